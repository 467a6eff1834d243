//! `bedding reproduce`: the paper's whole pipeline for each of its six targets (reference.md §14.1): collect
//! CMA-ES rollouts, train the supervised policy, train the PPO policy of each preset (`paper`, `tuned`), evaluate
//! every policy (original conditions, varied blanket, varied body) beside the random floor and the CMA-ES oracle
//! ceiling, and write `DIR/RESULTS.md` with our table beside the paper's (its CMA-ES-data and PPO columns), the
//! budget, the wall time of every stage, the exact command, a typical rollout picture per target and the plots.
//!
//! Every stage goes through the same code as its own subcommand: collection and training call
//! [`super::collect::run`], [`super::train::run`] and [`super::train_ppo::run`] (so their files equal what
//! `bedding collect`, `bedding train` and `bedding train --algo ppo` write, and an interrupted collection or PPO
//! run resumes from its file or checkpoint when the same command is re-run; a finished PPO checkpoint of the same
//! budget is reused, and so is an evaluation report whose inputs are unchanged), evaluation calls
//! [`bedding::evaluate::evaluate`] and writes the report `bedding eval --json`
//! would print (PPO with its deterministic mean action). The policies and the random and oracle bounds use the
//! same seeded evaluation poses, so they are paired; the oracle (CMA-ES per pose, up to its rollout budget per
//! episode) is costly and has its own episode count.
//!
//! Layout of DIR: `RESULTS.md`, `results.json`, `summary.png`, and per target `<target>/collect.jsonl`,
//! `model.safetensors`, `model.train.csv`, `eval-<condition>.json`, per PPO preset `ppo-<preset>.safetensors`,
//! `ppo-<preset>.train.csv`, `ppo-<preset>.ckpt.json`, `eval-ppo-<preset>-<condition>.json`, then
//! `rollout.png` and the plots `*.png`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use bedding::collect::{CollectConfig, CollectEnd, CollectJob, Limit, Shard, collect_to_file};
use bedding::config::Config;
use bedding::dataset::fnv1a_hex;
use bedding::evaluate::{EvalConfig, EvalReport, evaluate, oracle};
use bedding::policy::{Policy, PpoPolicy, RandomPolicy};
use bedding::ppo_model::PpoModel;
use bedding::stop::StopToken;
use bedding::train::log_path;
use bedding::train::ppo::{PpoEnd, PpoJob, checkpoint_path, read_checkpoint, train_ppo};
use bedding::train::supervised::{SupervisedError, SupervisedJob, train_supervised};
use human::Target;
use policy::ppo::{PpoConfig, Preset};
use policy::supervised::TrainConfig;
use serde::Serialize;
use serde_json::json;
use task::{Action, Scene, SceneSpec, rollout};

use super::plot::{collection, evaluation};
use crate::signals::StopFlags;
use viz::plot::figures::{
    BarGroup, PALETTE, best_per_pose, collect_figure, eval_figure, grouped_bars, parse_csv,
    training_figure,
};
use viz::plot::{Figure, render_png};

/// The paper's CMA-ES-data supervised policy in simulation (reference.md §14.1, 100 trials each): target,
/// mean F1, mean reward, reward standard deviation.
pub const PAPER_CMAES: [(Target, f64, f64, f64); 6] = [
    (Target::RightLowerLeg, 0.78, 44.4, 75.4),
    (Target::LeftArm, 0.20, -10.5, 70.7),
    (Target::LowerLegs, 0.93, 84.8, 11.9),
    (Target::UpperBody, 0.96, 91.5, 4.6),
    (Target::LowerBody, 0.91, 65.1, 45.5),
    (Target::EntireBody, 0.94, 88.7, 7.5),
];

/// The paper's PPO policy in simulation (reference.md §14.1, 100 trials each): target, mean F1, mean reward,
/// reward standard deviation.
pub const PAPER_PPO: [(Target, f64, f64, f64); 6] = [
    (Target::RightLowerLeg, 0.72, 54.6, 36.5),
    (Target::LeftArm, 0.35, 4.4, 76.7),
    (Target::LowerLegs, 0.86, 69.7, 55.2),
    (Target::UpperBody, 0.96, 92.9, 3.4),
    (Target::LowerBody, 0.89, 72.0, 37.6),
    (Target::EntireBody, 0.94, 87.2, 17.4),
];

/// The paper's PPO training budget per policy, rollouts (reference.md §14.3; its checkpoints hold 5,024, 157
/// iterations of 32).
pub const PAPER_PPO_ROLLOUTS: u64 = 5000;
/// PPO training rollouts per target and preset of a `--quick` smoke run: one iteration of the presets' 32 (the
/// smallest whole batch; every PPO rollout and evaluation episode builds a fresh scene, which dominates the cost).
pub const QUICK_PPO_ROLLOUTS: u64 = 32;
/// Iterations between PPO checkpoints (as `bedding train --algo ppo`'s default), so an interrupted run loses at
/// most this many.
const PPO_CHECKPOINT_EVERY: u32 = 10;
/// The evaluation conditions of every policy: file name, varied blanket, varied body.
const CONDITIONS: [(&str, bool, bool); 3] = [
    ("original", false, false),
    ("vary-blanket", true, false),
    ("vary-body", false, true),
];

/// The paper's collection budget per target, rollouts (reference.md §14.3).
pub const PAPER_COLLECT_ROLLOUTS: u64 = 5000;
/// The paper's evaluation trials per target.
pub const PAPER_EPISODES: u32 = 100;
/// Oracle episodes per condition of a full run (each may cost the whole per-pose CMA-ES budget).
pub const FULL_ORACLE_EPISODES: u32 = 20;
/// Collection rollouts per target of a `--quick` smoke run.
pub const QUICK_COLLECT_ROLLOUTS: u64 = 150;
/// CMA-ES rollouts per pose at most in a `--quick` collection (4 generations of 8), so that its few rollouts
/// cover several poses instead of one hard pose.
pub const QUICK_ROLLOUTS_PER_POSE: u32 = 32;
/// Evaluation episodes of a `--quick` run (model and random floor).
pub const QUICK_EPISODES: u32 = 10;
/// Oracle episodes of a `--quick` run.
pub const QUICK_ORACLE_EPISODES: u32 = 3;
/// Oracle rollouts per episode of a `--quick` run (8 generations of 8).
pub const QUICK_ORACLE_ROLLOUTS: u32 = 64;
/// F1 shortfall against the paper below which a target gets no explanatory note.
const SHORTFALL_F1: f64 = 0.05;
/// The reward filter of the fallback training (every pose's best action passes it).
const FALLBACK_MIN_REWARD: f32 = -1e9;

/// Flags of `bedding reproduce`.
#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// Targets, comma-separated (default: the paper's six: right-lower-leg, left-arm, lower-legs, upper-body,
    /// lower-body, entire-body).
    #[arg(long, value_delimiter = ',')]
    pub targets: Vec<String>,
    /// A smoke run of a few minutes: 150 collection rollouts per target (at most 32 per pose), 32 PPO training
    /// rollouts per preset, 10 evaluation episodes, 3 oracle episodes of at most 64 rollouts (the physics stays the
    /// default).
    #[arg(long)]
    pub quick: bool,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub out: PathBuf,
    /// Collection rollouts per target (overrides the budget: 5000, or 150 with --quick).
    #[arg(long)]
    pub collect_rollouts: Option<u64>,
    /// Evaluation episodes of the model and the random floor per condition (100, or 10 with --quick).
    #[arg(long)]
    pub episodes: Option<u32>,
    /// Oracle episodes (20, or 3 with --quick).
    #[arg(long)]
    pub oracle_episodes: Option<u32>,
    /// Oracle rollouts per episode (the config's collect.max_rollouts_per_pose, or at most 64 with --quick).
    #[arg(long)]
    pub oracle_rollouts: Option<u32>,
    /// Train on rollouts whose reward is strictly above this (the paper: 90).
    #[arg(long, default_value_t = 90.0, allow_hyphen_values = true)]
    pub min_reward: f32,
    /// PPO presets trained and evaluated per target, comma-separated: paper, tuned, or none to skip PPO.
    #[arg(long, value_delimiter = ',', default_values = ["paper", "tuned"])]
    pub ppo_presets: Vec<String>,
    /// PPO training rollouts per target and preset, rounded up to whole iterations of 32 (5000, or 32 with
    /// --quick).
    #[arg(long)]
    pub ppo_rollouts: Option<u64>,
}

/// The `--ppo-presets` list: `none` alone is the empty list, else each of `paper`, `tuned` at most once.
pub fn parse_ppo_presets(names: &[String]) -> Result<Vec<Preset>> {
    if names.len() == 1 && names[0] == "none" {
        return Ok(Vec::new());
    }
    let mut presets = Vec::new();
    for name in names {
        let preset: Preset = match name.as_str() {
            "none" => anyhow::bail!("--ppo-presets: none cannot be combined with a preset"),
            other => other.parse().map_err(|_| {
                anyhow::anyhow!("--ppo-presets: unknown preset {other:?} (paper, tuned or none)")
            })?,
        };
        if presets.contains(&preset) {
            anyhow::bail!("--ppo-presets: {preset} is given twice");
        }
        presets.push(preset);
    }
    if presets.is_empty() {
        anyhow::bail!("--ppo-presets: give paper, tuned or none");
    }
    Ok(presets)
}

