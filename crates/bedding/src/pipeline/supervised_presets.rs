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
}

impl SupervisedPreset {
    /// Every preset, in the order a run trains them.
    pub const ALL: [SupervisedPreset; 1] = [SupervisedPreset::AllPoses];

    /// The name on the command line and in the files.
    pub fn name(self) -> &'static str {
        match self {
            SupervisedPreset::AllPoses => "all-poses",
        }
    }

    /// The training settings of this preset, from the paper protocol's `paper`.
    pub fn train_config(self, paper: &TrainConfig) -> TrainConfig {
        match self {
            SupervisedPreset::AllPoses => TrainConfig {
                holdout_fraction: 0.0,
                ..paper.clone()
            },
        }
    }

    /// The model file of this preset in a target's directory.
    pub fn model_file(self) -> String {
        format!("model-{}.safetensors", self.name())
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
        assert_eq!(p.model_file(), "model-all-poses.safetensors");
        assert_eq!(p.eval_name("original"), "supervised-all-poses-original");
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
