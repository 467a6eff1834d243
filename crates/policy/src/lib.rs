//! Learners of bedding and their glue to the task.
//!
//! - [`cmaes`]: a native CMA-ES with pycma 4.6 parity (ask/tell, bounds, restarts).
//! - [`collect`]: the paper's per-pose CMA-ES data collection (no I/O).
//! - [`data`]: the records of a data-collection file.
//! - [`evaluate`]: seeded evaluation of a policy (model, random, CMA-ES oracle) over fresh poses.
//! - [`mlp`]: the 12-32-32-4 policy network on candle.
//! - [`model`]: model files (safetensors with bedding metadata) and observation checks.
//! - [`ppo`]: PPO for one-step episodes (Gaussian actor, critic, clipped surrogate, adaptive KL) and its model files.
//! - [`supervised`]: supervised training of the network on collected pairs.
//!
//! Every routine is deterministic: randomness comes only from the `rand::Rng` or seed the caller passes in, so
//! the same seed gives bit-identical results whatever the thread count.

#![forbid(unsafe_code)]

pub mod cmaes;
pub mod collect;
pub mod data;
pub mod evaluate;
pub mod mlp;
pub mod model;
pub mod ppo;
pub mod supervised;
