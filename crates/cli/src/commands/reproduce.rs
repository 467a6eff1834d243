//! `bedding reproduce`: the flags of [`bedding::pipeline::reproduce`], the paper's whole pipeline for each of its
//! six targets (collect, train the supervised and the PPO policies, evaluate them beside the random floor and
//! the oracle, write `DIR/RESULTS.md`, `results.json` and the pictures). This adapter turns the flags into a
//! [`ReproduceJob`], SIGINT/SIGTERM into the stop token, the pipeline's events into standard-error lines, and
//! prints the summary table (or `--json`); a stopped run exits 130 or 143 and the same command resumes it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use bedding::config::Config;
use bedding::pipeline::budget::{Budget, BudgetRequest, parse_ppo_presets};
use bedding::pipeline::paper::{paper_ppo_row, paper_row};
use bedding::pipeline::results::ppo_of;
use bedding::pipeline::supervised_presets::parse_supervised_presets;
use bedding::pipeline::{PpoSeeds, ReproduceEnd, ReproduceJob, reproduce};
use bedding::report::markdown::f1_cell;
use human::Target;
use serde_json::json;

use crate::signals::StopFlags;

/// Flags of `bedding reproduce`.
#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// Targets, comma-separated (default: the paper's six: right-lower-leg, left-arm, lower-legs, upper-body,
    /// lower-body, entire-body).
    #[arg(long, value_delimiter = ',')]
    pub targets: Vec<String>,
    /// A smoke run of a few minutes: 150 collection rollouts per target (at most 32 per pose), 32 PPO training
    /// rollouts per preset, 10 evaluation episodes, 3 oracle episodes of at most 64 rollouts (the physics stays the
    /// default).
    #[arg(long)]
    pub quick: bool,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub out: PathBuf,
    /// Collection rollouts per target (overrides the budget: 5000, or 150 with --quick).
    #[arg(long)]
    pub collect_rollouts: Option<u64>,
    /// Evaluation episodes of the model and the random floor per condition (100, or 10 with --quick).
    #[arg(long)]
    pub episodes: Option<u32>,
    /// Oracle episodes (20, or 3 with --quick).
    #[arg(long)]
    pub oracle_episodes: Option<u32>,
    /// Oracle rollouts per episode (the config's collect.max_rollouts_per_pose, or at most 64 with --quick).
    #[arg(long)]
    pub oracle_rollouts: Option<u32>,
    /// Train on rollouts whose reward is strictly above this (the paper: 90).
    #[arg(long, default_value_t = 90.0, allow_hyphen_values = true)]
    pub min_reward: f32,
    /// Supervised presets trained and evaluated per target beside the paper's protocol, on the same collection,
    /// comma-separated: all-poses, ensemble, or none (docs/NETWORKS.md 4.1).
    #[arg(long, value_delimiter = ',', default_values = ["all-poses", "ensemble"])]
    pub supervised_presets: Vec<String>,
    /// PPO presets trained and evaluated per target, comma-separated: paper, tuned, or none to skip PPO.
    #[arg(long, value_delimiter = ',', default_values = ["paper", "tuned"])]
    pub ppo_presets: Vec<String>,
    /// PPO training rollouts per target and preset, rounded up to whole iterations of 32 (5000, or 32 with
    /// --quick).
    #[arg(long)]
    pub ppo_rollouts: Option<u64>,
    /// Run the whole pipeline with N master seeds, the seed and the N - 1 after it: the first into --out, seed S
    /// into OUT/seed-S, and the spread over all of them at the end of OUT/RESULTS.md.
    #[arg(long, default_value_t = 1)]
    pub seeds: u64,
    /// With --seeds: which seeds train PPO, all or first (the first only; the further seeds run the supervised
    /// pipeline, the random floor and the oracle, and the spread's PPO columns hold the first seed's value).
    #[arg(long, value_name = "WHICH", default_value = "all")]
    pub seeds_ppo: String,
}

