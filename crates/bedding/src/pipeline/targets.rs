//! The stages of one target: collect CMA-ES rollouts, train the supervised policy, train the PPO policy of each
//! preset, evaluate every policy in the three conditions beside the random floor and the oracle ceiling, and
//! draw a typical rollout. Each stage goes through the same library call as its own subcommand, so its files
//! equal what `bedding collect`, `bedding train` and `bedding train --algo ppo` write, and a stopped stage
//! resumes from its file or checkpoint.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use human::Target;
use policy::ppo::{PpoConfig, Preset};
use policy::supervised::TrainConfig;
use viz::plot::figures::{best_per_pose, collect_figure, parse_csv, training_figure};

use crate::collect::{CollectEnd, CollectJob, CollectProgress, Limit, Shard, collect_to_file};
use crate::config::Config;
use crate::ensemble::Ensemble;
use crate::evaluate::{EvalConfig, EvalReport, oracle};
use crate::pipeline::budget::{Budget, ppo_iterations};
use crate::pipeline::eval::{CONDITIONS, run_eval};
use crate::pipeline::events::PipelineEvent;
use crate::pipeline::figures::{collection, median_episode, picture_of, write_figure};
use crate::pipeline::results::{
    CollectStats, EvalStats, ModelStats, PpoResult, StageTimes, SupervisedPresetResult,
    TargetResult,
};
use crate::pipeline::supervised_presets::SupervisedPreset;
use crate::policy::{PpoPolicy, RandomPolicy};
use crate::ppo_model::PpoModel;
use crate::stop::StopToken;
use crate::train::log_path;
use crate::train::ppo::{PpoEnd, PpoJob, checkpoint_path, read_checkpoint, train_ppo};
use crate::train::supervised::{SupervisedError, SupervisedJob, train_supervised};

/// Iterations between PPO checkpoints (as `bedding train --algo ppo`'s default), so an interrupted run loses at
/// most this many.
const PPO_CHECKPOINT_EVERY: u32 = 10;
/// The reward filter of the fallback training (every pose's best action passes it).
const FALLBACK_MIN_REWARD: f32 = -1e9;

