//! Contact physics: Coulomb friction on an incline (docs/SOLVER.md section 6, item 4), and a sheet dropped on a capsule
//! lying on a box that settles without penetrating anything (item 3, drape test of item 7).

use cloth::reference::ReferenceSolver;
use cloth::{
    BoxCollider, Capsule, ClothMesh, ClothParams, ClothState, CollisionWorld, GridSpec, Plane,
    Solver, Vec3,
};

/// A 3 x 3 patch (10 cm) resting on a plane inclined by `theta` about x; returns (downhill displacement after
/// `t_s`, downhill speed after `t_s`, max distance of the patch from the plane's margin shell).
fn slide_on_incline(theta: f32, mu: f32, t_s: f32) -> (f32, f32, f32) {
    let spec = GridSpec {
        n_x: 3,
        n_y: 3,
        width_m: 0.1,
        length_m: 0.1,
    };
    let params = ClothParams {
        friction: mu,
        damping_per_s: 0.0,
        ..ClothParams::default()
    };
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    let normal = Vec3::new(0.0, theta.sin(), theta.cos());
    let downhill = Vec3::new(0.0, theta.cos(), -theta.sin());
    let plane = Plane::new(normal, Vec3::ZERO);
    let world = CollisionWorld::new(vec![], vec![], None).with_planes(vec![plane]);
    let margin = params.collision_margin_m;
    let mut state = ClothState {
        positions: mesh
            .rest_positions()
            .iter()
            .map(|p| Vec3::X * p.x + downhill * p.y + normal * margin)
            .collect(),
        velocities: vec![Vec3::ZERO; mesh.n_vertices()],
    };
    let start = state.positions.clone();
    let mut solver = Solver::new(&mesh);
    let steps = (t_s / 0.01).round() as usize;
    let mut max_gap = 0.0f32;
    for _ in 0..steps {
        solver
            .step(&mesh, &mut state, &world, &params, None, 0.01, 6)
            .unwrap();
        for p in &state.positions {
            max_gap = max_gap.max((normal.dot(*p) - margin).abs());
        }
    }
    let n = state.positions.len() as f32;
    let disp = state
        .positions
        .iter()
        .zip(&start)
        .map(|(p, s)| (*p - *s).dot(downhill))
        .sum::<f32>()
        / n;
    let speed = state
        .velocities
        .iter()
        .map(|v| v.dot(downhill))
        .sum::<f32>()
        / n;
    (disp, speed, max_gap)
}

#[test]
fn patch_sticks_on_an_incline_flatter_than_the_friction_angle() {
    let mu = 0.5;
    for tan_theta in [0.2f32, 0.45] {
        let (disp, speed, gap) = slide_on_incline(tan_theta.atan(), mu, 1.0);
        eprintln!("tan {tan_theta}: displacement {disp:e} m, speed {speed:e} m/s, gap {gap:e} m");
        assert!(
            disp.abs() < 1e-4,
            "slid {disp} m at tan(theta) = {tan_theta}"
        );
        assert!(speed.abs() < 1e-3);
        assert!(gap < 1e-4, "left the surface by {gap} m");
    }
}

#[test]
fn patch_slides_with_acceleration_g_sin_minus_mu_cos_on_a_steeper_incline() {
    let mu = 0.5;
    let t = 0.5;
    for tan_theta in [0.8f32, 1.5] {
        let theta = tan_theta.atan();
        let a = 9.81 * (theta.sin() - mu * theta.cos());
        let (disp, speed, gap) = slide_on_incline(theta, mu, t);
        eprintln!(
            "tan {tan_theta}: a {a}, speed {speed} (expected {}), disp {disp} (expected {})",
            a * t,
            0.5 * a * t * t
        );
        assert!(
            (speed / (a * t) - 1.0).abs() < 0.01,
            "speed {speed} vs {}",
            a * t
        );
        assert!(
            (disp / (0.5 * a * t * t) - 1.0).abs() < 0.02,
            "displacement {disp} vs {}",
            0.5 * a * t * t
        );
        assert!(gap < 1e-4);
    }
}

