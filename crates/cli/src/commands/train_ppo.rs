//! `bedding train --algo ppo`: PPO on fresh random poses (reference.md §11, optimizers.md §3), with a per-iteration
//! CSV log, checkpoints every K iterations and `--resume`; writes the actor as a `bedding-ppo` `.safetensors` model.
//!
//! `bedding train` parses [`TrainCli`] (the supervised flags plus `--algo` and the PPO flags) and dispatches: `mlp`
//! to [`super::train::run`] unchanged, `ppo` to [`run`].

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::ValueEnum;
use human::Target;
use indicatif::{ProgressBar, ProgressStyle};
use policy::ppo::{BeddingEpisodes, Checkpoint, IterationLog, Ppo, PpoConfig, PpoModel, Preset};
use serde::{Deserialize, Serialize};
use serde_json::json;
use task::SceneSpec;

use super::train::{MlpFlags, TrainArgs};
use crate::config::Config;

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
    /// optimizers.md §3.6: tanh squashing, free log-std from 0.5, critic on scaled rewards.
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
    /// The collection file (JSON Lines written by `bedding collect` or `bedding merge`; --algo mlp).
    #[arg(long, value_name = "FILE")]
    pub data: Option<PathBuf>,
    /// Where to write the model (mlp default: the data file with extension .safetensors; ppo default:
    /// ppo-TARGET.safetensors). The log goes beside it with extension .train.csv, PPO checkpoints with .ckpt.json.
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
            let Some(data) = args.data.clone() else {
                anyhow::bail!("--algo mlp needs --data FILE (or use --algo ppo)");
            };
            let mlp = TrainArgs {
                data,
                out: args.out.clone(),
                mlp: args.mlp.clone(),
            };
            super::train::run(config, &mlp, json_output)
        }
        Algo::Ppo => {
            if args.data.is_some() {
                anyhow::bail!(
                    "--data is only used with --algo mlp (PPO simulates its own rollouts)"
                );
            }
            run(config, args, json_output)
        }
    }
}

/// The checkpoint path beside a model: `model.safetensors` → `model.ckpt.json`.
pub fn checkpoint_path(model: &Path) -> PathBuf {
    model.with_extension("ckpt.json")
}

/// A checkpoint as the CLI writes it: the run plus what the run was for.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CliCheckpoint {
    target: Target,
    preset: Preset,
    /// The simulator configuration as compact JSON (so a resume cannot silently switch physics).
    task: String,
    run: Checkpoint,
}

/// Reads the checkpoint `ckpt_file` and checks that it belongs to a run of this target, preset, PPO settings,
/// seed and simulator configuration (`task_json`, the compact JSON of [`Config::task`]), so that resuming it
/// continues that run; the run state on success, else why it cannot be resumed.
pub(crate) fn read_checkpoint(
    ckpt_file: &Path,
    target: Target,
    preset: Preset,
    ppo_config: &PpoConfig,
    seed: u64,
    task_json: &str,
) -> Result<Checkpoint> {
    let text = std::fs::read_to_string(ckpt_file)
        .with_context(|| format!("cannot read checkpoint {}", ckpt_file.display()))?;
    let c: CliCheckpoint = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a PPO checkpoint", ckpt_file.display()))?;
    if c.target != target {
        anyhow::bail!("the checkpoint is for target {}, not {target}", c.target);
    }
    if c.preset != preset || c.run.config != *ppo_config {
        anyhow::bail!(
            "the checkpoint was made with other PPO settings (--preset {})",
            c.preset
        );
    }
    if c.run.seed != seed {
        anyhow::bail!("the checkpoint has seed {}, not {seed}", c.run.seed);
    }
    if c.task != task_json {
        anyhow::bail!("the checkpoint was made with another simulator configuration (--config)");
    }
    Ok(c.run)
}

