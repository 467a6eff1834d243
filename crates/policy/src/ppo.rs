//! PPO for one-step episodes (optimizers.md §3, reference.md §11) on candle.
//!
//! An episode is (s, a, r): the pose observation, one action, its reward. So the return is r, the GAE advantage
//! is exactly `A = r − V(s)` for any γ, λ, and the critic's target is r (optimizers.md §3.4).
//!
//! - Actor: 12 → 50 → 50 (tanh) → 4 means, plus the log-std either as 4 more outputs of the last layer
//!   ([`LogStd::StateDependent`], RLlib's default that the paper ran) or as a free vector ([`LogStd::Free`]).
//! - Actions: `u ~ N(μ, σ)`; the environment gets `clip(u, −1, 1)` ([`Squash::Clip`], the paper) or `tanh(u)`
//!   ([`Squash::Tanh`]). The pre-squash `u` is stored, so the tanh Jacobian cancels in the probability ratio
//!   (optimizers.md §3.5 item 3) and the loss uses the Gaussian log-density of `u`.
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

use std::collections::HashMap;

use candle_core::{D, Device, Tensor, Var};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::random::{derive_seed, shuffle};

/// Width of the observation.
pub const OBS_DIM: usize = crate::OBSERVATION_DIM;
/// Width of the action (gx, gy, rx, ry, normalised).
pub const ACT_DIM: usize = crate::ACTION_DIM;
/// Width of each hidden layer (reference.md §11: `fcnet_hiddens = [50, 50]`).
pub const HIDDEN: usize = 50;
/// Floor of the advantage standard deviation in the batch standardisation (RLlib's 1e-4, optimizers.md §3.5).
pub const ADVANTAGE_STD_FLOOR: f64 = 1e-4;
/// Salt of the per-iteration action-noise stream.
const SAMPLE_SALT: u64 = 0x7361_6d70_6c65_0001;
/// Salt of the per-iteration minibatch-shuffle stream.
const SHUFFLE_SALT: u64 = 0x7368_7566_666c_0002;
/// Salt of the initialisation stream.
const INIT_SALT: u64 = 0x696e_6974_0000_0003;
/// ln(2π)/2, for the Gaussian log-density.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;

/// How the log-standard-deviation is produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LogStd {
    /// Four extra outputs of the actor's last layer (RLlib `free_log_std = False`, the paper).
    StateDependent,
    /// A free, state-independent vector (CleanRL / SB3, optimizers.md §3.6).
    Free,
}

/// How the Gaussian sample becomes an action in [-1, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Squash {
    /// `clip(u, −1, 1)`; log-probabilities on the unclipped `u` (RLlib, the paper).
    Clip,
    /// `tanh(u)` (optimizers.md §3.5 item 3).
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
    /// The reference's RLlib settings (reference.md §11).
    Paper,
    /// optimizers.md §3.6: the paper's schedule with tanh, a free log-std from log 0.5, critic on scaled rewards.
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
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig::preset(Preset::Paper)
    }
}

impl PpoConfig {
    /// The hyperparameters of a preset.
    pub fn preset(preset: Preset) -> PpoConfig {
        // reference.md §11: RLlib 1.x PPO defaults plus learn.py's overrides.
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
        };
        match preset {
            Preset::Paper => paper,
            // optimizers.md §3.6 "Recommended PPO defaults" with the scaled-reward critic.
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

/// What one step of an episode returned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// The reward.
    pub reward: f32,
    /// The episode's F1 score, when the environment has one.
    pub f1: Option<f32>,
}

/// A source of one-step episodes, addressed by a global rollout index so they can run in any order.
pub trait Episodes: Sync {
    /// The state an episode needs between its observation and its step.
    type Context: Send + Sync;
    /// The context and observation of episode `index`.
    fn reset(&self, index: u64) -> Result<(Self::Context, [f32; OBS_DIM]), String>;
    /// The outcome of `action` (in [-1, 1]^4) in episode `context`.
    fn step(&self, context: &Self::Context, action: [f32; ACT_DIM]) -> Result<StepOutcome, String>;
}

/// One dense layer, `y = x Wᵀ + b` with `W` `[out, in]` (PyTorch convention).
#[derive(Clone, Debug)]
struct Dense {
    weight: Var,
    bias: Var,
}

impl Dense {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        x.matmul(&self.weight.as_tensor().t()?)?
            .broadcast_add(self.bias.as_tensor())
    }
}

/// RLlib's `normc_initializer(std)`: `W ~ N(0, 1)`, then each output unit's incoming weights scaled to norm `std`;
/// zero biases. Returns `[out, in]` row-major.
fn normc(rng: &mut impl Rng, fan_in: usize, fan_out: usize, std: f64) -> Vec<f32> {
    let mut w = vec![0.0f32; fan_in * fan_out];
    for row in w.chunks_mut(fan_in) {
        let draws: Vec<f64> = (0..fan_in).map(|_| rng.sample(StandardNormal)).collect();
        let norm = draws.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-12);
        for (dst, d) in row.iter_mut().zip(&draws) {
            *dst = (d * std / norm) as f32;
        }
    }
    w
}

/// A diagonal Gaussian of one observation: means and log-stds (pre-squash, normalised action units).
pub type Gaussian = ([f32; ACT_DIM], [f32; ACT_DIM]);

/// A named parameter tensor: name, shape, values.
pub type Named = (String, Vec<usize>, Vec<f32>);

fn var(values: &[f32], shape: &[usize]) -> candle_core::Result<Var> {
    Var::from_tensor(&Tensor::from_slice(values, shape, &Device::Cpu)?)
}

fn values(v: &Var) -> candle_core::Result<Vec<f32>> {
    v.as_tensor().flatten_all()?.to_vec1::<f32>()
}

/// A 12 → 50 → 50 (tanh) → k network.
#[derive(Clone, Debug)]
struct Tower {
    layers: [Dense; 3],
}

impl Tower {
    fn new(
        rng: &mut impl Rng,
        out: usize,
        out_std: f64,
        out_bias: &[f32],
    ) -> candle_core::Result<Tower> {
        let sizes = [OBS_DIM, HIDDEN, HIDDEN, out];
        fn mk(
            rng: &mut impl Rng,
            sizes: &[usize; 4],
            k: usize,
            std: f64,
            bias: Vec<f32>,
        ) -> candle_core::Result<Dense> {
            let w = normc(rng, sizes[k], sizes[k + 1], std);
            Ok(Dense {
                weight: var(&w, &[sizes[k + 1], sizes[k]])?,
                bias: var(&bias, &[sizes[k + 1]])?,
            })
        }
        // RLlib fcnet: hidden layers normc(1.0), output layers normc(0.01) (optimizers.md §3.1).
        Ok(Tower {
            layers: [
                mk(rng, &sizes, 0, 1.0, vec![0.0; HIDDEN])?,
                mk(rng, &sizes, 1, 1.0, vec![0.0; HIDDEN])?,
                mk(rng, &sizes, 2, out_std, out_bias.to_vec())?,
            ],
        })
    }

    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let h = self.layers[0].forward(x)?.tanh()?;
        let h = self.layers[1].forward(&h)?.tanh()?;
        self.layers[2].forward(&h)
    }

    fn vars(&self) -> Vec<Var> {
        self.layers
            .iter()
            .flat_map(|d| [d.weight.clone(), d.bias.clone()])
            .collect()
    }

    fn named(&self, prefix: &str) -> candle_core::Result<Vec<Named>> {
        let mut out = Vec::new();
        for (k, d) in self.layers.iter().enumerate() {
            for (suffix, v) in [("weight", &d.weight), ("bias", &d.bias)] {
                out.push((
                    format!("{prefix}.{}.{suffix}", 2 * k),
                    v.dims().to_vec(),
                    values(v)?,
                ));
            }
        }
        Ok(out)
    }

    fn from_named(
        prefix: &str,
        out: usize,
        map: &HashMap<String, (Vec<usize>, Vec<f32>)>,
    ) -> Result<Tower, PpoError> {
        let sizes = [OBS_DIM, HIDDEN, HIDDEN, out];
        let get = |name: String, shape: Vec<usize>| -> Result<Var, PpoError> {
            let (s, v) = map
                .get(&name)
                .ok_or_else(|| PpoError::Format(format!("missing tensor {name}")))?;
            if s != &shape {
                return Err(PpoError::Format(format!(
                    "tensor {name} has shape {s:?}, expected {shape:?}"
                )));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(PpoError::Format(format!(
                    "tensor {name} holds a non-finite value at index {i}"
                )));
            }
            Ok(var(v, &shape)?)
        };
        let layer = |k: usize| -> Result<Dense, PpoError> {
            Ok(Dense {
                weight: get(
                    format!("{prefix}.{}.weight", 2 * k),
                    vec![sizes[k + 1], sizes[k]],
                )?,
                bias: get(format!("{prefix}.{}.bias", 2 * k), vec![sizes[k + 1]])?,
            })
        };
        Ok(Tower {
            layers: [layer(0)?, layer(1)?, layer(2)?],
        })
    }
}

