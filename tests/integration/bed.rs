//! The bed is solid from the floor to the mattress top: a blanket dropped off-centre (the varied-blanket condition)
//! hangs over the foot and side edges, and pulling it toward the head must not drag a flap up under the mattress
//! and through it. With the mattress modelled as a 15 cm slab over empty space, these six evaluation episodes of a
//! right-lower-leg policy (pose seeds and actions from its varied-blanket evaluation) all diverged at 4 substeps: a
//! flap vertex entered the slab's bottom face and was pushed out through the top in one substep (65-75 m/s).

use human::Target;
use rayon::prelude::*;
use task::{Action, Outcome, Scene, SceneSpec, TaskConfig, rollout};

const EPISODES: [(u64, [f32; 4]); 6] = [
    (
        9605273272651686053,
        [0.7904561, 0.599113, -0.13770261, -0.17843133],
    ),
    (
        11641717006720518597,
        [0.93318975, 0.6385995, 0.122752234, -0.27841428],
    ),
    (
        16021005827620366782,
        [0.7912736, 0.65463364, -0.027294463, -0.15231104],
    ),
    (
        1842906104718223194,
        [0.7865714, 0.60510445, -0.112393826, -0.13675138],
    ),
    (
        16789038870706065479,
        [0.9205402, 0.6331185, 0.123589024, -0.23533978],
    ),
    (
        4465755985612652823,
        [0.76785326, 0.64266884, 0.17662609, -0.17437658],
    ),
];

#[test]
fn pulling_an_off_centre_blanket_over_the_foot_edge_does_not_diverge() {
    let config = TaskConfig::default();
    let spec = SceneSpec {
        vary_blanket: true,
        ..SceneSpec::new(Target::RightLowerLeg)
    };
    let outcomes: Vec<(u64, Outcome, f32)> = EPISODES
        .par_iter()
        .map(|&(seed, a)| {
            let scene = Scene::build(&config, spec, seed).expect("scene builds");
            let r = rollout(&scene, &Action::new(a).expect("in range"));
            let depth = r
                .cloth
                .positions
                .iter()
                .map(|p| scene.world.penetration_depth_m(*p))
                .fold(0.0, f32::max);
            (seed, r.outcome, depth)
        })
        .collect();
    for (seed, outcome, depth) in outcomes {
        assert_eq!(outcome, Outcome::Completed, "pose seed {seed}");
        assert!(
            depth <= 0.002,
            "pose seed {seed}: {depth} m inside a collider"
        );
    }
}
