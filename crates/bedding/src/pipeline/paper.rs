//! The paper's published numbers (its simulation tables and training budgets) and the counts of a full and of a
//! `--quick` reproduction run.

use human::Target;

/// The paper's CMA-ES-data supervised policy in simulation (docs/REFERENCE.md §14.1, 100 trials each): target,
/// mean F1, mean reward, reward standard deviation.
pub const PAPER_CMAES: [(Target, f64, f64, f64); 6] = [
    (Target::RightLowerLeg, 0.78, 44.4, 75.4),
    (Target::LeftArm, 0.20, -10.5, 70.7),
    (Target::LowerLegs, 0.93, 84.8, 11.9),
    (Target::UpperBody, 0.96, 91.5, 4.6),
    (Target::LowerBody, 0.91, 65.1, 45.5),
    (Target::EntireBody, 0.94, 88.7, 7.5),
];

/// The paper's PPO policy in simulation (docs/REFERENCE.md §14.1, 100 trials each): target, mean F1, mean reward,
/// reward standard deviation.
pub const PAPER_PPO: [(Target, f64, f64, f64); 6] = [
    (Target::RightLowerLeg, 0.72, 54.6, 36.5),
    (Target::LeftArm, 0.35, 4.4, 76.7),
    (Target::LowerLegs, 0.86, 69.7, 55.2),
    (Target::UpperBody, 0.96, 92.9, 3.4),
    (Target::LowerBody, 0.89, 72.0, 37.6),
    (Target::EntireBody, 0.94, 87.2, 17.4),
];

/// The paper's PPO training budget per policy, rollouts (docs/REFERENCE.md §14.3; its checkpoints hold 5,024, 157
/// iterations of 32).
pub const PAPER_PPO_ROLLOUTS: u64 = 5000;
/// PPO training rollouts per target and preset of a `--quick` smoke run: one iteration of the presets' 32 (the
/// smallest whole batch; every PPO rollout and evaluation episode builds a fresh scene, which dominates the cost).
pub const QUICK_PPO_ROLLOUTS: u64 = 32;
/// The paper's collection budget per target, rollouts (docs/REFERENCE.md §14.3).
pub const PAPER_COLLECT_ROLLOUTS: u64 = 5000;
/// The paper's evaluation trials per target.
pub const PAPER_EPISODES: u32 = 100;
/// Oracle episodes per condition of a full run (each may cost the whole per-pose CMA-ES budget).
pub const FULL_ORACLE_EPISODES: u32 = 20;
/// Collection rollouts per target of a `--quick` smoke run.
pub const QUICK_COLLECT_ROLLOUTS: u64 = 150;
/// CMA-ES rollouts per pose at most in a `--quick` collection (4 generations of 8), so that its few rollouts
/// cover several poses instead of one hard pose.
pub const QUICK_ROLLOUTS_PER_POSE: u32 = 32;
/// Evaluation episodes of a `--quick` run (model and random floor).
pub const QUICK_EPISODES: u32 = 10;
/// Oracle episodes of a `--quick` run.
pub const QUICK_ORACLE_EPISODES: u32 = 3;
/// Oracle rollouts per episode of a `--quick` run (8 generations of 8).
pub const QUICK_ORACLE_ROLLOUTS: u32 = 64;

/// The paper's row for `target`, if it is one of the paper's six: mean F1, mean reward, reward standard deviation.
pub fn paper_row(target: Target) -> Option<(f64, f64, f64)> {
    PAPER_CMAES
        .iter()
        .find(|p| p.0 == target)
        .map(|p| (p.1, p.2, p.3))
}

/// The paper's PPO row for `target`, if it is one of the paper's six: mean F1, mean reward, reward standard
/// deviation.
pub fn paper_ppo_row(target: Target) -> Option<(f64, f64, f64)> {
    PAPER_PPO
        .iter()
        .find(|p| p.0 == target)
        .map(|p| (p.1, p.2, p.3))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_table_covers_the_six_paper_targets_in_order() {
        let targets: Vec<Target> = PAPER_CMAES.iter().map(|p| p.0).collect();
        assert_eq!(targets, Target::PAPER);
        let targets: Vec<Target> = PAPER_PPO.iter().map(|p| p.0).collect();
        assert_eq!(targets, Target::PAPER);
    }
}
