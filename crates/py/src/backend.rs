//! The Python package's glue over the `bedding` library: the configuration ([`bedding::config::Config`]: defaults,
//! TOML file, validation, the task part), the target parser with the command line's message, the before/after
//! picture, and the model loader ([`bedding::policy::load_policy`] with `bedding act`'s messages).

use std::path::Path;

use anyhow::{Context, Result};
use bedding::config::Config;
use bedding::policy::{LoadError, LoadOptions, ModelFile, Policy, PpoPolicy};
use human::Target;
use task::TaskConfig;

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

/// The one-line message of a model that cannot be loaded as asked, naming the flag (as `bedding act` words it).
fn load_error(e: LoadError) -> anyhow::Error {
    match e {
        LoadError::WrongTarget { .. }
        | LoadError::NeedsTarget { .. }
        | LoadError::NotTrainedFor { .. } => anyhow::anyhow!("{e} (--target)"),
        LoadError::SampleNeedsPpo => {
            anyhow::anyhow!("--sample needs a PPO model (an MLP policy is deterministic)")
        }
        other => anyhow::Error::new(other),
    }
}

/// Loads a model file as a policy as `bedding act --model PATH [--target T] [--sample]` does (same messages).
pub fn load_model_policy(
    path: &Path,
    target: Option<&str>,
    sample: bool,
    action_space: Option<task::ActionSpace>,
) -> Result<Box<dyn Policy>> {
    let target = target.map(bedding::messages::parse_target).transpose()?;
    let options = LoadOptions {
        target,
        sample,
        action_space,
    };
    bedding::policy::load_policy(path, options).map_err(load_error)
}

/// A policy the Python object can own (a Python class must be `Send`; [`Policy`] only asks for `Sync`).
type OwnedPolicy = Box<dyn Policy + Send + Sync>;

/// A trained policy file of either format, checked by [`bedding::policy::load_policy`]: the deterministic policy,
/// and for a PPO model the sampling one too.
pub struct LoadedPolicy {
    deterministic: OwnedPolicy,
    sampling: Option<OwnedPolicy>,
    /// The target it acts for (its own, or the one a conditioned model was loaded for).
    target: Target,
    /// A conditioned model's trained targets; `None` for a per-target model.
    targets: Option<Vec<Target>>,
}

/// Reads and checks a model file as `bedding act --model PATH [--target T]` does (same messages); with `target`,
/// refuses a model of another target.
pub fn load_policy(path: &Path, target: Option<&str>) -> Result<LoadedPolicy> {
    // The library's loader checks the file and the target (and words the errors); the owned copy below is the same
    // file, read again, as a value a Python object can hold.
    let checked = load_model_policy(path, target, false, None)?;
    let file = ModelFile::read(path).map_err(load_error)?;
    let acting_for = checked.target();
    let targets = file.conditioned_targets().map(<[Target]>::to_vec);
    let requested = target.map(bedding::messages::parse_target).transpose()?;
    let target = acting_for.or(requested).unwrap_or_else(|| file.target());
    Ok(match file {
        ModelFile::Mlp(model) if model.is_conditioned() => LoadedPolicy {
            deterministic: Box::new(
                bedding::policy::ConditionedPolicy::new(model, target)
                    .map_err(anyhow::Error::new)?,
            ),
            sampling: None,
            target,
            targets,
        },
        ModelFile::Mlp(model) => LoadedPolicy {
            deterministic: Box::new(model),
            sampling: None,
            target,
            targets,
        },
        ModelFile::Ppo(model) => LoadedPolicy {
            deterministic: Box::new(PpoPolicy {
                model: model.clone(),
                sample: false,
            }),
            sampling: Some(Box::new(PpoPolicy {
                model,
                sample: true,
            })),
            target,
            targets,
        },
    })
}

impl LoadedPolicy {
    /// The target the policy acts for: the model's, or for a conditioned model the one it was loaded for.
    pub fn target(&self) -> Target {
        self.target
    }

    /// A conditioned model's trained targets (code order); `None` for a per-target model.
    pub fn targets(&self) -> Option<&[Target]> {
        self.targets.as_deref()
    }

    /// "mlp" or "ppo".
    pub fn kind(&self) -> &'static str {
        if self.sampling.is_some() {
            "ppo"
        } else {
            "mlp"
        }
    }

    /// The action for one observation (checked as `bedding act --obs` checks it): deterministic, or with
    /// `sample` a PPO draw from a ChaCha8 stream of `seed` (as `bedding --seed S act --sample`).
    pub fn act(&self, observation: &[f32], sample: bool, seed: u64) -> Result<task::Action> {
        let observation = bedding::observation::check_observation(observation)
            .map_err(|e| anyhow::anyhow!("--obs: {e}"))?;
        let policy = match (&self.sampling, sample) {
            (_, false) => &self.deterministic,
            (Some(sampling), true) => sampling,
            (None, true) => {
                return Err(load_error(LoadError::SampleNeedsPpo));
            }
        };
        Ok(policy.act(&observation, seed)?)
    }
}