/// Trains (or resumes, or reuses) the PPO policy of `preset` through `bedding train --algo ppo`'s code into
/// `dir/ppo-<preset>.safetensors` and evaluates its mean action in the three conditions; the result and the
/// seconds spent drawing its plots, or `Ok(Err(Stopped))` when the training was interrupted (its checkpoint then
/// resumes it).
pub fn run_ppo(
    config: &Config,
    target: Target,
    preset: Preset,
    budget: &Budget,
    dir: &Path,
    stop: &StopToken,
    progress: &mut dyn FnMut(PipelineEvent),
) -> Result<Result<(PpoResult, f64), Stopped>> {
    let model_path = dir.join(format!("ppo-{preset}.safetensors"));
    let ppo_config = PpoConfig::preset(preset);
    let iterations = ppo_iterations(budget.ppo_rollouts, preset)
        .context("--ppo-rollouts: too many iterations")?;
    let rollouts = iterations as u64 * ppo_config.rollouts_per_iteration as u64;
    // A checkpoint of the same run (target, preset, seed, action space, physics) and at most this budget is
    // resumed: a finished one only rewrites the same model, an interrupted or smaller one continues
    // bit-identically.
    let ckpt = checkpoint_path(&model_path);
    let task = config.task();
    let resume_from = if ckpt.exists() {
        match read_checkpoint(&ckpt, target, preset, &ppo_config, config.seed, &task) {
            Ok(c) if c.iteration <= iterations => Some(c.iteration),
            Ok(c) => {
                progress(PipelineEvent::PpoCheckpointTooLong {
                    path: ckpt.clone(),
                    iterations: c.iteration,
                    budget_iterations: iterations,
                });
                None
            }
            Err(e) => {
                // The message names the checkpoint file.
                progress(PipelineEvent::PpoCheckpointUnusable {
                    error: format!("{e:#}"),
                });
                None
            }
        }
    } else {
        None
    };
    progress(PipelineEvent::PpoTraining {
        preset,
        rollouts,
        iterations,
        rollouts_per_iteration: ppo_config.rollouts_per_iteration,
        resume_from,
        path: model_path.clone(),
    });
    let t0 = Instant::now();
    let job = PpoJob {
        target,
        preset,
        config: ppo_config.clone(),
        seed: config.seed,
        task,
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
            progress(PipelineEvent::PpoStopped {
                checkpoint: done.checkpoint_path.clone(),
                iterations: done.run.iteration(),
                rollouts: done.run.rollouts(),
            });
            return Ok(Err(Stopped));
        }
        Ok(_) => {
            let bytes = std::fs::read(&model_path)
                .with_context(|| format!("cannot read {}", model_path.display()))?;
            PpoModel::from_bytes(&bytes)
                .map_err(|e| anyhow::anyhow!("{}: {e}", model_path.display()))?
        }
        Err(e) => {
            let e = anyhow::Error::new(e);
            progress(PipelineEvent::NoPpoModel {
                preset,
                error: format!("{e:#}"),
            });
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
    let (reports, eval_s) = run_conditions(
        config,
        target,
        &policy,
        budget,
        dir,
        &|condition| format!("ppo-{preset}-{condition}"),
        &[&model_path],
        progress,
    )?;
    result.eval_s = eval_s;
    [result.original, result.vary_blanket, result.vary_body] = reports.map(Some);
    Ok(Ok((result, pictures_s)))
}

/// A stage stopped by the stop token; its file or checkpoint resumes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stopped;

/// The statistics of a trained supervised model.
fn model_stats_of(m: &crate::model::Model) -> ModelStats {
    let meta = m.metadata();
    ModelStats {
        pairs_train: meta.data.pairs_train,
        pairs_holdout: meta.data.pairs_holdout,
        poses_train: meta.data.poses_train,
        final_train_mse: meta.final_train_mse,
        final_holdout_mse: meta.final_holdout_mse,
    }
}

/// Trains the supervised policy of `preset` on the paper protocol's collection (`paper.data`, with `paper`'s
/// settings changed as the preset says, docs/NETWORKS.md 4.1): one network per training seed into
/// `dir/<preset's model file>`, and evaluates it (a single network, or the ensemble of several) in the three
/// conditions on the same seeded poses. Too few training pairs is a result (`train_error`), not an error: the paper
/// protocol's row still stands.
#[allow(clippy::too_many_arguments)]
fn run_supervised_preset(
    config: &Config,
    target: Target,
    preset: SupervisedPreset,
    paper: &SupervisedJob,
    budget: &Budget,
    dir: &Path,
    stop: &StopToken,
    progress: &mut dyn FnMut(PipelineEvent),
) -> Result<SupervisedPresetResult> {
    let t0 = Instant::now();
    let mut result = SupervisedPresetResult {
        preset,
        model: None,
        train_error: None,
        original: None,
        vary_blanket: None,
        vary_body: None,
        train_s: 0.0,
        eval_s: 0.0,
    };
    let mut members = Vec::new();
    let mut paths = Vec::new();
    for (k, seed) in preset.training_seeds(paper.seed).into_iter().enumerate() {
        let model_path = dir.join(preset.model_file(k));
        progress(PipelineEvent::Training {
            path: model_path.clone(),
        });
        let job = SupervisedJob {
            out: model_path.clone(),
            config: preset.train_config(&paper.config),
            seed,
            ..paper.clone()
        };
        match train_supervised(&job, stop, |_| {}) {
            Ok(done) => members.push(done.model),
            Err(e @ SupervisedError::TooFewPairs { .. }) => {
                progress(PipelineEvent::NoModel {
                    error: format!("supervised {preset}: {e}"),
                });
                let _ = std::fs::remove_file(&model_path);
                result.train_error = Some(e.to_string());
                result.train_s = t0.elapsed().as_secs_f64();
                return Ok(result);
            }
            Err(e) => return Err(anyhow::Error::new(e).context(format!("supervised {preset}"))),
        }
        paths.push(model_path);
    }
    result.train_s = t0.elapsed().as_secs_f64();
    result.model = members.first().map(model_stats_of);
    let policy: Box<dyn crate::policy::Policy> = if members.len() == 1 {
        Box::new(members.remove(0))
    } else {
        Box::new(Ensemble::new(members)?)
    };
    let models: Vec<&Path> = paths.iter().map(PathBuf::as_path).collect();
    let (reports, eval_s) = run_conditions(
        config,
        target,
        policy.as_ref(),
        budget,
        dir,
        &|condition| preset.eval_name(condition),
        &models,
        progress,
    )?;
    result.eval_s = eval_s;
    [result.original, result.vary_blanket, result.vary_body] = reports.map(Some);
    Ok(result)
}

/// Evaluates `policy` (from the files `models`) in the three conditions on the budget's episodes, each report named
/// `name(condition)`; the three summaries and the seconds they took.
#[allow(clippy::too_many_arguments)]
fn run_conditions(
    config: &Config,
    target: Target,
    policy: &dyn crate::policy::Policy,
    budget: &Budget,
    dir: &Path,
    name: &dyn Fn(&str) -> String,
    models: &[&Path],
    progress: &mut dyn FnMut(PipelineEvent),
) -> Result<([EvalStats; 3], f64)> {
    let mut seconds = 0.0;
    let mut stats = Vec::with_capacity(3);
    for (condition, vary_blanket, vary_body) in CONDITIONS {
        let (report, s) = run_eval(
            config,
            target,
            policy,
            None,
            EvalConfig {
                episodes: budget.episodes,
                vary_blanket,
                vary_body,
            },
            dir,
            &name(condition),
            models,
            progress,
        )?;
        seconds += s;
        stats.push(EvalStats::of(&report));
    }
    let stats: [EvalStats; 3] = stats
        .try_into()
        .map_err(|_| anyhow::anyhow!("three conditions"))?;
    Ok((stats, seconds))
}

/// Runs the whole pipeline for one target into `dir`; `Ok(Err(Stopped))` when the collection or a PPO training
/// was stopped.
pub fn run_target(
    config: &Config,
    target: Target,
    budget: &Budget,
    dir: &Path,
    stop: &StopToken,
    progress: &mut dyn FnMut(PipelineEvent),
) -> Result<Result<TargetResult, Stopped>> {
    let mut config = config.clone();
    config.target = target;
    config.collect.max_rollouts_per_pose = budget.rollouts_per_pose;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut times = StageTimes::default();

    // 1. Collect (resumes a file of the same plan).
    let data = dir.join("collect.jsonl");
    progress(PipelineEvent::Collecting {
        rollouts: budget.collect_rollouts,
        path: data.clone(),
    });
    let t0 = Instant::now();
    let job = CollectJob {
        config: config.clone(),
        limit: Limit::Rollouts(budget.collect_rollouts),
        shard: Shard::WHOLE,
        vary_blanket: false,
        vary_body: false,
        out: data.clone(),
        resume: true,
        warm_start: None,
    };
    let end = collect_to_file(&job, stop, |p| {
        if let CollectProgress::Opened { warnings, .. } = p {
            for w in warnings {
                progress(PipelineEvent::Warning(w.to_string()));
            }
        }
    })?;
    if let CollectEnd::Stopped { stored_rollouts } = end {
        // The collection file holds whole generations; rerunning resumes it.
        progress(PipelineEvent::CollectStopped {
            path: data.clone(),
            stored_rollouts,
        });
        return Ok(Err(Stopped));
    }
    times.collect_s = t0.elapsed().as_secs_f64();
    let crate::dataset::Complete {
        header, records, ..
    } = crate::dataset::read_complete(&data)?;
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
    progress(PipelineEvent::Training {
        path: model_path.clone(),
    });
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
            progress(PipelineEvent::TrainingFallback {
                error: format!("{e:#}"),
            });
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
            progress(PipelineEvent::NoModel {
                error: format!("{e:#}"),
            });
            // A model left by an earlier run must not be mistaken for this run's.
            let _ = std::fs::remove_file(&model_path);
            (
                None,
                Some(fallback.take().unwrap_or_else(|| format!("{e:#}"))),
            )
        }
    };
    let model_stats = model.as_ref().map(model_stats_of);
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
                &[&model_path],
                progress,
            )?;
            times.eval_s += seconds;
            *slot = Some(report);
        }
    }
    let mut supervised_presets = Vec::new();
    for &preset in &budget.supervised_presets {
        let r = run_supervised_preset(
            &config,
            target,
            preset,
            &train_defaults,
            budget,
            dir,
            stop,
            progress,
        )?;
        times.train_s += r.train_s;
        times.eval_s += r.eval_s;
        supervised_presets.push(r);
    }
    let mut ppo = Vec::new();
    for &preset in &budget.ppo_presets {
        match run_ppo(&config, target, preset, budget, dir, stop, progress)? {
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
        &RandomPolicy {
            space: config.rollout.action_space,
        },
        None,
        eval(false, false),
        dir,
        "random",
        &[],
        progress,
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
        &[],
        progress,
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
            crate::io::write_file(&dir.join("rollout.png"), &png)?;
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
        supervised_presets,
        ppo,
        random: EvalStats::of(&random),
        oracle: EvalStats::of(&oracle),
        picture,
        times,
    }))
}
