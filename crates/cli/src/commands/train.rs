//! `bedding train`: the supervised policy on a collection file, written as one `.safetensors` model plus a
//! per-epoch log CSV beside it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use policy::data::fnv1a_hex;
use policy::model::{DataProvenance, Model, ModelMetadata};
use policy::supervised::{EpochLog, TrainConfig, TrainError, select_pairs, train};
use serde_json::json;

use crate::config::Config;

/// The supervised learner's flags of `bedding train` (`--algo mlp`); [`Default`] gives the command's defaults,
/// the paper's preset (DESIGN.md 7).
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct MlpFlags {
    /// Passes over the training pairs (mlp).
    #[arg(long, default_value_t = 100)]
    pub epochs: u32,
    /// Pairs per Adam step (mlp).
    #[arg(long, default_value_t = 8)]
    pub batch_size: u32,
    /// Adam learning rate (mlp).
    #[arg(long, default_value_t = 1e-3)]
    pub learning_rate: f64,
    /// Keep rollouts whose reward is strictly above this (mlp; the paper: 90).
    #[arg(long, default_value_t = 90.0, allow_hyphen_values = true)]
    pub min_reward: f32,
    /// Keep only the best action of each pose (mlp).
    #[arg(long)]
    pub best_per_pose: bool,
    /// Standardise the inputs with the training mean and standard deviation, stored in the model (mlp).
    #[arg(long)]
    pub standardise: bool,
    /// Fraction of the poses held out for validation, in [0, 1) (mlp).
    #[arg(long, default_value_t = 0.1)]
    pub holdout: f64,
}

impl Default for MlpFlags {
    fn default() -> Self {
        MlpFlags {
            epochs: 100,
            batch_size: 8,
            learning_rate: 1e-3,
            min_reward: 90.0,
            best_per_pose: false,
            standardise: false,
            holdout: 0.1,
        }
    }
}

/// What `bedding train --algo mlp` trains from and writes.
#[derive(Clone, Debug)]
pub struct TrainArgs {
    /// The collection file (JSON Lines written by `bedding collect` or `bedding merge`).
    pub data: PathBuf,
    /// Where to write the model (default: the data file with extension .safetensors). The log goes beside it
    /// with extension .train.csv.
    pub out: Option<PathBuf>,
    /// The learner's settings.
    pub mlp: MlpFlags,
}

/// The log CSV path beside a model: `model.safetensors` → `model.train.csv`.
pub fn log_path(model: &Path) -> PathBuf {
    model.with_extension("train.csv")
}

