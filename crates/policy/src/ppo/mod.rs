//! PPO for one-step episodes (docs/NETWORKS.md §3, docs/REFERENCE.md §11) on candle.
//!
//! An episode is (s, a, r): the pose observation, one action, its reward. So the return is r, the GAE advantage
//! is exactly `A = r − V(s)` for any γ, λ, and the critic's target is r (docs/NETWORKS.md §3.4).
//!
//! - Actor: 12 → 50 → 50 (tanh) → d means, d the width of the action (its space's dimension: 4 for the paper's
//!   pull, [`Ppo::new`]), plus the log-std either as d more outputs of the last layer ([`LogStd::StateDependent`],
//!   RLlib's default that the paper ran) or as a free d-vector ([`LogStd::Free`]).
//! - Actions: `u ~ N(μ, σ)`; the environment gets `clip(u, −1, 1)` ([`Squash::Clip`], the paper) or `tanh(u)`
//!   ([`Squash::Tanh`]). The pre-squash `u` is stored, so the tanh Jacobian cancels in the probability ratio
//!   (docs/NETWORKS.md §3.5 item 3) and the loss uses the Gaussian log-density of `u`.
//! - Critic: a separate 12 → 50 → 50 (tanh) → 1 network, fit to r (optionally with RLlib's value clip) or to
//!   r / running-std(r).
//! - Loss per minibatch: `−mean(min(ρÂ, clip(ρ, 1−ε, 1+ε)Â)) + β·mean(KL(old‖new)) + c_v·mean(value loss)`,
//!   `Â` standardised over the whole batch; β adapted once per iteration (×1.5 if KL > 2·target, ×0.5 if
//!   KL < target/2). Adam (TF1 form), optional global-norm gradient clipping.
//!
//! Determinism: the network work runs on a private one-thread rayon pool; rollouts run in parallel on the
//! caller's pool but each depends only on (seed, global rollout index, action); action noise and minibatch
//! shuffles come from ChaCha8 streams derived from (seed, iteration). So results are bit-identical for any
//! thread count, and a run resumed from a checkpoint continues exactly as an uninterrupted one.
//!
//! Files: `config` (presets, settings, errors), `gaussian` (log-density, KL), `network` (actor, critic),
//! `loss` (clipped surrogate, value loss and their gradients), `adam` (the optimiser), `stats` (batch
//! statistics), `trainer` (the iteration loop), `checkpoint` (resume state).

mod adam;
mod checkpoint;
mod config;
mod gaussian;
mod loss;
mod network;
mod stats;
mod trainer;

pub use checkpoint::{CHECKPOINT_FORMAT, Checkpoint};
pub use config::{
    ADVANTAGE_STD_FLOOR, HIDDEN, LogStd, OBS_DIM, PpoConfig, PpoError, Preset, Squash,
};
pub use gaussian::{Gaussian, gaussian_log_prob, log_one_minus_tanh_sq, tanh_gaussian_log_prob};
pub use loss::{clipped_surrogate, value_loss};
pub use network::{Actor, Named};
pub use stats::RunningStats;
pub use trainer::{Episodes, IterationLog, Ppo, StepOutcome};

#[cfg(test)]
mod tests;
