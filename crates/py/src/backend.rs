//! Every use of the `cli` crate by the Python package, in one place: the configuration (defaults, TOML file,
//! validation, the task part), the target parser's message, the before/after picture, and the model loader
//! (`bedding act`'s dispatch over `policy`'s two model formats).
//!
//! The command line's product logic is moving to a library crate; when it has, only this file changes (the rest of
//! the package sees [`Settings`], [`parse_target`], [`task_config`], [`picture_rgb`] and [`LoadedPolicy`]).

use std::path::Path;

use anyhow::{Context, Result};
use cli::config::Config;
use human::{PointClass, Target};
use task::{Outcome, Rollout, Scene, TaskConfig};
use viz::render::{PointState, RolloutPicture, render_rollout_png};

/// The whole configuration of the program, as `bedding --config FILE` reads it.
pub type Settings = Config;

/// The built-in defaults (what `bedding config` prints).
pub fn default_settings() -> Settings {
    Config::default()
}

/// Reads a TOML file over the defaults, with the command line's messages (`cannot read config PATH: ...`,
/// `config PATH (line N): ...`).
pub fn load_settings(path: &Path) -> Result<Settings> {
    Config::load(path)
}

/// Reads the JSON text of a Python dict with the same keys as the TOML file (missing keys keep their defaults,
/// unknown keys are errors).
pub fn settings_from_json(text: &str) -> Result<Settings> {
    serde_json::from_str::<Config>(text).map_err(|e| {
        // serde_json appends " at line L column C" of the generated JSON, which means nothing to the caller.
        let message = e.to_string();
        let message = match message.rfind(" at line ") {
            Some(at) => message[..at].to_string(),
            None => message,
        };
        anyhow::anyhow!("config: {message}")
    })
}

/// The configuration as TOML text (the serialiser `bedding config` uses).
pub fn settings_toml(settings: &Settings) -> Result<String> {
    toml::to_string_pretty(settings).context("serialising the config")
}

/// The master seed of the configuration.
pub fn settings_seed(settings: &Settings) -> u64 {
    settings.seed
}

/// Sets the master seed (`--seed`).
pub fn set_settings_seed(settings: &mut Settings, seed: u64) {
    settings.seed = seed;
}

/// The target of the configuration.
pub fn settings_target(settings: &Settings) -> Target {
    settings.target
}

/// Sets the target (`--target`).
pub fn set_settings_target(settings: &mut Settings, target: Target) {
    settings.target = target;
}

/// Sets `physics.substeps` (`bedding sim --substeps`).
pub fn set_settings_substeps(settings: &mut Settings, substeps: u32) {
    settings.physics.substeps = substeps;
}

/// Validates the configuration with the command line's message (`invalid config: ...`).
pub fn validate_settings(settings: &Settings) -> Result<()> {
    settings.validate()
}

/// The task part of the configuration, as `bedding sim` passes it to `Scene::build`.
pub fn task_config(settings: &Settings) -> TaskConfig {
    settings.task()
}

/// Parses a target name, alias or code 0-15 with the command line's message (`--target: ...`).
pub fn parse_target(text: &str) -> Result<Target> {
    text.parse::<Target>()
        .map_err(|e| anyhow::anyhow!("--target: {e}"))
}

fn point_state(class: PointClass, covered: bool) -> PointState {
    match (class, covered) {
        (PointClass::Head, false) => PointState::Head,
        (PointClass::Head, true) => PointState::HeadCovered,
        (PointClass::Target, false) => PointState::TargetUncovered,
        (PointClass::Target, true) => PointState::TargetCovered,
        (PointClass::NonTarget, false) => PointState::NonTargetUncovered,
        (PointClass::NonTarget, true) => PointState::NonTargetCovered,
    }
}