#[test]
fn frictionless_patch_slides_with_g_sin_theta() {
    let theta = 0.3f32;
    let (_, speed, _) = slide_on_incline(theta, 0.0, 0.5);
    assert!(
        (speed / (9.81 * theta.sin() * 0.5) - 1.0).abs() < 0.01,
        "speed {speed}"
    );
}

/// Drops a 20 x 20 sheet on a capsule lying on a table for `steps` x 10 ms with the fast or the reference solver;
/// returns the final state, the deepest penetration seen, the largest max speed over the last `window` steps and
/// the contacts of the last substep.
fn drop_on_capsule(
    use_reference: bool,
    steps: usize,
    window: usize,
) -> (ClothMesh, CollisionWorld, ClothState, f32, f32, u32) {
    let spec = GridSpec {
        n_x: 20,
        n_y: 20,
        width_m: 0.8,
        length_m: 0.8,
    };
    let params = ClothParams::default();
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    let table = BoxCollider {
        min: Vec3::new(-0.25, -0.6, 0.3),
        max: Vec3::new(0.25, 0.6, 0.5),
    };
    let capsule = Capsule::new(Vec3::new(0.0, -0.3, 0.56), Vec3::new(0.0, 0.3, 0.56), 0.06);
    let world = CollisionWorld::new(vec![capsule], vec![table], Some(0.0));
    let mut state = ClothState::placed(&mesh, Vec3::new(0.02, 0.05, 0.9), 0.2);
    let mut solver = Solver::new(&mesh);
    let mut reference = ReferenceSolver::new(&mesh);
    let mut worst_depth = 0.0f32;
    let mut window_speed = 0.0f32;
    let mut contacts = 0;
    for n in 0..steps {
        let stats = if use_reference {
            reference.step(&mesh, &mut state, &world, &params, None, 0.01, 6)
        } else {
            solver.step(&mesh, &mut state, &world, &params, None, 0.01, 6)
        }
        .unwrap();
        contacts = stats.contacts_last_substep;
        for p in &state.positions {
            worst_depth = worst_depth.max(world.penetration_depth_m(*p));
        }
        if n + window >= steps {
            window_speed = window_speed.max(stats.max_speed_m_s);
        }
    }
    (mesh, world, state, worst_depth, window_speed, contacts)
}

#[test]
fn sheet_dropped_on_a_capsule_lying_on_a_box_settles_without_penetration() {
    // Run with both solvers: the criterion must not depend on the Gauss-Seidel order. The corner flaps swing out
    // slowly (damping 1/s), so "settled" is judged over a whole second (6-7 s), not at one instant: a single sample
    // at 5 s read 0.013 m/s for the reference and 0.026 m/s for the fast solver, while both exceed 0.02 m/s at other
    // instants around 5 s.
    for use_reference in [false, true] {
        let (mesh, world, state, worst_depth, max_speed, contacts) =
            drop_on_capsule(use_reference, 700, 100);
        let top_z = state.positions.iter().map(|p| p.z).fold(f32::MIN, f32::max);
        let low_z = state.positions.iter().map(|p| p.z).fold(f32::MAX, f32::min);
        eprintln!(
            "drop (reference {use_reference}): worst depth {worst_depth:e} m, max speed over 6-7 s {max_speed} m/s, \
             z {low_z}..{top_z}, contacts {contacts}, max strain {}",
            mesh.max_edge_strain(&state)
        );
        assert!(
            worst_depth <= 0.002,
            "a vertex was {worst_depth} m inside a shape"
        );
        assert!(max_speed < 0.02, "still moving at {max_speed} m/s");
        // Draped over the capsule (top 0.62 + margin) with the flaps hanging over the table's long sides.
        assert!((top_z - 0.626).abs() < 0.01, "top z {top_z}");
        assert!(low_z < 0.45, "flaps do not hang: lowest z {low_z}");
        // It rests on the capsule and the table edges (measured: 49 vertex contacts in the last substep).
        assert!(contacts > 20, "only {contacts} contacts");
        assert!(
            state
                .positions
                .iter()
                .all(|p| world.penetration_depth_m(*p) <= 0.002)
        );
    }
}
