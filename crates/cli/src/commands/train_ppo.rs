//! `bedding train --algo ppo`: PPO on fresh random poses (docs/REFERENCE.md §11, docs/NETWORKS.md §3), with a
//! per-iteration CSV log, checkpoints every K iterations and `--resume`; writes the actor as a `bedding-ppo`
//! `.safetensors` model.
//!
//! `bedding train` parses [`TrainCli`] (the supervised flags plus `--algo` and the PPO flags) and dispatches: `mlp`
//! to [`super::train::run`] unchanged, `ppo` to [`run`].

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use bedding::config::Config;
use bedding::train::ppo::{PpoEnd, PpoJob, PpoRequest, train_ppo};
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use policy::ppo::Preset;
use serde_json::json;

use super::train::{MlpFlags, TrainArgs};
use crate::signals::StopFlags;

/// The learner of `bedding train`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Algo {
    /// The supervised MLP on a collection file (--data).
    Mlp,
    /// PPO on fresh random poses.
    Ppo,
}

/// The PPO preset flag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    /// The reference's RLlib settings (clip actions, state-dependent log-std, std 1, value clip 10).
    Paper,
    /// docs/NETWORKS.md §3.6: tanh squashing, free log-std from 0.5, critic on scaled rewards.
    Tuned,
}

impl From<PresetArg> for Preset {
    fn from(p: PresetArg) -> Preset {
        match p {
            PresetArg::Paper => Preset::Paper,
            PresetArg::Tuned => Preset::Tuned,
        }
    }
}

/// Flags of `bedding train`.
#[derive(Debug, clap::Args)]
pub struct TrainCli {
    /// The learner.
    #[arg(long, value_enum, default_value_t = Algo::Mlp)]
    pub algo: Algo,
    /// The collection file (JSON Lines written by `bedding collect` or `bedding merge`; --algo mlp). Repeat it to
    /// train one target-conditioned model on several files: one file per target (pool one target's collections with
    /// `bedding merge` first), no file twice, one action space; the model reads the observation and a one-hot of
    /// the target, and the pair filter and the held-out split apply per file.
    #[arg(long, value_name = "FILE")]
    pub data: Vec<PathBuf>,
    /// Where to write the model (mlp default: the data file with extension .safetensors, required with several
    /// --data; ppo default: ppo-TARGET.safetensors). The log goes beside it with extension .train.csv, PPO
    /// checkpoints with .ckpt.json.
    #[arg(long, value_name = "MODEL")]
    pub out: Option<PathBuf>,
    /// The supervised learner's flags.
    #[command(flatten)]
    pub mlp: MlpFlags,
    /// Target body part (ppo; default: the config's).
    #[arg(long)]
    pub target: Option<String>,
    /// Rollouts to train on, rounded up to whole iterations (ppo; the paper: 5000).
    #[arg(long, default_value_t = 5000)]
    pub rollouts: u64,
    /// Hyperparameter preset (ppo).
    #[arg(long, value_enum, default_value_t = PresetArg::Tuned)]
    pub preset: PresetArg,
    /// Rollouts per iteration (ppo; default: the preset's 32).
    #[arg(long)]
    pub batch_rollouts: Option<u32>,
    /// Passes over each batch (ppo; default: the preset's 50).
    #[arg(long)]
    pub ppo_epochs: Option<u32>,
    /// Weight of the entropy bonus in the PPO loss (ppo; default: the preset's 0, as the paper): the loss subtracts
    /// this times the mean entropy of the policy's Gaussian, which keeps it from narrowing early.
    #[arg(long, value_name = "C")]
    pub entropy_coeff: Option<f64>,
    /// Write a checkpoint every this many iterations (ppo; 0: only at the end).
    #[arg(long, default_value_t = 10)]
    pub checkpoint_every: u32,
    /// Continue from the checkpoint beside --out (ppo).
    #[arg(long)]
    pub resume: bool,
}

