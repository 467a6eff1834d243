//! Determinism and divergence reporting.

use cloth::{
    BoxCollider, Capsule, ClothMesh, ClothParams, ClothState, CollisionWorld, DivergenceReason,
    GridSpec, Gripper, Solver, Vec3, step,
};

/// A drop, grasp, lift, drag and release on a small sheet over a capsule and a mattress; returns the final state.
fn scripted_rollout(use_free_function: bool) -> ClothState {
    let spec = GridSpec {
        n_x: 16,
        n_y: 20,
        width_m: 0.6,
        length_m: 0.8,
    };
    let params = ClothParams::default();
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    let mattress = BoxCollider {
        min: Vec3::new(-0.3, -0.5, 0.43),
        max: Vec3::new(0.3, 0.5, 0.58),
    };
    let leg = Capsule::new(
        Vec3::new(0.05, -0.3, 0.64),
        Vec3::new(0.08, 0.3, 0.63),
        0.06,
    );
    let world = CollisionWorld::new(vec![leg], vec![mattress], Some(0.0));
    let mut state = ClothState::placed(&mesh, Vec3::new(0.01, 0.02, 0.9), 0.1);
    let mut solver = Solver::new(&mesh);
    let mut advance = |state: &mut ClothState, gripper: Option<(&mut Gripper, Vec3)>| {
        if use_free_function {
            step(&mesh, state, &world, &params, gripper, 0.01, 6).unwrap();
        } else {
            solver
                .step(&mesh, state, &world, &params, gripper, 0.01, 6)
                .unwrap();
        }
    };
    for _ in 0..60 {
        advance(&mut state, None);
    }
    let anchors = Gripper::nearest_vertices_xy(&state, Vec3::new(0.25, 0.3, 0.0), 4);
    let mut gripper = Gripper::new(state.positions[anchors[0] as usize], 0.025);
    gripper.attach(&state, &anchors);
    for n in 0..50 {
        let d = if n < 25 {
            Vec3::new(0.0, 0.0, 0.005)
        } else {
            Vec3::new(-0.004, -0.003, 0.0)
        };
        let target = gripper.centre + d;
        advance(&mut state, Some((&mut gripper, target)));
    }
    gripper.release();
    let c = gripper.centre;
    for _ in 0..20 {
        advance(&mut state, Some((&mut gripper, c)));
    }
    state
}

fn bits(s: &ClothState) -> Vec<u32> {
    s.positions
        .iter()
        .chain(&s.velocities)
        .flat_map(|v| v.to_array())
        .map(f32::to_bits)
        .collect()
}

#[test]
fn same_calls_give_bit_identical_states() {
    let a = scripted_rollout(false);
    let b = scripted_rollout(false);
    assert_eq!(bits(&a), bits(&b));
    // The allocation-free solver and the free function are the same computation.
    let c = scripted_rollout(true);
    assert_eq!(bits(&a), bits(&c));
    assert!(a.is_finite());
}

fn small_scene() -> (ClothMesh, ClothState, CollisionWorld, ClothParams) {
    let spec = GridSpec {
        n_x: 8,
        n_y: 8,
        width_m: 0.3,
        length_m: 0.3,
    };
    let params = ClothParams {
        damping_per_s: 0.0,
        ..ClothParams::default()
    };
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    let state = ClothState::placed(&mesh, Vec3::new(0.0, 0.0, 100.0), 0.0);
    // No colliders: nothing may catch a runaway vertex before the check does.
    (
        mesh,
        state,
        CollisionWorld::new(vec![], vec![], None),
        params,
    )
}

#[test]
fn huge_initial_velocity_is_reported_as_too_fast_in_the_first_substep() {
    let (mesh, mut state, world, params) = small_scene();
    state.velocities[5] = Vec3::new(1000.0, 0.0, 0.0);
    let err = step(&mesh, &mut state, &world, &params, None, 0.01, 6).unwrap_err();
    assert_eq!(err.substep, 1);
    match err.reason {
        DivergenceReason::TooFast {
            vertex,
            speed_m_s,
            limit_m_s,
        } => {
            assert!(speed_m_s > 50.0 && limit_m_s == 50.0);
            // The constraints spread the kick along the first row (vertices 0..8) within the substep.
            assert!(vertex < 8, "fastest vertex {vertex}");
        }
        other => panic!("expected TooFast, got {other:?}"),
    }
    assert!(
        err.to_string()
            .starts_with("cloth diverged in substep 1: vertex ")
    );
}

#[test]
fn divergence_names_the_substep_in_which_the_speed_limit_is_crossed() {
    // Falling at 40 m/s with h = 0.02 s and no damping: after k substeps v = 40 + 9.81 * 0.02 k, which first
    // exceeds 50 m/s at k = 51.
    let (mesh, mut state, world, params) = small_scene();
    for v in &mut state.velocities {
        *v = Vec3::new(0.0, 0.0, -40.0);
    }
    let err = step(&mesh, &mut state, &world, &params, None, 2.0, 100).unwrap_err();
    assert_eq!(err.substep, 51);
    assert!(matches!(err.reason, DivergenceReason::TooFast { .. }));
}

#[test]
fn absurd_time_step_with_rigid_constraints_is_an_error_not_silent_garbage() {
    let (mesh, mut state, world, mut params) = small_scene();
    params.stretch_compliance_m_per_n = 0.0;
    params.shear_compliance_m_per_n = 0.0;
    params.bend_compliance_m_per_n = 0.0;
    let err = step(&mesh, &mut state, &world, &params, None, 30.0, 1).unwrap_err();
    assert_eq!(err.substep, 1);
    assert!(matches!(err.reason, DivergenceReason::TooFast { .. }));
}

#[test]
fn non_finite_state_is_reported_not_propagated_silently() {
    let (mesh, mut state, world, params) = small_scene();
    state.positions[3].y = f32::NAN;
    let err = step(&mesh, &mut state, &world, &params, None, 0.01, 6).unwrap_err();
    assert_eq!(err.substep, 1);
    assert!(matches!(err.reason, DivergenceReason::NonFinite { .. }));
    let (mesh, mut state, world, params) = small_scene();
    state.velocities[0].x = f32::INFINITY;
    let err = step(&mesh, &mut state, &world, &params, None, 0.01, 6).unwrap_err();
    assert!(matches!(
        err.reason,
        DivergenceReason::NonFinite { vertex: _ }
    ));
}
