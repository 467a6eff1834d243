//! Shared fixtures for the cross-crate integration tests.

#![forbid(unsafe_code)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use task::{Action, Scene, SceneSpec, TaskConfig};

/// `n` actions drawn uniformly from [-1, 1]^4 with a fixed seed.
pub fn random_actions(n: usize, seed: u64) -> Vec<Action> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let mut u = [0.0f32; 4];
            for v in &mut u {
                *v = rng.random_range(-1.0..=1.0);
            }
            Action::new(u).expect("in range")
        })
        .collect()
}

/// A random-pose scene for `target` and `seed` with the default configuration.
pub fn scene(target: human::Target, seed: u64) -> Scene {
    Scene::build(&TaskConfig::default(), SceneSpec::new(target), seed)
        .expect("default scene builds")
}

/// FNV-1a digest of a blanket state's position and velocity bits.
pub fn digest(state: &cloth::ClothState) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for v in state.positions.iter().chain(&state.velocities) {
        for c in v.to_array() {
            for b in c.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x100000001b3);
            }
        }
    }
    h
}
