//! The counts of one reproduction run: the paper's budget, or the `--quick` smoke run's, with the caller's
//! overrides; and the PPO preset list (the supervised presets' list is in [`crate::pipeline::supervised_presets`]).

use anyhow::Result;
use policy::ppo::{PpoConfig, Preset};
use serde::Serialize;

use crate::collect::CollectConfig;
use crate::pipeline::paper::{
    FULL_ORACLE_EPISODES, PAPER_COLLECT_ROLLOUTS, PAPER_EPISODES, PAPER_PPO_ROLLOUTS,
    QUICK_COLLECT_ROLLOUTS, QUICK_EPISODES, QUICK_ORACLE_EPISODES, QUICK_ORACLE_ROLLOUTS,
    QUICK_PPO_ROLLOUTS, QUICK_ROLLOUTS_PER_POSE,
};
use crate::pipeline::supervised_presets::SupervisedPreset;

/// What the caller asks for: a full or `--quick` run and the counts it overrides (`None`: the run's default).
/// The error messages name the CLI flag of each field (`--episodes` for `episodes`, ...).
#[derive(Clone, Debug, PartialEq)]
pub struct BudgetRequest {
    /// A smoke run of a few minutes instead of the paper's budget.
    pub quick: bool,
    /// Collection rollouts per target.
    pub collect_rollouts: Option<u64>,
    /// Evaluation episodes of the policies and the random floor per condition.
    pub episodes: Option<u32>,
    /// Oracle episodes.
    pub oracle_episodes: Option<u32>,
    /// Oracle rollouts per episode.
    pub oracle_rollouts: Option<u32>,
    /// Train on rollouts whose reward is strictly above this (the paper: 90).
    pub min_reward: f32,
    /// Supervised presets trained and evaluated per target beside the paper's protocol, in order.
    pub supervised_presets: Vec<SupervisedPreset>,
    /// PPO presets trained and evaluated per target, in order (empty: no PPO).
    pub ppo_presets: Vec<Preset>,
    /// PPO training rollouts per target and preset.
    pub ppo_rollouts: Option<u64>,
}

impl Default for BudgetRequest {
    /// The paper's full run: reward filter 90, every supervised preset, both PPO presets.
    fn default() -> BudgetRequest {
        BudgetRequest {
            supervised_presets: SupervisedPreset::ALL.to_vec(),
            quick: false,
            collect_rollouts: None,
            episodes: None,
            oracle_episodes: None,
            oracle_rollouts: None,
            min_reward: 90.0,
            ppo_presets: vec![Preset::Paper, Preset::Tuned],
            ppo_rollouts: None,
        }
    }
}

/// The `--ppo-presets` list: `none` alone is the empty list, else each of `paper`, `tuned` at most once.
pub fn parse_ppo_presets(names: &[String]) -> Result<Vec<Preset>> {
    if names.len() == 1 && names[0] == "none" {
        return Ok(Vec::new());
    }
    let mut presets = Vec::new();
    for name in names {
        let preset: Preset = match name.as_str() {
            "none" => anyhow::bail!("--ppo-presets: none cannot be combined with a preset"),
            other => other.parse().map_err(|_| {
                anyhow::anyhow!("--ppo-presets: unknown preset {other:?} (paper, tuned or none)")
            })?,
        };
        if presets.contains(&preset) {
            anyhow::bail!("--ppo-presets: {preset} is given twice");
        }
        presets.push(preset);
    }
    if presets.is_empty() {
        anyhow::bail!("--ppo-presets: give paper, tuned or none");
    }
    Ok(presets)
}

/// The counts of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Budget {
    /// Collection rollouts per target.
    pub collect_rollouts: u64,
    /// CMA-ES rollouts per pose at most during collection.
    pub rollouts_per_pose: u32,
    /// Evaluation episodes of the model (per condition) and of the random floor.
    pub episodes: u32,
    /// Oracle episodes (original conditions).
    pub oracle_episodes: u32,
    /// Oracle rollouts per episode at most.
    pub oracle_rollouts: u32,
    /// Training epochs.
    pub epochs: u32,
    /// Training filter: rollouts with reward strictly above this.
    pub min_reward: f32,
    /// Supervised presets trained per target beside the paper's protocol, in order.
    pub supervised_presets: Vec<SupervisedPreset>,
    /// PPO presets trained per target, in order (empty: no PPO).
    pub ppo_presets: Vec<Preset>,
    /// PPO training rollouts per target and preset asked for (each preset rounds it up to whole iterations).
    pub ppo_rollouts: u64,
    /// A `--quick` smoke run.
    pub quick: bool,
}

