//! The reward and the paper's metrics.
//!
//! With `P_t` the target points, `P_n'` the non-target points still covered after the drop (non-target points the
//! drop left uncovered are pruned), `P_h'` the head points left uncovered by the drop (head points the drop covered
//! are pruned), `rho_t` the target points uncovered after the action, `rho_n` the points of `P_n'` uncovered and
//! `rho_h` the points of `P_h'` covered (docs/REFERENCE.md sections 7.2 and 7.3):
//!
//! ```text
//! R_t = +100 rho_t / |P_t|
//! R_n = -100 rho_n / |P_t|      (reference code; the paper's text divides by |P_n| instead: `Normalisation::Paper`)
//! R_h = -200 rho_h / |P_h'|     (0 when P_h' is empty)
//! R_d = -150 if |release - grasped vertex|_xy >= 1.5 m else 0
//! R   = R_t + R_n + R_h + R_d
//! ```
//!
//! Metrics (docs/REFERENCE.md 7.4): TP = rho_t, FP = rho_n, FN = |P_t| - rho_t, F1 = TP / (TP + (FP + FN) / 2).

use human::PointClass;
use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, non_negative, positive};

/// How the non-target penalty is normalised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Normalisation {
    /// Divide by the number of target points, as the reference code does (and as the paper's reported rewards
    /// imply, docs/REFERENCE.md 7.3).
    Reference,
    /// Divide by the number of (pruned) non-target points, as the paper's text says.
    Paper,
}

/// Where the distance penalty measures the grasp from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DistanceFrom {
    /// The grasped blanket vertex (reference code).
    GraspedVertex,
    /// The commanded grasp point (paper text).
    CommandedGrasp,
}

/// Reward weights and conventions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Radius within which a blanket vertex covers a body point in x-y, metres (default: 0.028, the paper's lambda).
    pub cover_radius_m: f32,
    /// Weight of the uncovered-target term (default: 100).
    pub uncover_target_weight: f32,
    /// Weight of the uncovered-non-target term (default: 100).
    pub uncover_nontarget_weight: f32,
    /// Weight of the covered-head term (default: 200).
    pub cover_head_weight: f32,
    /// Penalty applied when the pull is too long (default: 150).
    pub distance_penalty: f32,
    /// Pull length at or above which the distance penalty applies, metres (default: 1.5).
    pub max_pull_m: f32,
    /// Normalisation of the non-target term (default: reference).
    pub normalisation: Normalisation,
    /// Where the pull length is measured from (default: grasped-vertex).
    pub distance_from: DistanceFrom,
    /// Prune non-target points that the drop left uncovered and head points it covered (default: true, the
    /// reference code since December 2021).
    pub prune: bool,
}

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            cover_radius_m: 0.028,
            uncover_target_weight: 100.0,
            uncover_nontarget_weight: 100.0,
            cover_head_weight: 200.0,
            distance_penalty: 150.0,
            max_pull_m: 1.5,
            normalisation: Normalisation::Reference,
            distance_from: DistanceFrom::GraspedVertex,
            prune: true,
        }
    }
}

impl RewardConfig {
    /// Checks that the radius and pull threshold are positive and every weight finite and non-negative.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("reward.cover_radius_m", self.cover_radius_m)?;
        positive("reward.max_pull_m", self.max_pull_m)?;
        for (name, v) in [
            ("reward.uncover_target_weight", self.uncover_target_weight),
            (
                "reward.uncover_nontarget_weight",
                self.uncover_nontarget_weight,
            ),
            ("reward.cover_head_weight", self.cover_head_weight),
            ("reward.distance_penalty", self.distance_penalty),
        ] {
            non_negative(name, v)?;
        }
        Ok(())
    }
}

/// The point counts behind a reward (after pruning).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    /// |P_t|: all target points (never pruned).
    pub target_total: u32,
    /// rho_t: target points uncovered after the action.
    pub target_uncovered: u32,
    /// |P_n'|: non-target points covered after the drop (scored).
    pub nontarget_total: u32,
    /// rho_n: scored non-target points uncovered after the action.
    pub nontarget_uncovered: u32,
    /// |P_h'|: head points uncovered after the drop (scored).
    pub head_total: u32,
    /// rho_h: scored head points covered after the action.
    pub head_covered: u32,
    /// Non-target points removed because the drop left them uncovered.
    pub nontarget_pruned: u32,
    /// Head points removed because the drop covered them.
    pub head_pruned: u32,
}