/// The Gaussian actor.
#[derive(Clone, Debug)]
pub struct Actor {
    tower: Tower,
    free_log_std: Option<Var>,
    squash: Squash,
}

impl Actor {
    /// A freshly initialised actor (RLlib normc init; log-std from `initial_log_std`).
    pub fn new(
        rng: &mut impl Rng,
        log_std: LogStd,
        initial_log_std: f64,
        squash: Squash,
    ) -> Result<Actor, PpoError> {
        let l0 = initial_log_std as f32;
        let (tower, free_log_std) = match log_std {
            LogStd::StateDependent => {
                // Output bias: 0 for the means, the initial log-std for the log-std head.
                let bias: Vec<f32> = (0..2 * ACT_DIM)
                    .map(|j| if j < ACT_DIM { 0.0 } else { l0 })
                    .collect();
                (Tower::new(rng, 2 * ACT_DIM, 0.01, &bias)?, None)
            }
            LogStd::Free => (
                Tower::new(rng, ACT_DIM, 0.01, &[0.0; ACT_DIM])?,
                Some(var(&[l0; ACT_DIM], &[ACT_DIM])?),
            ),
        };
        Ok(Actor {
            tower,
            free_log_std,
            squash,
        })
    }

    /// State-dependent or free log-std.
    pub fn log_std_kind(&self) -> LogStd {
        if self.free_log_std.is_some() {
            LogStd::Free
        } else {
            LogStd::StateDependent
        }
    }

    /// Clip or tanh.
    pub fn squash(&self) -> Squash {
        self.squash
    }

    /// Means and log-stds `([n, 4], [n, 4])` of a batch `[n, 12]`.
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        let out = self.tower.forward(x)?;
        match &self.free_log_std {
            None => Ok((out.narrow(1, 0, ACT_DIM)?, out.narrow(1, ACT_DIM, ACT_DIM)?)),
            Some(l) => {
                let n = out.dim(0)?;
                Ok((
                    out.clone(),
                    l.as_tensor().unsqueeze(0)?.broadcast_as((n, ACT_DIM))?,
                ))
            }
        }
    }

    /// Means and log-stds of a batch of observations, as plain numbers.
    pub fn distribution(&self, observations: &[[f32; OBS_DIM]]) -> Result<Vec<Gaussian>, PpoError> {
        if observations.is_empty() {
            return Ok(Vec::new());
        }
        let (mu, ls) = self.forward(&obs_tensor(observations)?)?;
        let (mu, ls) = (mu.to_vec2::<f32>()?, ls.to_vec2::<f32>()?);
        Ok(mu
            .iter()
            .zip(&ls)
            .map(|(m, l)| (std::array::from_fn(|j| m[j]), std::array::from_fn(|j| l[j])))
            .collect())
    }

    /// The deterministic action: the squashed mean (optimizers.md §3.5 item 10).
    pub fn mean_action(&self, observation: &[f32; OBS_DIM]) -> Result<[f32; ACT_DIM], PpoError> {
        let (mu, _) = self.distribution(std::slice::from_ref(observation))?[0];
        Ok(mu.map(|m| self.squash.apply(m)))
    }

    /// A stochastic action: the squashed sample `u = μ + σ·ε`, ε ~ N(0, I) from `rng`.
    pub fn sample_action(
        &self,
        observation: &[f32; OBS_DIM],
        rng: &mut impl Rng,
    ) -> Result<[f32; ACT_DIM], PpoError> {
        let (mu, ls) = self.distribution(std::slice::from_ref(observation))?[0];
        Ok(std::array::from_fn(|j| {
            let e: f32 = rng.sample(StandardNormal);
            self.squash.apply(mu[j] + ls[j].exp() * e)
        }))
    }

    fn vars(&self) -> Vec<Var> {
        let mut v = self.tower.vars();
        v.extend(self.free_log_std.clone());
        v
    }

    /// The actor's tensors as (name, shape `[out, in]`, values), the model file's layout.
    pub fn named(&self) -> candle_core::Result<Vec<Named>> {
        let mut out = self.tower.named("actor")?;
        if let Some(l) = &self.free_log_std {
            out.push(("actor.log_std".into(), vec![ACT_DIM], values(l)?));
        }
        Ok(out)
    }

    /// The actor of tensors named as [`Actor::named`] gives them; an error names a missing or malformed tensor.
    pub fn from_named(
        kind: LogStd,
        squash: Squash,
        map: &HashMap<String, (Vec<usize>, Vec<f32>)>,
    ) -> Result<Actor, PpoError> {
        let (tower, free_log_std) = match kind {
            LogStd::StateDependent => (Tower::from_named("actor", 2 * ACT_DIM, map)?, None),
            LogStd::Free => {
                let (s, v) = map
                    .get("actor.log_std")
                    .ok_or_else(|| PpoError::Format("missing tensor actor.log_std".into()))?;
                if s != &[ACT_DIM] || v.iter().any(|x| !x.is_finite()) {
                    return Err(PpoError::Format(
                        "tensor actor.log_std is not 4 finite numbers".into(),
                    ));
                }
                (
                    Tower::from_named("actor", ACT_DIM, map)?,
                    Some(var(v, &[ACT_DIM])?),
                )
            }
        };
        Ok(Actor {
            tower,
            free_log_std,
            squash,
        })
    }
}

fn obs_tensor(observations: &[[f32; OBS_DIM]]) -> candle_core::Result<Tensor> {
    let flat: Vec<f32> = observations.iter().flatten().copied().collect();
    Tensor::from_vec(flat, (observations.len(), OBS_DIM), &Device::Cpu)
}

/// Diagonal-Gaussian log-density of `u` (summed over the components):
/// `−½ Σ ((u−μ)/σ)² − Σ log σ − (d/2) log 2π`.
pub fn gaussian_log_prob(u: &[f64], mean: &[f64], log_std: &[f64]) -> f64 {
    u.iter()
        .zip(mean)
        .zip(log_std)
        .map(|((u, m), l)| {
            let z = (u - m) / l.exp();
            -0.5 * z * z - l - HALF_LN_2PI
        })
        .sum()
}

