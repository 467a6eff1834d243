//! The actor and critic networks: 12 → 50 → 50 (tanh) → k towers of dense layers, RLlib's normc
//! initialisation, and the named-tensor layout of the model file. The actor is as wide as its action (`d`
//! components: 4 for a pull, docs/ACTIONS.md for the other spaces).

use std::collections::HashMap;

use candle_core::{Device, Tensor, Var};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

use super::config::{HIDDEN, LogStd, OBS_DIM, PpoError, Squash, check_action_dim};
use super::gaussian::Gaussian;
use crate::dense::Dense;

/// RLlib's `normc_initializer(std)`: `W ~ N(0, 1)`, then each output unit's incoming weights scaled to norm `std`;
/// zero biases. Returns `[out, in]` row-major.
pub(super) fn normc(rng: &mut impl Rng, fan_in: usize, fan_out: usize, std: f64) -> Vec<f32> {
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

/// A named parameter tensor: name, shape, values.
pub type Named = (String, Vec<usize>, Vec<f32>);

pub(super) fn var(values: &[f32], shape: &[usize]) -> candle_core::Result<Var> {
    Var::from_tensor(&Tensor::from_slice(values, shape, &Device::Cpu)?)
}

pub(super) fn values(v: &Var) -> candle_core::Result<Vec<f32>> {
    v.as_tensor().flatten_all()?.to_vec1::<f32>()
}

/// A 12 → 50 → 50 (tanh) → k network.
#[derive(Clone, Debug)]
pub(super) struct Tower {
    pub(super) layers: [Dense; 3],
}

impl Tower {
    pub(super) fn new(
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
        // RLlib fcnet: hidden layers normc(1.0), output layers normc(0.01) (docs/NETWORKS.md §3.1).
        Ok(Tower {
            layers: [
                mk(rng, &sizes, 0, 1.0, vec![0.0; HIDDEN])?,
                mk(rng, &sizes, 1, 1.0, vec![0.0; HIDDEN])?,
                mk(rng, &sizes, 2, out_std, out_bias.to_vec())?,
            ],
        })
    }

    pub(super) fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let h = self.layers[0].forward(x)?.tanh()?;
        let h = self.layers[1].forward(&h)?.tanh()?;
        self.layers[2].forward(&h)
    }

    pub(super) fn vars(&self) -> Vec<Var> {
        self.layers
            .iter()
            .flat_map(|d| [d.weight.clone(), d.bias.clone()])
            .collect()
    }

    pub(super) fn named(&self, prefix: &str) -> candle_core::Result<Vec<Named>> {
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

    pub(super) fn from_named(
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

/// The Gaussian actor of `d`-component actions.
#[derive(Clone, Debug)]
pub struct Actor {
    pub(super) tower: Tower,
    pub(super) free_log_std: Option<Var>,
    pub(super) squash: Squash,
    pub(super) action_dim: usize,
}

impl Actor {
    /// A freshly initialised actor of `action_dim`-component actions (RLlib normc init; log-std from
    /// `initial_log_std`). The draws from `rng` are the hidden layers' then the output layer's, row by row (a row
    /// per output: the d means, then the d log-stds of a state-dependent log-std).
    pub fn new(
        rng: &mut impl Rng,
        action_dim: usize,
        log_std: LogStd,
        initial_log_std: f64,
        squash: Squash,
    ) -> Result<Actor, PpoError> {
        check_action_dim(action_dim)?;
        let d = action_dim;
        let l0 = initial_log_std as f32;
        let (tower, free_log_std) = match log_std {
            LogStd::StateDependent => {
                // Output bias: 0 for the d means, the initial log-std for the d log-stds after them.
                let bias: Vec<f32> = (0..2 * d).map(|j| if j < d { 0.0 } else { l0 }).collect();
                (Tower::new(rng, 2 * d, 0.01, &bias)?, None)
            }
            LogStd::Free => (
                Tower::new(rng, d, 0.01, &vec![0.0; d])?,
                Some(var(&vec![l0; d], &[d])?),
            ),
        };
        Ok(Actor {
            tower,
            free_log_std,
            squash,
            action_dim,
        })
    }

    /// Components of the action (the means; as many log-stds).
    pub fn action_dim(&self) -> usize {
        self.action_dim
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

    /// Means and log-stds `([n, d], [n, d])` of a batch `[n, 12]`.
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        let out = self.tower.forward(x)?;
        let d = self.action_dim;
        match &self.free_log_std {
            None => Ok((out.narrow(1, 0, d)?, out.narrow(1, d, d)?)),
            Some(l) => {
                let n = out.dim(0)?;
                Ok((
                    out.clone(),
                    l.as_tensor().unsqueeze(0)?.broadcast_as((n, d))?,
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
        Ok(mu.into_iter().zip(ls).collect())
    }

    /// The deterministic action, `d` components: the squashed mean (docs/NETWORKS.md §3.5 item 10).
    pub fn mean_action(&self, observation: &[f32; OBS_DIM]) -> Result<Vec<f32>, PpoError> {
        let (mu, _) = self.one_distribution(observation)?;
        Ok(mu.into_iter().map(|m| self.squash.apply(m)).collect())
    }

    /// A stochastic action, `d` components: the squashed sample `u = μ + σ·ε`, ε ~ N(0, I) from `rng`, drawn
    /// component by component.
    pub fn sample_action(
        &self,
        observation: &[f32; OBS_DIM],
        rng: &mut impl Rng,
    ) -> Result<Vec<f32>, PpoError> {
        let (mu, ls) = self.one_distribution(observation)?;
        Ok(mu
            .iter()
            .zip(&ls)
            .map(|(m, l)| {
                let e: f32 = rng.sample(StandardNormal);
                self.squash.apply(m + l.exp() * e)
            })
            .collect())
    }

    fn one_distribution(&self, observation: &[f32; OBS_DIM]) -> Result<Gaussian, PpoError> {
        let mut d = self.distribution(std::slice::from_ref(observation))?;
        Ok(d.swap_remove(0))
    }

    pub(super) fn vars(&self) -> Vec<Var> {
        let mut v = self.tower.vars();
        v.extend(self.free_log_std.clone());
        v
    }

    /// The actor's tensors as (name, shape `[out, in]`, values), the model file's layout.
    pub fn named(&self) -> candle_core::Result<Vec<Named>> {
        let mut out = self.tower.named("actor")?;
        if let Some(l) = &self.free_log_std {
            out.push(("actor.log_std".into(), vec![self.action_dim], values(l)?));
        }
        Ok(out)
    }

    /// The actor of `action_dim`-component actions of tensors named as [`Actor::named`] gives them; an error names
    /// a missing or malformed tensor, or one of another width.
    pub fn from_named(
        kind: LogStd,
        squash: Squash,
        action_dim: usize,
        map: &HashMap<String, (Vec<usize>, Vec<f32>)>,
    ) -> Result<Actor, PpoError> {
        check_action_dim(action_dim).map_err(|e| PpoError::Format(e.to_string()))?;
        let d = action_dim;
        let (tower, free_log_std) = match kind {
            LogStd::StateDependent => (Tower::from_named("actor", 2 * d, map)?, None),
            LogStd::Free => {
                let (s, v) = map
                    .get("actor.log_std")
                    .ok_or_else(|| PpoError::Format("missing tensor actor.log_std".into()))?;
                if s != &[d] || v.iter().any(|x| !x.is_finite()) {
                    return Err(PpoError::Format(format!(
                        "tensor actor.log_std is not {d} finite numbers"
                    )));
                }
                (Tower::from_named("actor", d, map)?, Some(var(v, &[d])?))
            }
        };
        Ok(Actor {
            tower,
            free_log_std,
            squash,
            action_dim,
        })
    }
}

pub(super) fn obs_tensor(observations: &[[f32; OBS_DIM]]) -> candle_core::Result<Tensor> {
    let flat: Vec<f32> = observations.iter().flatten().copied().collect();
    Tensor::from_vec(flat, (observations.len(), OBS_DIM), &Device::Cpu)
}