/// Runs `bedding train` with the chosen learner.
pub fn dispatch(config: Config, args: &TrainCli, json_output: bool) -> Result<ExitCode> {
    match args.algo {
        Algo::Mlp => {
            if args.data.is_empty() {
                anyhow::bail!("--algo mlp needs --data FILE (or use --algo ppo)");
            }
            let mlp = TrainArgs {
                data: args.data.clone(),
                out: args.out.clone(),
                mlp: args.mlp.clone(),
            };
            super::train::run(config, &mlp, json_output)
        }
        Algo::Ppo => {
            if !args.data.is_empty() {
                anyhow::bail!(
                    "--data is only used with --algo mlp (PPO simulates its own rollouts)"
                );
            }
            run(config, args, json_output)
        }
    }
}

/// The PPO job of the flags over `config` (target, preset with overrides, output path); the settings are
/// validated by [`train_ppo`].
pub(crate) fn job(config: Config, args: &TrainCli) -> Result<PpoJob> {
    PpoRequest {
        target: args.target.clone(),
        preset: args.preset.into(),
        batch_rollouts: args.batch_rollouts,
        ppo_epochs: args.ppo_epochs,
        entropy_coeff: args.entropy_coeff,
        rollouts: args.rollouts,
        checkpoint_every: args.checkpoint_every,
        out: args.out.clone(),
        resume: args.resume,
    }
    .into_job(config)
}

/// Runs `bedding train --algo ppo`.
pub fn run(config: Config, args: &TrainCli, json_output: bool) -> Result<ExitCode> {
    let job = job(config, args)?;
    let (target, preset) = (job.target, job.preset);
    let iterations = job.iterations();
    let bar = if json_output {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(iterations as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} iterations, {msg}, eta {eta}",
        )
        .expect("valid template"),
    );
    bar.set_prefix(format!("ppo {target}"));
    let t0 = Instant::now();
    // Ctrl-C / SIGTERM: finish the iteration in progress, write a checkpoint, say how to resume.
    let stop = StopFlags::register()?;
    let done = train_ppo(&job, stop.token(), |run| {
        bar.set_position(run.iteration().min(iterations) as u64);
        if let Some(entry) = run.log().last() {
            bar.set_message(format!(
                "reward {:.1}, F1 {:.3}, std {:.3}",
                entry.mean_reward,
                entry.mean_f1.unwrap_or(f64::NAN),
                entry.policy_std
            ));
        }
    })
    .map_err(bedding::messages::ppo_job_error)?;
    bar.finish_and_clear();
    let (run, out, log_file, ckpt_file) =
        (&done.run, &job.out, &done.log_path, &done.checkpoint_path);
    if done.end == PpoEnd::Stopped {
        let signal = stop.raised().unwrap_or(crate::signals::Interrupted {
            signal: "SIGINT",
            exit_code: 130,
        });
        eprintln!(
            "{signal}: {} holds {} iterations ({} rollouts); run the same command with --resume to continue",
            ckpt_file.display(),
            run.iteration(),
            run.rollouts()
        );
        return Ok(ExitCode::from(signal.exit_code));
    }
    let ppo_config = &job.config;
    let seconds = t0.elapsed().as_secs_f64();
    let last = run.log().last().cloned();
    if json_output {
        let v = json!({
            "model": out.display().to_string(),
            "log": log_file.display().to_string(),
            "checkpoint": ckpt_file.display().to_string(),
            "target": target,
            "seed": job.seed,
            "preset": preset,
            "config": ppo_config,
            "iterations": run.iteration(),
            "rollouts": run.rollouts(),
            "final": last,
            "timing": { "seconds": seconds },
        });
        println!("{v}");
    } else {
        println!(
            "trained PPO {target} policy ({preset} preset), seed {}",
            job.seed
        );
        println!(
            "  rollouts   {} in {} iterations, {seconds:.1} s this run",
            run.rollouts(),
            run.iteration()
        );
        if let Some(l) = &last {
            println!(
                "  last batch mean reward {:.2}, mean F1 {}, policy std {:.3}, KL {:.4}",
                l.mean_reward,
                l.mean_f1
                    .map(|f| format!("{f:.3}"))
                    .unwrap_or_else(|| "-".into()),
                l.policy_std,
                l.approx_kl
            );
        }
        println!("  model      {}", out.display());
        println!("  log        {}", log_file.display());
        println!("  checkpoint {}", ckpt_file.display());
    }
    Ok(ExitCode::SUCCESS)
}
