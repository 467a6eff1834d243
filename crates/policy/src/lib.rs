//! Generic learners of bedding: nothing here knows the task, the body or the blanket.
//!
//! - [`cmaes`]: a native CMA-ES with pycma 4.6 parity (ask/tell, bounds, restarts).
//! - [`mlp`]: the 12-32-32-4 policy network on candle.
//! - [`ppo`]: PPO for one-step episodes (Gaussian actor, critic, clipped surrogate, adaptive KL).
//! - [`random`]: seed derivation and the seeded shuffle.
//! - [`supervised`]: supervised training of the network on observation-action pairs.
//!
//! Every routine is deterministic: randomness comes only from the `rand::Rng` or seed the caller passes in, so
//! the same seed gives bit-identical results whatever the thread count.

#![forbid(unsafe_code)]

pub mod cmaes;
mod dense;
pub mod mlp;
pub mod ppo;
pub mod random;
pub mod supervised;

/// Width of the observation the networks read (the bedding task's `task::OBSERVATION_LEN`; the `bedding` crate
/// checks at compile time that the two agree).
pub const OBSERVATION_DIM: usize = 12;
/// Width of the action the networks write (gx, gy, rx, ry, normalised; the bedding task's four
/// `task::ACTION_COMPONENTS`).
pub const ACTION_DIM: usize = 4;
