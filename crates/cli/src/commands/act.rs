//! `bedding act`: a trained policy's grasp and release points for one observed pose, in metres in the bed frame
//! (for a real robot, reference.md §12).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use policy::model::{Model, parse_observation};
use serde_json::json;

use crate::config::Config;

/// Flags of `bedding act`.
#[derive(Debug, clap::Args)]
pub struct ActArgs {
    /// The model file written by `bedding train`.
    #[arg(long, value_name = "MODEL")]
    pub model: PathBuf,
    /// The 12-number observation x,y,yaw of the right knee, left knee, right elbow and left elbow (metres in the
    /// bed frame, yaw in radians).
    #[arg(long, allow_hyphen_values = true, value_name = "X,Y,YAW,...")]
    pub obs: String,
    /// Refuse the model unless it was trained for this target.
    #[arg(long)]
    pub target: Option<String>,
    /// For a PPO model, sample the action (seeded by --seed) instead of the mean.
    #[arg(long)]
    pub sample: bool,
}

/// Reads and checks a model file; with `target`, also refuses a model of another target.
pub fn load_model(path: &Path, target: Option<&str>) -> Result<Model> {
    let bytes =
        std::fs::read(path).with_context(|| format!("cannot read model {}", path.display()))?;
    let model =
        Model::from_bytes(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    if let Some(t) = target {
        let t = super::parse_target(t)?;
        model
            .check_target(t)
            .map_err(|e| anyhow::anyhow!("{}: {e} (--target)", path.display()))?;
    }
    Ok(model)
}

/// Runs `bedding act`.
pub fn run(config: Config, args: &ActArgs, json_output: bool) -> Result<ExitCode> {
    let observation = parse_observation(&args.obs).map_err(|e| anyhow::anyhow!("--obs: {e}"))?;
    let model = super::train_ppo::LoadedModel::load(&args.model, args.target.as_deref())?;
    let action = model.act(&observation, args.sample, config.seed)?;
    let grasp = action.grasp_m(&config.bed);
    let release = action.release_m(&config.bed);
    if json_output {
        let v = json!({
            "model": args.model.display().to_string(),
            "target": model.target(),
            "observation": observation.0,
            "action": action.unit(),
            "grasp_m": grasp,
            "release_m": release,
        });
        println!("{v}");
    } else {
        let u = action.unit();
        println!("policy {} ({})", args.model.display(), model.target());
        println!("  grasp    x {:+.4} m, y {:+.4} m", grasp[0], grasp[1]);
        println!("  release  x {:+.4} m, y {:+.4} m", release[0], release[1]);
        println!(
            "  action   {:+.6}, {:+.6}, {:+.6}, {:+.6} (normalised)",
            u[0], u[1], u[2], u[3]
        );
        println!("  frame    bed centre origin, +x the person's right, +y toward the feet, metres");
    }
    Ok(ExitCode::SUCCESS)
}
