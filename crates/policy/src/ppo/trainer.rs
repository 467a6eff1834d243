//! The PPO iteration loop over an [`Episodes`] source: sample a batch of one-step episodes, compute the
//! advantages, run the epochs of minibatch Adam steps, adapt the KL coefficient (Schulman et al. 2017 §4).

use candle_core::{Device, Tensor, Var};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::adam::{Moments, adam_step};
use super::config::{ADVANTAGE_STD_FLOOR, OBS_DIM, PpoConfig, PpoError, check_action_dim};
use super::gaussian::{Gaussian, gaussian_log_prob, kl_tensor};
use super::loss::{Sample, head_gradients};
use super::network::{Actor, Tower, obs_tensor};
use super::stats::{RunningStats, mean_std};
use crate::random::{derive_seed, shuffle};

/// Salt of the per-iteration action-noise stream.
pub(super) const SAMPLE_SALT: u64 = 0x7361_6d70_6c65_0001;
/// Salt of the per-iteration minibatch-shuffle stream.
pub(super) const SHUFFLE_SALT: u64 = 0x7368_7566_666c_0002;
/// Salt of the initialisation stream.
pub(super) const INIT_SALT: u64 = 0x696e_6974_0000_0003;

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
    /// The outcome of `action` (in [-1, 1]^d, d the run's [`Ppo::action_dim`]) in episode `context`.
    fn step(&self, context: &Self::Context, action: &[f32]) -> Result<StepOutcome, String>;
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

/// A PPO run in progress.
#[derive(Debug)]
pub struct Ppo {
    pub(super) config: PpoConfig,
    pub(super) seed: u64,
    pub(super) actor: Actor,
    pub(super) critic: Tower,
    pub(super) vars: Vec<Var>,
    pub(super) moments: Vec<Moments>,
    pub(super) adam_steps: u64,
    pub(super) kl_coeff: f64,
    pub(super) reward_stats: RunningStats,
    pub(super) iteration: u32,
    pub(super) rollouts: u64,
    pub(super) log: Vec<IterationLog>,
    pub(super) pool: rayon::ThreadPool,
}

pub(super) fn seeded(seed: u64, salt: u64, k: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(seed ^ salt, k))
}

pub(super) fn private_pool() -> Result<rayon::ThreadPool, PpoError> {
    // candle's CPU kernels hand work to rayon; a private one-thread pool keeps the network work single-threaded
    // and independent of the caller's pool (as policy::supervised).
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| PpoError::InvalidConfig(format!("cannot start the training thread: {e}")))
}

impl Ppo {
    /// A fresh run of `action_dim`-component actions (the action space's dimension: 4 for the paper's pull);
    /// `seed` drives initialisation, action noise and shuffles.
    pub fn new(config: PpoConfig, seed: u64, action_dim: usize) -> Result<Ppo, PpoError> {
        config.validate()?;
        check_action_dim(action_dim)?;
        let mut rng = seeded(seed, INIT_SALT, 0);
        let actor = Actor::new(
            &mut rng,
            action_dim,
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
    pub(super) fn assemble(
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

    /// Components of the actions the run trains.
    pub fn action_dim(&self) -> usize {
        self.actor.action_dim()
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
        // ε drawn sample by sample, component by component.
        let u: Vec<Vec<f32>> = dist
            .iter()
            .map(|(mu, ls)| {
                mu.iter()
                    .zip(ls)
                    .map(|(m, l)| {
                        let e: f32 = rng.sample(StandardNormal);
                        m + l.exp() * e
                    })
                    .collect()
            })
            .collect();
        let squash = self.config.squash;
        let outcomes = resets
            .par_iter()
            .zip(u.par_iter())
            .enumerate()
            .map(|(i, ((ctx, _), u))| {
                let action: Vec<f32> = u.iter().map(|&v| squash.apply(v)).collect();
                env.step(ctx, &action).map_err(|message| PpoError::Episode {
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

    pub(super) fn update(
        &mut self,
        obs: &[[f32; OBS_DIM]],
        u: &[Vec<f32>],
        dist: &[Gaussian],
        outcomes: &[StepOutcome],
    ) -> Result<(), PpoError> {
        let n = obs.len();
        let d = self.actor.action_dim();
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
        // One-step episodes: A = r − V(s) (docs/NETWORKS.md §3.4), standardised over the batch (§3.5 item 1).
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
        let wide = |v: &[f32]| -> Vec<f64> { v.iter().map(|&x| f64::from(x)).collect() };
        let samples: Vec<Sample> = (0..n)
            .map(|i| Sample {
                u: u[i].clone(),
                logp_old: gaussian_log_prob(&wide(&u[i]), &wide(&dist[i].0), &wide(&dist[i].1)),
                mu_old: dist[i].0.clone(),
                ls_old: dist[i].1.clone(),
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
            dist.iter()
                .flat_map(|g| g.0.iter().copied())
                .collect::<Vec<f32>>(),
            (n, d),
            &Device::Cpu,
        )?;
        let ls_old = Tensor::from_vec(
            dist.iter()
                .flat_map(|g| g.1.iter().copied())
                .collect::<Vec<f32>>(),
            (n, d),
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
        let mean_log_std = dist
            .iter()
            .flat_map(|g| g.1.iter().copied())
            .map(f64::from)
            .sum::<f64>()
            / (n * d) as f64;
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
    pub(super) fn minibatch_step(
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
        let (b, d) = (batch.len(), self.actor.action_dim());
        let g_mu = Tensor::from_vec(h.g_mu, (b, d), &Device::Cpu)?;
        let g_ls = Tensor::from_vec(h.g_log_std, (b, d), &Device::Cpu)?;
        let g_v = Tensor::from_vec(h.g_value, b, &Device::Cpu)?;
        let vjp =
            (((mu_t * g_mu)?.sum_all()? + (ls_t * g_ls)?.sum_all()?)? + (v_t * g_v)?.sum_all()?)?;
        let grads = vjp.backward()?;
        adam_step(
            &self.config,
            &self.vars,
            &mut self.moments,
            &mut self.adam_steps,
            &grads,
        )?;
        Ok((h.loss, h.clip_fraction, h.value_loss))
    }
}