/// The budget the flags ask for, before the config's defaults fill it in.
pub fn budget_request(args: &ReproduceArgs) -> Result<BudgetRequest> {
    Ok(BudgetRequest {
        quick: args.quick,
        collect_rollouts: args.collect_rollouts,
        episodes: args.episodes,
        oracle_episodes: args.oracle_episodes,
        oracle_rollouts: args.oracle_rollouts,
        min_reward: args.min_reward,
        supervised_presets: parse_supervised_presets(&args.supervised_presets)?,
        ppo_presets: parse_ppo_presets(&args.ppo_presets)?,
        ppo_rollouts: args.ppo_rollouts,
    })
}

/// The command line that regenerates this run (`--action-space` named when the run's space is not `pull`).
pub fn command_line(
    args: &ReproduceArgs,
    config: Option<&Path>,
    seed: Option<u64>,
    action_space: task::ActionSpace,
) -> String {
    let mut c = String::from("bedding");
    if let Some(p) = config {
        let _ = write!(c, " --config {}", p.display());
    }
    if let Some(s) = seed {
        let _ = write!(c, " --seed {s}");
    }
    if !action_space.is_pull() {
        let _ = write!(c, " --action-space {action_space}");
    }
    c += " reproduce";
    if !args.targets.is_empty() {
        let _ = write!(c, " --targets {}", args.targets.join(","));
    }
    if args.quick {
        c += " --quick";
    }
    if let Some(n) = args.collect_rollouts {
        let _ = write!(c, " --collect-rollouts {n}");
    }
    if let Some(n) = args.episodes {
        let _ = write!(c, " --episodes {n}");
    }
    if let Some(n) = args.oracle_episodes {
        let _ = write!(c, " --oracle-episodes {n}");
    }
    if let Some(n) = args.oracle_rollouts {
        let _ = write!(c, " --oracle-rollouts {n}");
    }
    if args.min_reward != 90.0 {
        let _ = write!(c, " --min-reward {}", args.min_reward);
    }
    if args.supervised_presets != ["all-poses", "ensemble"] {
        let _ = write!(
            c,
            " --supervised-presets {}",
            args.supervised_presets.join(",")
        );
    }
    if args.ppo_presets != ["paper", "tuned"] {
        let _ = write!(c, " --ppo-presets {}", args.ppo_presets.join(","));
    }
    if let Some(n) = args.ppo_rollouts {
        let _ = write!(c, " --ppo-rollouts {n}");
    }
    if args.seeds != 1 {
        let _ = write!(c, " --seeds {}", args.seeds);
    }
    if args.seeds_ppo != "all" {
        let _ = write!(c, " --seeds-ppo {}", args.seeds_ppo);
    }
    let _ = write!(c, " --out {}", args.out.display());
    c
}

