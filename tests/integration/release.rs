//! Held vertices are kinematic and do not collide, so a vertex grasped on a fold, far below the gripper, can be
//! carried through the body. At the release it must be set on the body's surface, not shot out by the first
//! substep: these three evaluation episodes of a right-lower-leg policy (pose seeds and actions from its varied-body
//! evaluation) each carried a held vertex 10-13 cm into the torso, and all three diverged on the first substep after
//! the release (57 to 224 m/s at 4 to 16 substeps) before `Gripper::release_clear_of`.

use human::Target;
use rayon::prelude::*;
use task::{Action, Outcome, Phase, Scene, SceneSpec, TaskConfig, rollout_observed};

const EPISODES: [(u64, [f32; 4]); 3] = [
    (
        1221759443405324012,
        [0.80089223, 0.6777954, -0.029359706, -0.12748014],
    ),
    (
        16063022421399905915,
        [0.7739172, 0.6553282, 0.10119597, -0.17113353],
    ),
    (
        5340584430802210383,
        [0.79107964, 0.67445624, 0.08764242, -0.13353024],
    ),
];

/// What one episode showed: its outcome, the deepest held vertex at the end of the hold (m), the fastest vertex on
/// the first control step after the release (m/s) and the deepest vertex at the end (m).
fn run(seed: u64, action: [f32; 4]) -> (Outcome, f32, f32, f32) {
    let spec = SceneSpec {
        vary_body: true,
        ..SceneSpec::new(Target::RightLowerLeg)
    };
    let scene = Scene::build(&TaskConfig::default(), spec, seed).expect("scene builds");
    let (mut held_depth, mut first_settle_speed) = (0.0f32, None);
    let r = rollout_observed(&scene, &Action::new(action).expect("in range"), |v| {
        if v.phase == Phase::Hold {
            held_depth = v
                .gripper
                .attached
                .iter()
                .map(|&i| {
                    scene
                        .world
                        .penetration_depth_m(v.cloth.positions[i as usize])
                })
                .fold(0.0, f32::max);
        }
        if v.phase == Phase::Settle && first_settle_speed.is_none() {
            first_settle_speed = Some(v.cloth.max_speed_m_s());
        }
    });
    let end_depth = r
        .cloth
        .positions
        .iter()
        .map(|p| scene.world.penetration_depth_m(*p))
        .fold(0.0, f32::max);
    (
        r.outcome,
        held_depth,
        first_settle_speed.unwrap_or(f32::NAN),
        end_depth,
    )
}

#[test]
fn a_held_vertex_carried_into_the_body_is_set_on_its_surface_at_the_release() {
    let results: Vec<_> = EPISODES
        .par_iter()
        .map(|&(seed, a)| (seed, run(seed, a)))
        .collect();
    for (seed, (outcome, held_depth, speed, end_depth)) in results {
        println!(
            "pose seed {seed}: held vertex {:.0} mm deep at the end of the hold, {speed:.2} m/s max after the release, {outcome:?}",
            held_depth * 1e3
        );
        // The case arises: the carry left a held vertex deep inside a collider.
        assert!(
            held_depth > 0.05,
            "pose seed {seed}: held depth {held_depth}"
        );
        assert_eq!(outcome, Outcome::Completed, "pose seed {seed}");
        // Far below the 50 m/s divergence limit: the stretched cloth around the grasp recoils at a few m/s (the
        // reference's released bundle moved at 2-5 m/s, docs/REFERENCE.md Appendix A.2); measured 4.6-6.8 m/s.
        assert!(
            speed < 10.0,
            "pose seed {seed}: {speed} m/s after the release"
        );
        assert!(
            end_depth <= 0.002,
            "pose seed {seed}: {end_depth} m inside a collider at the end"
        );
    }
}
