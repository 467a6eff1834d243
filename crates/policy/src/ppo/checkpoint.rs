//! The PPO checkpoint: everything a run needs to continue bit-identically, and its save/restore.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use super::adam::Moments;
use super::config::{PpoConfig, PpoError, check_action_dim};
use super::network::{Actor, Named, Tower};
use super::stats::{RunningStats, exact_f64};
use super::trainer::{IterationLog, Ppo};

/// Everything a training run needs to continue bit-identically.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    /// Always [`CHECKPOINT_FORMAT`].
    pub format: String,
    /// The hyperparameters.
    pub config: PpoConfig,
    /// The PPO seed.
    pub seed: u64,
    /// Components of the actions (the actor's width). Left out of the file for the paper's 4 (a pull), so
    /// checkpoints written before other widths existed read as 4 and pull checkpoints keep their bytes.
    #[serde(default = "pull_width", skip_serializing_if = "is_pull_width")]
    pub action_dim: usize,
    /// Iterations done.
    pub iteration: u32,
    /// Rollouts done.
    pub rollouts: u64,
    /// Current KL coefficient (a decimal string in JSON, so it reads back bit-exactly).
    #[serde(with = "exact_f64")]
    pub kl_coeff: f64,
    /// Reward statistics of the scaled critic.
    pub reward_stats: RunningStats,
    /// Adam steps taken.
    pub adam_steps: u64,
    /// Parameter tensors: name, shape, values.
    pub(super) params: Vec<Named>,
    pub(super) moments: Vec<Moments>,
    /// The log so far (informational: its numbers may read back one ulp off, training state does not).
    pub log: Vec<IterationLog>,
}

/// The `format` field of a checkpoint.
pub const CHECKPOINT_FORMAT: &str = "bedding-ppo-checkpoint-1";

fn pull_width() -> usize {
    crate::ACTION_DIM
}

fn is_pull_width(d: &usize) -> bool {
    *d == crate::ACTION_DIM
}

impl Ppo {
    /// The run's state, for a checkpoint.
    pub fn checkpoint(&self) -> Result<Checkpoint, PpoError> {
        let mut params = self.actor.named()?;
        params.extend(self.critic.named("critic")?);
        Ok(Checkpoint {
            format: CHECKPOINT_FORMAT.into(),
            config: self.config.clone(),
            seed: self.seed,
            action_dim: self.actor.action_dim(),
            iteration: self.iteration,
            rollouts: self.rollouts,
            kl_coeff: self.kl_coeff,
            reward_stats: self.reward_stats.clone(),
            adam_steps: self.adam_steps,
            params,
            moments: self.moments.clone(),
            log: self.log.clone(),
        })
    }

    /// Continues a run from its checkpoint.
    pub fn from_checkpoint(c: Checkpoint) -> Result<Ppo, PpoError> {
        if c.format != CHECKPOINT_FORMAT {
            return Err(PpoError::Format(format!(
                "checkpoint format is {:?}, expected {CHECKPOINT_FORMAT:?}",
                c.format
            )));
        }
        c.config.validate()?;
        check_action_dim(c.action_dim).map_err(|e| PpoError::Format(e.to_string()))?;
        let map: HashMap<String, (Vec<usize>, Vec<f32>)> =
            c.params.into_iter().map(|(n, s, v)| (n, (s, v))).collect();
        let actor = Actor::from_named(c.config.log_std, c.config.squash, c.action_dim, &map)?;
        let critic = Tower::from_named("critic", 1, &map)?;
        Ppo::assemble(
            c.config,
            c.seed,
            actor,
            critic,
            Some(c.moments),
            c.adam_steps,
            c.kl_coeff,
            c.reward_stats,
            c.iteration,
            c.rollouts,
            c.log,
        )
    }
}
