//! Helpers shared by the collision tests: random offsets and the mattress box of a bed.

use glam::Vec3;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::shapes::BoxCollider;

/// A vector with every component uniform in `-half..half`, m.
pub(super) fn random_vec(rng: &mut ChaCha8Rng, half: f32) -> Vec3 {
    Vec3::new(
        rng.random_range(-half..half),
        rng.random_range(-half..half),
        rng.random_range(-half..half),
    )
}

/// The mattress of a bed: a box 0.88 x 2.1 x 0.15 m, top at z = 0.58 m.
pub(super) fn mattress() -> BoxCollider {
    BoxCollider {
        min: Vec3::new(-0.44, -1.05, 0.43),
        max: Vec3::new(0.44, 1.05, 0.58),
    }
}