/// Runs `bedding train`.
pub fn run(config: Config, args: &TrainArgs, json_output: bool) -> Result<ExitCode> {
    let m = &args.mlp;
    let train_config = TrainConfig {
        epochs: m.epochs,
        batch_size: m.batch_size,
        learning_rate: m.learning_rate,
        min_reward: m.min_reward,
        best_per_pose: m.best_per_pose,
        standardise: m.standardise,
        holdout_fraction: m.holdout,
        ..TrainConfig::default()
    };
    train_config
        .validate()
        .map_err(|e| anyhow::anyhow!("{}", flag_names(&e.to_string())))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.data.with_extension("safetensors"));
    if out == args.data {
        anyhow::bail!("--out {} would overwrite the data file", out.display());
    }
    let log_file = log_path(&out);
    // Fail before training, not after.
    crate::io::check_parent_dir(&out)?;
    let bytes = std::fs::read(&args.data)
        .with_context(|| format!("cannot read data {}", args.data.display()))?;
    let complete = crate::datafile::read_complete(&args.data)?;
    let (header, records) = (complete.header, complete.records);
    let pairs = select_pairs(
        &records,
        train_config.min_reward,
        train_config.best_per_pose,
    );
    let t0 = Instant::now();
    let trained = train(&pairs, &train_config, config.seed, |_| {}).map_err(|e| match e {
        TrainError::TooFewPairs { .. } => anyhow::anyhow!(
            "{}: {e} ({} records): lower --min-reward, collect more, or use --holdout 0",
            args.data.display(),
            records.len()
        ),
        other => anyhow::anyhow!("{}", flag_names(&other.to_string())),
    })?;
    let seconds = t0.elapsed().as_secs_f64();
    let last = *trained.log.last().expect("at least one epoch");
    let split = &trained.split;
    let data = DataProvenance {
        file_fnv1a: fnv1a_hex(&bytes),
        records: records.len() as u64,
        pairs_selected: pairs.len() as u64,
        pairs_train: split.train.len() as u64,
        pairs_holdout: split.holdout.len() as u64,
        poses_train: split.train_poses as u64,
        poses_holdout: split.holdout_poses.len() as u64,
        collect_seed: header.seed,
        collect_config_hash: header.config_hash.clone(),
    };
    let metadata = ModelMetadata::new(
        header.target,
        trained.mlp.input().clone(),
        train_config.clone(),
        config.seed,
        data,
        last.train_mse,
        last.holdout_mse,
    );
    let model = Model::new(trained.mlp, metadata)?;
    crate::io::write_atomic(&out, &model.to_bytes()?)?;
    crate::io::write_atomic(&log_file, log_csv(&trained.log).as_bytes())?;
    let ms_per_step = seconds * 1e3 / trained.steps.max(1) as f64;
    let meta = model.metadata();
    if json_output {
        let v = json!({
            "model": out.display().to_string(),
            "log": log_file.display().to_string(),
            "target": meta.target,
            "seed": config.seed,
            "data": meta.data,
            "training": meta.training,
            "normalisation": meta.normalisation,
            "steps": trained.steps,
            "final_train_mse": last.train_mse,
            "final_holdout_mse": last.holdout_mse,
            "timing": { "seconds": seconds, "ms_per_step": ms_per_step },
        });
        println!("{v}");
    } else {
        let d = &meta.data;
        println!("trained {} policy on {}", meta.target, args.data.display());
        println!(
            "  pairs      {} selected ({}) of {} records; {} train on {} poses, {} held out on {} poses",
            d.pairs_selected,
            train_config.filter_text(),
            d.records,
            d.pairs_train,
            d.poses_train,
            d.pairs_holdout,
            d.poses_holdout
        );
        println!(
            "  training   {} epochs, {} Adam steps, {:.1} s ({:.3} ms/step)",
            train_config.epochs, trained.steps, seconds, ms_per_step
        );
        let holdout = last
            .holdout_mse
            .map(|h| format!("{h:.5}"))
            .unwrap_or_else(|| "none".into());
        println!(
            "  final MSE  train {:.5}, held-out {holdout}",
            last.train_mse
        );
        println!("  model      {}", out.display());
        println!("  log        {}", log_file.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// The per-epoch log as CSV: `epoch,train_mse,holdout_mse` (empty held-out cell without a held-out set).
fn log_csv(log: &[EpochLog]) -> String {
    let mut s = String::from("epoch,train_mse,holdout_mse\n");
    for e in log {
        let h = e.holdout_mse.map(|h| format!("{h:e}")).unwrap_or_default();
        let _ = writeln!(s, "{},{:e},{h}", e.epoch, e.train_mse);
    }
    s
}

/// Library field names → the flags that set them, so a refused value names what the user typed.
fn flag_names(message: &str) -> String {
    message
        .replace("holdout_fraction", "--holdout")
        .replace("min_reward", "--min-reward")
        .replace("batch_size", "--batch-size")
        .replace("learning_rate", "--learning-rate")
        .replace("epochs", "--epochs")
}

#[cfg(test)]
mod tests {
    use super::MlpFlags;
    use clap::Parser;

    #[derive(Parser)]
    struct Flags {
        #[command(flatten)]
        mlp: MlpFlags,
    }

    #[test]
    fn mlp_flag_defaults_are_the_command_line_defaults() {
        assert_eq!(Flags::parse_from(["bedding"]).mlp, MlpFlags::default());
    }
}