/// The counts of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Budget {
    /// Collection rollouts per target.
    pub collect_rollouts: u64,
    /// CMA-ES rollouts per pose at most during collection.
    pub rollouts_per_pose: u32,
    /// Evaluation episodes of the model (per condition) and of the random floor.
    pub episodes: u32,
    /// Oracle episodes (original conditions).
    pub oracle_episodes: u32,
    /// Oracle rollouts per episode at most.
    pub oracle_rollouts: u32,
    /// Training epochs.
    pub epochs: u32,
    /// Training filter: rollouts with reward strictly above this.
    pub min_reward: f32,
    /// PPO presets trained per target, in order (empty: no PPO).
    pub ppo_presets: Vec<Preset>,
    /// PPO training rollouts per target and preset asked for (each preset rounds it up to whole iterations).
    pub ppo_rollouts: u64,
    /// A `--quick` smoke run.
    pub quick: bool,
}

impl Budget {
    /// The budget of the flags over the config: the paper's counts, or the smoke-run counts with `--quick`; an
    /// error naming the flag for an unknown PPO preset or a zero count.
    pub fn from_args(args: &ReproduceArgs, collect: &CollectConfig) -> Result<Budget> {
        let per_pose = collect.max_rollouts_per_pose;
        let (rollouts, episodes, oracle_episodes, oracle_rollouts) = if args.quick {
            (
                QUICK_COLLECT_ROLLOUTS,
                QUICK_EPISODES,
                QUICK_ORACLE_EPISODES,
                per_pose.min(QUICK_ORACLE_ROLLOUTS),
            )
        } else {
            (
                PAPER_COLLECT_ROLLOUTS,
                PAPER_EPISODES,
                FULL_ORACLE_EPISODES,
                per_pose,
            )
        };
        let ppo_presets = parse_ppo_presets(&args.ppo_presets)?;
        let ppo_rollouts = args.ppo_rollouts.unwrap_or(if args.quick {
            QUICK_PPO_ROLLOUTS
        } else {
            PAPER_PPO_ROLLOUTS
        });
        if ppo_rollouts == 0 {
            anyhow::bail!("--ppo-rollouts must be at least 1");
        }
        for &p in &ppo_presets {
            if ppo_iterations(ppo_rollouts, p).is_none() {
                anyhow::bail!("--ppo-rollouts {ppo_rollouts} is more than 2^32 iterations");
            }
        }
        Ok(Budget {
            collect_rollouts: args.collect_rollouts.unwrap_or(rollouts),
            rollouts_per_pose: if args.quick {
                per_pose.min(QUICK_ROLLOUTS_PER_POSE)
            } else {
                per_pose
            },
            episodes: args.episodes.unwrap_or(episodes),
            oracle_episodes: args.oracle_episodes.unwrap_or(oracle_episodes),
            oracle_rollouts: args.oracle_rollouts.unwrap_or(oracle_rollouts),
            epochs: policy::supervised::TrainConfig::default().epochs,
            min_reward: args.min_reward,
            ppo_presets,
            ppo_rollouts,
            quick: args.quick,
        })
    }
}

/// PPO iterations of `preset` for `rollouts` training rollouts: rounded up to whole batches, as
/// `bedding train --algo ppo --rollouts` does (none beyond `u32::MAX`).
pub fn ppo_iterations(rollouts: u64, preset: Preset) -> Option<u32> {
    let batch = PpoConfig::preset(preset).rollouts_per_iteration as u64;
    u32::try_from(rollouts.div_ceil(batch)).ok()
}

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
    /// Rollouts simulated.
    pub rollouts: u64,
}

