//! Seeded evaluation of a policy over fresh poses (docs/REFERENCE.md §12), with the paper's metrics (docs/REFERENCE.md
//! §7.4).
//!
//! Episode k uses the scene seed [`eval_pose_seed`]`(seed, k)`: the collection's [`pose_seed`] of a salted master
//! seed, so evaluation poses never coincide with the poses a model was trained on (the reference's evaluation
//! poses were unseeded; ours are reproducible). Episodes run in parallel with rayon and are returned in episode
//! order; every number in the summary is accumulated in that order, so the same inputs give the same report
//! whatever the thread count.
//!
//! The policy is any [`Policy`]: a trained model, the random floor or the CMA-ES oracle ([`crate::policy`]).

use human::Target;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use task::{Counts, Metrics, Reward, Scene, SceneSpec, TaskConfig};

use crate::dataset::pose_seed;
use crate::policy::{EpisodeSeeds, Oracle, Policy};

/// XOR-ed into the master seed before deriving evaluation pose seeds ("evalpose" in ASCII), so they differ from
/// the collection's `pose_seed(seed, k)`.
pub const EVAL_POSE_SALT: u64 = 0x6576_616c_706f_7365;

/// The scene seed of evaluation episode `k` under master seed `seed`.
pub fn eval_pose_seed(seed: u64, k: u64) -> u64 {
    pose_seed(seed ^ EVAL_POSE_SALT, k)
}

/// What to evaluate on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Episodes (poses), one rollout each for a model or the random policy (default: 100, docs/REFERENCE.md §12).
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
    /// The action taken (normalised units, as many as its space has).
    pub action: Vec<f32>,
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
    policy: &dyn Policy,
    config: &EvalConfig,
    seed: u64,
    on_episode: &(dyn Fn(&Episode) + Sync),
) -> Result<EvalReport, EvalError> {
    config.validate()?;
    task.validate()
        .map_err(|e| EvalError::InvalidConfig(e.to_string()))?;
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
    policy: &dyn Policy,
    seed: u64,
    k: u32,
) -> Result<Episode, EvalError> {
    let ps = eval_pose_seed(seed, k as u64);
    let scene = Scene::build(task, spec, ps).map_err(|e| EvalError::Scene {
        episode: k,
        pose_seed: ps,
        message: e.to_string(),
    })?;
    let seeds = EpisodeSeeds {
        plan_seed: seed ^ EVAL_POSE_SALT,
        index: k as u64,
        pose_seed: ps,
    };
    let p = policy.play(&scene, &seeds).map_err(|e| EvalError::Policy {
        episode: k,
        message: e.to_string(),
    })?;
    Ok(Episode {
        episode: k,
        pose_seed: ps,
        observation: scene.observation.0,
        action: p.action,
        reward: p.reward,
        counts: p.counts,
        metrics: p.metrics,
        clipped: p.clipped,
        diverged: p.diverged,
        rollouts: p.rollouts,
    })
}

/// The oracle of the configured collection with its per-pose budget replaced by `rollouts_per_pose`, validated
/// (the one place `eval --policy oracle` and the pipeline build it).
pub fn oracle(
    collect: &crate::collect::CollectConfig,
    rollouts_per_pose: u32,
) -> Result<Oracle, crate::collect::CollectError> {
    let collect = crate::collect::CollectConfig {
        max_rollouts_per_pose: rollouts_per_pose,
        ..collect.clone()
    };
    collect.validate()?;
    Ok(Oracle { collect })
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
            action: vec![0.0; 4],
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
