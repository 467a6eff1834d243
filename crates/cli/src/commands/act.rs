//! `bedding act`: a trained policy's grasp and release points for one observed pose, in metres in the bed frame
//! (for a real robot, docs/REFERENCE.md §12).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use bedding::config::Config;
use bedding::observation::parse_observation;
use bedding::policy::LoadOptions;
use serde_json::json;

/// Flags of `bedding act`.
#[derive(Debug, clap::Args)]
pub struct ActArgs {
    /// The model file written by `bedding train`.
    #[arg(long, value_name = "MODEL")]
    pub model: PathBuf,
    /// The 12-number observation x,y,yaw of the right knee, left knee, right elbow and left elbow (metres in the
    /// bed frame, yaw in radians).
    #[arg(
        long,
        allow_hyphen_values = true,
        value_name = "X,Y,YAW,...",
        required_unless_present = "pose_file",
        conflicts_with = "pose_file"
    )]
    pub obs: Option<String>,
    /// Act on the observation of the person in this pose file (joint angles and body shape, docs/POSE.md) instead
    /// of --obs.
    #[arg(long, value_name = "FILE")]
    pub pose_file: Option<PathBuf>,
    /// Refuse the model unless it was trained for this target; a conditioned model (trained on several targets)
    /// needs it and acts for it.
    #[arg(long)]
    pub target: Option<String>,
    /// For a PPO model, sample the action (seeded by --seed) instead of the mean.
    #[arg(long)]
    pub sample: bool,
}

/// The one-line message of a model that cannot be loaded as asked, naming the flag.
pub(crate) fn load_error(e: bedding::policy::LoadError) -> anyhow::Error {
    use bedding::policy::LoadError;
    match e {
        LoadError::WrongTarget { .. }
        | LoadError::NeedsTarget { .. }
        | LoadError::NotTrainedFor { .. } => anyhow::anyhow!("{e} (--target)"),
        LoadError::WrongActionSpace { .. } => anyhow::anyhow!("{e} (--action-space)"),
        LoadError::SampleNeedsPpo => {
            anyhow::anyhow!("--sample needs a PPO model (an MLP policy is deterministic)")
        }
        other => anyhow::Error::new(other),
    }
}

/// Loads `--model` as a policy: refused unless trained for `--target` (when given) and for `action_space` (when
/// given: the configuration's `rollout.action_space`); `sample` for PPO draws.
pub(crate) fn load(
    path: &std::path::Path,
    target: Option<&str>,
    sample: bool,
    action_space: Option<task::ActionSpace>,
) -> Result<Box<dyn bedding::policy::Policy>> {
    load_all(&[path], target, sample, action_space)
}

/// Loads one or several `--model` files as one policy ([`bedding::ensemble::load_members`]: one file is that
/// file's policy, several the ensemble of their supervised models), each checked as [`load`] says.
pub(crate) fn load_all(
    paths: &[&std::path::Path],
    target: Option<&str>,
    sample: bool,
    action_space: Option<task::ActionSpace>,
) -> Result<Box<dyn bedding::policy::Policy>> {
    let target = target.map(bedding::messages::parse_target).transpose()?;
    let options = LoadOptions {
        target,
        sample,
        action_space,
    };
    bedding::ensemble::load_members(paths, options).map_err(load_error)
}

/// Runs `bedding act`.
pub fn run(config: Config, args: &ActArgs, json_output: bool) -> Result<ExitCode> {
    let observation = match (&args.obs, &args.pose_file) {
        (Some(obs), _) => parse_observation(obs).map_err(|e| anyhow::anyhow!("--obs: {e}"))?,
        (None, Some(path)) => {
            let person = bedding::pose_file::PoseFile::read(path)?;
            person.observation(&config.task()).map_err(|e| {
                anyhow::anyhow!("{}: the body cannot be settled: {e}", path.display())
            })?
        }
        (None, None) => anyhow::bail!("act needs --obs or --pose-file"),
    };
    let model = load(
        &args.model,
        args.target.as_deref(),
        args.sample,
        Some(config.rollout.action_space),
    )?;
    let action = model.act(&observation, config.seed)?;
    // A conditioned model acts for --target (the loader refused it without one).
    let requested = args
        .target
        .as_deref()
        .map(bedding::messages::parse_target)
        .transpose()?;
    let target = model
        .target()
        .or(requested)
        .expect("a model file names its target, a conditioned one needs --target");
    let pulls = action.pulls(&config.bed);
    let (grasp, release) = (pulls[0].grasp_m, pulls[0].release_m);
    if json_output {
        let v = json!({
            "model": args.model.display().to_string(),
            "pose_file": args.pose_file.as_ref().map(|p| p.display().to_string()),
            "target": target,
            "observation": observation.0,
            "action": action.unit(),
            "action_space": action.space(),
            "grasp_m": grasp,
            "release_m": release,
            "pulls": pulls.iter().map(|p| json!({
                "grasp_m": p.grasp_m,
                "via_m": p.via_m,
                "release_m": p.release_m,
            })).collect::<Vec<_>>(),
        });
        println!("{v}");
    } else {
        println!("policy {} ({target})", args.model.display());
        for (k, p) in pulls.iter().enumerate() {
            if pulls.len() > 1 {
                println!("  pull {}", k + 1);
            }
            println!(
                "  grasp    x {:+.4} m, y {:+.4} m",
                p.grasp_m[0], p.grasp_m[1]
            );
            if let Some(v) = p.via_m {
                println!("  via      x {:+.4} m, y {:+.4} m", v[0], v[1]);
            }
            println!(
                "  release  x {:+.4} m, y {:+.4} m",
                p.release_m[0], p.release_m[1]
            );
        }
        let u: Vec<String> = action.unit().iter().map(|v| format!("{v:+.6}")).collect();
        println!("  action   {} (normalised)", u.join(", "));
        println!("  frame    bed centre origin, +x the person's right, +y toward the feet, metres");
    }
    Ok(ExitCode::SUCCESS)
}
