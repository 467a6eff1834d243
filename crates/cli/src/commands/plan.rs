//! `bedding plan`: the run-time planner on one observed person (a pose file or a seed): CMA-ES over the simulator,
//! warm-started at a policy's action, printing the best action found and its predicted outcome beside the warm
//! start's (`bedding::plan`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use bedding::config::Config;
use bedding::plan::{DEFAULT_PLAN_ROLLOUTS, PlanBudget, PlanConfig, PlanResult, Planner, plan};
use bedding::policy::Played;
use bedding::pose_file::PoseFile;
use bedding::stop::StopToken;
use serde_json::json;
use task::{Action, Scene, SceneSpec};

/// Flags of `bedding plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// The policy whose action is the warm start: a model file of either learner (`bedding train`); without it the
    /// search starts at the bed centre.
    #[arg(long, value_name = "MODEL")]
    pub model: Option<PathBuf>,
    /// The observed person (joint angles and body shape, docs/POSE.md); without it the pose drawn from --seed.
    /// The blanket drop is drawn from --seed either way.
    #[arg(long, value_name = "FILE")]
    pub pose_file: Option<PathBuf>,
    /// Target: for a model, refuse it unless trained for this; without one, the target planned for (default: the
    /// config's).
    #[arg(long)]
    pub target: Option<String>,
    /// Randomise the blanket's drop pose (drawn from --seed).
    #[arg(long)]
    pub vary_blanket: bool,
    /// Rollout budget, the warm start included (deterministic).
    #[arg(long, conflicts_with = "seconds")]
    pub rollouts: Option<u32>,
    /// Wall-clock budget in seconds instead of --rollouts: whole generations while the next is expected to end in
    /// time. NOT deterministic (the result depends on the machine's speed and load).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// CMA-ES initial step size, normalised action units (default: 0.1 with --model, 0.2 without).
    #[arg(long)]
    pub sigma0: Option<f64>,
    /// CMA-ES population, rollouts per generation (run in parallel).
    #[arg(long, default_value_t = bedding::plan::DEFAULT_PLAN_POPULATION)]
    pub population: u32,
    /// Also try the warm start's mirror image across the bed's centre line and search from the better of the two
    /// (one rollout of the budget).
    #[arg(long)]
    pub mirror_start: bool,
    /// When half the budget (or CMA-ES by itself) ends with no rollout of positive reward, restart the search at the
    /// collection's start (x0 0.5, sigma0 0.2) for the rest.
    #[arg(long)]
    pub cold_restart: bool,
}

/// The planner settings of the flags.
fn plan_config(args: &PlanArgs) -> Result<PlanConfig> {
    let budget = match args.seconds {
        Some(s) => PlanBudget::Seconds(s),
        None => PlanBudget::Rollouts(args.rollouts.unwrap_or(DEFAULT_PLAN_ROLLOUTS)),
    };
    let mut c = PlanConfig::new(budget, args.model.is_some());
    c.population = args.population;
    c.mirror_start = args.mirror_start;
    c.cold_restart = args.cold_restart;
    if let Some(s) = args.sigma0 {
        c.sigma0 = s;
    }
    c.validate()?;
    Ok(c)
}

