//! PPO hyperparameters: the network widths, the squash and log-std choices, the presets (the paper's RLlib
//! settings) and their validation, and the error type of the PPO modules.

use serde::{Deserialize, Serialize};

/// Width of the observation.
pub const OBS_DIM: usize = crate::OBSERVATION_DIM;
/// Width of each hidden layer (docs/REFERENCE.md §11: `fcnet_hiddens = [50, 50]`).
pub const HIDDEN: usize = 50;
/// Floor of the advantage standard deviation in the batch standardisation (RLlib's 1e-4, docs/NETWORKS.md §3.5).
pub const ADVANTAGE_STD_FLOOR: f64 = 1e-4;

/// How the log-standard-deviation is produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LogStd {
    /// One extra output of the actor's last layer per action component (RLlib `free_log_std = False`, the paper).
    StateDependent,
    /// A free, state-independent vector, one entry per action component (CleanRL / SB3, docs/NETWORKS.md §3.6).
    Free,
}

/// How the Gaussian sample becomes an action in [-1, 1], applied to each component.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Squash {
    /// `clip(u, −1, 1)`; log-probabilities on the unclipped `u` (RLlib, the paper).
    Clip,
    /// `tanh(u)` (docs/NETWORKS.md §3.5 item 3).
    Tanh,
}

impl Squash {
    /// The action of a pre-squash sample.
    pub fn apply(self, u: f32) -> f32 {
        match self {
            Squash::Clip => u.clamp(-1.0, 1.0),
            Squash::Tanh => u.tanh(),
        }
    }
}

/// A named hyperparameter set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// The reference's RLlib settings (docs/REFERENCE.md §11).
    Paper,
    /// docs/NETWORKS.md §3.6: the paper's schedule with tanh, a free log-std from log 0.5, critic on scaled rewards.
    Tuned,
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Preset, String> {
        match s {
            "paper" => Ok(Preset::Paper),
            "tuned" => Ok(Preset::Tuned),
            other => Err(format!("unknown preset {other:?} (paper, tuned)")),
        }
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Preset::Paper => "paper",
            Preset::Tuned => "tuned",
        })
    }
}

/// PPO hyperparameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Rollouts per iteration (default 32, the paper's `train_batch_size`).
    pub rollouts_per_iteration: u32,
    /// Passes over each batch (default 50, `num_sgd_iter`).
    pub epochs: u32,
    /// Samples per Adam step (default 2, `sgd_minibatch_size`).
    pub minibatch_size: u32,
    /// Adam learning rate (default 5e-5).
    pub learning_rate: f64,
    /// Adam β1 (default 0.9).
    pub beta1: f64,
    /// Adam β2 (default 0.999).
    pub beta2: f64,
    /// Adam ε (default 1e-8, TF1).
    pub epsilon: f64,
    /// Clip parameter ε of the surrogate (default 0.3).
    pub clip: f64,
    /// Initial KL-penalty coefficient β (default 0.2; 0 disables the penalty).
    pub kl_coeff: f64,
    /// KL target of the adaptive rule (default 0.01).
    pub kl_target: f64,
    /// Value clip around V_old in reward units, or none (default 10).
    pub value_clip: Option<f64>,
    /// Fit the critic to r / running-std(r) instead of r (default false).
    pub scale_rewards: bool,
    /// Weight of the value loss (default 1).
    pub value_coeff: f64,
    /// Global-norm gradient clip, or none (default none, RLlib).
    pub max_grad_norm: Option<f64>,
    /// State-dependent or free log-std (default state-dependent).
    pub log_std: LogStd,
    /// Initial log-std, natural log of the normalised action's std (default 0: std 1).
    pub initial_log_std: f64,
    /// Clip or tanh (default clip).
    pub squash: Squash,
    /// Weight c_H of the entropy bonus: the loss subtracts c_H times the mean entropy of the pre-squash Gaussian,
    /// `Σ_j (log σ_j + ½ log 2πe)` per sample (Schulman et al. 2017 eq. 9; default 0, the paper: RLlib's
    /// `entropy_coeff = 0`; docs/NETWORKS.md §3.10). Left out of checkpoints when 0, so files written before it
    /// existed keep their bytes.
    #[serde(skip_serializing_if = "is_zero")]
    pub entropy_coeff: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig::preset(Preset::Paper)
    }
}

