//! `bedding train`: the supervised policy on a collection file, written as one `.safetensors` model plus a
//! per-epoch log CSV beside it; with several `--data` files, one target-conditioned model for their targets.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use bedding::config::Config;
use bedding::stop::StopToken;
use bedding::train::supervised::{
    ConditionedJob, SupervisedJob, train_conditioned, train_supervised,
};
use policy::supervised::TrainConfig;
use serde_json::json;

/// The supervised learner's flags of `bedding train` (`--algo mlp`); [`Default`] gives the command's defaults,
/// the paper's preset (docs/REFERENCE.md 10).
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
    /// With --best-per-pose, keep each pose's best K actions instead of its best one (mlp).
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub pairs_per_pose: u32,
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
            pairs_per_pose: 1,
            standardise: false,
            holdout: 0.1,
        }
    }
}

/// What `bedding train --algo mlp` trains from and writes.
#[derive(Clone, Debug)]
pub struct TrainArgs {
    /// The collection files (JSON Lines written by `bedding collect` or `bedding merge`): one trains a per-target
    /// model, several one conditioned model.
    pub data: Vec<PathBuf>,
    /// Where to write the model (default: the data file with extension .safetensors; required with several data
    /// files). The log goes beside it with extension .train.csv.
    pub out: Option<PathBuf>,
    /// The learner's settings.
    pub mlp: MlpFlags,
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
        pairs_per_pose: m.pairs_per_pose,
        standardise: m.standardise,
        holdout_fraction: m.holdout,
        ..TrainConfig::default()
    };
    train_config
        .validate()
        .map_err(bedding::messages::train_error)?;
    let (first, conditioned) = match args.data.as_slice() {
        [] => anyhow::bail!("--algo mlp needs --data FILE (or use --algo ppo)"),
        [one] => (one, false),
        [first, ..] => (first, true),
    };
    let out = match &args.out {
        Some(out) => out.clone(),
        None if conditioned => {
            anyhow::bail!("several --data files train one conditioned model: name it with --out")
        }
        None => first.with_extension("safetensors"),
    };
    if args.data.contains(&out) {
        anyhow::bail!("--out {} would overwrite a data file", out.display());
    }
    let t0 = Instant::now();
    let done = if conditioned {
        let job = ConditionedJob {
            data: args.data.clone(),
            out: out.clone(),
            config: train_config.clone(),
            seed: config.seed,
        };
        train_conditioned(&job, &StopToken::new(), |_| {})
    } else {
        let job = SupervisedJob {
            data: first.clone(),
            out: out.clone(),
            config: train_config.clone(),
            seed: config.seed,
        };
        train_supervised(&job, &StopToken::new(), |_| {})
    }
    .map_err(bedding::messages::supervised_error)?;
    let seconds = t0.elapsed().as_secs_f64();
    let (model, trained, log_file) = (&done.model, &done.trained, &done.log_path);
    let last = *trained.log.last().expect("at least one epoch");
    let ms_per_step = seconds * 1e3 / trained.steps.max(1) as f64;
    let meta = model.metadata();
    let targets = meta.conditioned.as_ref().map(|c| c.targets.clone());
    if json_output {
        let mut v = json!({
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
        if let Some(t) = &targets {
            // A conditioned model serves several targets: `target` is null, `targets` lists them.
            v["target"] = serde_json::Value::Null;
            v["targets"] = json!(t);
        }
        println!("{v}");
    } else {
        let d = &meta.data;
        match &targets {
            Some(t) => println!(
                "trained conditioned policy for {} targets ({}) on {} data files",
                t.len(),
                bedding::model::target_list(t),
                args.data.len()
            ),
            None => println!("trained {} policy on {}", meta.target, first.display()),
        }
        for f in &d.files {
            println!(
                "  file       {} ({}): {} selected of {} records; {} train on {} poses, {} held out on {} poses",
                f.name,
                f.target,
                f.pairs_selected,
                f.records,
                f.pairs_train,
                f.poses_train,
                f.pairs_holdout,
                f.poses_holdout
            );
        }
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
