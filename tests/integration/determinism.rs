//! Same seed, same bits: run to run, with 1 or 2 threads, and on every SIMD width.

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

/// The bits of one scene and two rollouts as computed, before the solver had any SIMD dispatch, by the SSE2-only
/// build of 2026-12-12 (commit ad811eb, `crates/task/examples/fingerprint.rs`). The solver now runs AVX-512, AVX2 or
/// SSE2 copies of its loops, whichever the machine has; every copy computes the same IEEE operations per lane, so
/// every machine must reproduce these bits (and so the committed docs/results). A change meant to alter the physics
/// must update them, and regenerate docs/results.
#[test]
fn every_simd_width_reproduces_the_recorded_bits() {
    let s = scene(Target::RightLowerLeg, 21);
    assert_eq!(s.drop_steps, 283);
    assert_eq!(digest(&s.cloth), 0x7036_4c60_8d39_8959, "settled blanket");
    for (action, state, reward) in [
        (
            [0.0, 0.476, 0.0, -0.514],
            0x7c59_a66b_dd03_ec45,
            -61.68225f32,
        ),
        ([0.3, -0.2, -0.6, 0.7], 0xf027_0ba9_164f_1351, -578.03735),
    ] {
        let r = rollout(&s, &task::Action::new(action).expect("in range"));
        assert_eq!(digest(&r.cloth), state, "final blanket after {action:?}");
        assert_eq!(
            r.reward.total.to_bits(),
            reward.to_bits(),
            "reward of {action:?}"
        );
    }
}
