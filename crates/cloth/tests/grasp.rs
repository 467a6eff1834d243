//! Kinematic grasp (docs/SOLVER.md 3.5): attached vertices follow the gripper exactly; released vertices move freely;
//! the sphere pushes free vertices out.

use cloth::{
    BoxCollider, ClothMesh, ClothParams, ClothState, CollisionWorld, GridSpec, Gripper, Solver,
    Vec3,
};

fn sheet_on_table() -> (ClothMesh, ClothState, CollisionWorld, ClothParams, Solver) {
    let spec = GridSpec {
        n_x: 20,
        n_y: 20,
        width_m: 0.6,
        length_m: 0.6,
    };
    let params = ClothParams::default();
    let mesh = ClothMesh::grid(&spec, &params).unwrap();
    let table = BoxCollider {
        min: Vec3::new(-0.5, -0.5, 0.3),
        max: Vec3::new(0.5, 0.5, 0.5),
    };
    let world = CollisionWorld::new(vec![], vec![table], Some(0.0));
    let mut state = ClothState::placed(&mesh, Vec3::new(0.0, 0.0, 0.52), 0.0);
    let mut solver = Solver::new(&mesh);
    for _ in 0..50 {
        solver
            .step(&mesh, &mut state, &world, &params, None, 0.01, 6)
            .unwrap();
    }
    (mesh, state, world, params, solver)
}

#[test]
fn attached_vertices_track_the_gripper_exactly_and_move_freely_after_release() {
    let (mesh, mut state, world, params, mut solver) = sheet_on_table();
    let grasp_point = Vec3::new(0.1, -0.05, 0.0);
    let anchors = Gripper::nearest_vertices_xy(&state, grasp_point, 4);
    let mut gripper = Gripper::new(state.positions[anchors[0] as usize], 0.025);
    gripper.attach(&state, &anchors);
    // Lift at 0.5 m/s for 0.4 s, then move sideways for 0.2 s, checking every step.
    for n in 0..60 {
        let motion = if n < 40 {
            Vec3::new(0.0, 0.0, 0.005)
        } else {
            Vec3::new(0.005, 0.0, 0.0)
        };
        let target = gripper.centre + motion;
        solver
            .step(
                &mesh,
                &mut state,
                &world,
                &params,
                Some((&mut gripper, target)),
                0.01,
                6,
            )
            .unwrap();
        assert_eq!(gripper.centre, target);
        for (&a, &off) in gripper.attached.iter().zip(&gripper.offsets) {
            assert_eq!(
                state.positions[a as usize],
                target + off,
                "anchor {a} off the gripper at step {n}"
            );
        }
    }
    // The anchors carry the sheet up: the grasped corner region is lifted well above the table.
    assert!(state.positions[anchors[0] as usize].z > 0.7);
    let lifted: Vec<Vec3> = anchors
        .iter()
        .map(|&a| state.positions[a as usize])
        .collect();
    let snapshot = state.clone();
    gripper.release();

    // Released with the sphere gone: the former anchors fall with the sheet.
    let mut free = snapshot.clone();
    for _ in 0..30 {
        solver
            .step(&mesh, &mut free, &world, &params, None, 0.01, 6)
            .unwrap();
    }
    for (&a, before) in anchors.iter().zip(&lifted) {
        let now = free.positions[a as usize];
        assert!(
            now.z < before.z - 0.05,
            "released vertex {a} did not fall: {before} -> {now}"
        );
    }

    // Released with the sphere left in the air (the reference's behaviour): the former anchors, which sat inside
    // the sphere, are pushed out of it and no longer follow its offsets.
    let mut kept = snapshot;
    let centre = gripper.centre;
    for _ in 0..30 {
        solver
            .step(
                &mesh,
                &mut kept,
                &world,
                &params,
                Some((&mut gripper, centre)),
                0.01,
                6,
            )
            .unwrap();
    }
    let reach = gripper.radius_m + params.collision_margin_m;
    for &a in &anchors {
        let d = (kept.positions[a as usize] - centre).length();
        assert!(
            d >= reach - 1e-4,
            "released vertex {a} still inside the sphere ({d} m)"
        );
    }
}

#[test]
fn gripper_sphere_pushes_free_vertices_out() {
    let (mesh, mut state, world, params, mut solver) = sheet_on_table();
    // Press an empty sphere down into the middle of the sheet (2 cm below its rest height).
    let mut gripper = Gripper::new(Vec3::new(0.0, 0.0, 0.6), 0.025);
    for _ in 0..20 {
        let target = gripper.centre - Vec3::new(0.0, 0.0, 0.0035);
        solver
            .step(
                &mesh,
                &mut state,
                &world,
                &params,
                Some((&mut gripper, target)),
                0.01,
                6,
            )
            .unwrap();
    }
    let reach = gripper.radius_m + params.collision_margin_m;
    let closest = state
        .positions
        .iter()
        .map(|p| (*p - gripper.centre).length())
        .fold(f32::MAX, f32::min);
    assert!(
        closest >= reach - 1e-4,
        "a vertex is {closest} m from the sphere centre (reach {reach})"
    );
    // The sheet under the sphere was pushed down into contact: nothing got through to the table inside the sphere.
    assert!(gripper.centre.z < 0.54);
    assert!(
        state
            .positions
            .iter()
            .all(|p| world.penetration_depth_m(*p) == 0.0)
    );
}
