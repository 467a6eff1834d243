//! What the task-level measurement examples share (`convergence_sweep`, `settle_sweep`): fixed random actions, the
//! covered-point count after each, and the mean absolute difference of two such lists (docs/PHYSICS.md "Task-level
//! convergence").

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use task::{Action, Scene, rollout};

/// `n` uniform actions in [-1, 1]^4 from a ChaCha8 stream seeded with `seed`, components drawn in order.
pub fn random_actions(n: usize, seed: u64) -> Vec<Action> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            Action::new([0; 4].map(|_: i32| rng.random_range(-1.0f32..=1.0))).expect("in range")
        })
        .collect()
}

/// The number of body points covered after each action's rollout from `scene` (in parallel; the counts do not
/// depend on the thread count).
pub fn covered_counts(scene: &Scene, actions: &[Action]) -> Vec<f32> {
    actions
        .par_iter()
        .map(|a| rollout(scene, a).covered.iter().filter(|&&c| c).count() as f32)
        .collect()
}

/// The mean of |a_i - b_i|.
pub fn mean_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32
}
