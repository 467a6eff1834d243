//! Seeded evaluation of a policy over fresh poses (reference.md §12), with the paper's metrics (reference.md §7.4).
//!
//! Episode k uses the scene seed [`eval_pose_seed`]`(seed, k)`: the collection's [`pose_seed`] of a salted master
//! seed, so evaluation poses never coincide with the poses a model was trained on (the reference's evaluation
//! poses were unseeded; ours are reproducible). Episodes run in parallel with rayon and are returned in episode
//! order; every number in the summary is accumulated in that order, so the same inputs give the same report
//! whatever the thread count.
//!
//! Policies ([`EvalPolicy`]):
//! - a trained [`Model`]: its deterministic action on the pose's observation (as the paper's CMA-ES model);
//! - `Random`: a uniform action in [-1, 1]^4 from the episode's own ChaCha8 stream ([`STREAM_RANDOM_POLICY`]),
//!   the floor;
//! - `Oracle`: a fresh CMA-ES on the pose at the collection's budget ([`PoseRun`], reference.md §9), reporting the
//!   best rollout it found, the ceiling for a policy that sees only the observation.

use human::Target;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use task::{Action, Counts, Metrics, Outcome, Reward, Scene, SceneSpec, TaskConfig, rollout};

use crate::collect::{CollectConfig, PoseRun};
use crate::data::{RolloutRecord, pose_seed};
use crate::model::Model;
use crate::ppo::PpoModel;

/// XOR-ed into the master seed before deriving evaluation pose seeds ("evalpose" in ASCII), so they differ from
/// the collection's `pose_seed(seed, k)`.
pub const EVAL_POSE_SALT: u64 = 0x6576_616c_706f_7365;
/// ChaCha8 stream of the random policy's draws (the scene uses streams 1-3 and CMA-ES stream 4 of a pose seed).
pub const STREAM_RANDOM_POLICY: u64 = 5;
/// ChaCha8 stream of a sampled PPO action's noise.
pub const STREAM_PPO_SAMPLE: u64 = 6;

/// The scene seed of evaluation episode `k` under master seed `seed`.
pub fn eval_pose_seed(seed: u64, k: u64) -> u64 {
    pose_seed(seed ^ EVAL_POSE_SALT, k)
}

/// What to evaluate on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Episodes (poses), one rollout each for a model or the random policy (default: 100, reference.md §12).
    pub episodes: u32,
    /// Randomise the blanket's drop pose (default: false).
    pub vary_blanket: bool,
    /// Randomise the body shape (default: false).
    pub vary_body: bool,
}

impl Default for EvalConfig {
    fn default() -> Self {
        // The paper's 100 trials per policy, original conditions.
        EvalConfig {
            episodes: 100,
            vary_blanket: false,
            vary_body: false,
        }
    }
}

impl EvalConfig {
    /// Rejects nonsense values.
    pub fn validate(&self) -> Result<(), EvalError> {
        if self.episodes == 0 {
            return Err(EvalError::InvalidConfig(
                "episodes must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// The policy under evaluation.
#[derive(Clone, Copy, Debug)]
pub enum EvalPolicy<'a> {
    /// A trained model's deterministic action.
    Model(&'a Model),
    /// A PPO actor: its squashed mean action, or with `sample` a draw from the episode's own ChaCha8 stream
    /// ([`STREAM_PPO_SAMPLE`]), as the reference's RLlib `compute_action` (reference.md §12).
    Ppo {
        /// The model.
        model: &'a PpoModel,
        /// Sample the action instead of taking the mean.
        sample: bool,
    },
    /// Uniform random actions (the floor).
    Random,
    /// Per-pose CMA-ES with this budget (the ceiling).
    Oracle(&'a CollectConfig),
}

impl EvalPolicy<'_> {
    /// `model`, `random` or `oracle`.
    pub fn name(&self) -> &'static str {
        match self {
            EvalPolicy::Model(_) => "model",
            EvalPolicy::Ppo { sample: false, .. } => "ppo",
            EvalPolicy::Ppo { sample: true, .. } => "ppo-sampled",
            EvalPolicy::Random => "random",
            EvalPolicy::Oracle(_) => "oracle",
        }
    }
}

/// Why an evaluation failed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A configuration value is out of range.
    #[error("invalid eval config: {0}")]
    InvalidConfig(String),
    /// A scene could not be built.
    #[error("episode {episode} (pose seed {pose_seed}): {message}")]
    Scene {
        /// Episode index.
        episode: u32,
        /// Its scene seed.
        pose_seed: u64,
        /// The scene error.
        message: String,
    },
    /// The policy failed.
    #[error("episode {episode}: {message}")]
    Policy {
        /// Episode index.
        episode: u32,
        /// What failed.
        message: String,
    },
}

/// The result of one episode (for the oracle, its best rollout).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Episode index.
    pub episode: u32,
    /// Scene seed.
    pub pose_seed: u64,
    /// The observation the policy saw.
    pub observation: [f32; 12],
    /// The action taken (normalised units).
    pub action: [f32; 4],
    /// Reward terms.
    pub reward: Reward,
    /// Point counts.
    pub counts: Counts,
    /// TP, FP, FN, F1.
    pub metrics: Metrics,
    /// No vertex within the clip radius of the grasp point.
    pub clipped: bool,
    /// The rollout diverged.
    pub diverged: bool,
    /// Rollouts simulated for this episode (1, or the oracle's count).
    pub rollouts: u32,
}

/// The table of an evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    /// `model`, `random` or `oracle`.
    pub policy: String,
    /// The target.
    pub target: Target,
    /// Master seed.
    pub seed: u64,
    /// Episodes.
    pub episodes: u32,
    /// Blanket drop pose randomised.
    pub vary_blanket: bool,
    /// Body shape randomised.
    pub vary_body: bool,
    /// Mean F1.
    pub mean_f1: f64,
    /// Mean reward, reward points.
    pub mean_reward: f64,
    /// Population standard deviation of the reward, reward points (the paper's "mean ± std").
    pub std_reward: f64,
    /// Mean true positives (target points uncovered).
    pub mean_tp: f64,
    /// Mean false positives (non-target points uncovered).
    pub mean_fp: f64,
    /// Mean false negatives (target points left covered).
    pub mean_fn: f64,
    /// Episodes whose grasp found no cloth.
    pub clipped: u32,
    /// Episodes whose rollout diverged.
    pub diverged: u32,
    /// Rollouts simulated in total.
    pub rollouts: u64,
}

/// An evaluation: the table and every episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// The table.
    pub summary: EvalSummary,
    /// The episodes, in order.
    pub episodes: Vec<Episode>,
}