impl Budget {
    /// The budget of the flags over the config: the paper's counts, or the smoke-run counts with `--quick`; an
    /// error naming the flag for a zero count, too few evaluation episodes or fewer collection rollouts than one
    /// CMA-ES generation.
    pub fn new(request: &BudgetRequest, collect: &CollectConfig) -> Result<Budget> {
        let per_pose = collect.max_rollouts_per_pose;
        let (rollouts, episodes, oracle_episodes, oracle_rollouts) = if request.quick {
            (
                QUICK_COLLECT_ROLLOUTS,
                QUICK_EPISODES,
                QUICK_ORACLE_EPISODES,
                per_pose.min(QUICK_ORACLE_ROLLOUTS),
            )
        } else {
            (
                PAPER_COLLECT_ROLLOUTS,
                PAPER_EPISODES,
                FULL_ORACLE_EPISODES,
                per_pose,
            )
        };
        let ppo_presets = request.ppo_presets.clone();
        let ppo_rollouts = request.ppo_rollouts.unwrap_or(if request.quick {
            QUICK_PPO_ROLLOUTS
        } else {
            PAPER_PPO_ROLLOUTS
        });
        if ppo_rollouts == 0 {
            anyhow::bail!("--ppo-rollouts must be at least 1");
        }
        for &p in &ppo_presets {
            if ppo_iterations(ppo_rollouts, p).is_none() {
                anyhow::bail!("--ppo-rollouts {ppo_rollouts} is more than 2^32 iterations");
            }
        }
        let budget = Budget {
            collect_rollouts: request.collect_rollouts.unwrap_or(rollouts),
            rollouts_per_pose: if request.quick {
                per_pose.min(QUICK_ROLLOUTS_PER_POSE)
            } else {
                per_pose
            },
            episodes: request.episodes.unwrap_or(episodes),
            oracle_episodes: request.oracle_episodes.unwrap_or(oracle_episodes),
            oracle_rollouts: request.oracle_rollouts.unwrap_or(oracle_rollouts),
            epochs: policy::supervised::TrainConfig::default().epochs,
            min_reward: request.min_reward,
            supervised_presets: request.supervised_presets.clone(),
            ppo_presets,
            ppo_rollouts,
            quick: request.quick,
        };
        if budget.episodes == 0 || budget.oracle_episodes == 0 {
            anyhow::bail!("--episodes and --oracle-episodes must be at least 1");
        }
        if budget.collect_rollouts < collect.population as u64 {
            anyhow::bail!(
                "--collect-rollouts must be at least one generation ({} rollouts)",
                collect.population
            );
        }
        Ok(budget)
    }
}

/// PPO iterations of `preset` for `rollouts` training rollouts: rounded up to whole batches, as
/// `bedding train --algo ppo --rollouts` does (none beyond `u32::MAX`).
pub fn ppo_iterations(rollouts: u64, preset: Preset) -> Option<u32> {
    let batch = PpoConfig::preset(preset).rollouts_per_iteration as u64;
    u32::try_from(rollouts.div_ceil(batch)).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quick_request() -> BudgetRequest {
        BudgetRequest {
            quick: true,
            ..BudgetRequest::default()
        }
    }

    #[test]
    fn the_full_budget_is_the_papers_and_quick_cuts_it() {
        let collect = CollectConfig::default();
        let full = Budget::new(&BudgetRequest::default(), &collect).unwrap();
        assert_eq!(
            (
                full.collect_rollouts,
                full.episodes,
                full.oracle_episodes,
                full.oracle_rollouts
            ),
            (
                5000,
                100,
                FULL_ORACLE_EPISODES,
                collect.max_rollouts_per_pose
            )
        );
        let quick = Budget::new(&quick_request(), &collect).unwrap();
        assert_eq!(
            (
                quick.collect_rollouts,
                quick.episodes,
                quick.oracle_episodes,
                quick.oracle_rollouts
            ),
            (150, 10, 3, 64)
        );
        assert_eq!(quick.rollouts_per_pose, 32);
        assert_eq!(full.rollouts_per_pose, collect.max_rollouts_per_pose);
        let overridden = Budget::new(
            &BudgetRequest {
                episodes: Some(7),
                ..quick_request()
            },
            &collect,
        )
        .unwrap();
        assert_eq!(overridden.episodes, 7);
        assert_eq!(
            (full.ppo_presets.as_slice(), full.ppo_rollouts),
            (
                [Preset::Paper, Preset::Tuned].as_slice(),
                PAPER_PPO_ROLLOUTS
            )
        );
        assert_eq!(quick.ppo_rollouts, QUICK_PPO_ROLLOUTS);
        // The paper's 5,000 rollouts are 157 iterations of 32 (5,024, as its checkpoints hold).
        assert_eq!(ppo_iterations(PAPER_PPO_ROLLOUTS, Preset::Paper), Some(157));
        assert_eq!(ppo_iterations(QUICK_PPO_ROLLOUTS, Preset::Tuned), Some(1));
        assert_eq!(ppo_iterations(33, Preset::Tuned), Some(2));
    }

    #[test]
    fn ppo_presets_parse_none_and_refuse_unknown_repeated_or_mixed_names() {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(
            parse_ppo_presets(&names(&["tuned", "paper"])).unwrap(),
            [Preset::Tuned, Preset::Paper]
        );
        assert!(parse_ppo_presets(&names(&["none"])).unwrap().is_empty());
        for (bad, needle) in [
            (&["bogus"][..], "unknown preset \"bogus\""),
            (&["paper", "paper"][..], "paper is given twice"),
            (&["none", "tuned"][..], "none cannot be combined"),
            (&[][..], "give paper, tuned or none"),
        ] {
            let e = parse_ppo_presets(&names(bad)).unwrap_err().to_string();
            assert!(
                e.starts_with("--ppo-presets: ") && e.contains(needle),
                "{e}"
            );
        }
        let zero = BudgetRequest {
            ppo_rollouts: Some(0),
            ..quick_request()
        };
        let e = Budget::new(&zero, &CollectConfig::default()).unwrap_err();
        assert_eq!(e.to_string(), "--ppo-rollouts must be at least 1");
    }
}