/// `log(1 − tanh(u)²)` in the stable form `2 (log 2 − u − softplus(−2u))` (no cancellation for large |u|).
pub fn log_one_minus_tanh_sq(u: f64) -> f64 {
    let x = -2.0 * u;
    // softplus(x) = max(x, 0) + log1p(exp(−|x|)).
    let softplus = x.max(0.0) + (-x.abs()).exp().ln_1p();
    2.0 * (std::f64::consts::LN_2 - u - softplus)
}

/// Log-density of the action `a = tanh(u)` for the pre-tanh sample `u`:
/// `log N(u; μ, σ) − Σ log(1 − tanh(u)²)` (change of variables, Haarnoja et al. 2018 eq. 21).
pub fn tanh_gaussian_log_prob(u: &[f64], mean: &[f64], log_std: &[f64]) -> f64 {
    gaussian_log_prob(u, mean, log_std) - u.iter().map(|&u| log_one_minus_tanh_sq(u)).sum::<f64>()
}

/// Gaussian log-density of `u` rows `[n, 4]`, as `[n]`.
#[cfg(test)]
fn log_prob_tensor(u: &Tensor, mean: &Tensor, log_std: &Tensor) -> candle_core::Result<Tensor> {
    let z = ((u - mean)? * log_std.neg()?.exp()?)?;
    // −½ z² − log σ − ½ log 2π, summed over the 4 components.
    ((z.sqr()? * -0.5)? - log_std)?
        .sum(D::Minus1)?
        .affine(1.0, -(ACT_DIM as f64) * HALF_LN_2PI)
}

/// KL(old ‖ new) of diagonal Gaussians, `[n]`:
/// `Σ log(σ_new/σ_old) + (σ_old² + (μ_old − μ_new)²) / (2 σ_new²) − ½`.
fn kl_tensor(
    mu_old: &Tensor,
    ls_old: &Tensor,
    mu: &Tensor,
    ls: &Tensor,
) -> candle_core::Result<Tensor> {
    let var_ratio = ((ls_old - ls)? * 2.0)?.exp()?; // σ_old² / σ_new²
    let d = ((mu_old - mu)? * ls.neg()?.exp()?)?; // (μ_old − μ_new) / σ_new
    (((ls - ls_old)? + ((var_ratio + d.sqr()?)? * 0.5)?)?.affine(1.0, -0.5))?.sum(D::Minus1)
}

/// The clipped surrogate per sample, `min(ρ Â, clip(ρ, 1−ε, 1+ε) Â)` (Schulman et al. 2017 eq. 7), on plain
/// numbers.
pub fn clipped_surrogate(ratio: f64, advantage: f64, clip: f64) -> f64 {
    (ratio * advantage).min(ratio.clamp(1.0 - clip, 1.0 + clip) * advantage)
}

/// RLlib's clipped value loss per sample, `max((V − R)², (V_old + clip(V − V_old, ±c) − R)²)`, or `(V − R)²`
/// without a clip.
pub fn value_loss(value: f64, old_value: f64, target: f64, clip: Option<f64>) -> f64 {
    let plain = (value - target).powi(2);
    match clip {
        None => plain,
        Some(c) => plain.max((old_value + (value - old_value).clamp(-c, c) - target).powi(2)),
    }
}

/// The terms of the minibatch loss, as tensors.
#[cfg(test)]
struct LossTerms {
    total: Tensor,
    clipped: Tensor,
    value: Tensor,
}

/// One minibatch of stored samples.
#[cfg(test)]
struct Minibatch<'a> {
    x: &'a Tensor,
    u: &'a Tensor,
    logp_old: &'a Tensor,
    mu_old: &'a Tensor,
    ls_old: &'a Tensor,
    adv: &'a Tensor,
    v_old: &'a Tensor,
    target: &'a Tensor,
}

/// The PPO loss of a minibatch written with candle tensors end to end: the reference that the hand-derived
/// [`head_gradients`] is tested against.
#[cfg(test)]
fn ppo_loss(
    actor: &Actor,
    critic: &Tower,
    b: &Minibatch<'_>,
    config: &PpoConfig,
    kl_coeff: f64,
) -> candle_core::Result<LossTerms> {
    let (mu, ls) = actor.forward(b.x)?;
    let logp = log_prob_tensor(b.u, &mu, &ls)?;
    let ratio = (logp - b.logp_old)?.exp()?;
    let (lo, hi) = (1.0 - config.clip, 1.0 + config.clip);
    // Schulman et al. 2017 eq. 7: min(ρÂ, clip(ρ, 1−ε, 1+ε)Â).
    let surrogate = (&ratio * b.adv)?.minimum(&(ratio.clamp(lo, hi)? * b.adv)?)?;
    let clipped = ratio
        .affine(1.0, -1.0)?
        .abs()?
        .gt(config.clip)?
        .to_dtype(candle_core::DType::F32)?
        .mean_all()?;
    let mut total = surrogate.mean_all()?.neg()?;
    if kl_coeff > 0.0 {
        total = (total + (kl_tensor(b.mu_old, b.ls_old, &mu, &ls)?.mean_all()? * kl_coeff)?)?;
    }
    let v = critic.forward(b.x)?.squeeze(1)?;
    let plain = (&v - b.target)?.sqr()?;
    let vloss = match config.value_clip {
        None => plain,
        Some(c) => {
            // RLlib: max((V − R)², (V_old + clip(V − V_old, ±c) − R)²).
            let vc = (b.v_old + (&v - b.v_old)?.clamp(-c, c)?)?;
            plain.maximum(&(vc - b.target)?.sqr()?)?
        }
    }
    .mean_all()?;
    if config.value_coeff > 0.0 {
        total = (total + (&vloss * config.value_coeff)?)?;
    }
    Ok(LossTerms {
        total,
        clipped,
        value: vloss,
    })
}

/// Running mean and variance of the rewards (Welford), for the scaled critic.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunningStats {
    /// Samples seen.
    pub count: u64,
    /// Mean, reward points (a decimal string in JSON, so it reads back bit-exactly).
    #[serde(with = "exact_f64")]
    pub mean: f64,
    /// Sum of squared deviations, reward points² (a decimal string in JSON).
    #[serde(with = "exact_f64")]
    pub m2: f64,
}

impl RunningStats {
    /// Adds a sample (Welford 1962).
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        let d = x - self.mean;
        self.mean += d / self.count as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Population standard deviation, at least 1e-8 and 1 before two samples.
    pub fn std(&self) -> f64 {
        if self.count < 2 {
            1.0
        } else {
            (self.m2 / self.count as f64).sqrt().max(1e-8)
        }
    }
}

/// The per-iteration log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationLog {
    /// Iteration, from 1.
    pub iteration: u32,
    /// Rollouts done after this iteration.
    pub rollouts: u64,
    /// Mean reward of the batch.
    pub mean_reward: f64,
    /// Mean F1 of the batch, when the environment reports one.
    pub mean_f1: Option<f64>,
    /// Geometric-mean policy std over the batch and components (normalised action units, pre-squash).
    pub policy_std: f64,
    /// Mean KL(old ‖ new) over the batch after the epochs.
    pub approx_kl: f64,
    /// Mean minibatch loss (surrogate + KL penalty + value term) over all steps.
    pub loss: f64,
    /// Fraction of minibatch samples whose ratio left [1−ε, 1+ε], over all steps.
    pub clip_fraction: f64,
    /// Mean value loss over all steps (critic units).
    pub value_loss: f64,
    /// Explained variance of the critic on the batch before the update, 1 − Var(R − V)/Var(R).
    pub explained_variance: f64,
    /// KL coefficient after this iteration's adaptation.
    pub kl_coeff: f64,
}

