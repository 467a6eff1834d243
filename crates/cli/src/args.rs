//! Command-line flags.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::commands::act::ActArgs;
use crate::commands::bench::BenchArgs;
use crate::commands::collect::CollectArgs;
use crate::commands::eval::EvalArgs;
use crate::commands::export::ExportArgs;
use crate::commands::merge::MergeArgs;
use crate::commands::plan::PlanArgs;
use crate::commands::plot::PlotArgs;
use crate::commands::reproduce::ReproduceArgs;
use crate::commands::sim::SimArgs;
use crate::commands::train_ppo::TrainCli;

/// bedding: simulate and learn robotic blanket uncovering (a re-implementation of "Bodies Uncovered", RA-L 2022).
#[derive(Debug, Parser)]
#[command(name = "bedding", version, about, long_about = None)]
pub struct Args {
    /// TOML configuration file applied over the built-in defaults (see `bedding config`).
    #[arg(long, global = true, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Master seed (overrides the config's `seed`).
    #[arg(long, global = true)]
    pub seed: Option<u64>,
    /// Action space (overrides the config's `rollout.action_space`): pull (gx,gy,rx,ry; the paper's), via-point
    /// (gx,gy,vx,vy,rx,ry: through a via point) or two-pulls (two pulls in sequence, 8 numbers); docs/ACTIONS.md.
    #[arg(long, global = true, value_name = "SPACE")]
    pub action_space: Option<String>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// Machine-readable JSON on stdout instead of the human summary.
    #[arg(long, global = true)]
    pub json: bool,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one rollout and print its reward breakdown.
    Sim(SimArgs),
    /// Print the configuration as TOML: the built-in defaults with `--config` and `--seed` applied.
    Config,
    /// Collect CMA-ES rollouts over random poses (the paper's self-supervised data), crash-safe and resumable.
    Collect(CollectArgs),
    /// Join the shard files of one collection plan in pose order.
    Merge(MergeArgs),
    /// Train the supervised policy (12-32-32-4 MLP) on a collection file, or PPO (--algo ppo) on fresh poses;
    /// writes a .safetensors model.
    Train(TrainCli),
    /// Evaluate a model (or the random floor or the CMA-ES oracle) over seeded poses.
    Eval(EvalArgs),
    /// A model's grasp and release points in metres for one observed pose (for a real robot).
    Act(ActArgs),
    /// Plan one episode at run time: CMA-ES over the simulated scene of an observed pose (a pose file or the seed),
    /// warm-started at a model's action; prints the best action and its predicted outcome.
    Plan(PlanArgs),
    /// Draw a PNG figure of a collection (.jsonl), a training log (.csv) or an eval report (eval --json).
    Plot(PlotArgs),
    /// The paper's pipeline for its six targets (collect, train, evaluate with bounds) into DIR/RESULTS.md.
    Reproduce(ReproduceArgs),
    /// Time scene, rollout, step, substep, coverage, throughput and resolution cost on this machine (medians).
    Bench(BenchArgs),
    /// Write the bench scene (mattress, capsules, blanket, body points, actions) as JSON and OBJ for peer simulators.
    Export(ExportArgs),
}