/// Evaluates `policy` on `config.episodes` seeded poses of `target`; `on_episode` is called (from worker threads)
/// as each episode finishes, for progress reports.
pub fn evaluate(
    task: &TaskConfig,
    target: Target,
    policy: EvalPolicy<'_>,
    config: &EvalConfig,
    seed: u64,
    on_episode: &(dyn Fn(&Episode) + Sync),
) -> Result<EvalReport, EvalError> {
    config.validate()?;
    task.validate()
        .map_err(|e| EvalError::InvalidConfig(e.to_string()))?;
    if let EvalPolicy::Oracle(c) = policy {
        c.validate()
            .map_err(|e| EvalError::InvalidConfig(e.to_string()))?;
    }
    let spec = SceneSpec {
        vary_blanket: config.vary_blanket,
        vary_body: config.vary_body,
        ..SceneSpec::new(target)
    };
    let episodes = (0..config.episodes)
        .into_par_iter()
        .map(|k| {
            let e = episode(task, spec, policy, seed, k)?;
            on_episode(&e);
            Ok(e)
        })
        .collect::<Result<Vec<Episode>, EvalError>>()?;
    Ok(EvalReport {
        summary: summarise(&episodes, policy.name(), target, seed, config),
        episodes,
    })
}

fn episode(
    task: &TaskConfig,
    spec: SceneSpec,
    policy: EvalPolicy<'_>,
    seed: u64,
    k: u32,
) -> Result<Episode, EvalError> {
    let ps = eval_pose_seed(seed, k as u64);
    let scene = Scene::build(task, spec, ps).map_err(|e| EvalError::Scene {
        episode: k,
        pose_seed: ps,
        message: e.to_string(),
    })?;
    let policy_error = |message: String| EvalError::Policy {
        episode: k,
        message,
    };
    let single = |action: Action| {
        let r = rollout(&scene, &action);
        Episode {
            episode: k,
            pose_seed: ps,
            observation: scene.observation.0,
            action: action.unit(),
            reward: r.reward,
            counts: r.counts,
            metrics: r.metrics,
            clipped: r.clipped,
            diverged: matches!(r.outcome, Outcome::Diverged { .. }),
            rollouts: 1,
        }
    };
    match policy {
        EvalPolicy::Model(model) => {
            let action = model
                .act(&scene.observation)
                .map_err(|e| policy_error(e.to_string()))?;
            Ok(single(action))
        }
        EvalPolicy::Ppo { model, sample } => {
            let action = if sample {
                let mut rng = ChaCha8Rng::seed_from_u64(ps);
                rng.set_stream(STREAM_PPO_SAMPLE);
                model.act_sampled(&scene.observation, &mut rng)
            } else {
                model.act(&scene.observation)
            }
            .map_err(|e| policy_error(e.to_string()))?;
            Ok(single(action))
        }
        EvalPolicy::Random => {
            let mut rng = ChaCha8Rng::seed_from_u64(ps);
            rng.set_stream(STREAM_RANDOM_POLICY);
            let unit: [f32; 4] = std::array::from_fn(|_| rng.random_range(-1.0f32..=1.0));
            Ok(single(
                Action::new(unit).map_err(|e| policy_error(e.to_string()))?,
            ))
        }
        EvalPolicy::Oracle(collect) => {
            // PoseRun derives its pose seed as pose_seed(master, k): with the salted master it is this scene's.
            let mut run = PoseRun::new(collect, seed ^ EVAL_POSE_SALT, k as u64)
                .map_err(|e| policy_error(e.to_string()))?;
            debug_assert_eq!(run.summary().pose_seed, ps);
            let mut best: Option<RolloutRecord> = None;
            loop {
                let candidates = run.ask();
                let records = run
                    .evaluate(&scene, &candidates)
                    .map_err(|e| policy_error(e.to_string()))?;
                for r in &records {
                    // The first of equal rewards wins, so the choice is independent of scheduling.
                    if best
                        .as_ref()
                        .is_none_or(|b| r.reward.total > b.reward.total)
                    {
                        best = Some(r.clone());
                    }
                }
                let rewards: Vec<f32> = records.iter().map(|r| r.reward.total).collect();
                if run
                    .tell(&candidates, &rewards)
                    .map_err(|e| policy_error(e.to_string()))?
                    .is_some()
                {
                    break;
                }
            }
            let b = best.ok_or_else(|| policy_error("the oracle ran no rollout".into()))?;
            let metrics = Metrics::from_counts(&b.counts);
            Ok(Episode {
                episode: k,
                pose_seed: ps,
                observation: scene.observation.0,
                action: b.action,
                reward: b.reward,
                counts: b.counts,
                metrics,
                clipped: b.clipped,
                diverged: b.outcome == "diverged",
                rollouts: run.summary().rollouts,
            })
        }
    }
}