/// Runs `bedding reproduce`.
pub fn run(
    config: Config,
    args: &ReproduceArgs,
    config_path: Option<&Path>,
    seed: Option<u64>,
    json_output: bool,
) -> Result<ExitCode> {
    config.validate()?;
    config.collect.validate()?;
    let targets: Vec<Target> = if args.targets.is_empty() {
        Target::PAPER.to_vec()
    } else {
        args.targets
            .iter()
            .map(|t| {
                bedding::messages::parse_target(t).map_err(|e| anyhow::anyhow!("--targets: {e}"))
            })
            .collect::<Result<_>>()?
    };
    let budget = Budget::new(&budget_request(args)?, &config.collect)?;
    if args.seeds == 0 {
        anyhow::bail!("--seeds must be at least 1");
    }
    let seeds = (0..args.seeds)
        .map(|k| config.seed.checked_add(k))
        .collect::<Option<Vec<u64>>>()
        .ok_or_else(|| anyhow::anyhow!("--seeds {}: the seeds pass 2^64", args.seeds))?;
    let ppo_seeds = PpoSeeds::parse(&args.seeds_ppo)?;
    let command = command_line(args, config_path, seed, config.rollout.action_space);
    let job = ReproduceJob {
        config,
        targets,
        budget,
        out: args.out.clone(),
        command,
        seeds,
        ppo_seeds,
    };
    let stop = StopFlags::register()?;
    let (results, total_s, results_md) =
        match reproduce(&job, stop.token(), |event| eprintln!("{event}"))? {
            ReproduceEnd::Finished {
                results,
                wall_s,
                results_md,
            } => (results, wall_s, results_md),
            ReproduceEnd::Stopped { target } => {
                let signal = stop.raised().unwrap_or(crate::signals::Interrupted {
                    signal: "SIGINT",
                    exit_code: 130,
                });
                eprintln!(
                    "{signal}: reproduce stopped at {target}; the same command resumes it ({})",
                    job.command
                );
                return Ok(ExitCode::from(signal.exit_code));
            }
        };
    let (budget, command) = (&job.budget, &job.command);
    if json_output {
        let v = json!({
            "results": results_md.display().to_string(),
            "command": command,
            "budget": budget,
            "targets": results,
            "wall_s": total_s,
        });
        println!("{v}");
    } else {
        println!("wrote {}", results_md.display());
        let ppo_heads: String = budget
            .ppo_presets
            .iter()
            .map(|p| format!("  {:>9}", format!("PPO {p}")))
            .collect();
        let paper_ppo_head = if budget.ppo_presets.is_empty() {
            ""
        } else {
            "  paper PPO"
        };
        println!(
            "target            paper F1  ours F1{paper_ppo_head}{ppo_heads}  random F1  oracle F1"
        );
        for r in &results {
            let mut ppo_cells = String::new();
            if !budget.ppo_presets.is_empty() {
                let paper = paper_ppo_row(r.target).map_or("-".into(), |p| format!("{:.2}", p.0));
                let _ = write!(ppo_cells, "  {paper:>9}");
                for &p in &budget.ppo_presets {
                    let cell = f1_cell(&ppo_of(r, p).and_then(|x| x.original.clone()));
                    let _ = write!(ppo_cells, "  {cell:>9}");
                }
            }
            println!(
                "{:<17} {:>8}  {:>7}{ppo_cells}  {:>9.2}  {:>9.2}",
                r.target.to_string(),
                paper_row(r.target).map_or("-".into(), |p| format!("{:.2}", p.0)),
                f1_cell(&r.original),
                r.random.mean_f1,
                r.oracle.mean_f1
            );
        }
        println!("wall time {total_s:.1} s");
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(quick: bool) -> ReproduceArgs {
        ReproduceArgs {
            targets: vec![],
            quick,
            out: PathBuf::from("results"),
            collect_rollouts: None,
            episodes: None,
            oracle_episodes: None,
            oracle_rollouts: None,
            min_reward: 90.0,
            supervised_presets: vec!["all-poses".into(), "ensemble".into()],
            ppo_presets: vec!["paper".into(), "tuned".into()],
            ppo_rollouts: None,
            seeds: 1,
            seeds_ppo: "all".into(),
        }
    }

    #[test]
    fn the_command_line_names_every_flag_that_changes_the_result() {
        let a = ReproduceArgs {
            targets: vec!["left-arm".into(), "upper-body".into()],
            oracle_episodes: Some(4),
            min_reward: 50.0,
            supervised_presets: vec!["none".into()],
            ppo_presets: vec!["tuned".into()],
            ppo_rollouts: Some(96),
            seeds: 3,
            seeds_ppo: "first".into(),
            ..args(true)
        };
        assert_eq!(
            command_line(
                &a,
                Some(Path::new("c.toml")),
                Some(7),
                task::ActionSpace::Pull
            ),
            "bedding --config c.toml --seed 7 reproduce --targets left-arm,upper-body --quick \
             --oracle-episodes 4 --min-reward 50 --supervised-presets none --ppo-presets tuned --ppo-rollouts 96 \
             --seeds 3 --seeds-ppo first --out results"
        );
        assert_eq!(
            command_line(&args(false), None, None, task::ActionSpace::Pull),
            "bedding reproduce --out results"
        );
        assert_eq!(
            command_line(&args(false), None, None, task::ActionSpace::TwoPulls),
            "bedding --action-space two-pulls reproduce --out results"
        );
    }
}
