//! Command-line flags.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::commands::sim::SimArgs;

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

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one rollout and print its reward breakdown.
    Sim(SimArgs),
    /// Print the default configuration as TOML.
    Config,
}