fn summarise(
    episodes: &[Episode],
    policy: &str,
    target: Target,
    seed: u64,
    config: &EvalConfig,
) -> EvalSummary {
    let n = episodes.len().max(1) as f64;
    let mean = |f: &dyn Fn(&Episode) -> f64| episodes.iter().map(f).sum::<f64>() / n;
    let mean_reward = mean(&|e| e.reward.total as f64);
    // Population standard deviation (numpy's default std, as the paper's tables).
    let var = mean(&|e| (e.reward.total as f64 - mean_reward).powi(2));
    EvalSummary {
        policy: policy.to_string(),
        target,
        seed,
        episodes: episodes.len() as u32,
        vary_blanket: config.vary_blanket,
        vary_body: config.vary_body,
        mean_f1: mean(&|e| e.metrics.f1 as f64),
        mean_reward,
        std_reward: var.sqrt(),
        mean_tp: mean(&|e| e.metrics.tp as f64),
        mean_fp: mean(&|e| e.metrics.fp as f64),
        mean_fn: mean(&|e| e.metrics.fn_ as f64),
        clipped: episodes.iter().filter(|e| e.clipped).count() as u32,
        diverged: episodes.iter().filter(|e| e.diverged).count() as u32,
        rollouts: episodes.iter().map(|e| e.rollouts as u64).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode_with(reward: f32, f1: f32, clipped: bool, diverged: bool) -> Episode {
        Episode {
            episode: 0,
            pose_seed: 0,
            observation: [0.0; 12],
            action: [0.0; 4],
            reward: Reward {
                total: reward,
                ..Reward::default()
            },
            counts: Counts::default(),
            metrics: Metrics {
                tp: 10,
                fp: 2,
                fn_: 4,
                f1,
            },
            clipped,
            diverged,
            rollouts: 1,
        }
    }

    #[test]
    fn summary_uses_the_population_std_and_counts_failures() {
        let eps = [
            episode_with(10.0, 0.5, false, false),
            episode_with(30.0, 1.0, true, false),
            episode_with(20.0, 0.0, false, true),
        ];
        let s = summarise(&eps, "model", Target::LowerLegs, 3, &EvalConfig::default());
        assert_eq!(s.mean_reward, 20.0);
        // Population std of 10, 30, 20: sqrt(200/3).
        assert!((s.std_reward - (200.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(s.mean_f1, 0.5);
        assert_eq!((s.mean_tp, s.mean_fp, s.mean_fn), (10.0, 2.0, 4.0));
        assert_eq!(
            (s.clipped, s.diverged, s.rollouts, s.episodes),
            (1, 1, 3, 3)
        );
    }

    #[test]
    fn evaluation_poses_differ_from_collection_poses() {
        for k in 0..50 {
            assert_ne!(eval_pose_seed(1, k), pose_seed(1, k));
        }
        assert_eq!(eval_pose_seed(4, 2), eval_pose_seed(4, 2));
        assert_ne!(eval_pose_seed(4, 2), eval_pose_seed(5, 2));
    }

    #[test]
    fn zero_episodes_is_refused() {
        let e = EvalConfig {
            episodes: 0,
            ..EvalConfig::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("episodes"), "{e}");
    }
}
