//! `bedding reproduce`: the paper's whole pipeline for each of its six targets (reference.md §14.1): collect
//! CMA-ES rollouts, train the supervised policy, evaluate it (original conditions, varied blanket, varied body)
//! beside the random floor and the CMA-ES oracle ceiling, and write `DIR/RESULTS.md` with our table beside the
//! paper's, the budget, the wall time of every stage, the exact command, a typical rollout picture per target and
//! the plots.
//!
//! Every stage goes through the same code as its own subcommand: collection and training call
//! [`super::collect::run`] and [`super::train::run`] (so their files equal what `bedding collect` and
//! `bedding train` write, and an interrupted collection resumes), evaluation calls [`policy::evaluate::evaluate`]
//! and writes the report `bedding eval --json` would print. The random and oracle bounds use the same seeded
//! evaluation poses as the model, so the three are paired; the oracle (CMA-ES per pose, up to its rollout budget
//! per episode) is costly and has its own episode count.
//!
//! Layout of DIR: `RESULTS.md`, `results.json`, `summary.png`, and per target `<target>/collect.jsonl`,
//! `model.safetensors`, `model.train.csv`, `eval-<condition>.json`, `rollout.png` and the plots `*.png`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use human::Target;
use policy::collect::CollectConfig;
use policy::data::fnv1a_hex;
use policy::evaluate::{EvalConfig, EvalPolicy, EvalReport, evaluate};
use serde::Serialize;
use serde_json::json;
use task::{Action, Scene, SceneSpec, rollout};

use super::collect::CollectArgs;
use super::train::{TrainArgs, log_path};
use crate::config::Config;
use crate::plot::figures::{
    BarGroup, PALETTE, best_per_pose, collect_figure, eval_figure_of, grouped_bars, parse_collect,
    reward_threshold, training_figure,
};
use crate::plot::{Figure, render_png};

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
    /// A smoke run of a few minutes: 150 collection rollouts per target (at most 32 per pose), 10 evaluation
    /// episodes, 3 oracle episodes of at most 64 rollouts (the physics stays the default).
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
    /// A `--quick` smoke run.
    pub quick: bool,
}

impl Budget {
    /// The budget of the flags over the config: the paper's counts, or the smoke-run counts with `--quick`.
    pub fn from_args(args: &ReproduceArgs, collect: &CollectConfig) -> Budget {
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
        Budget {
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
            quick: args.quick,
        }
    }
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
    let _ = write!(c, " --out {}", args.out.display());
    c
}

/// Writes the report `bedding eval --json` prints for `report`.
fn write_eval_json(
    path: &Path,
    report: &EvalReport,
    model: Option<&Path>,
    seconds: f64,
) -> Result<()> {
    let mut v = serde_json::to_value(&report.summary)?;
    v["model"] = json!(model.map(|p| p.display().to_string()));
    v["episode_results"] = serde_json::to_value(&report.episodes)?;
    v["timing"] = json!({ "seconds": seconds });
    crate::io::write_atomic(path, serde_json::to_string_pretty(&v)?.as_bytes())
}

fn write_figure(path: &Path, figure: &Figure) -> Result<()> {
    let png = render_png(figure).with_context(|| format!("drawing {}", path.display()))?;
    crate::io::write_atomic(path, &png)
}

/// One evaluation, timed, written as `eval-<name>.json` with its histogram plot `eval-<name>.png`.
fn run_eval(
    config: &Config,
    target: Target,
    policy: EvalPolicy<'_>,
    eval: EvalConfig,
    dir: &Path,
    name: &str,
    model_path: Option<&Path>,
) -> Result<(EvalReport, f64)> {
    eprintln!(
        "  eval {} ({}, {} episodes)",
        policy.name(),
        name,
        eval.episodes
    );
    let t0 = Instant::now();
    let report = evaluate(&config.task(), target, policy, &eval, config.seed, &|_| {})
        .with_context(|| format!("{target}: eval {name}"))?;
    let seconds = t0.elapsed().as_secs_f64();
    write_eval_json(
        &dir.join(format!("eval-{name}.json")),
        &report,
        model_path,
        seconds,
    )?;
    write_figure(
        &dir.join(format!("eval-{name}.png")),
        &eval_figure_of(
            &format!("{target}/eval-{name}.json"),
            &report.summary,
            &report.episodes,
        ),
    )?;
    Ok((report, seconds))
}

