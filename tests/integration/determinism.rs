//! Same seed, same bits: run to run and with 1 or 2 threads.

use bedding_tests::{digest, random_actions, scene};
use human::Target;
use rayon::prelude::*;
use task::rollout;

#[test]
fn same_seed_gives_identical_scene_and_rollout() {
    let a = scene(Target::RightLowerLeg, 3);
    let b = scene(Target::RightLowerLeg, 3);
    assert_eq!(digest(&a.cloth), digest(&b.cloth));
    assert_eq!(a.observation, b.observation);
    let action = random_actions(1, 5)[0];
    let ra = rollout(&a, &action);
    let rb = rollout(&b, &action);
    assert_eq!(digest(&ra.cloth), digest(&rb.cloth));
    assert_eq!(ra.reward.total.to_bits(), rb.reward.total.to_bits());
    let c = scene(Target::RightLowerLeg, 4);
    assert_ne!(
        a.observation, c.observation,
        "different seeds give different poses"
    );
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let s = scene(Target::LowerLegs, 8);
    let actions = random_actions(4, 17);
    let run = |threads: usize| -> Vec<(u64, u32)> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            actions
                .par_iter()
                .map(|a| {
                    let r = rollout(&s, a);
                    (digest(&r.cloth), r.reward.total.to_bits())
                })
                .collect()
        })
    };
    assert_eq!(run(1), run(2));
}
