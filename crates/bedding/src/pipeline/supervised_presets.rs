//! The supervised presets a reproduction trains beside the paper's protocol, on the same collection file (the same
//! 5000 CMA-ES rollouts per target): how each one trains, and the names of its files.
//!
//! The paper's protocol (reward > 90, 100 epochs, batch 8, Adam 1e-3, 10 % of the poses held out for the
//! validation curve) always runs and keeps its file names (`model.safetensors`, `eval-<condition>.json`). A
//! preset here changes only what the training does with the same data; its evaluations use the same seeded poses.

use std::fmt;
use std::str::FromStr;

use policy::supervised::TrainConfig;
use serde::Serialize;

/// A supervised preset trained beside the paper's protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SupervisedPreset {
    /// Every pose of the collection trains the network: the paper's protocol holds one pose in ten out only to
    /// draw a validation curve, a tenth of the data that no choice is made from (docs/NETWORKS.md 4.1).
    AllPoses,
    /// [`ENSEMBLE_MEMBERS`] networks trained as `all-poses` with the training seeds s, s + 1, ..., acting as the
    /// mean of their actions ([`crate::ensemble`]): the training seed alone moves one network's F1 by several
    /// hundredths at these data sizes.
    Ensemble,
}

/// Networks in the `ensemble` preset.
pub const ENSEMBLE_MEMBERS: u64 = 5;

impl SupervisedPreset {
    /// Every preset, in the order a run trains them.
    pub const ALL: [SupervisedPreset; 2] = [SupervisedPreset::AllPoses, SupervisedPreset::Ensemble];

    /// The name on the command line and in the files.
    pub fn name(self) -> &'static str {
        match self {
            SupervisedPreset::AllPoses => "all-poses",
            SupervisedPreset::Ensemble => "ensemble",
        }
    }

    /// The training settings of this preset, from the paper protocol's `paper`.
    pub fn train_config(self, paper: &TrainConfig) -> TrainConfig {
        match self {
            SupervisedPreset::AllPoses | SupervisedPreset::Ensemble => TrainConfig {
                holdout_fraction: 0.0,
                ..paper.clone()
            },
        }
    }

    /// The training seeds of the preset's networks for the run's seed `seed`, one per network.
    pub fn training_seeds(self, seed: u64) -> Vec<u64> {
        match self {
            SupervisedPreset::AllPoses => vec![seed],
            SupervisedPreset::Ensemble => (0..ENSEMBLE_MEMBERS)
                .map(|k| seed.wrapping_add(k))
                .collect(),
        }
    }

    /// The model file of network `k` of this preset in a target's directory.
    pub fn model_file(self, k: usize) -> String {
        match self {
            SupervisedPreset::AllPoses => format!("model-{}.safetensors", self.name()),
            SupervisedPreset::Ensemble => format!("model-{}-{k}.safetensors", self.name()),
        }
    }

    /// The name of this preset's evaluation in `condition` (`eval-<name>.json`).
    pub fn eval_name(self, condition: &str) -> String {
        format!("supervised-{}-{condition}", self.name())
    }
}

impl fmt::Display for SupervisedPreset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SupervisedPreset {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        SupervisedPreset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = SupervisedPreset::ALL.iter().map(|p| p.name()).collect();
                format!("unknown preset {s:?} ({} or none)", names.join(", "))
            })
    }
}

/// The `--supervised-presets` list: `none` alone is the empty list, else each preset at most once.
pub fn parse_supervised_presets(names: &[String]) -> anyhow::Result<Vec<SupervisedPreset>> {
    if names.len() == 1 && names[0] == "none" {
        return Ok(Vec::new());
    }
    let mut presets = Vec::new();
    for name in names {
        if name == "none" {
            anyhow::bail!("--supervised-presets: none cannot be combined with a preset");
        }
        let preset: SupervisedPreset = name
            .parse()
            .map_err(|e| anyhow::anyhow!("--supervised-presets: {e}"))?;
        if presets.contains(&preset) {
            anyhow::bail!("--supervised-presets: {preset} is given twice");
        }
        presets.push(preset);
    }
    if presets.is_empty() {
        anyhow::bail!("--supervised-presets: give a preset or none");
    }
    Ok(presets)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn all_poses_trains_on_every_pose_and_changes_nothing_else() {
        let paper = TrainConfig::default();
        let tuned = SupervisedPreset::AllPoses.train_config(&paper);
        assert_eq!(tuned.holdout_fraction, 0.0);
        assert_eq!(
            TrainConfig {
                holdout_fraction: paper.holdout_fraction,
                ..tuned
            },
            paper
        );
    }

    #[test]
    fn a_presets_files_do_not_collide_with_the_paper_protocols() {
        let p = SupervisedPreset::AllPoses;
        assert_eq!(p.model_file(0), "model-all-poses.safetensors");
        assert_eq!(p.eval_name("original"), "supervised-all-poses-original");
        let e = SupervisedPreset::Ensemble;
        assert_eq!(e.model_file(4), "model-ensemble-4.safetensors");
        assert_eq!(e.eval_name("vary-body"), "supervised-ensemble-vary-body");
    }

    #[test]
    fn the_ensemble_trains_five_all_poses_networks_on_consecutive_seeds() {
        let e = SupervisedPreset::Ensemble;
        assert_eq!(e.training_seeds(7), [7, 8, 9, 10, 11]);
        assert_eq!(SupervisedPreset::AllPoses.training_seeds(7), [7]);
        let paper = TrainConfig::default();
        assert_eq!(
            e.train_config(&paper),
            SupervisedPreset::AllPoses.train_config(&paper)
        );
    }

    #[test]
    fn supervised_presets_parse_none_and_refuse_unknown_repeated_or_mixed_names() {
        assert_eq!(
            parse_supervised_presets(&names(&["all-poses"])).unwrap(),
            [SupervisedPreset::AllPoses]
        );
        assert!(
            parse_supervised_presets(&names(&["none"]))
                .unwrap()
                .is_empty()
        );
        for (bad, needle) in [
            (&["bogus"][..], "unknown preset \"bogus\""),
            (&["all-poses", "all-poses"][..], "all-poses is given twice"),
            (&["none", "all-poses"][..], "none cannot be combined"),
            (&[][..], "give a preset or none"),
            (&["bogus"][..], "(all-poses, ensemble or none)"),
        ] {
            let e = parse_supervised_presets(&names(bad))
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("--supervised-presets: ") && e.contains(needle),
                "{e}"
            );
        }
    }
}
