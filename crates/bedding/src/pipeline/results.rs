//! What a reproduction run measures: per target the collection, the supervised model, the PPO policies, the
//! evaluations and the wall time of every stage (the rows of RESULTS.md and results.json).

use human::Target;
use policy::ppo::Preset;
use serde::Serialize;

use crate::evaluate::EvalReport;
use crate::pipeline::supervised_presets::SupervisedPreset;

/// Wall time of each stage of one target, seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Collection (only what this run simulated; a resumed file counts its earlier part as 0).
    pub collect_s: f64,
    /// Training.
    pub train_s: f64,
    /// The model's three evaluations.
    pub eval_s: f64,
    /// PPO training, all presets (only the iterations this run simulated; a resumed or reused checkpoint counts
    /// its earlier part as 0).
    pub ppo_train_s: f64,
    /// The PPO models' evaluations, all presets and conditions.
    pub ppo_eval_s: f64,
    /// The random floor.
    pub random_s: f64,
    /// The oracle ceiling.
    pub oracle_s: f64,
    /// Pictures and plots.
    pub pictures_s: f64,
}

impl StageTimes {
    /// The sum of the stages.
    pub fn total_s(&self) -> f64 {
        self.collect_s
            + self.train_s
            + self.eval_s
            + self.ppo_train_s
            + self.ppo_eval_s
            + self.random_s
            + self.oracle_s
            + self.pictures_s
    }
}

/// The collection of one target, as read back from its file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CollectStats {
    /// Rollouts in the file.
    pub rollouts: u64,
    /// Poses begun.
    pub poses: u64,
    /// Fraction of poses whose best reward reached the threshold.
    pub solved_fraction: f64,
    /// The stop threshold.
    pub reward_threshold: f64,
    /// Rollouts with reward strictly above the training filter (the paper: 90).
    pub pairs_above_filter: u64,
}

/// The trained model of one target.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelStats {
    /// Pairs used for training.
    pub pairs_train: u64,
    /// Pairs held out.
    pub pairs_holdout: u64,
    /// Poses the training pairs come from.
    pub poses_train: u64,
    /// Final training MSE.
    pub final_train_mse: f64,
    /// Final held-out MSE (none without a held-out set).
    pub final_holdout_mse: Option<f64>,
}

/// The mean F1 and reward of one evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalStats {
    /// Episodes.
    pub episodes: u32,
    /// Mean F1.
    pub mean_f1: f64,
    /// Mean reward.
    pub mean_reward: f64,
    /// Population standard deviation of the reward.
    pub std_reward: f64,
    /// Diverged rollouts.
    pub diverged: u32,
    /// Episodes whose grasp point had no blanket vertex within reach (a clipped grasp lifts nothing).
    pub clipped: u32,
    /// Mean target points uncovered per episode (true positives).
    pub mean_tp: f64,
    /// Rollouts simulated.
    pub rollouts: u64,
}

impl EvalStats {
    /// The summary numbers of `report`.
    pub fn of(report: &EvalReport) -> EvalStats {
        let s = &report.summary;
        EvalStats {
            episodes: s.episodes,
            mean_f1: s.mean_f1,
            mean_reward: s.mean_reward,
            std_reward: s.std_reward,
            diverged: s.diverged,
            clipped: s.clipped,
            mean_tp: s.mean_tp,
            rollouts: s.rollouts,
        }
    }
}

/// The PPO policy of one preset on one target.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PpoResult {
    /// The hyperparameter preset.
    pub preset: Preset,
    /// Training iterations planned (rollouts rounded up to whole batches).
    pub iterations: u32,
    /// Training rollouts planned (iterations times the batch).
    pub rollouts: u64,
    /// Iterations an earlier run's checkpoint already held and this run resumed from (0: trained from scratch;
    /// all of them: the finished model was reused).
    pub resumed_iterations: u32,
    /// Mean reward of the last training batch (sampled actions), when a model exists.
    pub final_batch_reward: Option<f64>,
    /// Why there is no model.
    pub train_error: Option<String>,
    /// The model (mean action) in the original conditions.
    pub original: Option<EvalStats>,
    /// The model with a varied blanket.
    pub vary_blanket: Option<EvalStats>,
    /// The model with a varied body.
    pub vary_body: Option<EvalStats>,
    /// Training wall time of this run, seconds.
    pub train_s: f64,
    /// Evaluation wall time (three conditions), seconds.
    pub eval_s: f64,
}

