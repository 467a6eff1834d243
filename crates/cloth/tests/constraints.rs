//! Constraint-level physics: the XPBD oscillator, the static sag of a hanging chain, and the strain of a hanging
//! sheet versus the substep count (docs/SOLVER.md section 6, items 1 and 2).

use cloth::{ClothMesh, ClothParams, ClothState, CollisionWorld, GridSpec, Gripper, Solver, Vec3};

/// Period of a 1 kg particle on a 1 m XPBD distance constraint to a pinned particle, started at 1.5 m, no gravity,
/// sampled every 10 ms; upward zero crossings of C = l - 1 are interpolated linearly.
fn oscillator_period_s(substeps: u32, alpha: f32) -> f32 {
    let spec = GridSpec {
        n_x: 1,
        n_y: 2,
        width_m: 1.0,
        length_m: 1.0,
    };
    let params = ClothParams {
        area_density_kg_m2: 2.0, // 1 kg per vertex
        stretch_compliance_m_per_n: alpha,
        damping_per_s: 0.0,
        gravity_m_s2: Vec3::ZERO,
        ..ClothParams::default()
    };
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    assert_eq!(mesh.vertex_mass_kg(), 1.0);
    let mut state = ClothState::placed(&mesh, Vec3::ZERO, 0.0);
    state.positions[1].y += 0.5; // l = 1.5 m
    let world = CollisionWorld::new(vec![], vec![], None);
    let mut gripper = Gripper::new(state.positions[0], 0.01);
    gripper.attach(&state, &[0]);
    let centre = gripper.centre;
    let mut solver = Solver::new(&mesh);
    let dt = 0.01;
    let mut crossings = Vec::new();
    let mut prev_c = 0.5f32;
    for n in 1..=200 {
        solver
            .step(
                &mesh,
                &mut state,
                &world,
                &params,
                Some((&mut gripper, centre)),
                dt,
                substeps,
            )
            .unwrap();
        let c = (state.positions[1] - state.positions[0]).length() - 1.0;
        if prev_c < 0.0 && c >= 0.0 {
            let t = (n - 1) as f32 * dt + dt * (-prev_c / (c - prev_c));
            crossings.push(t);
        }
        prev_c = c;
    }
    assert!(crossings.len() >= 5, "only {} crossings", crossings.len());
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f32
}

#[test]
fn xpbd_oscillator_period_matches_two_pi_sqrt_alpha_m_for_any_substep_count() {
    let alpha = 1e-3;
    let analytic = 2.0 * std::f32::consts::PI * (alpha * 1.0f32).sqrt();
    let periods: Vec<f32> = [2, 4, 8, 16]
        .iter()
        .map(|&s| oscillator_period_s(s, alpha))
        .collect();
    eprintln!("analytic {analytic:.5} s, measured {periods:?}");
    for p in &periods {
        assert!(
            (p / analytic - 1.0).abs() < 0.015,
            "period {p} vs {analytic}"
        );
    }
    let spread = periods.iter().cloned().fold(f32::MIN, f32::max)
        - periods.iter().cloned().fold(f32::MAX, f32::min);
    assert!(
        spread / analytic < 0.01,
        "periods depend on substeps: {periods:?}"
    );
}

