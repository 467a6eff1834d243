//! The whole configuration: built-in defaults, then a TOML file (`--config`), then flags; validated once; and its
//! hash, the fingerprint stored in every collection header.

use std::path::Path;

use anyhow::{Context, Result};
use cloth::{ClothParams, GridSpec};
use human::{PoseConfig, Target};
use serde::{Deserialize, Serialize};
use task::{Bed, BlanketConfig, PhysicsConfig, RewardConfig, RolloutConfig, TaskConfig};

/// Every setting of the program. `bedding config` prints the defaults; `assets/default.toml` is that output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Master seed; every random stream derives from it (default: 1).
    pub seed: u64,
    /// Body part to uncover (default: lower-legs).
    pub target: Target,
    /// The mattress.
    pub bed: Bed,
    /// Time stepping.
    pub physics: PhysicsConfig,
    /// Blanket resolution and size.
    pub grid: GridSpec,
    /// Blanket material and solver.
    pub cloth: ClothParams,
    /// Blanket drop.
    pub blanket: BlanketConfig,
    /// Human pose sampling.
    pub pose: PoseConfig,
    /// Manipulation schedule.
    pub rollout: RolloutConfig,
    /// Reward.
    pub reward: RewardConfig,
    /// CMA-ES data collection (`bedding collect`).
    pub collect: crate::collect::CollectConfig,
}

impl Default for Config {
    fn default() -> Self {
        let t = TaskConfig::default();
        Config {
            seed: 1,
            target: Target::LowerLegs,
            bed: t.bed,
            physics: t.physics,
            grid: t.grid,
            cloth: t.cloth,
            blanket: t.blanket,
            pose: t.pose,
            rollout: t.rollout,
            reward: t.reward,
            collect: crate::collect::CollectConfig::default(),
        }
    }
}

impl Config {
    /// Loads a TOML file over the defaults (missing keys keep their defaults; unknown keys are errors).
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config {}", path.display()))?;
        let config: Config = toml::from_str(&text).map_err(|e| {
            // toml's messages span several lines; keep the first one, which names the key.
            let msg = e.message().lines().next().unwrap_or("").to_string();
            let at = e
                .span()
                .map(|s| line_of(&text, s.start))
                .map(|l| format!(" (line {l})"))
                .unwrap_or_default();
            anyhow::anyhow!("config {}{at}: {msg}", path.display())
        })?;
        Ok(config)
    }

    /// The configuration as a JSON tree (the `config` field of a collection header).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("the config serialises")
    }

    /// FNV-1a 64 (16 hex digits) of the compact JSON of [`Config::to_json`]: equal configurations, equal hashes.
    pub fn hash(&self) -> String {
        config_hash(&self.to_json())
    }

    /// The defaults as pretty TOML.
    pub fn default_toml() -> String {
        Config::default().to_toml()
    }

    /// This configuration as pretty TOML: a file that, passed as `--config`, gives this configuration back.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a configuration serialises")
    }

    /// The task part of the configuration.
    pub fn task(&self) -> TaskConfig {
        TaskConfig {
            bed: self.bed.clone(),
            physics: self.physics.clone(),
            grid: self.grid.clone(),
            cloth: self.cloth.clone(),
            blanket: self.blanket.clone(),
            pose: self.pose.clone(),
            rollout: self.rollout.clone(),
            reward: self.reward.clone(),
        }
    }

    /// Validates every section.
    pub fn validate(&self) -> Result<()> {
        self.task()
            .validate()
            .map_err(|e| anyhow::anyhow!("invalid config: {e}"))
    }
}

/// FNV-1a 64 (16 hex digits) of the compact JSON of a configuration tree's canonical form
/// ([`crate::canonical`]: later keys at their defaults left out).
pub fn config_hash(config_json: &serde_json::Value) -> String {
    let canonical = crate::canonical::canonical(config_json, &Config::default().to_json());
    let text = serde_json::to_string(&canonical).expect("a JSON tree serialises");
    crate::dataset::fnv1a_hex(text.as_bytes())
}

fn line_of(text: &str, byte: usize) -> usize {
    text[..byte.min(text.len())].matches('\n').count() + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assets_default_toml_matches_the_built_in_defaults() {
        // The package directory at run time (cargo test sets it), not at compile time: a target directory shared
        // by two checkouts may hold a test binary compiled in the other one.
        let path = format!(
            "{}/../../assets/default.toml",
            std::env::var("CARGO_MANIFEST_DIR").expect("cargo test sets CARGO_MANIFEST_DIR")
        );
        let on_disk = std::fs::read_to_string(path).expect("assets/default.toml exists");
        assert_eq!(
            on_disk,
            Config::default_toml(),
            "regenerate with `cargo run -p cli -- config > assets/default.toml`"
        );
    }

    #[test]
    fn default_toml_round_trips() {
        let parsed: Config = toml::from_str(&Config::default_toml()).unwrap();
        assert_eq!(parsed, Config::default());
    }

    #[test]
    fn a_changed_config_round_trips_through_its_toml() {
        let mut config = Config {
            seed: 7,
            ..Config::default()
        };
        config.cloth.self_collision = true;
        let parsed: Config = toml::from_str(&config.to_toml()).unwrap();
        assert_eq!(parsed, config);
    }

    #[test]
    fn unknown_key_is_an_error() {
        assert!(toml::from_str::<Config>("[physics]\nsubstep = 3\n").is_err());
    }
}
