//! Energy bookkeeping (docs/SOLVER.md section 6, item 12): free fall must not gain energy; a damped swinging sheet must
//! lose it monotonically.

use cloth::{ClothMesh, ClothParams, ClothState, CollisionWorld, GridSpec, Gripper, Solver, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Kinetic plus gravitational energy. The constraints' C^2 / (2 alpha) is left out on purpose: at the default
/// compliances the bending constraints are solver-limited (alpha / h^2 is ~100x smaller than w), so their residual
/// C is iteration error, not stored elastic energy, and adding it produces spurious spikes of tenths of a joule.
fn total_energy_j(mesh: &ClothMesh, state: &ClothState, params: &ClothParams) -> f64 {
    state.kinetic_energy_j(mesh) + state.gravitational_energy_j(mesh, params.gravity_m_s2)
}

#[test]
fn free_fall_without_damping_or_contact_never_gains_energy() {
    let spec = GridSpec {
        n_x: 10,
        n_y: 10,
        width_m: 0.3,
        length_m: 0.3,
    };
    let params = ClothParams {
        damping_per_s: 0.0,
        ..ClothParams::default()
    };
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    let mut state = ClothState::placed(&mesh, Vec3::new(0.0, 0.0, 3.0), 0.3);
    // A tumbling, crumpling start: random velocities of up to 1 m/s per component.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for v in &mut state.velocities {
        *v = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
    }
    let world = CollisionWorld::new(vec![], vec![], None);
    let mut solver = Solver::new(&mesh);
    let e0 = total_energy_j(&mesh, &state, &params);
    let mut max_rel_gain = f64::MIN;
    for _ in 0..100 {
        solver
            .step(&mesh, &mut state, &world, &params, None, 0.01, 6)
            .unwrap();
        let e = total_energy_j(&mesh, &state, &params);
        max_rel_gain = max_rel_gain.max((e - e0) / e0.abs());
    }
    eprintln!("free fall: initial energy {e0:.6} J, max relative gain {max_rel_gain:.3e}");
    assert!(max_rel_gain <= 1e-4, "energy grew by {max_rel_gain}");
}

/// Total energy of a 15 x 15 sheet pinned along one edge, released horizontal, sampled every 0.1 s for 3 s.
fn swing_energies(damping_per_s: f32) -> Vec<f64> {
    let spec = GridSpec {
        n_x: 15,
        n_y: 15,
        width_m: 0.5,
        length_m: 0.5,
    };
    let params = ClothParams {
        damping_per_s,
        ..ClothParams::default()
    };
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    let mut state = ClothState::placed(&mesh, Vec3::new(0.0, 0.0, 1.0), 0.0);
    let edge: Vec<u32> = (0..15).map(|i| spec.vertex_index(i, 0)).collect();
    let mut gripper = Gripper::new(Vec3::new(0.0, -0.25, 1.0), 0.01);
    gripper.attach(&state, &edge);
    let centre = gripper.centre;
    let world = CollisionWorld::new(vec![], vec![], None);
    let mut solver = Solver::new(&mesh);
    let mut energies = vec![total_energy_j(&mesh, &state, &params)];
    for step in 1..=300 {
        solver
            .step(
                &mesh,
                &mut state,
                &world,
                &params,
                Some((&mut gripper, centre)),
                0.01,
                6,
            )
            .unwrap();
        if step % 10 == 0 {
            energies.push(total_energy_j(&mesh, &state, &params));
        }
    }
    energies
}

#[test]
fn damped_swinging_sheet_loses_energy_monotonically() {
    let e = swing_energies(1.0);
    eprintln!("damped swing energies every 0.1 s: {e:?}");
    for w in e.windows(2) {
        assert!(w[1] < w[0], "energy rose: {e:?}");
    }
    // The sheet's centre falls by 0.25 m: 0.075 kg x 9.81 x 0.25 = 0.18 J leaves the system once it hangs still.
    let lost = e[0] - e[e.len() - 1];
    assert!(lost > 0.15, "only {lost} J dissipated");
}

#[test]
fn undamped_swinging_sheet_does_not_gain_energy() {
    let e = swing_energies(0.0);
    eprintln!("undamped swing energies every 0.1 s: {e:?}");
    for x in &e[1..] {
        assert!(*x <= e[0] + 1e-6, "energy above the initial value: {e:?}");
    }
}