/// The episode of median reward (the lower median), as a typical rollout.
fn median_episode(report: &EvalReport) -> Option<&policy::evaluate::Episode> {
    let mut order: Vec<&policy::evaluate::Episode> = report.episodes.iter().collect();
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
    episode: &policy::evaluate::Episode,
) -> Result<Vec<u8>> {
    let scene = Scene::build(&config.task(), SceneSpec::new(target), episode.pose_seed)?;
    let action = Action::new(episode.action).map_err(|e| anyhow::anyhow!("{e}"))?;
    let r = rollout(&scene, &action);
    super::sim::picture(&scene, &r)
}

/// Runs the whole pipeline for one target into `dir`; `Ok(Err(code))` when the collection was interrupted.
fn run_target(
    config: &Config,
    target: Target,
    budget: &Budget,
    dir: &Path,
    json_output: bool,
) -> Result<Result<TargetResult, ExitCode>> {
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
    let code = super::collect::run(
        config.clone(),
        &CollectArgs {
            target: None,
            rollouts: Some(budget.collect_rollouts),
            poses: None,
            out: Some(data.clone()),
            resume: true,
            vary_blanket: false,
            vary_body: false,
            shard: None,
            quiet: false,
        },
        json_output,
    )?;
    if code != ExitCode::SUCCESS {
        // Interrupted (Ctrl-C): the collection file holds whole generations; rerunning resumes it.
        return Ok(Err(code));
    }
    times.collect_s = t0.elapsed().as_secs_f64();
    let text = std::fs::read_to_string(&data)
        .with_context(|| format!("cannot read {}", data.display()))?;
    let (header, records) = parse_collect(&text).with_context(|| data.display().to_string())?;
    let best = best_per_pose(&records);
    let threshold = reward_threshold(&header);
    let train_defaults = TrainArgs {
        data: data.clone(),
        out: Some(dir.join("model.safetensors")),
        epochs: budget.epochs,
        batch_size: 8,
        learning_rate: 1e-3,
        min_reward: budget.min_reward,
        best_per_pose: false,
        standardise: false,
        holdout: 0.1,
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
            .filter(|r| r.reward.total > train_defaults.min_reward)
            .count() as u64,
    };
    let t_pictures = Instant::now();
    write_figure(
        &dir.join("collect.png"),
        &collect_figure(&format!("{target}/collect.jsonl"), &header, &records),
    )?;
    times.pictures_s += t_pictures.elapsed().as_secs_f64();

    // 2. Train (the paper preset: reward > 90, 100 epochs, batch 8, Adam 1e-3, 10 % of poses held out).
    let model_path = dir.join("model.safetensors");
    eprintln!("  train -> {}", model_path.display());
    let t0 = Instant::now();
    let mut trained = super::train::run(config.clone(), &train_defaults, json_output);
    let mut fallback = None;
    if let Err(e) = &trained {
        // Too few rollouts passed the filter (a small budget, a hard target): train on the best action of each
        // pose instead, and say so in the table.
        if best.len() as u64 > collect.pairs_above_filter {
            eprintln!("  {e:#}\n  falling back to the best action of each pose");
            fallback = Some(format!("{e:#}"));
            trained = super::train::run(
                config.clone(),
                &TrainArgs {
                    data: data.clone(),
                    out: train_defaults.out.clone(),
                    min_reward: FALLBACK_MIN_REWARD,
                    best_per_pose: true,
                    ..train_defaults
                },
                json_output,
            );
        }
    }
    times.train_s = t0.elapsed().as_secs_f64();
    let (model, train_error) = match trained {
        Ok(_) => (Some(super::act::load_model(&model_path, None)?), None),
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
            &training_figure(&format!("{target}/model.train.csv"), &csv)?,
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
        let conditions = [
            ("original", false, false),
            ("vary-blanket", true, false),
            ("vary-body", false, true),
        ];
        for (slot, (name, blanket, body)) in model_reports.iter_mut().zip(conditions) {
            let (report, seconds) = run_eval(
                &config,
                target,
                EvalPolicy::Model(m),
                eval(blanket, body),
                dir,
                name,
                Some(&model_path),
            )?;
            times.eval_s += seconds;
            *slot = Some(report);
        }
    }
    let (random, seconds) = run_eval(
        &config,
        target,
        EvalPolicy::Random,
        eval(false, false),
        dir,
        "random",
        None,
    )?;
    times.random_s = seconds;
    let oracle_config = CollectConfig {
        max_rollouts_per_pose: budget.oracle_rollouts,
        ..config.collect.clone()
    };
    oracle_config
        .validate()
        .map_err(|e| anyhow::anyhow!("--oracle-rollouts: {e}"))?;
    let (oracle, seconds) = run_eval(
        &config,
        target,
        EvalPolicy::Oracle(&oracle_config),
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
            crate::io::write_atomic(&dir.join("rollout.png"), &png)?;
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
        "- **{}**: F1 {} against the paper's {paper_f1:.2}: {}.",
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
            "> **Smoke run (`--quick`).** The collection budget below is cut {:.0}-fold from the paper's and the \
             evaluation {:.0}-fold, so these numbers show that the pipeline works end to end, not what the method \
             achieves. The full run is the same command without `--quick`.\n",
            PAPER_COLLECT_ROLLOUTS as f64 / budget.collect_rollouts.max(1) as f64,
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
        "| training | {} epochs, batch 8, Adam 1e-3, pairs with reward > {}, 10 % of poses held out | 100 epochs, batch 8, Adam 1e-3, reward > 90 |\n",
        budget.epochs, budget.min_reward
    );

    let _ = writeln!(
        md,
        "## Supervised policy against the paper (original conditions)\n"
    );
    let _ = writeln!(
        md,
        "Paper: the CMA-ES-data policy of reference.md §14.1 (100 trials). Ours: mean over {} seeded episodes; \
         reward as mean (+-population std). Random: uniform actions, {} episodes. Oracle: CMA-ES on each \
         evaluation pose itself (the ceiling of the data), {} episodes of at most {} rollouts.\n",
        budget.episodes, budget.episodes, budget.oracle_episodes, budget.oracle_rollouts
    );
    let _ = writeln!(
        md,
        "| target | paper F1 | ours F1 | paper reward | ours reward | random F1 | random reward | oracle F1 | oracle reward |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for r in results {
        let (pf1, pr) = paper_row(r.target).map_or(("-".into(), "-".into()), |(f, m, s)| {
            (format!("{f:.2}"), format!("{m:.1} (+-{s:.1})"))
        });
        let _ = writeln!(
            md,
            "| {} | {pf1} | {} | {pr} | {} | {:.2} | {} | {:.2} | {} |",
            r.target,
            model_f1_cell(r),
            r.original.as_ref().map_or("-".into(), reward_cell),
            r.random.mean_f1,
            reward_cell(&r.random),
            r.oracle.mean_f1,
            reward_cell(&r.oracle)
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
    let _ = writeln!(md, "\n## Robustness (the model under varied conditions)\n");
    let _ = writeln!(
        md,
        "| target | original F1 | varied blanket F1 | varied body F1 | original reward | varied blanket reward | varied body reward |\n|---|---|---|---|---|---|---|"
    );
    for r in results {
        let rw = |e: &Option<EvalStats>| e.as_ref().map_or("-".into(), reward_cell);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.target,
            f1_cell(&r.original),
            f1_cell(&r.vary_blanket),
            f1_cell(&r.vary_body),
            rw(&r.original),
            rw(&r.vary_blanket),
            rw(&r.vary_body)
        );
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
    let _ = writeln!(md, "\n## Wall time per stage (seconds)\n");
    let _ = writeln!(
        md,
        "| target | collect | train | eval (3 conditions) | random | oracle | pictures | total |\n|---|---|---|---|---|---|---|---|"
    );
    for r in results {
        let t = &r.times;
        let _ = writeln!(
            md,
            "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
            r.target,
            t.collect_s,
            t.train_s,
            t.eval_s,
            t.random_s,
            t.oracle_s,
            t.pictures_s,
            t.total_s()
        );
    }
    let _ = writeln!(
        md,
        "\nWhole run: {total_s:.0} s ({:.1} min) on {} threads. A resumed collection counts only the part simulated \
         in this run.\n",
        total_s / 60.0,
        rayon::current_num_threads()
    );
    let notes: Vec<String> = results
        .iter()
        .filter_map(|r| shortfall_note(r, budget))
        .collect();
    let _ = writeln!(md, "## Where we fall short of the paper\n");
    if notes.is_empty() {
        let _ = writeln!(
            md,
            "Every target is within {SHORTFALL_F1} F1 of the paper (or above it).\n"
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
        let _ = writeln!(
            md,
            ", [random]({t}/eval-random.png), [oracle]({t}/eval-oracle.png).\n"
        );
    }
    md
}

/// F1 and reward per target as grouped bars: the paper, the model in three conditions, random and oracle.
pub fn summary_figure(results: &[TargetResult], budget: &Budget) -> Figure {
    let names: Vec<String> = results.iter().map(|r| r.target.to_string()).collect();
    let groups = |f: &dyn Fn(&EvalStats) -> f64, paper: &dyn Fn((f64, f64, f64)) -> f64| {
        vec![
            BarGroup {
                label: "paper (CMA-ES data)".into(),
                color: PALETTE[7],
                values: results
                    .iter()
                    .map(|r| paper_row(r.target).map(paper))
                    .collect(),
            },
            BarGroup {
                label: "ours".into(),
                color: PALETTE[0],
                values: results.iter().map(|r| r.original.as_ref().map(f)).collect(),
            },
            BarGroup {
                label: "ours, varied blanket".into(),
                color: PALETTE[1],
                values: results
                    .iter()
                    .map(|r| r.vary_blanket.as_ref().map(f))
                    .collect(),
            },
            BarGroup {
                label: "ours, varied body".into(),
                color: PALETTE[4],
                values: results
                    .iter()
                    .map(|r| r.vary_body.as_ref().map(f))
                    .collect(),
            },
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
        ]
    };
    let title = format!(
        "bedding reproduce{}: {} collection rollouts, {} episodes per target",
        if budget.quick {
            " --quick (smoke run)"
        } else {
            ""
        },
        budget.collect_rollouts,
        budget.episodes
    );
    // Wide enough for six targets of six bars and a one-row legend.
    let width = (160 * results.len() as u32 + 200).clamp(1280, crate::plot::MAX_PANEL_WIDTH_PX);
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
    let budget = Budget::from_args(args, &config.collect);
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
    let t0 = Instant::now();
    let mut results = Vec::new();
    for (i, &target) in targets.iter().enumerate() {
        eprintln!("[{}/{}] {target}", i + 1, targets.len());
        let dir = args.out.join(target.to_string());
        match run_target(&config, target, &budget, &dir, json_output)? {
            Ok(r) => results.push(r),
            Err(code) => {
                eprintln!("reproduce stopped at {target}; the same command resumes it ({command})");
                return Ok(code);
            }
        }
        // Rewrite the report after every target, so a long run shows its progress.
        let total_s = t0.elapsed().as_secs_f64();
        let md = results_markdown(&results, &budget, &command, &config, total_s);
        crate::io::write_atomic(&args.out.join("RESULTS.md"), md.as_bytes())?;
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
        crate::io::write_atomic(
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
        println!("target            paper F1  ours F1  random F1  oracle F1");
        for r in &results {
            println!(
                "{:<17} {:>8}  {:>7}  {:>9.2}  {:>9.2}",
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
            random: stats(0.2, -100.0),
            oracle: stats(oracle, 90.0),
            picture: None,
            times: StageTimes::default(),
        }
    }

    #[test]
    fn the_full_budget_is_the_papers_and_quick_cuts_it() {
        let collect = CollectConfig::default();
        let full = Budget::from_args(&args(false), &collect);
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
        let quick = Budget::from_args(&args(true), &collect);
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
        );
        assert_eq!(overridden.episodes, 7);
    }

    #[test]
    fn the_command_line_names_every_flag_that_changes_the_result() {
        let a = ReproduceArgs {
            targets: vec!["left-arm".into(), "upper-body".into()],
            oracle_episodes: Some(4),
            min_reward: 50.0,
            ..args(true)
        };
        assert_eq!(
            command_line(&a, Some(Path::new("c.toml")), Some(7)),
            "bedding --config c.toml --seed 7 reproduce --targets left-arm,upper-body --quick \
             --oracle-episodes 4 --min-reward 50 --out results"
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
    }

    #[test]
    fn shortfall_notes_blame_the_task_when_the_oracle_also_falls_short() {
        let budget = Budget::from_args(&args(false), &CollectConfig::default());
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
    fn the_markdown_holds_the_table_the_budget_and_the_smoke_run_warning() {
        let results = [
            result(Target::UpperBody, Some(0.95), 0.98),
            result(Target::LeftArm, None, 0.3),
        ];
        let quick = Budget::from_args(&args(true), &CollectConfig::default());
        let md = results_markdown(
            &results,
            &quick,
            "bedding reproduce --quick",
            &Config::default(),
            12.0,
        );
        assert!(md.contains("**Smoke run (`--quick`).**"));
        assert!(md.contains("cut 33-fold"));
        assert!(
            md.contains("| upper-body | 0.96 | 0.95 | 91.5 (+-4.6) | 50.0 (+-1.0) |"),
            "{md}"
        );
        assert!(md.contains("| left-arm | 0.20 | - |"), "{md}");
        assert!(md.contains("configuration the defaults"));
        let full = Budget::from_args(&args(false), &CollectConfig::default());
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
        let budget = Budget::from_args(&args(true), &CollectConfig::default());
        let f = summary_figure(&results, &budget);
        assert_eq!(f.panels.len(), 2);
        let bars: usize = f.panels[0].series.iter().map(|s| s.points.len()).sum();
        // Paper 2, ours 1 in each of three conditions, random 2, oracle 2.
        assert_eq!(bars, 2 + 3 + 2 + 2);
        assert!(render_png(&f).is_ok());
    }
}