/// Adam moments of one variable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Moments {
    m: Vec<f32>,
    v: Vec<f32>,
}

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
    params: Vec<Named>,
    moments: Vec<Moments>,
    /// The log so far (informational: its numbers may read back one ulp off, training state does not).
    pub log: Vec<IterationLog>,
}

/// f64 as its shortest round-trip decimal string: serde_json's default float parser may be off by one ulp, Rust's
/// `str::parse` is exact, so checkpoints resume bit-identically.
mod exact_f64 {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `v` as a string.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{v:e}"))
    }

    /// Reads a string written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        let text = String::deserialize(d)?;
        text.parse::<f64>().map_err(serde::de::Error::custom)
    }
}

/// The `format` field of a checkpoint.
pub const CHECKPOINT_FORMAT: &str = "bedding-ppo-checkpoint-1";

/// A PPO run in progress.
#[derive(Debug)]
pub struct Ppo {
    config: PpoConfig,
    seed: u64,
    actor: Actor,
    critic: Tower,
    vars: Vec<Var>,
    moments: Vec<Moments>,
    adam_steps: u64,
    kl_coeff: f64,
    reward_stats: RunningStats,
    iteration: u32,
    rollouts: u64,
    log: Vec<IterationLog>,
    pool: rayon::ThreadPool,
}

fn seeded(seed: u64, salt: u64, k: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(seed ^ salt, k))
}

fn private_pool() -> Result<rayon::ThreadPool, PpoError> {
    // candle's CPU kernels hand work to rayon; a private one-thread pool keeps the network work single-threaded
    // and independent of the caller's pool (as policy::supervised).
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| PpoError::InvalidConfig(format!("cannot start the training thread: {e}")))
}

