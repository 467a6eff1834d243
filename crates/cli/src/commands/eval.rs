//! `bedding eval`: a policy over seeded evaluation poses, as the paper's table (mean F1, mean reward ± std,
//! TP/FP/FN), with the random floor and the CMA-ES oracle ceiling as alternative policies.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use bedding::config::Config;
use bedding::evaluate::{EvalConfig, EvalReport, evaluate, oracle};
use bedding::plan::{PlanBudget, PlanConfig, Planner};
use bedding::policy::{Policy, RandomPolicy};

use super::live::EpisodeStream;
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

/// Which policy `eval` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PolicyArg {
    /// The trained model of --model.
    Model,
    /// Uniform random actions (the floor).
    Random,
    /// CMA-ES per pose at the collection budget (the ceiling).
    Oracle,
    /// The run-time planner on each episode's scene, warm-started at --model's action (or the bed centre), with
    /// --plan-rollouts rollouts.
    Plan,
}

/// Flags of `bedding eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The model file written by `bedding train` (required for --policy model). Repeated: the ensemble of those
    /// supervised models, acting as the mean of their actions (as `reproduce`'s ensemble preset).
    #[arg(long, value_name = "MODEL")]
    pub model: Vec<PathBuf>,
    /// Evaluation episodes (poses), one rollout each for a model.
    #[arg(long, default_value_t = 100)]
    pub episodes: u32,
    /// Randomise the blanket's drop pose.
    #[arg(long)]
    pub vary_blanket: bool,
    /// Randomise the body shape.
    #[arg(long)]
    pub vary_body: bool,
    /// The policy to evaluate.
    #[arg(long, value_enum, default_value_t = PolicyArg::Model)]
    pub policy: PolicyArg,
    /// Target: for a model, refuse it unless trained for this (a conditioned model needs it: the target it is
    /// evaluated on, one of its trained targets); for random and oracle, the target evaluated (default: the
    /// config's).
    #[arg(long)]
    pub target: Option<String>,
    /// Oracle budget per pose, rollouts (counted in whole generations of 8; the collection's 300).
    #[arg(long, default_value_t = 300)]
    pub oracle_rollouts: u32,
    /// Planner budget per episode, rollouts (the warm start included), for --policy plan.
    #[arg(long, default_value_t = bedding::plan::DEFAULT_PLAN_ROLLOUTS)]
    pub plan_rollouts: u32,
    /// Planner initial step size for --policy plan, normalised action units (default: 0.1 with --model, 0.2
    /// without).
    #[arg(long)]
    pub plan_sigma0: Option<f64>,
    /// Planner CMA-ES population for --policy plan, candidates per generation (the collection's 8).
    #[arg(long, default_value_t = bedding::plan::DEFAULT_PLAN_POPULATION)]
    pub plan_population: u32,
    /// For --policy plan: also try the warm start's mirror image across the bed's centre line and search from the
    /// better of the two (one rollout of the budget).
    #[arg(long)]
    pub plan_mirror_start: bool,
    /// For --policy plan: when half the budget (or CMA-ES by itself) ends with no rollout of positive reward, restart
    /// the search at the collection's start (x0 0.5, sigma0 0.2) for the rest.
    #[arg(long)]
    pub plan_cold_restart: bool,
    /// For a PPO model, sample the action (as the reference's RLlib evaluation) instead of the mean.
    #[arg(long)]
    pub sample: bool,
    /// Write a Foxglove MCAP replay of the first `--mcap-episodes` episodes: FILE for one episode, FILE with
    /// `-ep<K>` before the extension for several.
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// How many episodes `--mcap` records (default: 1).
    #[arg(long, default_value_t = 1)]
    pub mcap_episodes: u32,
    /// The live view: episodes stream to the Foxglove app as they finish (`--live`, `--live-wait`).
    #[command(flatten)]
    pub live: super::live::LiveFlags,
}

