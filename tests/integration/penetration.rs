//! No cloth vertex ends up deeper than 2 mm inside a body capsule or the mattress, after the drop and during and
//! after rollouts.

use bedding_tests::{random_actions, scene};
use human::Target;
use rayon::prelude::*;
use task::rollout_observed;

const MAX_DEPTH_M: f32 = 0.002;

fn max_depth(world: &cloth::CollisionWorld, positions: &[glam::Vec3], skip: &[u32]) -> f32 {
    positions
        .iter()
        .enumerate()
        .filter(|(i, _)| !skip.contains(&(*i as u32)))
        .map(|(_, p)| world.penetration_depth_m(*p))
        .fold(0.0, f32::max)
}

#[test]
fn no_penetration_after_the_drop_and_during_rollouts() {
    let s = scene(Target::LowerLegs, 11);
    let after_drop = max_depth(&s.world, &s.cloth.positions, &[]);
    assert!(after_drop <= MAX_DEPTH_M, "after the drop: {after_drop}");
    let actions = random_actions(12, 99);
    let worst: Vec<f32> = actions
        .par_iter()
        .map(|a| {
            let mut worst = 0.0f32;
            let r = rollout_observed(&s, a, |view| {
                // Grasped vertices are kinematic: they follow the gripper and are not collision-projected.
                worst = worst.max(max_depth(
                    &s.world,
                    &view.cloth.positions,
                    &view.gripper.attached,
                ));
            });
            worst.max(max_depth(&s.world, &r.cloth.positions, &[]))
        })
        .collect();
    println!("max penetration per action (m): {worst:?}");
    for (a, d) in actions.iter().zip(&worst) {
        assert!(*d <= MAX_DEPTH_M, "action {a}: depth {d}");
    }
}