/// Runs `bedding plan`.
pub fn run(mut config: Config, args: &PlanArgs, json_output: bool) -> Result<ExitCode> {
    config.validate()?;
    let plan_config = plan_config(args)?;
    let warm_policy = match &args.model {
        Some(path) => Some(super::act::load(
            path,
            args.target.as_deref(),
            false,
            Some(config.rollout.action_space),
        )?),
        None => None,
    };
    if warm_policy.is_none()
        && let Some(t) = &args.target
    {
        config.target = bedding::messages::parse_target(t)?;
    }
    let person = args.pose_file.as_deref().map(PoseFile::read).transpose()?;
    let planner = Planner {
        warm_start: warm_policy,
        config: plan_config,
    };
    let target = bedding::policy::Policy::target(&planner).unwrap_or(config.target);
    let spec = SceneSpec {
        vary_blanket: args.vary_blanket,
        ..SceneSpec::new(target)
    };
    let task = config.task();
    let t0 = Instant::now();
    let scene = match &person {
        Some(p) => p.scene(&task, spec, config.seed)?,
        None => Scene::build(&task, spec, config.seed)?,
    };
    let scene_s = t0.elapsed().as_secs_f64();
    let warm =
        planner.warm_start_action(&scene.observation, config.seed, config.rollout.action_space)?;
    let t1 = Instant::now();
    let result = plan(&scene, &warm, &plan_config, config.seed, &StopToken::new())?;
    let plan_s = t1.elapsed().as_secs_f64();
    let budget = match plan_config.budget {
        PlanBudget::Rollouts(n) => json!({ "rollouts": n }),
        PlanBudget::Seconds(s) => json!({ "seconds": s }),
    };
    if json_output {
        let v = json!({
            "target": target,
            "seed": config.seed,
            "pose_file": args.pose_file.as_ref().map(|p| p.display().to_string()),
            "model": args.model.as_ref().map(|p| p.display().to_string()),
            "vary_blanket": args.vary_blanket,
            "observation": scene.observation.0,
            "budget": budget,
            "deterministic": matches!(plan_config.budget, PlanBudget::Rollouts(_)),
            "population": plan_config.population,
            "sigma0": plan_config.sigma0,
            "mirror_start": plan_config.mirror_start,
            "cold_restart": plan_config.cold_restart,
            "best": played_json(&result.best, &config),
            "warm_start": played_json(&result.warm_start, &config),
            "best_rollout": result.best_rollout,
            "rollouts": result.rollouts,
            "generations": result.generations,
            "stop": result.stop,
            "timing": { "scene_s": scene_s, "plan_s": plan_s },
        });
        println!("{v}");
    } else {
        print!("{}", text(args, &config, target, &result, plan_config));
        println!("  time     scene {scene_s:.2} s, plan {plan_s:.2} s");
    }
    Ok(ExitCode::SUCCESS)
}

fn played_json(p: &Played, config: &Config) -> serde_json::Value {
    let a = Action::try_from(p.action.clone()).expect("a simulated action is valid");
    let c = &p.counts;
    json!({
        "action": p.action,
        "grasp_m": a.grasp_m(&config.bed),
        "release_m": a.release_m(&config.bed),
        "reward": p.reward,
        "f1": p.metrics.f1,
        "tp": p.metrics.tp,
        "fp": p.metrics.fp,
        "fn": p.metrics.fn_,
        "counts": c,
        "clipped": p.clipped,
        "diverged": p.diverged,
    })
}

fn text(
    args: &PlanArgs,
    config: &Config,
    target: human::Target,
    r: &PlanResult,
    c: PlanConfig,
) -> String {
    let person = match &args.pose_file {
        Some(p) => format!("pose file {}", p.display()),
        None => format!("pose of seed {}", config.seed),
    };
    let start = match &args.model {
        Some(m) => format!("warm start {}", m.display()),
        None => "start at the bed centre".into(),
    };
    let budget = match c.budget {
        PlanBudget::Rollouts(n) => format!("{n} rollouts"),
        PlanBudget::Seconds(s) => format!("{s} s (wall clock, not deterministic)"),
    };
    let line = |name: &str, p: &Played| {
        let a = Action::try_from(p.action.clone()).expect("a simulated action is valid");
        let (g, rel) = (a.grasp_m(&config.bed), a.release_m(&config.bed));
        format!(
            "  {name:<10} reward {:7.2}  F1 {:.3} (TP {}, FP {}, FN {})  grasp ({:+.3}, {:+.3}) m  release ({:+.3}, {:+.3}) m{}\n",
            p.reward.total,
            p.metrics.f1,
            p.metrics.tp,
            p.metrics.fp,
            p.metrics.fn_,
            g[0],
            g[1],
            rel[0],
            rel[1],
            if p.diverged { "  [diverged]" } else { "" }
        )
    };
    let u = r
        .best
        .action
        .iter()
        .map(|v| format!("{v:+.6}"))
        .collect::<Vec<_>>()
        .join(", ");
    let mut s = format!(
        "plan target {target}, {person}, {start}, budget {budget}, sigma0 {}, population {}{}{}\n",
        c.sigma0,
        c.population,
        if c.mirror_start { ", mirror start" } else { "" },
        if c.cold_restart { ", cold restart" } else { "" }
    );
    s += &line("warm start", &r.warm_start);
    s += &line("best", &r.best);
    s += &format!(
        "  action   {u} (normalised; rollout {} of {}, {} generations, stop {:?})\n",
        r.best_rollout, r.rollouts, r.generations, r.stop
    );
    s
}
