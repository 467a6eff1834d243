//! What a reproduction run reports while it works: one event per stage begun, reused or refused. The caller
//! decides how to show them; their `Display` is the line `bedding reproduce` prints on standard error.

use std::fmt;
use std::path::PathBuf;

use human::Target;
use policy::ppo::Preset;

/// One step of the pipeline.
#[derive(Clone, Debug, PartialEq)]
pub enum PipelineEvent {
    /// The run of master seed `seed` begins, into `out` (only when several seeds run).
    SeedStarted {
        /// The master seed.
        seed: u64,
        /// Its output directory.
        out: PathBuf,
    },
    /// Target `index` (from 1) of `count` begins.
    TargetStarted {
        /// Its place in the run, from 1.
        index: usize,
        /// Targets in the run.
        count: usize,
        /// The target.
        target: Target,
    },
    /// The collection begins (or resumes its file).
    Collecting {
        /// Rollouts the file will hold.
        rollouts: u64,
        /// The collection file.
        path: PathBuf,
    },
    /// A warning of the collection file (e.g. a torn last line that is rewritten).
    Warning(String),
    /// The collection was stopped; its file resumes it.
    CollectStopped {
        /// The collection file.
        path: PathBuf,
        /// Rollouts it holds, in whole generations.
        stored_rollouts: u64,
    },
    /// The supervised training begins.
    Training {
        /// The model file.
        path: PathBuf,
    },
    /// Too few rollouts passed the reward filter: the model is trained on the best action of each pose.
    TrainingFallback {
        /// Why the filtered training was refused.
        error: String,
    },
    /// No supervised model was trained.
    NoModel {
        /// Why.
        error: String,
    },
    /// A PPO checkpoint on disk holds more iterations than this budget, so the training starts afresh.
    PpoCheckpointTooLong {
        /// The checkpoint file.
        path: PathBuf,
        /// Iterations it holds.
        iterations: u32,
        /// Iterations of this budget.
        budget_iterations: u32,
    },
    /// A PPO checkpoint on disk cannot be resumed (the message names the file), so the training starts afresh.
    PpoCheckpointUnusable {
        /// Why.
        error: String,
    },
    /// The PPO training of a preset begins, resumes or reuses its finished checkpoint.
    PpoTraining {
        /// The preset.
        preset: Preset,
        /// Training rollouts planned.
        rollouts: u64,
        /// Iterations planned.
        iterations: u32,
        /// Rollouts per iteration.
        rollouts_per_iteration: u32,
        /// Iterations of the checkpoint resumed (all of them: the finished model is reused).
        resume_from: Option<u32>,
        /// The model file.
        path: PathBuf,
    },
    /// The PPO training was stopped; its checkpoint resumes it.
    PpoStopped {
        /// The checkpoint file.
        checkpoint: PathBuf,
        /// Iterations it holds.
        iterations: u32,
        /// Rollouts it holds.
        rollouts: u64,
    },
    /// No PPO model of a preset was trained.
    NoPpoModel {
        /// The preset.
        preset: Preset,
        /// Why.
        error: String,
    },
    /// An evaluation begins, or its report on disk is reused.
    Evaluating {
        /// The policy's name.
        policy: String,
        /// The report's name (`eval-<name>.json`).
        name: String,
        /// Episodes.
        episodes: u32,
        /// The report on disk had the same inputs and is reused.
        reused: bool,
    },
}

impl fmt::Display for PipelineEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PipelineEvent::SeedStarted { seed, out } => {
                write!(f, "seed {seed} -> {}", out.display())
            }
            PipelineEvent::TargetStarted {
                index,
                count,
                target,
            } => write!(f, "[{index}/{count}] {target}"),
            PipelineEvent::Collecting { rollouts, path } => {
                write!(f, "  collect {rollouts} rollouts -> {}", path.display())
            }
            PipelineEvent::Warning(w) => write!(f, "warning: {w}"),
            PipelineEvent::CollectStopped {
                path,
                stored_rollouts,
            } => write!(
                f,
                "{} holds {stored_rollouts} rollouts in whole generations",
                path.display()
            ),
            PipelineEvent::Training { path } => write!(f, "  train -> {}", path.display()),
            PipelineEvent::TrainingFallback { error } => {
                write!(
                    f,
                    "  {error}\n  falling back to the best action of each pose"
                )
            }
            PipelineEvent::NoModel { error } => write!(f, "  no model: {error}"),
            PipelineEvent::PpoCheckpointTooLong {
                path,
                iterations,
                budget_iterations,
            } => write!(
                f,
                "  {} holds {iterations} iterations, more than this budget's {budget_iterations}: training afresh",
                path.display()
            ),
            PipelineEvent::PpoCheckpointUnusable { error } => {
                write!(f, "  {error}: training afresh")
            }
            PipelineEvent::PpoTraining {
                preset,
                rollouts,
                iterations,
                rollouts_per_iteration,
                resume_from,
                path,
            } => write!(
                f,
                "  ppo {preset}: {rollouts} rollouts ({iterations} x {rollouts_per_iteration} per iteration){} -> {}",
                match resume_from {
                    Some(n) if n == iterations => " (finished checkpoint, reused)".to_string(),
                    Some(n) => format!(", resuming at iteration {n}"),
                    None => String::new(),
                },
                path.display()
            ),
            PipelineEvent::PpoStopped {
                checkpoint,
                iterations,
                rollouts,
            } => write!(
                f,
                "{} holds {iterations} iterations ({rollouts} rollouts); the same command resumes it",
                checkpoint.display()
            ),
            PipelineEvent::NoPpoModel { preset, error } => {
                write!(f, "  no PPO {preset} model: {error}")
            }
            PipelineEvent::Evaluating {
                policy,
                name,
                episodes,
                reused,
            } => write!(
                f,
                "  eval {policy} ({name}, {episodes} episodes){}",
                if *reused {
                    " (same inputs as the report on disk, reused)"
                } else {
                    ""
                }
            ),
        }
    }
}
