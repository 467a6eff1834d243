//! Command-line flags.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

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

/// Pose choice for `sim`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PoseArg {
    /// The nominal pose (no joint noise).
    Nominal,
    /// A random pose drawn from the seed.
    Random,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one rollout and print its reward breakdown.
    Sim(SimArgs),
    /// Print the default configuration as TOML.
    Config,
}

/// Flags of `bedding sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// The action gx,gy,rx,ry: grasp and release points in normalised bed units, each in [-1, 1]
    /// (x scales by 0.44 m, y by 1.05 m; head at y = -1).
    #[arg(long, allow_hyphen_values = true, value_name = "GX,GY,RX,RY")]
    pub action: String,
    /// Target body part: a name (lower-legs, right-lower-leg, left-arm, upper-body, lower-body, entire-body, ...),
    /// an alias (legs) or the reference's code 0-15.
    #[arg(long)]
    pub target: Option<String>,
    /// Nominal or seeded random pose.
    #[arg(long, value_enum, default_value_t = PoseArg::Random)]
    pub pose: PoseArg,
    /// Randomise the blanket's drop pose (x +-2 cm, y -25..+5 cm, yaw +-45 deg).
    #[arg(long)]
    pub vary_blanket: bool,
    /// Randomise the body shape (height 1.60-1.85 m).
    #[arg(long)]
    pub vary_body: bool,
    /// XPBD substeps per 10 ms control step (overrides physics.substeps).
    #[arg(long)]
    pub substeps: Option<u32>,
    /// Write a before/after picture of the rollout to this PNG file.
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
}