impl Ppo {
    /// A fresh run; `seed` drives initialisation, action noise and shuffles.
    pub fn new(config: PpoConfig, seed: u64) -> Result<Ppo, PpoError> {
        config.validate()?;
        let mut rng = seeded(seed, INIT_SALT, 0);
        let actor = Actor::new(
            &mut rng,
            config.log_std,
            config.initial_log_std,
            config.squash,
        )?;
        let critic = Tower::new(&mut rng, 1, 0.01, &[0.0])?;
        Ppo::assemble(
            config.clone(),
            seed,
            actor,
            critic,
            None,
            0,
            config.kl_coeff,
            RunningStats::default(),
            0,
            0,
            Vec::new(),
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn assemble(
        config: PpoConfig,
        seed: u64,
        actor: Actor,
        critic: Tower,
        moments: Option<Vec<Moments>>,
        adam_steps: u64,
        kl_coeff: f64,
        reward_stats: RunningStats,
        iteration: u32,
        rollouts: u64,
        log: Vec<IterationLog>,
    ) -> Result<Ppo, PpoError> {
        let mut vars = actor.vars();
        vars.extend(critic.vars());
        let moments = match moments {
            Some(m) => {
                if m.len() != vars.len()
                    || m.iter()
                        .zip(&vars)
                        .any(|(m, v)| m.m.len() != v.elem_count() || m.v.len() != v.elem_count())
                {
                    return Err(PpoError::Format(
                        "checkpoint Adam moments do not match the networks".into(),
                    ));
                }
                m
            }
            None => vars
                .iter()
                .map(|v| Moments {
                    m: vec![0.0; v.elem_count()],
                    v: vec![0.0; v.elem_count()],
                })
                .collect(),
        };
        Ok(Ppo {
            config,
            seed,
            actor,
            critic,
            vars,
            moments,
            adam_steps,
            kl_coeff,
            reward_stats,
            iteration,
            rollouts,
            log,
            pool: private_pool()?,
        })
    }

    /// The hyperparameters.
    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The current actor.
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// Iterations done.
    pub fn iteration(&self) -> u32 {
        self.iteration
    }

    /// Rollouts done.
    pub fn rollouts(&self) -> u64 {
        self.rollouts
    }

    /// The log so far.
    pub fn log(&self) -> &[IterationLog] {
        &self.log
    }

    /// One iteration: a batch of rollouts (in parallel on the caller's rayon pool), then the epochs of Adam steps.
    pub fn iterate<E: Episodes>(&mut self, env: &E) -> Result<&IterationLog, PpoError> {
        let n = self.config.rollouts_per_iteration as usize;
        let first = self.rollouts;
        let resets = (0..n as u64)
            .into_par_iter()
            .map(|i| {
                env.reset(first + i).map_err(|message| PpoError::Episode {
                    index: first + i,
                    message,
                })
            })
            .collect::<Result<Vec<_>, PpoError>>()?;
        let obs: Vec<[f32; OBS_DIM]> = resets.iter().map(|(_, o)| *o).collect();
        let dist = self.pool.install(|| self.actor.distribution(&obs))?;
        let mut rng = seeded(self.seed, SAMPLE_SALT, self.iteration as u64);
        let u: Vec<[f32; ACT_DIM]> = dist
            .iter()
            .map(|(mu, ls)| {
                std::array::from_fn(|j| {
                    let e: f32 = rng.sample(StandardNormal);
                    mu[j] + ls[j].exp() * e
                })
            })
            .collect();
        let squash = self.config.squash;
        let outcomes = resets
            .par_iter()
            .zip(u.par_iter())
            .enumerate()
            .map(|(i, ((ctx, _), u))| {
                env.step(ctx, u.map(|v| squash.apply(v)))
                    .map_err(|message| PpoError::Episode {
                        index: first + i as u64,
                        message,
                    })
            })
            .collect::<Result<Vec<StepOutcome>, PpoError>>()?;
        drop(resets);
        let pool = std::mem::replace(&mut self.pool, private_pool()?);
        let result = pool.install(|| self.update(&obs, &u, &dist, &outcomes));
        self.pool = pool;
        result?;
        Ok(self.log.last().expect("update pushed a log entry"))
    }

    fn update(
        &mut self,
        obs: &[[f32; OBS_DIM]],
        u: &[[f32; ACT_DIM]],
        dist: &[Gaussian],
        outcomes: &[StepOutcome],
    ) -> Result<(), PpoError> {
        let n = obs.len();
        let cfg = self.config.clone();
        let rewards: Vec<f64> = outcomes.iter().map(|o| o.reward as f64).collect();
        if let Some(i) = rewards.iter().position(|r| !r.is_finite()) {
            return Err(PpoError::Episode {
                index: self.rollouts + i as u64,
                message: format!("reward {} is not finite", rewards[i]),
            });
        }
        if cfg.scale_rewards {
            for &r in &rewards {
                self.reward_stats.push(r);
            }
        }
        let scale = if cfg.scale_rewards {
            self.reward_stats.std()
        } else {
            1.0
        };
        let x = obs_tensor(obs)?;
        let v_old: Vec<f64> = self
            .critic
            .forward(&x)?
            .squeeze(1)?
            .to_vec1::<f32>()?
            .into_iter()
            .map(f64::from)
            .collect();
        let targets: Vec<f64> = rewards.iter().map(|r| r / scale).collect();
        // One-step episodes: A = r − V(s) (optimizers.md §3.4), standardised over the batch (§3.5 item 1).
        let adv_raw: Vec<f64> = targets.iter().zip(&v_old).map(|(t, v)| t - v).collect();
        let (am, asd) = mean_std(&adv_raw);
        let adv: Vec<f64> = adv_raw
            .iter()
            .map(|a| (a - am) / asd.max(ADVANTAGE_STD_FLOOR))
            .collect();
        let explained_variance = {
            let (_, tsd) = mean_std(&targets);
            let (_, rsd) = mean_std(&adv_raw);
            if tsd > 0.0 {
                1.0 - (rsd * rsd) / (tsd * tsd)
            } else {
                0.0
            }
        };
        let samples: Vec<Sample> = (0..n)
            .map(|i| Sample {
                u: u[i],
                logp_old: gaussian_log_prob(
                    &u[i].map(f64::from),
                    &dist[i].0.map(f64::from),
                    &dist[i].1.map(f64::from),
                ),
                mu_old: dist[i].0,
                ls_old: dist[i].1,
                adv: adv[i] as f64,
                v_old: v_old[i],
                target: targets[i],
            })
            .collect();
        let mut shuffle_rng = seeded(self.seed, SHUFFLE_SALT, self.iteration as u64);
        let mut order: Vec<u32> = (0..n as u32).collect();
        let (mut loss_sum, mut clip_sum, mut vloss_sum, mut steps) = (0.0f64, 0.0f64, 0.0f64, 0u64);
        for _ in 0..cfg.epochs {
            shuffle(&mut order, &mut shuffle_rng);
            for chunk in order.chunks(cfg.minibatch_size as usize) {
                let bx: Vec<[f32; OBS_DIM]> = chunk.iter().map(|&i| obs[i as usize]).collect();
                let batch: Vec<&Sample> = chunk.iter().map(|&i| &samples[i as usize]).collect();
                let (loss, clipped, vloss) = self.minibatch_step(&obs_tensor(&bx)?, &batch)?;
                loss_sum += loss;
                clip_sum += clipped;
                vloss_sum += vloss;
                steps += 1;
            }
        }
        let mu_old = Tensor::from_vec(
            dist.iter().flat_map(|d| d.0).collect::<Vec<f32>>(),
            (n, ACT_DIM),
            &Device::Cpu,
        )?;
        let ls_old = Tensor::from_vec(
            dist.iter().flat_map(|d| d.1).collect::<Vec<f32>>(),
            (n, ACT_DIM),
            &Device::Cpu,
        )?;
        // KL(old ‖ new) over the whole batch after the epochs, and the adaptive rule (RLlib, once per iteration).
        let (mu, ls) = self.actor.forward(&x)?;
        let approx_kl = kl_tensor(&mu_old, &ls_old, &mu, &ls)?
            .mean_all()?
            .to_scalar::<f32>()? as f64;
        if cfg.kl_coeff > 0.0 {
            if approx_kl > 2.0 * cfg.kl_target {
                self.kl_coeff *= 1.5;
            } else if approx_kl < 0.5 * cfg.kl_target {
                self.kl_coeff *= 0.5;
            }
        }
        let mean_log_std =
            dist.iter().flat_map(|d| d.1).map(f64::from).sum::<f64>() / (n * ACT_DIM) as f64;
        let f1: Vec<f64> = outcomes
            .iter()
            .filter_map(|o| o.f1.map(f64::from))
            .collect();
        self.iteration += 1;
        self.rollouts += n as u64;
        self.log.push(IterationLog {
            iteration: self.iteration,
            rollouts: self.rollouts,
            mean_reward: rewards.iter().sum::<f64>() / n as f64,
            mean_f1: (f1.len() == n).then(|| f1.iter().sum::<f64>() / n as f64),
            policy_std: mean_log_std.exp(),
            approx_kl,
            loss: loss_sum / steps.max(1) as f64,
            clip_fraction: clip_sum / steps.max(1) as f64,
            value_loss: vloss_sum / steps.max(1) as f64,
            explained_variance,
            kl_coeff: self.kl_coeff,
        });
        Ok(())
    }

    /// One Adam step on a minibatch; returns its clip fraction and value loss. The loss's gradient with respect to
    /// the network outputs is [`head_gradients`]; candle back-propagates it through the networks as the
    /// vector-Jacobian product `Σ g_μ·μ + g_logσ·logσ + g_V·V`, which has the loss's parameter gradient.
    fn minibatch_step(
        &mut self,
        x: &Tensor,
        batch: &[&Sample],
    ) -> Result<(f64, f64, f64), PpoError> {
        let (mu_t, ls_t) = self.actor.forward(x)?;
        let v_t = self.critic.forward(x)?.squeeze(1)?;
        let (mu, ls, v) = (
            mu_t.to_vec2::<f32>()?,
            ls_t.to_vec2::<f32>()?,
            v_t.to_vec1::<f32>()?,
        );
        let h = head_gradients(&mu, &ls, &v, batch, &self.config, self.kl_coeff);
        let b = batch.len();
        let g_mu = Tensor::from_vec(h.g_mu, (b, ACT_DIM), &Device::Cpu)?;
        let g_ls = Tensor::from_vec(h.g_log_std, (b, ACT_DIM), &Device::Cpu)?;
        let g_v = Tensor::from_vec(h.g_value, b, &Device::Cpu)?;
        let vjp =
            (((mu_t * g_mu)?.sum_all()? + (ls_t * g_ls)?.sum_all()?)? + (v_t * g_v)?.sum_all()?)?;
        let grads = vjp.backward()?;
        self.adam_step(&grads)?;
        Ok((h.loss, h.clip_fraction, h.value_loss))
    }

    /// One Adam step over all variables, after the optional global-norm clip.
    fn adam_step(&mut self, grads: &candle_core::backprop::GradStore) -> Result<(), PpoError> {
        let mut g: Vec<Vec<f32>> = self
            .vars
            .iter()
            .map(|v| match grads.get(v.as_tensor()) {
                Some(t) => t.flatten_all()?.to_vec1::<f32>(),
                None => Ok(vec![0.0; v.elem_count()]),
            })
            .collect::<candle_core::Result<_>>()?;
        if let Some(max) = self.config.max_grad_norm {
            // Global-norm clipping (Pascanu et al. 2013): g ← g · min(1, max / ‖g‖).
            let norm = g
                .iter()
                .flatten()
                .map(|&x| (x as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            if norm > max {
                let s = (max / norm) as f32;
                g.iter_mut().flatten().for_each(|x| *x *= s);
            }
        }
        self.adam_steps += 1;
        let t = self.adam_steps as i32;
        let (b1, b2) = (self.config.beta1, self.config.beta2);
        // Kingma & Ba 2015 §2, the "efficient" form TF1's AdamOptimizer uses:
        // lr_t = lr·sqrt(1 − β2^t)/(1 − β1^t); θ ← θ − lr_t · m / (sqrt(v) + ε̂).
        let lr_t =
            (self.config.learning_rate * (1.0 - b2.powi(t)).sqrt() / (1.0 - b1.powi(t))) as f32;
        let (b1, b2, eps) = (b1 as f32, b2 as f32, self.config.epsilon as f32);
        for ((var, grad), mom) in self.vars.iter().zip(&g).zip(self.moments.iter_mut()) {
            let mut p = values(var)?;
            for i in 0..p.len() {
                mom.m[i] = b1 * mom.m[i] + (1.0 - b1) * grad[i];
                mom.v[i] = b2 * mom.v[i] + (1.0 - b2) * grad[i] * grad[i];
                p[i] -= lr_t * mom.m[i] / (mom.v[i].sqrt() + eps);
            }
            var.set(&Tensor::from_vec(p, var.shape(), &Device::Cpu)?)?;
        }
        Ok(())
    }

    /// The run's state, for a checkpoint.
    pub fn checkpoint(&self) -> Result<Checkpoint, PpoError> {
        let mut params = self.actor.named()?;
        params.extend(self.critic.named("critic")?);
        Ok(Checkpoint {
            format: CHECKPOINT_FORMAT.into(),
            config: self.config.clone(),
            seed: self.seed,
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
        let map: HashMap<String, (Vec<usize>, Vec<f32>)> =
            c.params.into_iter().map(|(n, s, v)| (n, (s, v))).collect();
        let actor = Actor::from_named(c.config.log_std, c.config.squash, &map)?;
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

/// What a minibatch sample keeps from sampling time.
#[derive(Clone, Debug)]
struct Sample {
    u: [f32; ACT_DIM],
    logp_old: f64,
    mu_old: [f32; ACT_DIM],
    ls_old: [f32; ACT_DIM],
    adv: f64,
    v_old: f64,
    target: f64,
}

/// The minibatch loss and its gradient with respect to the network outputs.
#[derive(Clone, Debug)]
struct HeadGradients {
    loss: f64,
    clip_fraction: f64,
    value_loss: f64,
    g_mu: Vec<f32>,
    g_log_std: Vec<f32>,
    g_value: Vec<f32>,
}

/// The PPO loss of a minibatch (optimizers.md §3.4) from the network outputs, with its gradient:
/// `L = (1/B) Σ_i [−min(ρ_i Â_i, clip(ρ_i, 1±ε) Â_i) + β KL_i + c_v ℓ_i]`, `ρ = exp(log π(u) − log π_old(u))`.
fn head_gradients(
    mu: &[Vec<f32>],
    ls: &[Vec<f32>],
    v: &[f32],
    batch: &[&Sample],
    cfg: &PpoConfig,
    kl_coeff: f64,
) -> HeadGradients {
    let b = batch.len() as f64;
    let (mut loss, mut clipped, mut vloss) = (0.0, 0.0, 0.0);
    let mut g_mu = Vec::with_capacity(batch.len() * ACT_DIM);
    let mut g_ls = Vec::with_capacity(batch.len() * ACT_DIM);
    let mut g_v = Vec::with_capacity(batch.len());
    for (i, s) in batch.iter().enumerate() {
        let m: [f64; ACT_DIM] = std::array::from_fn(|j| mu[i][j] as f64);
        let l: [f64; ACT_DIM] = std::array::from_fn(|j| ls[i][j] as f64);
        let u = s.u.map(f64::from);
        let ratio = (gaussian_log_prob(&u, &m, &l) - s.logp_old).exp();
        let (lo, hi) = (1.0 - cfg.clip, 1.0 + cfg.clip);
        let surrogate = clipped_surrogate(ratio, s.adv, cfg.clip);
        if (ratio - 1.0).abs() > cfg.clip {
            clipped += 1.0;
        }
        // d/dρ of min(ρÂ, clip(ρ)Â): Â where the unclipped term is the minimum or ρ is inside the clip range.
        let d_ratio = if ratio * s.adv <= ratio.clamp(lo, hi) * s.adv || (lo < ratio && ratio < hi)
        {
            s.adv
        } else {
            0.0
        };
        // dL/dlog π = −(1/B) · dsurr/dρ · ρ.
        let d_logp = -d_ratio * ratio / b;
        let mut kl = 0.0;
        for j in 0..ACT_DIM {
            let inv_s = (-l[j]).exp();
            let z = (u[j] - m[j]) * inv_s;
            // ∂log N/∂μ = z/σ, ∂log N/∂log σ = z² − 1.
            let (mut gm, mut gl) = (d_logp * z * inv_s, d_logp * (z * z - 1.0));
            if kl_coeff > 0.0 {
                let (mo, lo_) = (s.mu_old[j] as f64, s.ls_old[j] as f64);
                let var_ratio = (2.0 * (lo_ - l[j])).exp();
                let d = (mo - m[j]) * inv_s;
                // KL_j = log σ − log σ_old + (σ_old² + (μ_old − μ)²)/(2σ²) − ½.
                kl += l[j] - lo_ + 0.5 * (var_ratio + d * d) - 0.5;
                // ∂KL_j/∂μ = (μ − μ_old)/σ², ∂KL_j/∂log σ = 1 − σ_old²/σ² − (μ_old − μ)²/σ².
                gm += kl_coeff / b * (m[j] - mo) * inv_s * inv_s;
                gl += kl_coeff / b * (1.0 - var_ratio - d * d);
            }
            g_mu.push(gm as f32);
            g_ls.push(gl as f32);
        }
        // RLlib's value loss: max((V − R)², (V_old + clip(V − V_old, ±c) − R)²).
        let value = v[i] as f64;
        let plain = (value - s.target).powi(2);
        let (vl, dv) = match cfg.value_clip {
            Some(c) => {
                let vc = s.v_old + (value - s.v_old).clamp(-c, c);
                let cl = (vc - s.target).powi(2);
                if plain >= cl {
                    (plain, 2.0 * (value - s.target))
                } else {
                    // The clipped branch moves with V only inside the clip range.
                    (
                        cl,
                        if (value - s.v_old).abs() < c {
                            2.0 * (vc - s.target)
                        } else {
                            0.0
                        },
                    )
                }
            }
            None => (plain, 2.0 * (value - s.target)),
        };
        vloss += vl / b;
        g_v.push((cfg.value_coeff * dv / b) as f32);
        loss += (-surrogate + kl_coeff * kl + cfg.value_coeff * vl) / b;
    }
    HeadGradients {
        loss,
        clip_fraction: clipped / b,
        value_loss: vloss,
        g_mu,
        g_log_std: g_ls,
        g_value: g_v,
    }
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n;
    (m, var.sqrt())
}

/// Fisher–Yates shuffle (Durstenfeld 1964), drawing from `rng` from the last position down.

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipped_surrogate_matches_a_hand_worked_example() {
        // ε = 0.3. Positive advantage: the ratio is capped at 1.3 (1.5 → 1.3·2 = 2.6); below 1 it is not.
        assert!((clipped_surrogate(1.5, 2.0, 0.3) - 2.6).abs() < 1e-12);
        assert!((clipped_surrogate(0.5, 2.0, 0.3) - 1.0).abs() < 1e-12);
        // Negative advantage: the pessimistic bound keeps the large ratio (1.5·−2 = −3), caps the small at 0.7.
        assert!((clipped_surrogate(1.5, -2.0, 0.3) + 3.0).abs() < 1e-12);
        assert!((clipped_surrogate(0.5, -2.0, 0.3) + 1.4).abs() < 1e-12);
        assert!((clipped_surrogate(1.1, -2.0, 0.3) + 2.2).abs() < 1e-12);
    }

    #[test]
    fn the_tensor_loss_equals_the_hand_worked_surrogate_and_value_terms() {
        // Two samples with hand-chosen old log-probs so the ratios are exactly e^{0.4} and e^{−0.5}.
        let cfg = PpoConfig {
            kl_coeff: 0.0,
            value_clip: Some(10.0),
            ..PpoConfig::preset(Preset::Paper)
        };
        let actor = Actor::new(
            &mut seeded(1, INIT_SALT, 0),
            LogStd::Free,
            0.0,
            Squash::Clip,
        )
        .unwrap();
        let critic = Tower::new(&mut seeded(1, INIT_SALT, 1), 1, 0.01, &[0.0]).unwrap();
        let obs = [[0.1f32; OBS_DIM], [-0.2f32; OBS_DIM]];
        let x = obs_tensor(&obs).unwrap();
        let (mu, ls) = actor.forward(&x).unwrap();
        let u = Tensor::new(
            &[[0.3f32, -0.2, 0.1, 0.0], [0.5, 0.5, -0.5, 0.2]],
            &Device::Cpu,
        )
        .unwrap();
        let logp = log_prob_tensor(&u, &mu, &ls)
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let shifts = [-0.4f32, 0.5];
        let logp_old =
            Tensor::new(&[logp[0] + shifts[0], logp[1] + shifts[1]], &Device::Cpu).unwrap();
        let adv = Tensor::new(&[1.5f32, 1.0], &Device::Cpu).unwrap();
        let v_old = Tensor::new(&[-20.0f32, 0.0], &Device::Cpu).unwrap();
        let target = Tensor::new(&[30.0f32, -4.0], &Device::Cpu).unwrap();
        let mb = Minibatch {
            x: &x,
            u: &u,
            logp_old: &logp_old,
            mu_old: &mu,
            ls_old: &ls,
            adv: &adv,
            v_old: &v_old,
            target: &target,
        };
        let terms = ppo_loss(&actor, &critic, &mb, &cfg, 0.0).unwrap();
        let v = critic
            .forward(&x)
            .unwrap()
            .squeeze(1)
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        // ρ0 = e^0.4 = 1.4918 > 1.3 → clipped to 1.3·1.5 = 1.95; ρ1 = e^−0.5 = 0.6065 → unclipped 0.6065·1.
        let surrogate = (1.3 * 1.5 + (-0.5f64).exp()) / 2.0;
        // Sample 0: V_old = −20, V ≈ 0, clip 10 → V_clipped = −10 and (−10 − 30)² = 1600 beats (V − 30)² ≈ 900.
        let vl = (value_loss(v[0] as f64, -20.0, 30.0, Some(10.0))
            + value_loss(v[1] as f64, 0.0, -4.0, Some(10.0)))
            / 2.0;
        assert!((value_loss(v[0] as f64, -20.0, 30.0, Some(10.0)) - 1600.0).abs() < 1e-9);
        let expected = -surrogate + vl;
        assert!((terms.value.to_scalar::<f32>().unwrap() as f64 - vl).abs() < 1e-3);
        let got = terms.total.to_scalar::<f32>().unwrap() as f64;
        assert!((got - expected).abs() < 1e-4, "{got} vs {expected}");
        assert_eq!(
            terms.clipped.to_scalar::<f32>().unwrap(),
            1.0,
            "both ratios leave [0.7, 1.3]"
        );
    }

    #[test]
    fn hand_derived_head_gradients_equal_candle_autograd_of_the_tensor_loss() {
        for (preset, kl_coeff) in [(Preset::Paper, 0.7), (Preset::Tuned, 0.2)] {
            let cfg = PpoConfig {
                value_clip: Some(0.5),
                ..PpoConfig::preset(preset)
            };
            let mut rng = seeded(5, INIT_SALT, 0);
            let actor = Actor::new(&mut rng, cfg.log_std, cfg.initial_log_std, cfg.squash).unwrap();
            let critic = Tower::new(&mut rng, 1, 1.0, &[0.3]).unwrap();
            let obs: Vec<[f32; OBS_DIM]> = (0..4)
                .map(|i| std::array::from_fn(|j| ((i * 7 + j) as f32 * 0.37).sin()))
                .collect();
            let d = actor.distribution(&obs).unwrap();
            // Old policies shifted so ratios land inside and outside the clip range, the KL is non-zero, and the value
            // clip is active for some samples.
            let samples: Vec<Sample> = (0..4)
                .map(|i| {
                    let mu_old: [f32; 4] =
                        std::array::from_fn(|j| d[i].0[j] + 0.3 * ((i + j) as f32).cos());
                    let ls_old: [f32; 4] =
                        std::array::from_fn(|j| d[i].1[j] - 0.2 + 0.1 * j as f32);
                    let u: [f32; 4] =
                        std::array::from_fn(|j| mu_old[j] + 0.5 * ((3 * i + j) as f32).sin());
                    Sample {
                        u,
                        logp_old: gaussian_log_prob(
                            &u.map(f64::from),
                            &mu_old.map(f64::from),
                            &ls_old.map(f64::from),
                        ),
                        mu_old,
                        ls_old,
                        adv: [1.2, -0.8, 0.4, -1.5][i],
                        v_old: [0.0, 1.0, -0.5, 2.0][i],
                        target: [3.0, 0.9, -2.0, 2.1][i],
                    }
                })
                .collect();
            let x = obs_tensor(&obs).unwrap();
            let t2 = |f: &dyn Fn(&Sample) -> [f32; 4]| {
                Tensor::from_vec(
                    samples.iter().flat_map(f).collect::<Vec<f32>>(),
                    (4, 4),
                    &Device::Cpu,
                )
                .unwrap()
            };
            let t1 = |f: &dyn Fn(&Sample) -> f32| {
                Tensor::new(samples.iter().map(f).collect::<Vec<_>>(), &Device::Cpu).unwrap()
            };
            let (u, mo, lo) = (t2(&|s| s.u), t2(&|s| s.mu_old), t2(&|s| s.ls_old));
            let (lp, adv, vo, tg) = (
                t1(&|s| s.logp_old as f32),
                t1(&|s| s.adv as f32),
                t1(&|s| s.v_old as f32),
                t1(&|s| s.target as f32),
            );
            let mb = Minibatch {
                x: &x,
                u: &u,
                logp_old: &lp,
                mu_old: &mo,
                ls_old: &lo,
                adv: &adv,
                v_old: &vo,
                target: &tg,
            };
            let terms = ppo_loss(&actor, &critic, &mb, &cfg, kl_coeff).unwrap();
            let auto = terms.total.backward().unwrap();
            // The hand-derived path.
            let (mu_t, ls_t) = actor.forward(&x).unwrap();
            let v_t = critic.forward(&x).unwrap().squeeze(1).unwrap();
            let batch: Vec<&Sample> = samples.iter().collect();
            let h = head_gradients(
                &mu_t.to_vec2().unwrap(),
                &ls_t.to_vec2().unwrap(),
                &v_t.to_vec1().unwrap(),
                &batch,
                &cfg,
                kl_coeff,
            );
            let clip = terms.clipped.to_scalar::<f32>().unwrap() as f64;
            assert!(
                clip > 0.0 && clip < 1.0,
                "some but not all ratios clipped: {clip}"
            );
            assert!(
                (h.loss - terms.total.to_scalar::<f32>().unwrap() as f64).abs() < 1e-4,
                "{} vs {}",
                h.loss,
                terms.total
            );
            assert!((h.clip_fraction - clip).abs() < 1e-12);
            let g = |v: Vec<f32>, shape: (usize, usize)| {
                Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
            };
            let vjp = ((mu_t * g(h.g_mu, (4, 4))).unwrap().sum_all().unwrap()
                + (ls_t * g(h.g_log_std, (4, 4))).unwrap().sum_all().unwrap())
            .unwrap();
            let vjp = (vjp
                + (v_t * Tensor::from_vec(h.g_value, 4, &Device::Cpu).unwrap())
                    .unwrap()
                    .sum_all()
                    .unwrap())
            .unwrap();
            let hand = vjp.backward().unwrap();
            let mut vars = actor.vars();
            vars.extend(critic.vars());
            for (k, var) in vars.iter().enumerate() {
                let a = auto
                    .get(var.as_tensor())
                    .unwrap()
                    .flatten_all()
                    .unwrap()
                    .to_vec1::<f32>()
                    .unwrap();
                let b = hand
                    .get(var.as_tensor())
                    .unwrap()
                    .flatten_all()
                    .unwrap()
                    .to_vec1::<f32>()
                    .unwrap();
                let scale = a.iter().fold(1e-3f32, |m, x| m.max(x.abs()));
                for (x, y) in a.iter().zip(&b) {
                    assert!(
                        (x - y).abs() <= 1e-4 * scale,
                        "{preset} var {k}: {x} vs {y}"
                    );
                }
            }
        }
    }

    #[test]
    fn gaussian_log_prob_matches_the_closed_form_and_the_tensor_version() {
        let u = [0.3, -1.2, 0.0, 2.0];
        let mu = [0.1, -1.0, 0.5, 1.0];
        let ls = [0.0, -0.5, 0.7, -1.0];
        // Closed form, one component at a time: log(exp(−z²/2) / (σ √(2π))).
        let closed: f64 = (0..4)
            .map(|j| {
                let s = f64::exp(ls[j]);
                let z = (u[j] - mu[j]) / s;
                ((-0.5 * z * z).exp() / (s * (2.0 * std::f64::consts::PI).sqrt())).ln()
            })
            .sum();
        assert!((gaussian_log_prob(&u, &mu, &ls) - closed).abs() < 1e-12);
        let t = |v: &[f64; 4]| Tensor::new(&[v.map(|x| x as f32)], &Device::Cpu).unwrap();
        let lt = log_prob_tensor(&t(&u), &t(&mu), &t(&ls))
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()[0] as f64;
        assert!((lt - closed).abs() < 1e-5, "{lt} vs {closed}");
    }

    #[test]
    fn tanh_log_prob_is_the_density_of_the_squashed_action() {
        let (mu, ls) = (0.4, -0.3);
        // Closed form of the density of a = tanh(u): N(atanh a) / (1 − a²).
        for a in [-0.99, -0.5, 0.0, 0.3, 0.95] {
            let u: f64 = f64::atanh(a);
            let s = f64::exp(ls);
            let z = (u - mu) / s;
            let density =
                (-0.5 * z * z).exp() / (s * (2.0 * std::f64::consts::PI).sqrt()) / (1.0 - a * a);
            let lp = tanh_gaussian_log_prob(&[u], &[mu], &[ls]);
            assert!(
                (lp - density.ln()).abs() < 1e-9,
                "a {a}: {lp} vs {}",
                density.ln()
            );
        }
        // The density integrates to 1 over (−1, 1) (midpoint rule in u-space would hide the Jacobian, so integrate
        // in a-space).
        let m = 200_000;
        let total: f64 = (0..m)
            .map(|i| {
                let a = -1.0 + (i as f64 + 0.5) * 2.0 / m as f64;
                tanh_gaussian_log_prob(&[a.atanh()], &[mu], &[ls]).exp() * 2.0 / m as f64
            })
            .sum();
        assert!((total - 1.0).abs() < 1e-4, "{total}");
    }

    #[test]
    fn the_stable_tanh_jacobian_agrees_with_the_naive_one_and_stays_finite() {
        for u in [-3.0, -0.7, 0.0, 0.2, 2.5] {
            let naive = (1.0 - f64::tanh(u).powi(2)).ln();
            assert!((log_one_minus_tanh_sq(u) - naive).abs() < 1e-10, "u {u}");
        }
        // At |u| = 40 the naive form is log(0) = −inf; the stable one is ≈ 2 log 2 − 2|u|.
        assert!(((1.0 - f64::tanh(40.0).powi(2)).ln()).is_infinite());
        let stable = log_one_minus_tanh_sq(40.0);
        assert!(
            (stable - (2.0 * std::f64::consts::LN_2 - 80.0)).abs() < 1e-9,
            "{stable}"
        );
        assert!((log_one_minus_tanh_sq(-40.0) - stable).abs() < 1e-9);
    }

    #[test]
    fn the_tensor_kl_is_zero_for_equal_gaussians_and_matches_the_closed_form() {
        let t = |v: [f32; 4]| Tensor::new(&[v], &Device::Cpu).unwrap();
        let (m0, l0) = ([0.1f32, 0.2, -0.3, 0.0], [0.0f32, -0.5, 0.3, -1.0]);
        let (m1, l1) = ([0.0f32, 0.5, -0.3, 0.4], [0.2f32, -0.2, 0.3, -0.7]);
        let same = kl_tensor(&t(m0), &t(l0), &t(m0), &t(l0))
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()[0];
        assert!(same.abs() < 1e-7);
        let kl = kl_tensor(&t(m0), &t(l0), &t(m1), &t(l1))
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()[0] as f64;
        let closed: f64 = (0..4)
            .map(|j| {
                let (s0, s1) = ((l0[j] as f64).exp(), (l1[j] as f64).exp());
                (s1 / s0).ln()
                    + (s0 * s0 + (m0[j] - m1[j]) as f64 * (m0[j] - m1[j]) as f64) / (2.0 * s1 * s1)
                    - 0.5
            })
            .sum();
        assert!((kl - closed).abs() < 1e-5, "{kl} vs {closed}");
    }

    #[test]
    fn presets_and_validation() {
        let p = PpoConfig::preset(Preset::Paper);
        assert_eq!(
            (p.rollouts_per_iteration, p.epochs, p.minibatch_size),
            (32, 50, 2)
        );
        assert_eq!(
            (
                p.learning_rate,
                p.clip,
                p.kl_coeff,
                p.kl_target,
                p.value_clip
            ),
            (5e-5, 0.3, 0.2, 0.01, Some(10.0))
        );
        assert_eq!(
            (p.log_std, p.squash),
            (LogStd::StateDependent, Squash::Clip)
        );
        let t = PpoConfig::preset(Preset::Tuned);
        assert_eq!(
            (t.log_std, t.squash, t.value_clip, t.scale_rewards),
            (LogStd::Free, Squash::Tanh, None, true)
        );
        assert!((t.initial_log_std.exp() - 0.5).abs() < 1e-12);
        p.validate().unwrap();
        t.validate().unwrap();
        let e = PpoConfig {
            minibatch_size: 64,
            ..p.clone()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("minibatch_size"), "{e}");
        let e = PpoConfig {
            learning_rate: f64::NAN,
            ..p.clone()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("learning_rate"), "{e}");
        let e = PpoConfig {
            value_clip: Some(-1.0),
            ..p
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("value_clip"), "{e}");
    }

    #[test]
    fn initial_policies_have_the_configured_std_and_near_zero_means() {
        for (kind, l0) in [(LogStd::StateDependent, 0.0), (LogStd::Free, 0.5f64.ln())] {
            let actor = Actor::new(&mut seeded(3, INIT_SALT, 0), kind, l0, Squash::Tanh).unwrap();
            let d = actor
                .distribution(&[[0.5; OBS_DIM], [-0.3; OBS_DIM]])
                .unwrap();
            for (mu, ls) in d {
                assert!(mu.iter().all(|m| m.abs() < 0.05), "{mu:?}");
                assert!(ls.iter().all(|l| (*l as f64 - l0).abs() < 0.05), "{ls:?}");
            }
        }
    }

    #[test]
    fn running_stats_give_the_population_std() {
        let mut s = RunningStats::default();
        for x in [1.0, 2.0, 3.0, 4.0] {
            s.push(x);
        }
        assert!((s.mean - 2.5).abs() < 1e-12);
        assert!((s.std() - 1.25f64.sqrt()).abs() < 1e-12);
    }
}