/// The before/after picture of `bedding sim --png` as a `height x width x 3` RGB buffer, row-major; with no
/// rollout (after a reset), both halves show the settled scene and the caption says so.
pub fn picture_rgb(scene: &Scene, rollout: Option<&Rollout>) -> Result<(usize, usize, Vec<u8>)> {
    let before: Vec<[f32; 3]> = scene.cloth.positions.iter().map(|p| p.to_array()).collect();
    let after: Vec<[f32; 3]> = match rollout {
        Some(r) => r.cloth.positions.iter().map(|p| p.to_array()).collect(),
        None => before.clone(),
    };
    let capsules: Vec<([f32; 3], [f32; 3], f32)> = scene
        .body
        .capsules()
        .iter()
        .map(|(_, c)| (c.segment.a.to_array(), c.segment.b.to_array(), c.radius))
        .collect();
    let points: Vec<[f32; 3]> = scene
        .points
        .positions
        .iter()
        .map(|p| p.to_array())
        .collect();
    let states = |covered: &[bool]| -> Vec<PointState> {
        scene
            .classes
            .iter()
            .zip(covered)
            .map(|(&c, &v)| point_state(c, v))
            .collect()
    };
    let states_before = states(&scene.covered);
    let states_after = states(rollout.map_or(&scene.covered, |r| &r.covered));
    let bed = &scene.config.bed;
    let (grasp_m, release_m, title, caption) = match rollout {
        Some(r) => (
            r.grasped_vertex_m,
            r.release_m,
            format!(
                "target: {}   seed {}   action {}",
                scene.spec.target, scene.seed, r.action
            ),
            format!(
                "reward {:.1} (target {:+.1}, non-target {:+.1}, head {:+.1}, distance {:+.1})   F1 {:.2}{}",
                r.reward.total,
                r.reward.uncover_target,
                r.reward.uncover_nontarget,
                r.reward.cover_head,
                r.reward.distance,
                r.metrics.f1,
                if matches!(r.outcome, Outcome::Completed) {
                    ""
                } else {
                    "   DIVERGED"
                }
            ),
        ),
        None => (
            [0.0, 0.0],
            [0.0, 0.0],
            format!(
                "target: {}   seed {}   no action yet",
                scene.spec.target, scene.seed
            ),
            "the settled scene (reset); step() takes the action".to_string(),
        ),
    };
    let picture = RolloutPicture {
        bed_half_extent_m: [bed.half_width_m, bed.half_length_m],
        mattress_top_z_m: bed.top_z_m,
        triangles: scene.mesh.triangles(),
        blanket_before: &before,
        blanket_after: &after,
        body_capsules: &capsules,
        points: &points,
        states_before: &states_before,
        states_after: &states_after,
        grasp_m,
        release_m,
        title,
        caption,
    };
    let png = render_rollout_png(&picture).map_err(|e| anyhow::anyhow!("{e}"))?;
    let pixmap = tiny_skia::Pixmap::decode_png(&png).context("decoding the rendered picture")?;
    let (width, height) = (pixmap.width() as usize, pixmap.height() as usize);
    // The picture is opaque (a filled background), so premultiplied RGBA is plain RGBA: drop the alpha.
    let rgb: Vec<u8> = pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|px| [px[0], px[1], px[2]])
        .collect();
    Ok((height, width, rgb))
}

/// A trained policy file of either format: a supervised MLP (`bedding-mlp`) or a PPO actor (`bedding-ppo`).
pub enum LoadedPolicy {
    /// A supervised MLP.
    Mlp(Box<bedding::model::Model>),
    /// A PPO actor.
    Ppo(Box<bedding::ppo_model::PpoModel>),
}

/// Reads and checks a model file as `bedding act --model PATH [--target T]` does (same messages); with `target`,
/// refuses a model of another target.
pub fn load_policy(path: &Path, target: Option<&str>) -> Result<LoadedPolicy> {
    let bytes =
        std::fs::read(path).with_context(|| format!("cannot read model {}", path.display()))?;
    let wanted = target.map(parse_target).transpose()?;
    if !bedding::ppo_model::PpoModel::is_ppo_file(&bytes) {
        let model = bedding::model::Model::from_bytes(&bytes)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        if let Some(t) = wanted {
            model
                .check_target(t)
                .map_err(|e| anyhow::anyhow!("{}: {e} (--target)", path.display()))?;
        }
        return Ok(LoadedPolicy::Mlp(Box::new(model)));
    }
    let model = bedding::ppo_model::PpoModel::from_bytes(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    if let Some(t) = wanted
        && model.metadata().target != t
    {
        anyhow::bail!(
            "{}: the model is for target {}, not {t} (--target)",
            path.display(),
            model.metadata().target
        );
    }
    Ok(LoadedPolicy::Ppo(Box::new(model)))
}

impl LoadedPolicy {
    /// The target the model was trained for.
    pub fn target(&self) -> Target {
        match self {
            LoadedPolicy::Mlp(m) => m.metadata().target,
            LoadedPolicy::Ppo(m) => m.metadata().target,
        }
    }

    /// "mlp" or "ppo".
    pub fn kind(&self) -> &'static str {
        match self {
            LoadedPolicy::Mlp(_) => "mlp",
            LoadedPolicy::Ppo(_) => "ppo",
        }
    }

    /// The action for one observation (checked as `bedding act --obs` checks it): deterministic, or with
    /// `sample` a PPO draw from a ChaCha8 stream of `seed` (as `bedding --seed S act --sample`).
    pub fn act(&self, observation: &[f32], sample: bool, seed: u64) -> Result<task::Action> {
        let observation = bedding::model::check_observation(observation)
            .map_err(|e| anyhow::anyhow!("--obs: {e}"))?;
        match self {
            LoadedPolicy::Mlp(_) if sample => {
                anyhow::bail!("--sample needs a PPO model (an MLP policy is deterministic)")
            }
            LoadedPolicy::Mlp(m) => Ok(m.act(&observation)?),
            LoadedPolicy::Ppo(m) if sample => {
                use bedding::policy::Policy as _;
                let policy = bedding::policy::PpoPolicy {
                    model: (**m).clone(),
                    sample: true,
                };
                Ok(policy.act(&observation, seed)?)
            }
            LoadedPolicy::Ppo(m) => Ok(m.act(&observation)?),
        }
    }
}