impl EvalStats {
    fn of(report: &EvalReport) -> EvalStats {
        let s = &report.summary;
        EvalStats {
            episodes: s.episodes,
            mean_f1: s.mean_f1,
            mean_reward: s.mean_reward,
            std_reward: s.std_reward,
            diverged: s.diverged,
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

/// The command line that regenerates this run.
pub fn command_line(args: &ReproduceArgs, config: Option<&Path>, seed: Option<u64>) -> String {
    let mut c = String::from("bedding");
    if let Some(p) = config {
        let _ = write!(c, " --config {}", p.display());
    }
    if let Some(s) = seed {
        let _ = write!(c, " --seed {s}");
    }
    c += " reproduce";
    if !args.targets.is_empty() {
        let _ = write!(c, " --targets {}", args.targets.join(","));
    }
    if args.quick {
        c += " --quick";
    }
    if let Some(n) = args.collect_rollouts {
        let _ = write!(c, " --collect-rollouts {n}");
    }
    if let Some(n) = args.episodes {
        let _ = write!(c, " --episodes {n}");
    }
    if let Some(n) = args.oracle_episodes {
        let _ = write!(c, " --oracle-episodes {n}");
    }
    if let Some(n) = args.oracle_rollouts {
        let _ = write!(c, " --oracle-rollouts {n}");
    }
    if args.min_reward != 90.0 {
        let _ = write!(c, " --min-reward {}", args.min_reward);
    }
    if args.ppo_presets != ["paper", "tuned"] {
        let _ = write!(c, " --ppo-presets {}", args.ppo_presets.join(","));
    }
    if let Some(n) = args.ppo_rollouts {
        let _ = write!(c, " --ppo-rollouts {n}");
    }
    let _ = write!(c, " --out {}", args.out.display());
    c
}

/// Writes the report `bedding eval --json` prints for `report`, plus `inputs_fnv1a`, the fingerprint of what
/// produced it (see [`eval_inputs_fnv1a`]).
fn write_eval_json(
    path: &Path,
    report: &EvalReport,
    model: Option<&Path>,
    seconds: f64,
    inputs_fnv1a: &str,
) -> Result<()> {
    let mut v = serde_json::to_value(&report.summary)?;
    v["model"] = json!(model.map(|p| p.display().to_string()));
    v["episode_results"] = serde_json::to_value(&report.episodes)?;
    v["timing"] = json!({ "seconds": seconds });
    v["inputs_fnv1a"] = json!(inputs_fnv1a);
    bedding::io::write_file(path, serde_json::to_string_pretty(&v)?.as_bytes())
}

/// Fingerprint of everything an evaluation's result depends on: the bedding version, the task configuration, the
/// target, the seed, the evaluation settings, the policy kind and its parameters (the model file's bytes, or the
/// oracle's CMA-ES budget).
fn eval_inputs_fnv1a(
    config: &Config,
    target: Target,
    policy: &dyn Policy,
    oracle: Option<&CollectConfig>,
    eval: &EvalConfig,
    model_path: Option<&Path>,
) -> Result<String> {
    let model_fnv1a = match model_path {
        Some(p) => Some(fnv1a_hex(
            &std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?,
        )),
        None => None,
    };
    let oracle = oracle.map(serde_json::to_value).transpose()?;
    let inputs = json!({
        "version": env!("CARGO_PKG_VERSION"),
        "task": config.task(),
        "target": target,
        "seed": config.seed,
        "eval": eval,
        "policy": policy.name(),
        "model_fnv1a": model_fnv1a,
        "oracle": oracle,
    });
    Ok(fnv1a_hex(serde_json::to_string(&inputs)?.as_bytes()))
}

/// The report in `path` if it was written by [`write_eval_json`] for the same `inputs_fnv1a`.
fn reusable_eval(path: &Path, inputs_fnv1a: &str) -> Option<EvalReport> {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()?;
    if v.get("inputs_fnv1a")?.as_str()? != inputs_fnv1a {
        return None;
    }
    let episodes = serde_json::from_value(v.get("episode_results")?.clone()).ok()?;
    let summary = serde_json::from_value(v).ok()?;
    Some(EvalReport { summary, episodes })
}

fn write_figure(path: &Path, figure: &Figure) -> Result<()> {
    let png = render_png(figure).with_context(|| format!("drawing {}", path.display()))?;
    bedding::io::write_file(path, &png)
}

/// One evaluation, timed, written as `eval-<name>.json` with its histogram plot `eval-<name>.png`. A report
/// already in `eval-<name>.json` with the same inputs (an earlier run of the same command) is reused; its time
/// then counts as 0, like a resumed collection.
fn run_eval(
    config: &Config,
    target: Target,
    policy: &dyn Policy,
    oracle: Option<&CollectConfig>,
    eval: EvalConfig,
    dir: &Path,
    name: &str,
    model_path: Option<&Path>,
) -> Result<(EvalReport, f64)> {
    let path = dir.join(format!("eval-{name}.json"));
    let inputs = eval_inputs_fnv1a(config, target, policy, oracle, &eval, model_path)?;
    let reused = reusable_eval(&path, &inputs);
    eprintln!(
        "  eval {} ({}, {} episodes){}",
        policy.name(),
        name,
        eval.episodes,
        if reused.is_some() {
            " (same inputs as the report on disk, reused)"
        } else {
            ""
        }
    );
    let (report, seconds) = match reused {
        Some(report) => (report, 0.0),
        None => {
            let t0 = Instant::now();
            let report = evaluate(&config.task(), target, policy, &eval, config.seed, &|_| {})
                .with_context(|| format!("{target}: eval {name}"))?;
            let seconds = t0.elapsed().as_secs_f64();
            write_eval_json(&path, &report, model_path, seconds, &inputs)?;
            (report, seconds)
        }
    };
    write_figure(
        &dir.join(format!("eval-{name}.png")),
        &eval_figure(
            &format!("{target}/eval-{name}.json"),
            &evaluation(&report.summary, &report.episodes),
        ),
    )?;
    Ok((report, seconds))
}

/// The episode of median reward (the lower median), as a typical rollout.
fn median_episode(report: &EvalReport) -> Option<&bedding::evaluate::Episode> {
    let mut order: Vec<&bedding::evaluate::Episode> = report.episodes.iter().collect();
    order.sort_by(|a, b| {
        a.reward
            .total
            .total_cmp(&b.reward.total)
            .then(a.episode.cmp(&b.episode))
    });
    order.get(order.len().saturating_sub(1) / 2).copied()
}

/// Re-simulates an evaluation episode (same scene seed, same action) and renders its before/after picture.
fn picture_of(
    config: &Config,
    target: Target,
    episode: &bedding::evaluate::Episode,
) -> Result<Vec<u8>> {
    let scene = Scene::build(&config.task(), SceneSpec::new(target), episode.pose_seed)?;
    let action = Action::new(episode.action).map_err(|e| anyhow::anyhow!("{e}"))?;
    let r = rollout(&scene, &action);
    super::sim::picture(&scene, &r)
}

/// Trains (or resumes, or reuses) the PPO policy of `preset` through `bedding train --algo ppo`'s code into
/// `dir/ppo-<preset>.safetensors` and evaluates its mean action in the three conditions; the result and the
/// seconds spent drawing its plots, or `Ok(Err(code))` when the training was interrupted (its checkpoint then
/// resumes it).
fn run_ppo(
    config: &Config,
    target: Target,
    preset: Preset,
    budget: &Budget,
    dir: &Path,
    stop: &StopToken,
) -> Result<Result<(PpoResult, f64), Stopped>> {
    let model_path = dir.join(format!("ppo-{preset}.safetensors"));
    let ppo_config = PpoConfig::preset(preset);
    let iterations = ppo_iterations(budget.ppo_rollouts, preset)
        .context("--ppo-rollouts: too many iterations")?;
    let rollouts = iterations as u64 * ppo_config.rollouts_per_iteration as u64;
    // A checkpoint of the same run (target, preset, seed, physics) and at most this budget is resumed: a
    // finished one only rewrites the same model, an interrupted or smaller one continues bit-identically.
    let ckpt = checkpoint_path(&model_path);
    let task_json = serde_json::to_string(&config.task())?;
    let resume_from = if ckpt.exists() {
        match read_checkpoint(&ckpt, target, preset, &ppo_config, config.seed, &task_json) {
            Ok(c) if c.iteration <= iterations => Some(c.iteration),
            Ok(c) => {
                eprintln!(
                    "  {} holds {} iterations, more than this budget's {iterations}: training afresh",
                    ckpt.display(),
                    c.iteration
                );
                None
            }
            Err(e) => {
                // The message names the checkpoint file.
                eprintln!("  {e:#}: training afresh");
                None
            }
        }
    } else {
        None
    };
    eprintln!(
        "  ppo {preset}: {rollouts} rollouts ({iterations} x {} per iteration){} -> {}",
        ppo_config.rollouts_per_iteration,
        match resume_from {
            Some(n) if n == iterations => " (finished checkpoint, reused)".to_string(),
            Some(n) => format!(", resuming at iteration {n}"),
            None => String::new(),
        },
        model_path.display()
    );
    let t0 = Instant::now();
    let job = PpoJob {
        target,
        preset,
        config: ppo_config.clone(),
        seed: config.seed,
        task: config.task(),
        rollouts,
        checkpoint_every: PPO_CHECKPOINT_EVERY,
        out: model_path.clone(),
        resume: resume_from.is_some(),
    };
    let trained = train_ppo(&job, stop, |_| {});
    let train_s = t0.elapsed().as_secs_f64();
    let mut result = PpoResult {
        preset,
        iterations,
        rollouts,
        resumed_iterations: resume_from.unwrap_or(0),
        final_batch_reward: None,
        train_error: None,
        original: None,
        vary_blanket: None,
        vary_body: None,
        train_s,
        eval_s: 0.0,
    };
    let model = match trained {
        Ok(done) if done.end == PpoEnd::Stopped => {
            eprintln!(
                "{} holds {} iterations ({} rollouts); the same command resumes it",
                done.checkpoint_path.display(),
                done.run.iteration(),
                done.run.rollouts()
            );
            return Ok(Err(Stopped));
        }
        Ok(_) => {
            let bytes = std::fs::read(&model_path)
                .with_context(|| format!("cannot read {}", model_path.display()))?;
            PpoModel::from_bytes(&bytes)
                .map_err(|e| anyhow::anyhow!("{}: {e}", model_path.display()))?
        }
        Err(e) => {
            let e = super::train_ppo::job_error(e);
            eprintln!("  no PPO {preset} model: {e:#}");
            // A model left by an earlier run must not be mistaken for this run's.
            let _ = std::fs::remove_file(&model_path);
            result.train_error = Some(format!("{e:#}"));
            return Ok(Ok((result, 0.0)));
        }
    };
    let meta = model.metadata();
    if meta.iterations != iterations || meta.target != target || meta.preset != Some(preset) {
        anyhow::bail!(
            "{}: the model holds {} iterations of {} ({:?}), not {iterations} of {target} ({preset})",
            model_path.display(),
            meta.iterations,
            meta.target,
            meta.preset
        );
    }
    result.final_batch_reward = meta.final_mean_reward;
    let policy = PpoPolicy {
        model: model.clone(),
        sample: false,
    };
    let t_pictures = Instant::now();
    let log = log_path(&model_path);
    let csv =
        std::fs::read_to_string(&log).with_context(|| format!("cannot read {}", log.display()))?;
    write_figure(
        &dir.join(format!("train-ppo-{preset}.png")),
        &training_figure(
            &format!("{target}/ppo-{preset}.train.csv"),
            &parse_csv(&csv)?,
        )?,
    )?;
    let pictures_s = t_pictures.elapsed().as_secs_f64();
    let mut reports = [None, None, None];
    for (slot, (condition, vary_blanket, vary_body)) in reports.iter_mut().zip(CONDITIONS) {
        let (report, seconds) = run_eval(
            config,
            target,
            &policy,
            None,
            EvalConfig {
                episodes: budget.episodes,
                vary_blanket,
                vary_body,
            },
            dir,
            &format!("ppo-{preset}-{condition}"),
            Some(&model_path),
        )?;
        result.eval_s += seconds;
        *slot = Some(EvalStats::of(&report));
    }
    [result.original, result.vary_blanket, result.vary_body] = reports;
    Ok(Ok((result, pictures_s)))
}

/// A stage stopped by the stop token; its file or checkpoint resumes it.
struct Stopped;

/// Runs the whole pipeline for one target into `dir`; `Ok(Err(Stopped))` when the collection or a PPO training
/// was stopped.
fn run_target(
    config: &Config,
    target: Target,
    budget: &Budget,
    dir: &Path,
    stop: &StopToken,
) -> Result<Result<TargetResult, Stopped>> {
    let mut config = config.clone();
    config.target = target;
    config.collect.max_rollouts_per_pose = budget.rollouts_per_pose;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut times = StageTimes::default();

    // 1. Collect (resumes a file of the same plan).
    let data = dir.join("collect.jsonl");
    eprintln!(
        "  collect {} rollouts -> {}",
        budget.collect_rollouts,
        data.display()
    );
    let t0 = Instant::now();
    let job = CollectJob {
        config: config.clone(),
        limit: Limit::Rollouts(budget.collect_rollouts),
        shard: Shard::WHOLE,
        vary_blanket: false,
        vary_body: false,
        out: data.clone(),
        resume: true,
    };
    let end = collect_to_file(&job, stop, |p| {
        if let bedding::collect::CollectProgress::Opened { warnings, .. } = p {
            for w in warnings {
                eprintln!("warning: {w}");
            }
        }
    })?;
    if let CollectEnd::Stopped { stored_rollouts } = end {
        // The collection file holds whole generations; rerunning resumes it.
        eprintln!(
            "{} holds {stored_rollouts} rollouts in whole generations",
            data.display()
        );
        return Ok(Err(Stopped));
    }
    times.collect_s = t0.elapsed().as_secs_f64();
    let bedding::dataset::Complete {
        header, records, ..
    } = bedding::dataset::read_complete(&data)?;
    let collected = collection(&header, &records);
    let best = best_per_pose(&collected.rollouts);
    let threshold = collected.reward_threshold;
    let train_defaults = SupervisedJob {
        data: data.clone(),
        out: dir.join("model.safetensors"),
        config: TrainConfig {
            epochs: budget.epochs,
            min_reward: budget.min_reward,
            ..TrainConfig::default()
        },
        seed: config.seed,
    };
    let collect = CollectStats {
        rollouts: records.len() as u64,
        poses: best.len() as u64,
        solved_fraction: if best.is_empty() {
            0.0
        } else {
            best.iter().filter(|b| b.1 as f64 >= threshold).count() as f64 / best.len() as f64
        },
        reward_threshold: threshold,
        pairs_above_filter: records
            .iter()
            .filter(|r| r.reward.total > train_defaults.config.min_reward)
            .count() as u64,
    };
    let t_pictures = Instant::now();
    write_figure(
        &dir.join("collect.png"),
        &collect_figure(&format!("{target}/collect.jsonl"), &collected),
    )?;
    times.pictures_s += t_pictures.elapsed().as_secs_f64();

    // 2. Train (the paper preset: reward > 90, 100 epochs, batch 8, Adam 1e-3, 10 % of poses held out).
    let model_path = dir.join("model.safetensors");
    eprintln!("  train -> {}", model_path.display());
    let t0 = Instant::now();
    let train = |job: &SupervisedJob| {
        train_supervised(job, stop, |_| {}).map_err(|e| match e {
            SupervisedError::TooFewPairs { .. } => {
                anyhow::anyhow!("{e}: lower --min-reward, collect more, or use --holdout 0")
            }
            other => anyhow::Error::new(other),
        })
    };
    let mut trained = train(&train_defaults);
    let mut fallback = None;
    if let Err(e) = &trained {
        // Too few rollouts passed the filter (a small budget, a hard target): train on the best action of each
        // pose instead, and say so in the table.
        if best.len() as u64 > collect.pairs_above_filter {
            eprintln!("  {e:#}\n  falling back to the best action of each pose");
            fallback = Some(format!("{e:#}"));
            trained = train(&SupervisedJob {
                config: TrainConfig {
                    min_reward: FALLBACK_MIN_REWARD,
                    best_per_pose: true,
                    ..train_defaults.config.clone()
                },
                ..train_defaults.clone()
            });
        }
    }
    times.train_s = t0.elapsed().as_secs_f64();
    let (model, train_error) = match trained {
        Ok(done) => (Some(done.model), None),
        Err(e) => {
            eprintln!("  no model: {e:#}");
            // A model left by an earlier run must not be mistaken for this run's.
            let _ = std::fs::remove_file(&model_path);
            (
                None,
                Some(fallback.take().unwrap_or_else(|| format!("{e:#}"))),
            )
        }
    };
    let model_stats = model.as_ref().map(|m| {
        let meta = m.metadata();
        ModelStats {
            pairs_train: meta.data.pairs_train,
            pairs_holdout: meta.data.pairs_holdout,
            poses_train: meta.data.poses_train,
            final_train_mse: meta.final_train_mse,
            final_holdout_mse: meta.final_holdout_mse,
        }
    });
    if model.is_some() {
        let log = log_path(&model_path);
        let csv = std::fs::read_to_string(&log)
            .with_context(|| format!("cannot read {}", log.display()))?;
        let t_pictures = Instant::now();
        write_figure(
            &dir.join("train.png"),
            &training_figure(&format!("{target}/model.train.csv"), &parse_csv(&csv)?)?,
        )?;
        times.pictures_s += t_pictures.elapsed().as_secs_f64();
    }

    // 3. Evaluate the model in the three conditions, then the bounds.
    let eval = |vary_blanket, vary_body| EvalConfig {
        episodes: budget.episodes,
        vary_blanket,
        vary_body,
    };
    let mut model_reports: [Option<EvalReport>; 3] = [None, None, None];
    if let Some(m) = &model {
        for (slot, (name, blanket, body)) in model_reports.iter_mut().zip(CONDITIONS) {
            let (report, seconds) = run_eval(
                &config,
                target,
                m,
                None,
                eval(blanket, body),
                dir,
                name,
                Some(&model_path),
            )?;
            times.eval_s += seconds;
            *slot = Some(report);
        }
    }
    let mut ppo = Vec::new();
    for &preset in &budget.ppo_presets {
        match run_ppo(&config, target, preset, budget, dir, stop)? {
            Ok((r, pictures_s)) => {
                times.ppo_train_s += r.train_s;
                times.ppo_eval_s += r.eval_s;
                times.pictures_s += pictures_s;
                ppo.push(r);
            }
            Err(stopped) => return Ok(Err(stopped)),
        }
    }
    let (random, seconds) = run_eval(
        &config,
        target,
        &RandomPolicy,
        None,
        eval(false, false),
        dir,
        "random",
        None,
    )?;
    times.random_s = seconds;
    let oracle_policy = oracle(&config.collect, budget.oracle_rollouts)
        .map_err(|e| anyhow::anyhow!("--oracle-rollouts: {e}"))?;
    let (oracle, seconds) = run_eval(
        &config,
        target,
        &oracle_policy,
        Some(&oracle_policy.collect),
        EvalConfig {
            episodes: budget.oracle_episodes,
            ..eval(false, false)
        },
        dir,
        "oracle",
        None,
    )?;
    times.oracle_s = seconds;

    // 4. A typical rollout: the median-reward episode of the model (else of the oracle).
    let t_pictures = Instant::now();
    let (shown, source) = match &model_reports[0] {
        Some(r) => (r, "model"),
        None => (&oracle, "oracle"),
    };
    let picture = match median_episode(shown) {
        Some(e) => {
            let png = picture_of(&config, target, e)?;
            bedding::io::write_file(&dir.join("rollout.png"), &png)?;
            Some(format!(
                "{source}, evaluation episode {} (median reward {:.1})",
                e.episode, e.reward.total
            ))
        }
        None => None,
    };
    times.pictures_s += t_pictures.elapsed().as_secs_f64();
    let [original, vary_blanket, vary_body] = model_reports.map(|r| r.as_ref().map(EvalStats::of));
    Ok(Ok(TargetResult {
        target,
        collect,
        model: model_stats,
        train_error,
        fallback,
        original,
        vary_blanket,
        vary_body,
        ppo,
        random: EvalStats::of(&random),
        oracle: EvalStats::of(&oracle),
        picture,
        times,
    }))
}

/// The paper's row for `target`, if it is one of the paper's six.
fn paper_row(target: Target) -> Option<(f64, f64, f64)> {
    PAPER_CMAES
        .iter()
        .find(|p| p.0 == target)
        .map(|p| (p.1, p.2, p.3))
}

/// The paper's PPO row for `target`, if it is one of the paper's six.
fn paper_ppo_row(target: Target) -> Option<(f64, f64, f64)> {
    PAPER_PPO
        .iter()
        .find(|p| p.0 == target)
        .map(|p| (p.1, p.2, p.3))
}

/// The PPO result of `preset` on a target, if that preset was run.
fn ppo_of(r: &TargetResult, preset: Preset) -> Option<&PpoResult> {
    r.ppo.iter().find(|p| p.preset == preset)
}

/// Why a target's PPO policy falls short of the paper's PPO: its training budget against the paper's, what the
/// last training batch reached, and the oracle (whether the task itself is solvable here).
fn ppo_shortfall_note(r: &TargetResult, p: &PpoResult, budget: &Budget) -> Option<String> {
    let (paper_f1, _, _) = paper_ppo_row(r.target)?;
    let ours = p.original.as_ref().map(|e| e.mean_f1);
    if ours.is_some_and(|f| f >= paper_f1 - SHORTFALL_F1) {
        return None;
    }
    let mut why = Vec::new();
    if let Some(e) = &p.train_error {
        why.push(format!("no PPO policy was trained ({e})"));
    }
    let share = 100.0 * p.rollouts as f64 / PAPER_PPO_ROLLOUTS as f64;
    if p.rollouts < PAPER_PPO_ROLLOUTS {
        why.push(format!(
            "it trained on {} rollouts ({} x {} per iteration), {share:.1} % of the paper's {PAPER_PPO_ROLLOUTS}: PPO learns \
             from its own samples, so a cut budget leaves it near its initial policy; more --ppo-rollouts would close \
             this part",
            p.rollouts,
            p.iterations,
            p.rollouts / p.iterations.max(1) as u64
        ));
    } else {
        why.push(format!(
            "it trained on the paper's budget ({} rollouts in {} iterations), so the gap is not the budget's",
            p.rollouts, p.iterations
        ));
    }
    if let Some(m) = p.final_batch_reward {
        why.push(format!(
            "its last training batch (sampled actions) averaged reward {m:.1}"
        ));
    }
    if r.oracle.mean_f1 < paper_f1 - SHORTFALL_F1 {
        why.push(format!(
            "even the per-pose CMA-ES oracle reaches only F1 {:.2} here, so the simulated task itself is harder than \
             in the paper's PyBullet scene and no policy can close the whole gap",
            r.oracle.mean_f1
        ));
    } else {
        why.push(format!(
            "the oracle reaches F1 {:.2}, so the task is solvable here and the gap is the PPO policy's",
            r.oracle.mean_f1
        ));
    }
    if budget.quick {
        why.push("this is a smoke-run budget".into());
    }
    Some(format!(
        "- **{}, PPO {}**: F1 {} against the paper's PPO {paper_f1:.2}: {}.",
        r.target,
        p.preset,
        ours.map_or("-".into(), |f| format!("{f:.2}")),
        why.join("; ")
    ))
}

fn f1_cell(e: &Option<EvalStats>) -> String {
    e.as_ref()
        .map_or("-".into(), |e| format!("{:.2}", e.mean_f1))
}

/// The F1 cell of the model in the original conditions, marked (b) for a best-per-pose fallback model.
fn model_f1_cell(r: &TargetResult) -> String {
    let cell = f1_cell(&r.original);
    if r.fallback.is_some() && r.original.is_some() {
        format!("{cell} (b)")
    } else {
        cell
    }
}

fn reward_cell(e: &EvalStats) -> String {
    format!("{:.1} (+-{:.1})", e.mean_reward, e.std_reward)
}

/// Why a target falls short of the paper, from what was measured (data count, pose coverage, the oracle).
fn shortfall_note(r: &TargetResult, budget: &Budget) -> Option<String> {
    let (paper_f1, _, _) = paper_row(r.target)?;
    let ours = r.original.as_ref().map(|e| e.mean_f1);
    if ours.is_some_and(|f| f >= paper_f1 - SHORTFALL_F1) {
        return None;
    }
    let mut why = Vec::new();
    match (&r.model, &r.train_error) {
        (None, Some(e)) => why.push(format!(
            "no policy was trained ({e}): {} of {} rollouts scored above {}",
            r.collect.pairs_above_filter, r.collect.rollouts, budget.min_reward
        )),
        (Some(m), _) => why.push(format!(
            "the policy learned from {} pairs on {} poses{} ({} rollouts collected, {:.0} % of {} poses reached {})",
            m.pairs_train,
            m.poses_train,
            if r.fallback.is_some() {
                ", the best action of each pose, as too few rollouts passed the reward filter"
            } else {
                ""
            },
            r.collect.rollouts,
            100.0 * r.collect.solved_fraction,
            r.collect.poses,
            r.collect.reward_threshold
        )),
        (None, None) => {}
    }
    if r.oracle.mean_f1 < paper_f1 - SHORTFALL_F1 {
        why.push(format!(
            "even the per-pose CMA-ES oracle reaches only F1 {:.2} here ({} episodes, at most {} rollouts each), so the simulated task itself (cloth physics, grasp, reward) is harder than in the paper's PyBullet scene: no policy trained on this data can close the gap; the physics is what would have to change",
            r.oracle.mean_f1, r.oracle.episodes, budget.oracle_rollouts
        ));
    } else {
        why.push(format!(
            "the oracle reaches F1 {:.2}, so the task is solvable here and the gap is the supervised policy's: more collection rollouts (pose coverage) and more pairs above the filter would close it",
            r.oracle.mean_f1
        ));
    }
    if budget.quick {
        why.push("this is a smoke-run budget".into());
    }
    Some(format!(
        "- **{}, supervised**: F1 {} against the paper's {paper_f1:.2}: {}.",
        r.target,
        ours.map_or("-".into(), |f| format!("{f:.2}")),
        why.join("; ")
    ))
}

/// The Markdown report.
pub fn results_markdown(
    results: &[TargetResult],
    budget: &Budget,
    command: &str,
    config: &Config,
    total_s: f64,
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Bodies Uncovered, reproduced: results\n");
    if budget.quick {
        let _ = writeln!(
            md,
            "> **Smoke run (`--quick`).** The collection budget below is cut {:.0}-fold from the paper's, {}the \
             evaluation {:.0}-fold, so these numbers show that the pipeline works end to end, not what the method \
             achieves. The full run is the same command without `--quick`.\n",
            PAPER_COLLECT_ROLLOUTS as f64 / budget.collect_rollouts.max(1) as f64,
            if budget.ppo_presets.is_empty() {
                String::new()
            } else {
                format!(
                    "PPO training {:.0}-fold and ",
                    PAPER_PPO_ROLLOUTS as f64 / budget.ppo_rollouts.max(1) as f64
                )
            },
            PAPER_EPISODES as f64 / budget.episodes.max(1) as f64
        );
    }
    let _ = writeln!(md, "Regenerate with:\n\n```sh\n{command}\n```\n");
    let config_json = serde_json::to_string(&serde_json::to_value(config).unwrap_or_default())
        .unwrap_or_default();
    let default_config = *config
        == Config {
            seed: config.seed,
            target: config.target,
            ..Config::default()
        };
    let _ = writeln!(
        md,
        "bedding {}, seed {}, configuration {} (FNV-1a {}), blanket {} x {} vertices, {} substeps per 10 ms step. \
         Evaluation poses are seeded; the model, the random floor and the oracle see the same poses.\n",
        env!("CARGO_PKG_VERSION"),
        config.seed,
        if default_config {
            "the defaults"
        } else {
            "custom (--config)"
        },
        fnv1a_hex(config_json.as_bytes()),
        config.grid.n_x,
        config.grid.n_y,
        config.physics.substeps
    );
    let _ = writeln!(md, "## Budget\n");
    let _ = writeln!(md, "| item | this run | paper |\n|---|---|---|");
    let _ = writeln!(
        md,
        "| CMA-ES collection rollouts per target | {} | {PAPER_COLLECT_ROLLOUTS} |",
        budget.collect_rollouts
    );
    let _ = writeln!(
        md,
        "| CMA-ES rollouts per pose during collection, at most | {} | 300 |",
        budget.rollouts_per_pose
    );
    let _ = writeln!(
        md,
        "| evaluation episodes per condition (model, random) | {} | {PAPER_EPISODES} |",
        budget.episodes
    );
    let _ = writeln!(
        md,
        "| oracle episodes (original conditions) | {} | - |",
        budget.oracle_episodes
    );
    let _ = writeln!(
        md,
        "| oracle rollouts per episode, at most | {} | - |",
        budget.oracle_rollouts
    );
    let _ = writeln!(
        md,
        "| training | {} epochs, batch 8, Adam 1e-3, pairs with reward > {}, 10 % of poses held out | 100 epochs, batch 8, Adam 1e-3, reward > 90 |",
        budget.epochs, budget.min_reward
    );
    if budget.ppo_presets.is_empty() {
        let _ = writeln!(
            md,
            "| PPO training rollouts per target and preset | none (--ppo-presets none) | {PAPER_PPO_ROLLOUTS} |"
        );
    }
    for &p in &budget.ppo_presets {
        let c = PpoConfig::preset(p);
        let iterations = ppo_iterations(budget.ppo_rollouts, p).unwrap_or(u32::MAX);
        let _ = writeln!(
            md,
            "| PPO training rollouts per target, preset {p} | {} ({iterations} x {} per iteration, {} epochs, lr {:e}) | {PAPER_PPO_ROLLOUTS} (157 x 32 = 5,024 in its checkpoints, 50 epochs, lr 5e-5) |",
            iterations as u64 * c.rollouts_per_iteration as u64,
            c.rollouts_per_iteration,
            c.epochs,
            c.learning_rate
        );
    }
    let _ = writeln!(md);

    let _ = writeln!(md, "## Against the paper (original conditions)\n");
    let ppo_text = if budget.ppo_presets.is_empty() {
        "PPO was not run (--ppo-presets none).".to_string()
    } else {
        format!(
            "Paper PPO: its PPO policy (reference.md §14.1, 100 trials, 5,000 training rollouts). Ours PPO: the \
             deterministic mean action of the policy trained with each preset ({}) on {} rollouts (rounded up to \
             whole iterations, see the budget), on the same episodes.",
            budget
                .ppo_presets
                .iter()
                .map(|p| p.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            budget.ppo_rollouts
        )
    };
    let _ = writeln!(
        md,
        "Paper supervised: the CMA-ES-data policy of reference.md §14.1 (100 trials). Ours supervised: mean over {} \
         seeded episodes. {ppo_text} Random: uniform actions, {} episodes. Oracle: CMA-ES on each evaluation pose \
         itself (the ceiling of the data), {} episodes of at most {} rollouts. Rewards as mean (+-population std).\n",
        budget.episodes, budget.episodes, budget.oracle_episodes, budget.oracle_rollouts
    );
    let ppo_heads: String = budget
        .ppo_presets
        .iter()
        .map(|p| format!(" ours PPO {p} F1 |"))
        .collect();
    let ppo_paper_head = if budget.ppo_presets.is_empty() {
        ""
    } else {
        " paper PPO F1 |"
    };
    let columns = 5 + budget.ppo_presets.len() + usize::from(!budget.ppo_presets.is_empty());
    let _ = writeln!(
        md,
        "| target | paper supervised F1 | ours supervised F1 |{ppo_paper_head}{ppo_heads} random F1 | oracle F1 |\n|{}",
        "---|".repeat(columns)
    );
    for r in results {
        let mut row = format!(
            "| {} | {} | {} |",
            r.target,
            paper_row(r.target).map_or("-".into(), |p| format!("{:.2}", p.0)),
            model_f1_cell(r)
        );
        if !budget.ppo_presets.is_empty() {
            let _ = write!(
                row,
                " {} |",
                paper_ppo_row(r.target).map_or("-".into(), |p| format!("{:.2}", p.0))
            );
            for &p in &budget.ppo_presets {
                let _ = write!(
                    row,
                    " {} |",
                    f1_cell(&ppo_of(r, p).and_then(|x| x.original.clone()))
                );
            }
        }
        let _ = writeln!(
            md,
            "{row} {:.2} | {:.2} |",
            r.random.mean_f1, r.oracle.mean_f1
        );
    }
    if results.iter().any(|r| r.fallback.is_some()) {
        let _ = writeln!(
            md,
            "\n(b): fewer than two rollouts passed the filter reward > {} (or all of them fell in the held-out \
             poses), so this model was trained on the best action of each pose instead (the best-per-pose option, \
             reward filter off). It is not the paper's recipe.",
            budget.min_reward
        );
    }
    let ppo_heads: String = budget
        .ppo_presets
        .iter()
        .map(|p| format!(" ours PPO {p} reward |"))
        .collect();
    let ppo_paper_head = if budget.ppo_presets.is_empty() {
        ""
    } else {
        " paper PPO reward |"
    };
    let _ = writeln!(
        md,
        "\n| target | paper supervised reward | ours supervised reward |{ppo_paper_head}{ppo_heads} random reward | oracle reward |\n|{}",
        "---|".repeat(columns)
    );
    let paper_reward =
        |p: Option<(f64, f64, f64)>| p.map_or("-".into(), |(_, m, s)| format!("{m:.1} (+-{s:.1})"));
    for r in results {
        let mut row = format!(
            "| {} | {} | {} |",
            r.target,
            paper_reward(paper_row(r.target)),
            r.original.as_ref().map_or("-".into(), reward_cell)
        );
        if !budget.ppo_presets.is_empty() {
            let _ = write!(row, " {} |", paper_reward(paper_ppo_row(r.target)));
            for &p in &budget.ppo_presets {
                let _ = write!(
                    row,
                    " {} |",
                    ppo_of(r, p)
                        .and_then(|x| x.original.as_ref())
                        .map_or("-".into(), reward_cell)
                );
            }
        }
        let _ = writeln!(
            md,
            "{row} {} | {} |",
            reward_cell(&r.random),
            reward_cell(&r.oracle)
        );
    }
    let _ = writeln!(
        md,
        "\n## Robustness (each policy under varied conditions)\n"
    );
    let _ = writeln!(
        md,
        "| target | policy | original F1 | varied blanket F1 | varied body F1 | original reward | varied blanket reward | varied body reward |\n|---|---|---|---|---|---|---|---|"
    );
    let rw = |e: &Option<EvalStats>| e.as_ref().map_or("-".into(), reward_cell);
    for r in results {
        let _ = writeln!(
            md,
            "| {} | supervised | {} | {} | {} | {} | {} | {} |",
            r.target,
            f1_cell(&r.original),
            f1_cell(&r.vary_blanket),
            f1_cell(&r.vary_body),
            rw(&r.original),
            rw(&r.vary_blanket),
            rw(&r.vary_body)
        );
        for p in &r.ppo {
            let _ = writeln!(
                md,
                "| {} | PPO {} | {} | {} | {} | {} | {} | {} |",
                r.target,
                p.preset,
                f1_cell(&p.original),
                f1_cell(&p.vary_blanket),
                f1_cell(&p.vary_body),
                rw(&p.original),
                rw(&p.vary_blanket),
                rw(&p.vary_body)
            );
        }
    }
    let _ = writeln!(md, "\n## Data and training\n");
    let _ = writeln!(
        md,
        "| target | rollouts | poses | poses reaching the stop reward | rollouts with reward > {} | train / held-out pairs | final train MSE | final held-out MSE |\n|---|---|---|---|---|---|---|---|",
        budget.min_reward
    );
    for r in results {
        let c = &r.collect;
        let (pairs, train_mse, holdout_mse) = match &r.model {
            Some(m) => (
                format!("{} / {}", m.pairs_train, m.pairs_holdout),
                format!("{:.4}", m.final_train_mse),
                m.final_holdout_mse
                    .map_or("-".into(), |h| format!("{h:.4}")),
            ),
            None => ("no model".into(), "-".into(), "-".into()),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.0} % (>= {}) | {} | {pairs} | {train_mse} | {holdout_mse} |",
            r.target,
            c.rollouts,
            c.poses,
            100.0 * c.solved_fraction,
            c.reward_threshold,
            c.pairs_above_filter
        );
    }
    if !budget.ppo_presets.is_empty() {
        let _ = writeln!(
            md,
            "\nPPO (`bedding train --algo ppo`, fresh random poses each iteration; the paper: {PAPER_PPO_ROLLOUTS} \
             rollouts, 5,024 in its checkpoints):\n\n\
             | target | preset | iterations | rollouts | resumed from iteration | last batch mean reward (sampled) | train s (this run) | eval s |\n|---|---|---|---|---|---|---|---|"
        );
        for r in results {
            for p in &r.ppo {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {} | {} | {:.1} | {:.1} |",
                    r.target,
                    p.preset,
                    p.iterations,
                    p.rollouts,
                    p.resumed_iterations,
                    match (&p.train_error, p.final_batch_reward) {
                        (Some(e), _) => format!("no model: {e}"),
                        (None, Some(m)) => format!("{m:.1}"),
                        (None, None) => "-".into(),
                    },
                    p.train_s,
                    p.eval_s
                );
            }
        }
    }
    let _ = writeln!(md, "\n## Wall time per stage (seconds)\n");
    let _ = writeln!(
        md,
        "| target | collect | train | eval (3 conditions) | PPO train (all presets) | PPO eval (all presets, 3 conditions) | random | oracle | pictures | total |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in results {
        let t = &r.times;
        let _ = writeln!(
            md,
            "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
            r.target,
            t.collect_s,
            t.train_s,
            t.eval_s,
            t.ppo_train_s,
            t.ppo_eval_s,
            t.random_s,
            t.oracle_s,
            t.pictures_s,
            t.total_s()
        );
    }
    let _ = writeln!(
        md,
        "\nWhole run: {total_s:.0} s ({:.1} min) on {} threads. A resumed collection or PPO checkpoint counts only the \
         part simulated in this run, a reused evaluation report (same inputs) 0.\n",
        total_s / 60.0,
        rayon::current_num_threads()
    );
    let notes: Vec<String> = results
        .iter()
        .flat_map(|r| {
            std::iter::once(shortfall_note(r, budget))
                .chain(r.ppo.iter().map(|p| ppo_shortfall_note(r, p, budget)))
        })
        .flatten()
        .collect();
    let _ = writeln!(md, "## Where we fall short of the paper\n");
    if notes.is_empty() {
        let _ = writeln!(
            md,
            "Every policy on every target is within {SHORTFALL_F1} F1 of the paper (or above it).\n"
        );
    } else {
        for n in notes {
            let _ = writeln!(md, "{n}");
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "## Figures\n");
    let _ = writeln!(
        md,
        "![F1 and reward per target: paper, ours, the bounds](summary.png)\n"
    );
    for r in results {
        let t = r.target;
        let _ = writeln!(md, "### {t}\n");
        match &r.picture {
            Some(p) => {
                let _ = writeln!(
                    md,
                    "Typical rollout: {p}.\n\n![{t}: typical rollout]({t}/rollout.png)\n"
                );
            }
            None => {
                let _ = writeln!(md, "No rollout picture (no episodes).\n");
            }
        }
        let _ = write!(md, "Plots: [collection]({t}/collect.png)");
        if r.model.is_some() {
            let _ = write!(
                md,
                ", [training]({t}/train.png), [eval original]({t}/eval-original.png), \
                 [eval varied blanket]({t}/eval-vary-blanket.png), [eval varied body]({t}/eval-vary-body.png)"
            );
        }
        for p in &r.ppo {
            let pr = p.preset;
            if p.original.is_some() {
                let _ = write!(
                    md,
                    ", [PPO {pr} training]({t}/train-ppo-{pr}.png), [PPO {pr} original]({t}/eval-ppo-{pr}-original.png), \
                     [PPO {pr} varied blanket]({t}/eval-ppo-{pr}-vary-blanket.png), \
                     [PPO {pr} varied body]({t}/eval-ppo-{pr}-vary-body.png)"
                );
            }
        }
        let _ = writeln!(
            md,
            ", [random]({t}/eval-random.png), [oracle]({t}/eval-oracle.png).\n"
        );
    }
    md
}

/// Colour of the paper's PPO bars: a lighter grey than its supervised bars (`PALETTE[7]`).
const PAPER_PPO_COLOR: [u8; 3] = [190, 190, 190];

/// F1 and reward per target as grouped bars: the paper's supervised policy, ours in three conditions, the paper's
/// PPO and ours per preset (original conditions), random and oracle.
pub fn summary_figure(results: &[TargetResult], budget: &Budget) -> Figure {
    let names: Vec<String> = results.iter().map(|r| r.target.to_string()).collect();
    let groups = |f: &dyn Fn(&EvalStats) -> f64, paper: &dyn Fn((f64, f64, f64)) -> f64| {
        let mut ppo = Vec::new();
        if !budget.ppo_presets.is_empty() {
            ppo.push(BarGroup {
                label: "paper PPO".into(),
                color: PAPER_PPO_COLOR,
                values: results
                    .iter()
                    .map(|r| paper_ppo_row(r.target).map(paper))
                    .collect(),
            });
        }
        for (i, &p) in budget.ppo_presets.iter().enumerate() {
            ppo.push(BarGroup {
                label: format!("PPO {p}"),
                color: PALETTE[5 + i % 2],
                values: results
                    .iter()
                    .map(|r| ppo_of(r, p).and_then(|x| x.original.as_ref()).map(f))
                    .collect(),
            });
        }
        let mut groups = vec![
            BarGroup {
                label: "paper supervised".into(),
                color: PALETTE[7],
                values: results
                    .iter()
                    .map(|r| paper_row(r.target).map(paper))
                    .collect(),
            },
            BarGroup {
                label: "supervised".into(),
                color: PALETTE[0],
                values: results.iter().map(|r| r.original.as_ref().map(f)).collect(),
            },
            BarGroup {
                label: "varied blanket".into(),
                color: PALETTE[1],
                values: results
                    .iter()
                    .map(|r| r.vary_blanket.as_ref().map(f))
                    .collect(),
            },
            BarGroup {
                label: "varied body".into(),
                color: PALETTE[4],
                values: results
                    .iter()
                    .map(|r| r.vary_body.as_ref().map(f))
                    .collect(),
            },
        ];
        groups.extend(ppo);
        groups.extend([
            BarGroup {
                label: "random".into(),
                color: PALETTE[3],
                values: results.iter().map(|r| Some(f(&r.random))).collect(),
            },
            BarGroup {
                label: "oracle".into(),
                color: PALETTE[2],
                values: results.iter().map(|r| Some(f(&r.oracle))).collect(),
            },
        ]);
        groups
    };
    let title = format!(
        "bedding reproduce{}: {} collection rollouts{}, {} episodes per target",
        if budget.quick {
            " --quick (smoke run)"
        } else {
            ""
        },
        budget.collect_rollouts,
        if budget.ppo_presets.is_empty() {
            String::new()
        } else {
            format!(", {} PPO rollouts per preset", budget.ppo_rollouts)
        },
        budget.episodes
    );
    // Wide enough for six targets of nine bars and a one-row legend of nine entries beside the longer panel
    // title ("mean reward per target").
    let width = (200 * results.len() as u32 + 200).clamp(1600, viz::plot::MAX_PANEL_WIDTH_PX);
    let f1 = grouped_bars(
        &title,
        width,
        "mean F1 per target",
        "mean F1",
        &names,
        &groups(&|e| e.mean_f1, &|p| p.0),
        Some([0.0, 1.0]),
    );
    let reward = grouped_bars(
        &title,
        width,
        "mean reward per target",
        "mean reward",
        &names,
        &groups(&|e| e.mean_reward, &|p| p.1),
        None,
    );
    Figure {
        title,
        columns: 1,
        panel_width_px: width,
        panels: f1.panels.into_iter().chain(reward.panels).collect(),
    }
}

/// Runs `bedding reproduce`.
pub fn run(
    config: Config,
    args: &ReproduceArgs,
    config_path: Option<&Path>,
    seed: Option<u64>,
    json_output: bool,
) -> Result<ExitCode> {
    config.validate()?;
    config.collect.validate()?;
    let targets: Vec<Target> = if args.targets.is_empty() {
        Target::PAPER.to_vec()
    } else {
        args.targets
            .iter()
            .map(|t| super::parse_target(t).map_err(|e| anyhow::anyhow!("--targets: {e}")))
            .collect::<Result<_>>()?
    };
    let budget = Budget::from_args(args, &config.collect)?;
    if budget.episodes == 0 || budget.oracle_episodes == 0 {
        anyhow::bail!("--episodes and --oracle-episodes must be at least 1");
    }
    if budget.collect_rollouts < config.collect.population as u64 {
        anyhow::bail!(
            "--collect-rollouts must be at least one generation ({} rollouts)",
            config.collect.population
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let command = command_line(args, config_path, seed);
    let stop = StopFlags::register()?;
    let t0 = Instant::now();
    let mut results = Vec::new();
    for (i, &target) in targets.iter().enumerate() {
        eprintln!("[{}/{}] {target}", i + 1, targets.len());
        let dir = args.out.join(target.to_string());
        match run_target(&config, target, &budget, &dir, stop.token())? {
            Ok(r) => results.push(r),
            Err(Stopped) => {
                let signal = stop.raised().unwrap_or(crate::signals::Interrupted {
                    signal: "SIGINT",
                    exit_code: 130,
                });
                eprintln!(
                    "{signal}: reproduce stopped at {target}; the same command resumes it ({command})"
                );
                return Ok(ExitCode::from(signal.exit_code));
            }
        }
        // Rewrite the report after every target, so a long run shows its progress.
        let total_s = t0.elapsed().as_secs_f64();
        let md = results_markdown(&results, &budget, &command, &config, total_s);
        bedding::io::write_file(&args.out.join("RESULTS.md"), md.as_bytes())?;
        write_figure(
            &args.out.join("summary.png"),
            &summary_figure(&results, &budget),
        )?;
        let v = json!({
            "command": command,
            "budget": budget,
            "targets": results,
            "wall_s": total_s,
            "complete": i + 1 == targets.len(),
        });
        bedding::io::write_file(
            &args.out.join("results.json"),
            serde_json::to_string_pretty(&v)?.as_bytes(),
        )?;
    }
    let total_s = t0.elapsed().as_secs_f64();
    let results_md = args.out.join("RESULTS.md");
    if json_output {
        let v = json!({
            "results": results_md.display().to_string(),
            "command": command,
            "budget": budget,
            "targets": results,
            "wall_s": total_s,
        });
        println!("{v}");
    } else {
        println!("wrote {}", results_md.display());
        let ppo_heads: String = budget
            .ppo_presets
            .iter()
            .map(|p| format!("  {:>9}", format!("PPO {p}")))
            .collect();
        let paper_ppo_head = if budget.ppo_presets.is_empty() {
            ""
        } else {
            "  paper PPO"
        };
        println!(
            "target            paper F1  ours F1{paper_ppo_head}{ppo_heads}  random F1  oracle F1"
        );
        for r in &results {
            let mut ppo_cells = String::new();
            if !budget.ppo_presets.is_empty() {
                let paper = paper_ppo_row(r.target).map_or("-".into(), |p| format!("{:.2}", p.0));
                let _ = write!(ppo_cells, "  {paper:>9}");
                for &p in &budget.ppo_presets {
                    let cell = f1_cell(&ppo_of(r, p).and_then(|x| x.original.clone()));
                    let _ = write!(ppo_cells, "  {cell:>9}");
                }
            }
            println!(
                "{:<17} {:>8}  {:>7}{ppo_cells}  {:>9.2}  {:>9.2}",
                r.target.to_string(),
                paper_row(r.target).map_or("-".into(), |p| format!("{:.2}", p.0)),
                f1_cell(&r.original),
                r.random.mean_f1,
                r.oracle.mean_f1
            );
        }
        println!("wall time {total_s:.1} s");
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(quick: bool) -> ReproduceArgs {
        ReproduceArgs {
            targets: vec![],
            quick,
            out: PathBuf::from("results"),
            collect_rollouts: None,
            episodes: None,
            oracle_episodes: None,
            oracle_rollouts: None,
            min_reward: 90.0,
            ppo_presets: vec!["paper".into(), "tuned".into()],
            ppo_rollouts: None,
        }
    }

    fn ppo(preset: Preset, f1: Option<f64>) -> PpoResult {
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

    fn stats(f1: f64, reward: f64) -> EvalStats {
        EvalStats {
            episodes: 10,
            mean_f1: f1,
            mean_reward: reward,
            std_reward: 1.0,
            diverged: 0,
            rollouts: 10,
        }
    }

    fn result(target: Target, ours: Option<f64>, oracle: f64) -> TargetResult {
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

    #[test]
    fn the_full_budget_is_the_papers_and_quick_cuts_it() {
        let collect = CollectConfig::default();
        let full = Budget::from_args(&args(false), &collect).unwrap();
        assert_eq!(
            (
                full.collect_rollouts,
                full.episodes,
                full.oracle_episodes,
                full.oracle_rollouts
            ),
            (
                5000,
                100,
                FULL_ORACLE_EPISODES,
                collect.max_rollouts_per_pose
            )
        );
        let quick = Budget::from_args(&args(true), &collect).unwrap();
        assert_eq!(
            (
                quick.collect_rollouts,
                quick.episodes,
                quick.oracle_episodes,
                quick.oracle_rollouts
            ),
            (150, 10, 3, 64)
        );
        assert_eq!(quick.rollouts_per_pose, 32);
        assert_eq!(full.rollouts_per_pose, collect.max_rollouts_per_pose);
        let overridden = Budget::from_args(
            &ReproduceArgs {
                episodes: Some(7),
                ..args(true)
            },
            &collect,
        )
        .unwrap();
        assert_eq!(overridden.episodes, 7);
        assert_eq!(
            (full.ppo_presets.as_slice(), full.ppo_rollouts),
            (
                [Preset::Paper, Preset::Tuned].as_slice(),
                PAPER_PPO_ROLLOUTS
            )
        );
        assert_eq!(quick.ppo_rollouts, QUICK_PPO_ROLLOUTS);
        // The paper's 5,000 rollouts are 157 iterations of 32 (5,024, as its checkpoints hold).
        assert_eq!(ppo_iterations(PAPER_PPO_ROLLOUTS, Preset::Paper), Some(157));
        assert_eq!(ppo_iterations(QUICK_PPO_ROLLOUTS, Preset::Tuned), Some(1));
        assert_eq!(ppo_iterations(33, Preset::Tuned), Some(2));
    }

    #[test]
    fn ppo_presets_parse_none_and_refuse_unknown_repeated_or_mixed_names() {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(
            parse_ppo_presets(&names(&["tuned", "paper"])).unwrap(),
            [Preset::Tuned, Preset::Paper]
        );
        assert!(parse_ppo_presets(&names(&["none"])).unwrap().is_empty());
        for (bad, needle) in [
            (&["bogus"][..], "unknown preset \"bogus\""),
            (&["paper", "paper"][..], "paper is given twice"),
            (&["none", "tuned"][..], "none cannot be combined"),
            (&[][..], "give paper, tuned or none"),
        ] {
            let e = parse_ppo_presets(&names(bad)).unwrap_err().to_string();
            assert!(
                e.starts_with("--ppo-presets: ") && e.contains(needle),
                "{e}"
            );
        }
        let zero = ReproduceArgs {
            ppo_rollouts: Some(0),
            ..args(true)
        };
        let e = Budget::from_args(&zero, &CollectConfig::default()).unwrap_err();
        assert_eq!(e.to_string(), "--ppo-rollouts must be at least 1");
    }

    #[test]
    fn the_command_line_names_every_flag_that_changes_the_result() {
        let a = ReproduceArgs {
            targets: vec!["left-arm".into(), "upper-body".into()],
            oracle_episodes: Some(4),
            min_reward: 50.0,
            ppo_presets: vec!["tuned".into()],
            ppo_rollouts: Some(96),
            ..args(true)
        };
        assert_eq!(
            command_line(&a, Some(Path::new("c.toml")), Some(7)),
            "bedding --config c.toml --seed 7 reproduce --targets left-arm,upper-body --quick \
             --oracle-episodes 4 --min-reward 50 --ppo-presets tuned --ppo-rollouts 96 --out results"
        );
        assert_eq!(
            command_line(&args(false), None, None),
            "bedding reproduce --out results"
        );
    }

    #[test]
    fn the_paper_table_covers_the_six_paper_targets_in_order() {
        let targets: Vec<Target> = PAPER_CMAES.iter().map(|p| p.0).collect();
        assert_eq!(targets, Target::PAPER);
        let targets: Vec<Target> = PAPER_PPO.iter().map(|p| p.0).collect();
        assert_eq!(targets, Target::PAPER);
    }

    #[test]
    fn shortfall_notes_blame_the_task_when_the_oracle_also_falls_short() {
        let budget = Budget::from_args(&args(false), &CollectConfig::default()).unwrap();
        // Within 0.05 of the paper (0.96): no note.
        assert!(shortfall_note(&result(Target::UpperBody, Some(0.93), 0.98), &budget).is_none());
        let policy_gap =
            shortfall_note(&result(Target::LowerLegs, Some(0.5), 0.99), &budget).unwrap();
        assert!(
            policy_gap.contains("the gap is the supervised policy's"),
            "{policy_gap}"
        );
        let task_gap =
            shortfall_note(&result(Target::RightLowerLeg, Some(0.3), 0.4), &budget).unwrap();
        assert!(
            task_gap.contains("even the per-pose CMA-ES oracle"),
            "{task_gap}"
        );
        let no_model = shortfall_note(&result(Target::LeftArm, None, 0.3), &budget).unwrap();
        assert!(no_model.contains("no policy was trained"), "{no_model}");
        // Targets outside the paper's table get no comparison.
        assert!(shortfall_note(&result(Target::RightArm, Some(0.1), 0.1), &budget).is_none());
    }

    #[test]
    fn ppo_shortfall_notes_name_the_budget_the_oracle_and_a_failed_training() {
        let budget = Budget::from_args(&args(false), &CollectConfig::default()).unwrap();
        let r = result(Target::LowerLegs, Some(0.9), 0.99);
        // Tuned reaches 0.5 against the paper's PPO 0.86 on 32 of 5000 rollouts, and the oracle solves the task.
        let note = ppo_shortfall_note(&r, &r.ppo[1], &budget).unwrap();
        assert!(
            note.starts_with("- **lower-legs, PPO tuned**: F1 0.50 against the paper's PPO 0.86"),
            "{note}"
        );
        assert!(
            note.contains("32 rollouts (1 x 32 per iteration), 0.6 % of the paper's 5000"),
            "{note}"
        );
        assert!(note.contains("the gap is the PPO policy's"), "{note}");
        assert!(!note.contains("smoke-run"), "{note}");
        // Within 0.05 of the paper's PPO: no note.
        let close = PpoResult {
            original: Some(stats(0.83, 70.0)),
            ..r.ppo[1].clone()
        };
        assert!(ppo_shortfall_note(&r, &close, &budget).is_none());
        let hard = result(Target::RightLowerLeg, Some(0.3), 0.4);
        let note = ppo_shortfall_note(&hard, &hard.ppo[1], &budget).unwrap();
        assert!(
            note.contains("even the per-pose CMA-ES oracle reaches only F1 0.40"),
            "{note}"
        );
        let failed = result(Target::LeftArm, None, 0.3);
        let note = ppo_shortfall_note(&failed, &failed.ppo[0], &budget).unwrap();
        assert!(note.contains("F1 - against the paper's PPO 0.35"), "{note}");
        assert!(
            note.contains("no PPO policy was trained (policy diverged)"),
            "{note}"
        );
        assert!(
            ppo_shortfall_note(
                &result(Target::RightArm, Some(0.1), 0.1),
                &r.ppo[1],
                &budget
            )
            .is_none()
        );
    }

    #[test]
    fn the_markdown_holds_the_table_the_budget_and_the_smoke_run_warning() {
        let results = [
            result(Target::UpperBody, Some(0.95), 0.98),
            result(Target::LeftArm, None, 0.3),
        ];
        let quick = Budget::from_args(&args(true), &CollectConfig::default()).unwrap();
        let md = results_markdown(
            &results,
            &quick,
            "bedding reproduce --quick",
            &Config::default(),
            12.0,
        );
        assert!(md.contains("**Smoke run (`--quick`).**"));
        assert!(
            md.contains("cut 33-fold from the paper's, PPO training 156-fold and"),
            "{md}"
        );
        for row in [
            // F1: paper supervised, ours supervised, paper PPO, ours PPO paper and tuned, random, oracle.
            "| target | paper supervised F1 | ours supervised F1 | paper PPO F1 | ours PPO paper F1 | ours PPO tuned F1 | random F1 | oracle F1 |\n|---|---|---|---|---|---|---|---|",
            "| upper-body | 0.96 | 0.95 | 0.96 | 0.45 | 0.50 | 0.20 | 0.98 |",
            "| left-arm | 0.20 | - | 0.35 | - | 0.50 | 0.20 | 0.30 |",
            "| upper-body | 91.5 (+-4.6) | 50.0 (+-1.0) | 92.9 (+-3.4) | 30.0 (+-1.0) | 30.0 (+-1.0) | -100.0 (+-1.0) | 90.0 (+-1.0) |",
            "| upper-body | PPO tuned | 0.50 | 0.50 | 0.50 | 30.0 (+-1.0) | 20.0 (+-1.0) | 25.0 (+-1.0) |",
            "| PPO training rollouts per target, preset tuned | 32 (1 x 32 per iteration, 50 epochs, lr 5e-5) | 5000 (157 x 32 = 5,024 in its checkpoints, 50 epochs, lr 5e-5) |",
            "| upper-body | paper | 1 | 32 | 0 | 20.0 | 1.0 | 1.0 |",
            "| left-arm | paper | 1 | 32 | 0 | no model: policy diverged | 1.0 | 1.0 |",
            "| target | collect | train | eval (3 conditions) | PPO train (all presets) | PPO eval (all presets, 3 conditions) |",
            "- **upper-body, PPO tuned**: F1 0.50 against the paper's PPO 0.96",
            "[PPO tuned original](upper-body/eval-ppo-tuned-original.png)",
        ] {
            assert!(md.contains(row), "lacks {row:?}:\n{md}");
        }
        // No PPO links for a preset without a model.
        assert!(!md.contains("left-arm/eval-ppo-paper-original.png"), "{md}");
        assert!(md.contains("configuration the defaults"));
        let no_ppo = Budget::from_args(
            &ReproduceArgs {
                ppo_presets: vec!["none".into()],
                ..args(true)
            },
            &CollectConfig::default(),
        )
        .unwrap();
        let results_no_ppo = results.clone().map(|r| TargetResult { ppo: vec![], ..r });
        let md = results_markdown(&results_no_ppo, &no_ppo, "c", &Config::default(), 1.0);
        assert!(
            md.contains("| upper-body | 0.96 | 0.95 | 0.20 | 0.98 |"),
            "{md}"
        );
        assert!(
            md.contains(
                "| PPO training rollouts per target and preset | none (--ppo-presets none) | 5000 |"
            ),
            "{md}"
        );
        assert!(!md.contains("paper PPO"), "{md}");
        assert!(
            md.contains("cut 33-fold from the paper's, the evaluation 10-fold"),
            "{md}"
        );
        let full = Budget::from_args(&args(false), &CollectConfig::default()).unwrap();
        let md = results_markdown(
            &results,
            &full,
            "bedding reproduce",
            &Config::default(),
            12.0,
        );
        assert!(!md.contains("Smoke run"));
    }

    #[test]
    fn the_summary_figure_has_a_bar_per_measured_value() {
        let results = [
            result(Target::UpperBody, Some(0.95), 0.98),
            result(Target::LeftArm, None, 0.3),
        ];
        let budget = Budget::from_args(&args(true), &CollectConfig::default()).unwrap();
        let f = summary_figure(&results, &budget);
        assert_eq!(f.panels.len(), 2);
        let bars: usize = f.panels[0].series.iter().map(|s| s.points.len()).sum();
        // Paper supervised 2, ours 1 in each of three conditions, paper PPO 2, PPO paper 1 (left-arm has no model),
        // PPO tuned 2, random 2, oracle 2.
        assert_eq!(bars, 2 + 3 + 2 + 1 + 2 + 2 + 2);
        assert!(render_png(&f).is_ok());
        let no_ppo = Budget {
            ppo_presets: vec![],
            ..budget
        };
        let f = summary_figure(&results, &no_ppo);
        let bars: usize = f.panels[0].series.iter().map(|s| s.points.len()).sum();
        assert_eq!(bars, 2 + 3 + 2 + 2);
    }
}