impl PpoConfig {
    /// The hyperparameters of a preset.
    pub fn preset(preset: Preset) -> PpoConfig {
        // docs/REFERENCE.md §11: RLlib 1.x PPO defaults plus learn.py's overrides.
        let paper = PpoConfig {
            rollouts_per_iteration: 32,
            epochs: 50,
            minibatch_size: 2,
            learning_rate: 5e-5,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
            clip: 0.3,
            kl_coeff: 0.2,
            kl_target: 0.01,
            value_clip: Some(10.0),
            scale_rewards: false,
            value_coeff: 1.0,
            max_grad_norm: None,
            log_std: LogStd::StateDependent,
            // RLlib's output layer starts near 0, so log-std ≈ 0 and std ≈ 1.
            initial_log_std: 0.0,
            squash: Squash::Clip,
            entropy_coeff: 0.0,
        };
        match preset {
            Preset::Paper => paper,
            // docs/NETWORKS.md §3.6 "Recommended PPO defaults" with the scaled-reward critic.
            Preset::Tuned => PpoConfig {
                value_clip: None,
                scale_rewards: true,
                log_std: LogStd::Free,
                initial_log_std: 0.5f64.ln(),
                squash: Squash::Tanh,
                ..paper
            },
        }
    }

    /// Rejects nonsense values.
    pub fn validate(&self) -> Result<(), PpoError> {
        let bad =
            |field: &'static str, problem: String| Err(PpoError::InvalidSetting { field, problem });
        if self.rollouts_per_iteration < 2 {
            return bad(
                "rollouts_per_iteration",
                "must be at least 2 (advantages are standardised)".into(),
            );
        }
        if self.epochs == 0 {
            return bad("epochs", "must be at least 1".into());
        }
        if self.minibatch_size == 0 || self.minibatch_size > self.rollouts_per_iteration {
            return bad(
                "minibatch_size",
                format!(
                    "must be in 1..={}, got {}",
                    self.rollouts_per_iteration, self.minibatch_size
                ),
            );
        }
        let positive = [
            ("learning_rate", self.learning_rate),
            ("epsilon", self.epsilon),
            ("clip", self.clip),
            ("kl_target", self.kl_target),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be finite and positive, got {v}"));
            }
        }
        for (name, v) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return bad(name, format!("must be in [0, 1), got {v}"));
            }
        }
        for (name, v) in [
            ("kl_coeff", self.kl_coeff),
            ("value_coeff", self.value_coeff),
            ("entropy_coeff", self.entropy_coeff),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, format!("must be finite and non-negative, got {v}"));
            }
        }
        for (name, v) in [
            ("value_clip", self.value_clip),
            ("max_grad_norm", self.max_grad_norm),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return bad(
                    name,
                    format!("must be finite and positive when set, got {v}"),
                );
            }
        }
        if !(self.initial_log_std.is_finite() && self.initial_log_std.abs() <= 5.0) {
            return bad(
                "initial_log_std",
                format!(
                    "must be finite and within [-5, 5], got {}",
                    self.initial_log_std
                ),
            );
        }
        Ok(())
    }
}

/// Rejects an actor without outputs: `action_dim` is the width of the action (the action space's dimension, 4
/// for the paper's pull).
pub(super) fn check_action_dim(action_dim: usize) -> Result<(), PpoError> {
    if action_dim == 0 {
        return Err(PpoError::InvalidConfig(
            "the actor needs at least one action component".into(),
        ));
    }
    Ok(())
}

/// Why PPO failed.
#[derive(Debug, thiserror::Error)]
pub enum PpoError {
    /// A hyperparameter is out of range.
    #[error("invalid ppo config: {0}")]
    InvalidConfig(String),
    /// A setting is out of range: the field (as named in the configuration) and what is wrong with it, so a front
    /// end can name its own flag for the field.
    #[error("invalid ppo config: {field} {problem}")]
    InvalidSetting {
        /// The field, as named in the configuration.
        field: &'static str,
        /// What is wrong, starting with a verb ("must be at least 1", "is 0, must be ...").
        problem: String,
    },
    /// An episode could not be run.
    #[error("rollout {index}: {message}")]
    Episode {
        /// Global rollout index.
        index: u64,
        /// What failed.
        message: String,
    },
    /// A checkpoint or model file is unusable.
    #[error("{0}")]
    Format(String),
    /// candle reported an error.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}