/// Runs `bedding eval`.
pub fn run(mut config: Config, args: &EvalArgs, json_output: bool) -> Result<ExitCode> {
    config.validate()?;
    let eval_config = EvalConfig {
        episodes: args.episodes,
        vary_blanket: args.vary_blanket,
        vary_body: args.vary_body,
    };
    eval_config
        .validate()
        .map_err(|e| anyhow::anyhow!("--episodes: {e}"))?;
    if args.sample && args.policy != PolicyArg::Model {
        anyhow::bail!("--sample needs --policy model with a PPO model");
    }
    let plan_config = (args.policy == PolicyArg::Plan)
        .then(|| {
            let mut c = PlanConfig::new(
                PlanBudget::Rollouts(args.plan_rollouts),
                !args.model.is_empty(),
            );
            if let Some(s) = args.plan_sigma0 {
                c.sigma0 = s;
            }
            c.population = args.plan_population;
            c.mirror_start = args.plan_mirror_start;
            c.cold_restart = args.plan_cold_restart;
            c.validate()
                .map_err(|e| anyhow::anyhow!("{}", e.to_string().replacen("--", "--plan-", 1)))
                .map(|()| c)
        })
        .transpose()?;
    let models: Vec<&std::path::Path> = args.model.iter().map(PathBuf::as_path).collect();
    let load = |sample: bool| {
        super::act::load_all(
            &models,
            args.target.as_deref(),
            sample,
            Some(config.rollout.action_space),
        )
    };
    let policy: Box<dyn Policy> = match (args.policy, models.is_empty()) {
        (PolicyArg::Model, true) => {
            anyhow::bail!(bedding::messages::MODEL_POLICY_NEEDS_A_MODEL)
        }
        (PolicyArg::Model, false) => load(args.sample)?,
        (PolicyArg::Plan, no_model) => {
            let warm_start = (!no_model).then(|| load(false)).transpose()?;
            if warm_start.is_none()
                && let Some(t) = &args.target
            {
                config.target = bedding::messages::parse_target(t)?;
            }
            Box::new(Planner {
                warm_start,
                config: plan_config.expect("built for --policy plan"),
            })
        }
        (_, false) => anyhow::bail!("--model is only used with --policy model or plan"),
        (kind, true) => {
            if let Some(t) = &args.target {
                config.target = bedding::messages::parse_target(t)?;
            }
            if kind == PolicyArg::Oracle {
                // The configured `[collect]` with the flag's budget: the same oracle as the pipeline's.
                Box::new(
                    oracle(&config.collect, args.oracle_rollouts)
                        .map_err(|e| anyhow::anyhow!("--oracle-rollouts: {e}"))?,
                )
            } else {
                Box::new(RandomPolicy {
                    space: config.rollout.action_space,
                })
            }
        }
    };
    // A conditioned model serves several targets: it is evaluated on --target (which its loader required).
    let requested = args
        .target
        .as_deref()
        .map(bedding::messages::parse_target)
        .transpose()?;
    let target = policy.target().or(requested).unwrap_or(config.target);
    if let Some(path) = &args.mcap {
        // Fail before evaluating, not after.
        bedding::io::check_parent_dir(path)?;
        if args.mcap_episodes == 0 || args.mcap_episodes > args.episodes {
            anyhow::bail!(
                "--mcap-episodes must be between 1 and --episodes ({}), got {}",
                args.episodes,
                args.mcap_episodes
            );
        }
    }
    let spec = task::SceneSpec {
        vary_blanket: eval_config.vary_blanket,
        vary_body: eval_config.vary_body,
        ..task::SceneSpec::new(target)
    };
    let stream = args
        .live
        .start()?
        .map(|live| EpisodeStream::start(live, config.task(), spec));
    let bar = if json_output {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(args.episodes as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} episodes, eta {eta}")
            .expect("valid template"),
    );
    bar.set_prefix(format!("eval {}", policy.name()));
    let t0 = Instant::now();
    let report = evaluate(
        &config.task(),
        target,
        policy.as_ref(),
        &eval_config,
        config.seed,
        &|episode| {
            bar.inc(1);
            if let Some(s) = &stream {
                s.offer(episode);
            }
        },
    )?;
    bar.finish_and_clear();
    if let Some(s) = stream {
        let streamed = s.finish()?;
        eprintln!(
            "live view: streamed {streamed} of {} episodes (the newest as each was finished)",
            args.episodes
        );
    }
    let seconds = t0.elapsed().as_secs_f64();
    if let Some(path) = &args.mcap {
        write_replays(&config, spec, &report, path, args.mcap_episodes)?;
    }
    if json_output {
        let mut v = serde_json::to_value(&report.summary)?;
        // No model: null; one: its path; an ensemble: its members' paths (as reproduce's reports).
        let shown: Vec<String> = args.model.iter().map(|p| p.display().to_string()).collect();
        v["model"] = match shown.as_slice() {
            [] => serde_json::Value::Null,
            [one] => json!(one),
            many => json!(many),
        };
        v["episode_results"] = serde_json::to_value(&report.episodes)?;
        v["timing"] = json!({ "seconds": seconds });
        if let Some(c) = &plan_config {
            v["plan"] = json!({
                "budget": c.budget,
                "population": c.population,
                "sigma0": c.sigma0,
                "mirror_start": c.mirror_start,
                "cold_restart": c.cold_restart,
            });
        }
        println!("{v}");
    } else {
        print!(
            "{}",
            table(
                &report,
                (!args.model.is_empty()).then(|| {
                    args.model
                        .iter()
                        .map(|p| p.display().to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                })
            )
        );
        println!("  wall time          {seconds:.1} s");
    }
    Ok(ExitCode::SUCCESS)
}

/// Re-simulates the first `n` episodes (rollouts are deterministic, so each replay is the evaluated episode) and
/// writes one MCAP replay per episode.
fn write_replays(
    config: &Config,
    spec: task::SceneSpec,
    report: &EvalReport,
    path: &std::path::Path,
    n: u32,
) -> Result<()> {
    for e in report.episodes.iter().take(n as usize) {
        let file = if n == 1 {
            path.to_path_buf()
        } else {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let ext = path
                .extension()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mcap".into());
            path.with_file_name(format!("{stem}-ep{}.{ext}", e.episode))
        };
        let scene = task::Scene::build(&config.task(), spec, e.pose_seed)?;
        let action = task::Action::try_from(e.action.clone())?;
        let (_, replay) = viz::replay::record_rollout(&scene, &action)?;
        bedding::io::write_file(&file, &replay.mcap)?;
    }
    Ok(())
}

/// The human table (everything but the wall time, so equal seeds give equal tables).
fn table(report: &EvalReport, model: Option<String>) -> String {
    let s = &report.summary;
    let conditions = match (s.vary_blanket, s.vary_body) {
        (false, false) => "original conditions",
        (true, false) => "varied blanket",
        (false, true) => "varied body",
        (true, true) => "varied blanket and body",
    };
    let source = model.map(|m| format!(" ({m})")).unwrap_or_default();
    let n = s.episodes;
    format!(
        "eval policy {}{source}, target {}, {n} episodes, seed {}, {conditions}\n\
         \x20 mean F1            {:.3}\n\
         \x20 mean reward        {:.2} +- {:.2} (population std)\n\
         \x20 mean TP / FP / FN  {:.1} / {:.1} / {:.1}\n\
         \x20 clipped grasps     {} of {n}\n\
         \x20 diverged rollouts  {} of {n}\n\
         \x20 rollouts           {}\n",
        s.policy,
        s.target,
        s.seed,
        s.mean_f1,
        s.mean_reward,
        s.std_reward,
        s.mean_tp,
        s.mean_fp,
        s.mean_fn,
        s.clipped,
        s.diverged,
        s.rollouts
    )
}