/// The supervised policy of one preset on one target, trained on the paper protocol's collection.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SupervisedPresetResult {
    /// The preset.
    pub preset: SupervisedPreset,
    /// The model, when training succeeded.
    pub model: Option<ModelStats>,
    /// Why there is no model.
    pub train_error: Option<String>,
    /// The model in the original conditions.
    pub original: Option<EvalStats>,
    /// The model with a varied blanket.
    pub vary_blanket: Option<EvalStats>,
    /// The model with a varied body.
    pub vary_body: Option<EvalStats>,
    /// Training wall time, seconds.
    pub train_s: f64,
    /// Evaluation wall time (three conditions; a reused report counts 0), seconds.
    pub eval_s: f64,
}

/// Everything measured for one target.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TargetResult {
    /// The target.
    pub target: Target,
    /// The collection.
    pub collect: CollectStats,
    /// The model, when training succeeded.
    pub model: Option<ModelStats>,
    /// Why there is no model.
    pub train_error: Option<String>,
    /// Why the model was trained on the best action of each pose instead of the paper's filter (too few pairs).
    pub fallback: Option<String>,
    /// The model in the original conditions.
    pub original: Option<EvalStats>,
    /// The model with a varied blanket.
    pub vary_blanket: Option<EvalStats>,
    /// The model with a varied body.
    pub vary_body: Option<EvalStats>,
    /// The supervised presets beside the paper's protocol, in the order of the budget's presets.
    pub supervised_presets: Vec<SupervisedPresetResult>,
    /// The PPO policies, in the order of the budget's presets.
    pub ppo: Vec<PpoResult>,
    /// The random floor (original conditions).
    pub random: EvalStats,
    /// The oracle ceiling (original conditions).
    pub oracle: EvalStats,
    /// Which policy the rollout picture shows and its episode's reward.
    pub picture: Option<String>,
    /// Wall times.
    pub times: StageTimes,
}

/// The result of supervised `preset` on a target, if that preset was run.
pub fn supervised_of(
    r: &TargetResult,
    preset: SupervisedPreset,
) -> Option<&SupervisedPresetResult> {
    r.supervised_presets.iter().find(|p| p.preset == preset)
}

/// The PPO result of `preset` on a target, if that preset was run.
pub fn ppo_of(r: &TargetResult, preset: Preset) -> Option<&PpoResult> {
    r.ppo.iter().find(|p| p.preset == preset)
}

/// Results of made-up runs for the tests of the report and the figures.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::*;

    pub(crate) fn ppo(preset: Preset, f1: Option<f64>) -> PpoResult {
        PpoResult {
            preset,
            iterations: 1,
            rollouts: 32,
            resumed_iterations: 0,
            final_batch_reward: f1.map(|_| 20.0),
            train_error: f1.is_none().then(|| "policy diverged".to_string()),
            original: f1.map(|f| stats(f, 30.0)),
            vary_blanket: f1.map(|f| stats(f, 20.0)),
            vary_body: f1.map(|f| stats(f, 25.0)),
            train_s: 1.0,
            eval_s: 1.0,
        }
    }

    pub(crate) fn stats(f1: f64, reward: f64) -> EvalStats {
        EvalStats {
            episodes: 10,
            mean_f1: f1,
            mean_reward: reward,
            std_reward: 1.0,
            diverged: 0,
            clipped: 0,
            mean_tp: 100.0 * f1,
            rollouts: 10,
        }
    }

    pub(crate) fn result(target: Target, ours: Option<f64>, oracle: f64) -> TargetResult {
        TargetResult {
            target,
            collect: CollectStats {
                rollouts: 150,
                poses: 5,
                solved_fraction: 0.4,
                reward_threshold: 95.0,
                pairs_above_filter: 12,
            },
            model: ours.map(|_| ModelStats {
                pairs_train: 10,
                pairs_holdout: 2,
                poses_train: 4,
                final_train_mse: 0.01,
                final_holdout_mse: Some(0.02),
            }),
            train_error: ours.is_none().then(|| "too few pairs".to_string()),
            fallback: None,
            original: ours.map(|f| stats(f, 50.0)),
            vary_blanket: ours.map(|f| stats(f, 40.0)),
            vary_body: ours.map(|f| stats(f, 45.0)),
            supervised_presets: vec![SupervisedPresetResult {
                preset: SupervisedPreset::AllPoses,
                model: None,
                train_error: None,
                original: ours.map(|f| stats(f + 0.01, 52.0)),
                vary_blanket: ours.map(|f| stats(f, 41.0)),
                vary_body: ours.map(|f| stats(f, 46.0)),
                train_s: 1.0,
                eval_s: 1.0,
            }],
            ppo: vec![
                ppo(Preset::Paper, ours.map(|f| f - 0.5)),
                ppo(Preset::Tuned, Some(0.5)),
            ],
            random: stats(0.2, -100.0),
            oracle: stats(oracle, 90.0),
            picture: None,
            times: StageTimes::default(),
        }
    }
}