#[test]
fn hanging_chain_static_sag_matches_analytic_extension() {
    // 11 vertices of 0.05 kg, 0.1 m apart, hanging from the top one; bending made negligible (alpha 1e3 m/N).
    let n = 11usize;
    let spec = GridSpec {
        n_x: 1,
        n_y: n,
        width_m: 1.0,
        length_m: 1.0,
    };
    let alpha = 0.01f32;
    let params = ClothParams {
        area_density_kg_m2: 0.55, // 0.55 * 1 m^2 / 11 = 0.05 kg per vertex
        stretch_compliance_m_per_n: alpha,
        bend_compliance_m_per_n: 1e3,
        damping_per_s: 5.0,
        ..ClothParams::default()
    };
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    let m = mesh.vertex_mass_kg();
    assert!((m - 0.05).abs() < 1e-6);
    let mut state = ClothState {
        positions: (0..n)
            .map(|j| Vec3::new(0.0, 0.0, 2.0 - 0.1 * j as f32))
            .collect(),
        velocities: vec![Vec3::ZERO; n],
    };
    let world = CollisionWorld::new(vec![], vec![], None);
    let mut gripper = Gripper::new(state.positions[0], 0.01);
    gripper.attach(&state, &[0]);
    let centre = gripper.centre;
    let mut solver = Solver::new(&mesh);
    for _ in 0..600 {
        solver
            .step(
                &mesh,
                &mut state,
                &world,
                &params,
                Some((&mut gripper, centre)),
                0.01,
                10,
            )
            .unwrap();
    }
    assert!(
        state.max_speed_m_s() < 1e-3,
        "chain still moving at {}",
        state.max_speed_m_s()
    );
    // Edge k carries the weight of the n - 1 - k vertices below it: extension alpha (n - 1 - k) m g.
    let g = 9.81f32;
    let mut worst = 0.0f32;
    for k in 0..n - 1 {
        let ext = (state.positions[k] - state.positions[k + 1]).length() - 0.1;
        let expected = alpha * (n - 1 - k) as f32 * m * g;
        worst = worst.max((ext / expected - 1.0).abs());
    }
    let total = (state.positions[0] - state.positions[n - 1]).length() - 1.0;
    let expected_total = alpha * m * g * ((n - 1) * n / 2) as f32;
    eprintln!(
        "total sag {total:.5} m, analytic {expected_total:.5} m, worst edge rel. error {worst:.4}"
    );
    assert!((total / expected_total - 1.0).abs() < 0.01);
    assert!(worst < 0.02);
}

/// Max structural strain of a 20 x 20 sheet (0.6 m) hanging from its top row for 2 s.
fn hanging_sheet_max_strain(substeps: u32) -> f32 {
    let spec = GridSpec {
        n_x: 20,
        n_y: 20,
        width_m: 0.6,
        length_m: 0.6,
    };
    // Nearly inextensible stretch and shear so that the strain measures solver error, not the material.
    let params = ClothParams {
        stretch_compliance_m_per_n: 1e-6,
        shear_compliance_m_per_n: 1e-6,
        ..ClothParams::default()
    };
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    let mut state = ClothState::placed(&mesh, Vec3::ZERO, 0.0);
    // Hang it in the x-z plane: rest y becomes height, the top row (j = 19) at z = 2.
    for p in &mut state.positions {
        *p = Vec3::new(p.x, 0.0, 1.7 + p.y);
    }
    let top: Vec<u32> = (0..20).map(|i| spec.vertex_index(i, 19)).collect();
    let mut gripper = Gripper::new(Vec3::new(0.0, 0.0, 2.0), 0.01);
    gripper.attach(&state, &top);
    let centre = gripper.centre;
    let world = CollisionWorld::new(vec![], vec![], None);
    let mut solver = Solver::new(&mesh);
    for _ in 0..200 {
        solver
            .step(
                &mesh,
                &mut state,
                &world,
                &params,
                Some((&mut gripper, centre)),
                0.01,
                substeps,
            )
            .unwrap();
    }
    mesh.max_edge_strain(&state)
}

#[test]
fn hanging_sheet_max_strain_decreases_as_substeps_increase() {
    let strains: Vec<f32> = [2, 4, 8, 16]
        .iter()
        .map(|&s| hanging_sheet_max_strain(s))
        .collect();
    eprintln!("max strain at 2/4/8/16 substeps: {strains:?}");
    for w in strains.windows(2) {
        assert!(w[1] < 0.5 * w[0], "strain did not drop enough: {strains:?}");
    }
}