/// The reward, term by term.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Reward {
    /// R: the sum of the four terms.
    pub total: f32,
    /// R_t >= 0.
    pub uncover_target: f32,
    /// R_n <= 0.
    pub uncover_nontarget: f32,
    /// R_h <= 0.
    pub cover_head: f32,
    /// R_d: 0 or minus the distance penalty.
    pub distance: f32,
}

/// True positives, false positives, false negatives and F1 (docs/REFERENCE.md 7.4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Target points uncovered.
    pub tp: u32,
    /// Scored non-target points uncovered.
    pub fp: u32,
    /// Target points still covered.
    pub fn_: u32,
    /// TP / (TP + (FP + FN) / 2); 0 when TP = 0.
    pub f1: f32,
}

impl Metrics {
    /// Metrics from the counts.
    pub fn from_counts(c: &Counts) -> Metrics {
        let tp = c.target_uncovered;
        let fp = c.nontarget_uncovered;
        let fn_ = c.target_total - c.target_uncovered;
        let denom = tp as f32 + 0.5 * (fp + fn_) as f32;
        let f1 = if tp == 0 { 0.0 } else { tp as f32 / denom };
        Metrics { tp, fp, fn_, f1 }
    }
}

/// Counts the scored points from the class of every point and its coverage before and after the action.
pub fn count(
    classes: &[PointClass],
    covered_before: &[bool],
    covered_after: &[bool],
    prune: bool,
) -> Counts {
    let mut c = Counts::default();
    for ((class, &before), &after) in classes.iter().zip(covered_before).zip(covered_after) {
        match class {
            PointClass::Target => {
                c.target_total += 1;
                c.target_uncovered += u32::from(!after);
            }
            PointClass::NonTarget => {
                if prune && !before {
                    c.nontarget_pruned += 1;
                } else {
                    c.nontarget_total += 1;
                    c.nontarget_uncovered += u32::from(!after);
                }
            }
            PointClass::Head => {
                if prune && before {
                    c.head_pruned += 1;
                } else {
                    c.head_total += 1;
                    c.head_covered += u32::from(after);
                }
            }
        }
    }
    c
}

/// The reward for the counts and the pull length (metres, measured as `config.distance_from` says).
pub fn reward(counts: &Counts, pull_length_m: f32, config: &RewardConfig) -> Reward {
    let ratio = |num: u32, den: u32| {
        if den == 0 {
            0.0
        } else {
            num as f32 / den as f32
        }
    };
    let uncover_target =
        config.uncover_target_weight * ratio(counts.target_uncovered, counts.target_total);
    let nontarget_den = match config.normalisation {
        Normalisation::Reference => counts.target_total,
        Normalisation::Paper => counts.nontarget_total,
    };
    let uncover_nontarget = if counts.nontarget_total == 0 {
        0.0
    } else {
        -config.uncover_nontarget_weight * ratio(counts.nontarget_uncovered, nontarget_den)
    };
    let cover_head = -config.cover_head_weight * ratio(counts.head_covered, counts.head_total);
    let distance = if pull_length_m >= config.max_pull_m {
        -config.distance_penalty
    } else {
        0.0
    };
    Reward {
        total: uncover_target + uncover_nontarget + cover_head + distance,
        uncover_target,
        uncover_nontarget,
        cover_head,
        distance,
    }
}

/// The lowest reward any rollout of this scene could score: every scored non-target point uncovered, every scored
/// head point covered, no target point uncovered, and the distance penalty. A diverged rollout scores this.
pub fn worst_reward(counts_before: &Counts, config: &RewardConfig) -> f32 {
    let worst = Counts {
        target_uncovered: 0,
        nontarget_uncovered: counts_before.nontarget_total,
        head_covered: counts_before.head_total,
        ..*counts_before
    };
    reward(&worst, f32::INFINITY, config).total
}