/// Runs `bedding train --algo ppo`.
pub fn run(mut config: Config, args: &TrainCli, json_output: bool) -> Result<ExitCode> {
    config.validate()?;
    if let Some(t) = &args.target {
        config.target = super::parse_target(t)?;
    }
    let target = config.target;
    let preset: Preset = args.preset.into();
    let mut ppo_config = PpoConfig::preset(preset);
    if let Some(b) = args.batch_rollouts {
        ppo_config.rollouts_per_iteration = b;
    }
    if let Some(e) = args.ppo_epochs {
        ppo_config.epochs = e;
    }
    ppo_config.validate().map_err(|e| {
        anyhow::anyhow!(
            "{}",
            e.to_string()
                .replace("rollouts_per_iteration", "--batch-rollouts")
                .replace("epochs", "--ppo-epochs")
        )
    })?;
    if args.rollouts == 0 {
        anyhow::bail!("--rollouts must be at least 1");
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("ppo-{target}.safetensors")));
    crate::io::check_parent_dir(&out)?;
    let log_file = super::train::log_path(&out);
    let ckpt_file = checkpoint_path(&out);
    let task = config.task();
    let task_json = serde_json::to_string(&task)?;
    let mut run = if args.resume {
        let c = read_checkpoint(
            &ckpt_file,
            target,
            preset,
            &ppo_config,
            config.seed,
            &task_json,
        )
        .map_err(|e| anyhow::anyhow!("--resume: {e:#}"))?;
        Ppo::from_checkpoint(c).map_err(|e| anyhow::anyhow!("{}: {e}", ckpt_file.display()))?
    } else {
        Ppo::new(ppo_config.clone(), config.seed)?
    };
    let env = BeddingEpisodes {
        task,
        spec: SceneSpec::new(target),
        seed: config.seed,
    };
    let batch = ppo_config.rollouts_per_iteration as u64;
    let iterations = args.rollouts.div_ceil(batch) as u32;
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
    bar.set_position(run.iteration().min(iterations) as u64);
    let t0 = Instant::now();
    let save = |run: &Ppo| -> Result<()> {
        let c = CliCheckpoint {
            target,
            preset,
            task: task_json.clone(),
            run: run.checkpoint()?,
        };
        crate::io::write_atomic(&ckpt_file, serde_json::to_string(&c)?.as_bytes())?;
        crate::io::write_atomic(&log_file, log_csv(run.log()).as_bytes())
    };
    // Ctrl-C / SIGTERM: finish the iteration in progress, write a checkpoint, say how to resume.
    let stop = super::collect::StopFlags::register()?;
    while run.iteration() < iterations {
        if let Some(signal) = stop.raised() {
            bar.finish_and_clear();
            save(&run)?;
            eprintln!(
                "{signal}: {} holds {} iterations ({} rollouts); run the same command with --resume to continue",
                ckpt_file.display(),
                run.iteration(),
                run.rollouts()
            );
            return Ok(ExitCode::from(signal.exit_code));
        }
        let entry = run.iterate(&env)?.clone();
        bar.set_message(format!(
            "reward {:.1}, F1 {:.3}, std {:.3}",
            entry.mean_reward,
            entry.mean_f1.unwrap_or(f64::NAN),
            entry.policy_std
        ));
        bar.inc(1);
        if args.checkpoint_every > 0 && run.iteration() % args.checkpoint_every == 0 {
            save(&run)?;
        }
    }
    bar.finish_and_clear();
    save(&run)?;
    let model = PpoModel::from_run(&run, target, Some(preset));
    crate::io::write_atomic(&out, &model.to_bytes()?)?;
    let seconds = t0.elapsed().as_secs_f64();
    let last = run.log().last().cloned();
    if json_output {
        let v = json!({
            "model": out.display().to_string(),
            "log": log_file.display().to_string(),
            "checkpoint": ckpt_file.display().to_string(),
            "target": target,
            "seed": config.seed,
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
            config.seed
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

/// The per-iteration log as CSV.
fn log_csv(log: &[IterationLog]) -> String {
    let mut s = String::from(
        "iteration,rollouts,mean_reward,mean_f1,policy_std,approx_kl,clip_fraction,value_loss,explained_variance,kl_coeff,loss\n",
    );
    for e in log {
        let f1 = e.mean_f1.map(|f| format!("{f:e}")).unwrap_or_default();
        let _ = writeln!(
            s,
            "{},{},{:e},{f1},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            e.iteration,
            e.rollouts,
            e.mean_reward,
            e.policy_std,
            e.approx_kl,
            e.clip_fraction,
            e.value_loss,
            e.explained_variance,
            e.kl_coeff,
            e.loss
        );
    }
    s
}

/// A model file of either learner, as `bedding eval` and `bedding act` read it.
#[derive(Debug)]
pub enum LoadedModel {
    /// A supervised MLP (`bedding-mlp`).
    Mlp(Box<policy::model::Model>),
    /// A PPO actor (`bedding-ppo`).
    Ppo(Box<PpoModel>),
}

impl LoadedModel {
    /// Reads and checks a model file of either format; with `target`, refuses a model of another target.
    pub fn load(path: &Path, target: Option<&str>) -> Result<LoadedModel> {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read model {}", path.display()))?;
        if !PpoModel::is_ppo_file(&bytes) {
            return Ok(LoadedModel::Mlp(Box::new(super::act::load_model(
                path, target,
            )?)));
        }
        let model =
            PpoModel::from_bytes(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        if let Some(t) = target {
            let t = super::parse_target(t)?;
            if model.metadata().target != t {
                anyhow::bail!(
                    "{}: the model is for target {}, not {t} (--target)",
                    path.display(),
                    model.metadata().target
                );
            }
        }
        Ok(LoadedModel::Ppo(Box::new(model)))
    }

    /// The target the model was trained for.
    pub fn target(&self) -> Target {
        match self {
            LoadedModel::Mlp(m) => m.metadata().target,
            LoadedModel::Ppo(m) => m.metadata().target,
        }
    }

    /// The evaluation policy; `sample` draws PPO actions instead of taking the mean (an error for an MLP).
    pub fn eval_policy(&self, sample: bool) -> Result<policy::evaluate::EvalPolicy<'_>> {
        match self {
            LoadedModel::Mlp(_) if sample => {
                anyhow::bail!("--sample needs a PPO model (an MLP policy is deterministic)")
            }
            LoadedModel::Mlp(m) => Ok(policy::evaluate::EvalPolicy::Model(m.as_ref())),
            LoadedModel::Ppo(model) => Ok(policy::evaluate::EvalPolicy::Ppo {
                model: model.as_ref(),
                sample,
            }),
        }
    }

    /// The action for one observation: deterministic, or with `sample` a PPO draw from a ChaCha8 stream of `seed`.
    pub fn act(
        &self,
        observation: &task::Observation,
        sample: bool,
        seed: u64,
    ) -> Result<task::Action> {
        match self {
            LoadedModel::Mlp(_) if sample => {
                anyhow::bail!("--sample needs a PPO model (an MLP policy is deterministic)")
            }
            LoadedModel::Mlp(m) => Ok(m.act(observation)?),
            LoadedModel::Ppo(m) if sample => Ok(m.act_seeded(observation, seed)?),
            LoadedModel::Ppo(m) => Ok(m.act(observation)?),
        }
    }
}
