//! `bedding collect`: the paper's self-supervised CMA-ES data collection into a crash-safe JSON Lines file.
//!
//! The protocol, the budget rule and the shard rule are documented in `policy::collect`; in short:
//! `--rollouts B` collects the first ⌊B/λ⌋ generations in pose order (the last pose may be cut at a generation
//! boundary); `--poses P` collects poses 0..P, each to its own stop, and is the only plan that can be sharded
//! (`--shard K/N` takes poses K, K+N, ...; `bedding merge` of all N shards equals the unsharded file).
//!
//! SIGINT (Ctrl-C) or SIGTERM stops the run after the generation in progress is written: the file holds whole
//! generations, a one-line message on stderr says how to resume, and the exit code is 130 (SIGINT) or 143
//! (SIGTERM). A second signal of the same kind exits at once with that code (`--resume` drops a torn last line).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Result;
use bedding::collect::{
    CollectEnd, CollectJob, CollectProgress, CollectRequest, Limit, Plan, collect_to_file,
};
use bedding::config::Config;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;

use crate::signals::StopFlags;

/// Flags of `bedding collect`.
#[derive(Debug, clap::Args)]
pub struct CollectArgs {
    /// Target body part (name, alias or code 0-15; default: the config's `target`).
    #[arg(long)]
    pub target: Option<String>,
    /// Rollout budget B: the first floor(B / population) generations in pose order (default: 5000).
    #[arg(long, conflicts_with = "poses")]
    pub rollouts: Option<u64>,
    /// Collect poses 0..P instead, each to its own stop (the plan that `--shard` splits exactly).
    #[arg(long)]
    pub poses: Option<u64>,
    /// Output file (default: collect-<target>-seed<S>.jsonl, or ...-shard<K>of<N>.jsonl).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted file of the same plan (a missing file starts afresh).
    #[arg(long)]
    pub resume: bool,
    /// Randomise the blanket's drop pose.
    #[arg(long)]
    pub vary_blanket: bool,
    /// Randomise the body shape.
    #[arg(long)]
    pub vary_body: bool,
    /// Collect shard K of N (0-based): poses K, K+N, K+2N, ...; needs --poses.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Start each pose's CMA-ES at this model's action for the pose (a supervised or PPO model file of the same
    /// target and action space) instead of `collect.x0`; not with --shard.
    #[arg(long, value_name = "MODEL")]
    pub warm_start: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The collection job of the flags over `config` (target, plan, output path), validated.
pub(crate) fn job(config: Config, args: &CollectArgs) -> Result<CollectJob> {
    CollectRequest {
        target: args.target.clone(),
        rollouts: args.rollouts,
        poses: args.poses,
        out: args.out.clone(),
        resume: args.resume,
        vary_blanket: args.vary_blanket,
        vary_body: args.vary_body,
        shard: args.shard.clone(),
        warm_start: args.warm_start.clone(),
    }
    .into_job(config)
}

/// Runs `bedding collect`.
pub fn run(config: Config, args: &CollectArgs, json_output: bool) -> Result<ExitCode> {
    let job = job(config, args)?;
    let (config, plan, out) = (&job.config, job.plan(), &job.out);
    let stop = StopFlags::register()?;
    let mut progress: Option<ProgressBar> = None;
    let t0 = Instant::now();
    let end = collect_to_file(&job, stop.token(), |p| match p {
        CollectProgress::Opened {
            stored_rollouts,
            warnings,
        } => {
            for w in warnings {
                eprintln!("warning: {w}");
            }
            progress = progress_bar(args.quiet, &plan, config, stored_rollouts);
        }
        CollectProgress::Generation(g) => {
            if let Some(pb) = &progress {
                match plan.limit {
                    Limit::Rollouts(_) => pb.set_position(g.rollouts_done),
                    Limit::Poses(_) => pb.set_position(
                        g.poses_begun.saturating_sub(1) + g.pose.stop.is_some() as u64,
                    ),
                }
                pb.set_message(format!(
                    "pose {} best {:.1} ({} rollouts)",
                    g.pose.pose, g.pose.best_reward, g.rollouts_done
                ));
            }
        }
    });
    let wall = t0.elapsed();
    if let Some(pb) = &progress {
        pb.finish_and_clear();
    }
    let summary = match end? {
        CollectEnd::Finished(s) => s,
        CollectEnd::Stopped { stored_rollouts } => {
            let signal = stop.raised().unwrap_or(crate::signals::Interrupted {
                signal: "SIGINT",
                exit_code: 130,
            });
            eprintln!(
                "{signal}: {} holds {stored_rollouts} rollouts in whole generations; run the same command with --resume to continue",
                out.display()
            );
            return Ok(ExitCode::from(signal.exit_code));
        }
    };
    let shard = job.shard;
    let rate = summary.rollouts_simulated as f64 / wall.as_secs_f64().max(1e-9);
    let median = summary.median_best_reward();
    if json_output {
        let v = json!({
            "out": out.display().to_string(),
            "target": config.target,
            "seed": config.seed,
            "shard": [shard.index, shard.count],
            "poses": summary.poses.len(),
            "solved_fraction": summary.solved_fraction(),
            "reward_threshold": config.collect.reward_threshold,
            "median_best_reward": median,
            "rollouts": summary.rollouts,
            "rollouts_simulated": summary.rollouts_simulated,
            "rollouts_per_s": rate,
            "wall_s": wall.as_secs_f64(),
        });
        println!("{v}");
    } else {
        println!("wrote {}", out.display());
        println!("poses               {}", summary.poses.len());
        println!(
            "reached {:<11} {:.1} % of poses",
            config.collect.reward_threshold,
            100.0 * summary.solved_fraction()
        );
        println!(
            "median best reward  {}",
            median.map_or("-".into(), |m| format!("{m:.1}"))
        );
        println!(
            "rollouts            {} ({} simulated now)",
            summary.rollouts, summary.rollouts_simulated
        );
        println!("rollouts per second {rate:.2}");
        println!("wall time           {:.1} s", wall.as_secs_f64());
    }
    Ok(ExitCode::SUCCESS)
}

/// A progress bar on stderr when it is a terminal and not `--quiet`: rollouts done / budget (or poses done /
/// poses for a pose-count plan), ETA, current pose and its best reward.
fn progress_bar(
    quiet: bool,
    plan: &Plan,
    config: &Config,
    stored_rollouts: u64,
) -> Option<ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let (len, unit) = match plan.limit {
        Limit::Rollouts(_) => (
            plan.generation_budget(&config.collect).unwrap_or(0) * config.collect.population as u64,
            "rollouts",
        ),
        Limit::Poses(_) => (plan.shard_pose_count().unwrap_or(0), "poses"),
    };
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template(&format!(
        "{{bar:30}} {{pos}}/{{len}} {unit}  eta {{eta}}  {{msg}}"
    ))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    if matches!(plan.limit, Limit::Rollouts(_)) {
        pb.set_position(stored_rollouts);
    }
    pb.enable_steady_tick(Duration::from_millis(500));
    Some(pb)
}
