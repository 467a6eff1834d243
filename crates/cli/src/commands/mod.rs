//! One module per subcommand.

pub mod act;
pub mod bench;
pub mod collect;
pub mod eval;
pub mod export;
pub mod live;
pub mod merge;
pub mod plan;
pub mod plot;
pub mod reproduce;
pub mod sim;
pub mod train;
pub mod train_ppo;

use std::process::ExitCode;

use anyhow::Result;

use crate::args::{Args, Command};
use bedding::config::Config;

/// Loads the configuration (defaults, then `--config`, then global flags) and runs the subcommand.
pub fn dispatch(args: Args) -> Result<ExitCode> {
    let mut config = match &args.config {
        Some(path) => Config::load(path)?,
        None => Config::default(),
    };
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(space) = &args.action_space {
        config.rollout.action_space = space
            .parse()
            .map_err(|e| anyhow::anyhow!("--action-space: {e}"))?;
    }
    if let Some(threads) = args.threads {
        if threads == 0 {
            anyhow::bail!("--threads must be at least 1");
        }
        // Ignore the error of a second initialisation (tests call run() repeatedly in one process).
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global();
    }
    match args.command {
        Command::Sim(sim) => sim::run(config, &sim, args.json),
        Command::Collect(c) => collect::run(config, &c, args.json),
        Command::Merge(m) => merge::run(&m, args.json),
        Command::Train(t) => train_ppo::dispatch(config, &t, args.json),
        Command::Eval(e) => eval::run(config, &e, args.json),
        Command::Act(a) => act::run(config, &a, args.json),
        Command::Plan(p) => plan::run(config, &p, args.json),
        Command::Plot(p) => plot::run(&p, args.json),
        Command::Reproduce(r) => {
            reproduce::run(config, &r, args.config.as_deref(), args.seed, args.json)
        }
        Command::Bench(b) => bench::run(config, &b, args.json),
        Command::Export(x) => export::run(config, &x, args.json),
        Command::Config => {
            print!("{}", config.to_toml());
            Ok(ExitCode::SUCCESS)
        }
    }
}