#[cfg(test)]
mod tests {
    use super::*;
    use PointClass::{Head, NonTarget, Target};

    #[test]
    fn pruning_drops_initially_uncovered_nontarget_and_initially_covered_head() {
        let classes = [Target, Target, NonTarget, NonTarget, NonTarget, Head, Head];
        let before = [true, false, true, false, true, true, false];
        let after = [false, false, false, false, true, true, true];
        let c = count(&classes, &before, &after, true);
        assert_eq!(
            c,
            Counts {
                target_total: 2,
                target_uncovered: 2,
                nontarget_total: 2,
                nontarget_uncovered: 1,
                head_total: 1,
                head_covered: 1,
                nontarget_pruned: 1,
                head_pruned: 1
            }
        );
        let unpruned = count(&classes, &before, &after, false);
        assert_eq!(
            (
                unpruned.nontarget_total,
                unpruned.nontarget_uncovered,
                unpruned.head_total,
                unpruned.head_covered
            ),
            (3, 2, 2, 2)
        );
    }

    #[test]
    fn reference_normalisation_divides_nontarget_by_target_count() {
        // docs/REFERENCE.md 7.3: code 4 uncovering all 1476 non-target points gives -690.
        let c = Counts {
            target_total: 214,
            target_uncovered: 0,
            nontarget_total: 1476,
            nontarget_uncovered: 1476,
            ..Counts::default()
        };
        let r = reward(&c, 0.5, &RewardConfig::default());
        assert!((r.uncover_nontarget - (-100.0 * 1476.0 / 214.0)).abs() < 1e-3);
        let paper = reward(
            &c,
            0.5,
            &RewardConfig {
                normalisation: Normalisation::Paper,
                ..RewardConfig::default()
            },
        );
        assert!((paper.uncover_nontarget + 100.0).abs() < 1e-4);
    }

    #[test]
    fn real_robot_left_arm_example_matches_reported_reward() {
        // docs/REFERENCE.md 7.3: recall 1.00, precision 0.24 => 100 - 100 * (1/0.24 - 1) = about -217 (paper: -222).
        let c = Counts {
            target_total: 100,
            target_uncovered: 100,
            nontarget_total: 1000,
            nontarget_uncovered: 317,
            ..Counts::default()
        };
        let r = reward(&c, 0.3, &RewardConfig::default());
        assert!((r.total - (-217.0)).abs() < 1e-3);
    }

    #[test]
    fn distance_penalty_applies_at_and_above_threshold() {
        let c = Counts {
            target_total: 10,
            ..Counts::default()
        };
        assert_eq!(reward(&c, 1.5, &RewardConfig::default()).distance, -150.0);
        assert_eq!(reward(&c, 1.4999, &RewardConfig::default()).distance, 0.0);
    }

    #[test]
    fn empty_head_and_nontarget_sets_score_zero() {
        let c = Counts {
            target_total: 10,
            target_uncovered: 5,
            ..Counts::default()
        };
        let r = reward(&c, 0.0, &RewardConfig::default());
        assert_eq!(
            (r.total, r.cover_head, r.uncover_nontarget),
            (50.0, 0.0, 0.0)
        );
    }

    #[test]
    fn f1_follows_the_paper_formula() {
        let c = Counts {
            target_total: 10,
            target_uncovered: 8,
            nontarget_total: 50,
            nontarget_uncovered: 4,
            ..Counts::default()
        };
        let m = Metrics::from_counts(&c);
        assert_eq!((m.tp, m.fp, m.fn_), (8, 4, 2));
        assert!((m.f1 - 8.0 / (8.0 + 3.0)).abs() < 1e-6);
        assert_eq!(
            Metrics::from_counts(&Counts {
                target_total: 10,
                ..Counts::default()
            })
            .f1,
            0.0
        );
    }

    #[test]
    fn worst_reward_is_a_lower_bound() {
        let before = Counts {
            target_total: 214,
            nontarget_total: 1400,
            head_total: 80,
            ..Counts::default()
        };
        let w = worst_reward(&before, &RewardConfig::default());
        assert!((w - (-100.0 * 1400.0 / 214.0 - 200.0 - 150.0)).abs() < 1e-2);
    }
}
