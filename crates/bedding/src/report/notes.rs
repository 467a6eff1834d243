//! The notes under RESULTS.md's table: why a target falls short of the paper, from what was measured (data
//! count, pose coverage, the PPO budget, the oracle).

use crate::pipeline::budget::Budget;
use crate::pipeline::paper::{PAPER_PPO_ROLLOUTS, paper_ppo_row, paper_row};
use crate::pipeline::results::{PpoResult, TargetResult};

/// F1 shortfall against the paper below which a target gets no explanatory note.
pub const SHORTFALL_F1: f64 = 0.05;

/// Why a target's PPO policy falls short of the paper's PPO: its training budget against the paper's, what the
/// last training batch reached, and the oracle (whether the task itself is solvable here).
pub fn ppo_shortfall_note(r: &TargetResult, p: &PpoResult, budget: &Budget) -> Option<String> {
    let (paper_f1, _, _) = paper_ppo_row(r.target)?;
    let ours = p.original.as_ref().map(|e| e.mean_f1);
    if ours.is_some_and(|f| f >= paper_f1 - SHORTFALL_F1) {
        return None;
    }
    let mut why = Vec::new();
    if let Some(e) = &p.train_error {
        why.push(format!("no PPO policy was trained ({e})"));
    }
    let share = 100.0 * p.rollouts as f64 / PAPER_PPO_ROLLOUTS as f64;
    if p.rollouts < PAPER_PPO_ROLLOUTS {
        why.push(format!(
            "it trained on {} rollouts ({} x {} per iteration), {share:.1} % of the paper's {PAPER_PPO_ROLLOUTS}: PPO learns \
             from its own samples, so a cut budget leaves it near its initial policy; more --ppo-rollouts would close \
             this part",
            p.rollouts,
            p.iterations,
            p.rollouts / p.iterations.max(1) as u64
        ));
    } else {
        why.push(format!(
            "it trained on the paper's budget ({} rollouts in {} iterations), so the gap is not the budget's",
            p.rollouts, p.iterations
        ));
    }
    if let Some(m) = p.final_batch_reward {
        why.push(format!(
            "its last training batch (sampled actions) averaged reward {m:.1}"
        ));
    }
    if r.oracle.mean_f1 < paper_f1 - SHORTFALL_F1 {
        why.push(format!(
            "even the per-pose CMA-ES oracle reaches only F1 {:.2} here, so the simulated task itself is harder than \
             in the paper's PyBullet scene and no policy can close the whole gap",
            r.oracle.mean_f1
        ));
    } else {
        why.push(format!(
            "the oracle reaches F1 {:.2}, so the task is solvable here and the gap is the PPO policy's",
            r.oracle.mean_f1
        ));
    }
    if budget.quick {
        why.push("this is a smoke-run budget".into());
    }
    Some(format!(
        "- **{}, PPO {}**: F1 {} against the paper's PPO {paper_f1:.2}: {}.",
        r.target,
        p.preset,
        ours.map_or("-".into(), |f| format!("{f:.2}")),
        why.join("; ")
    ))
}

/// Why a target falls short of the paper, from what was measured (data count, pose coverage, the oracle).
pub fn shortfall_note(r: &TargetResult, budget: &Budget) -> Option<String> {
    let (paper_f1, _, _) = paper_row(r.target)?;
    let ours = r.original.as_ref().map(|e| e.mean_f1);
    if ours.is_some_and(|f| f >= paper_f1 - SHORTFALL_F1) {
        return None;
    }
    let mut why = Vec::new();
    match (&r.model, &r.train_error) {
        (None, Some(e)) => why.push(format!(
            "no policy was trained ({e}): {} of {} rollouts scored above {}",
            r.collect.pairs_above_filter, r.collect.rollouts, budget.min_reward
        )),
        (Some(m), _) => why.push(format!(
            "the policy learned from {} pairs on {} poses{} ({} rollouts collected, {:.0} % of {} poses reached {})",
            m.pairs_train,
            m.poses_train,
            if r.fallback.is_some() {
                ", the best action of each pose, as too few rollouts passed the reward filter"
            } else {
                ""
            },
            r.collect.rollouts,
            100.0 * r.collect.solved_fraction,
            r.collect.poses,
            r.collect.reward_threshold
        )),
        (None, None) => {}
    }
    for p in &r.supervised_presets {
        match &p.original {
            Some(e) => why.push(format!(
                "the {} preset on the same data reaches F1 {:.2}",
                p.preset, e.mean_f1
            )),
            None => why.push(format!("the {} preset trained no model", p.preset)),
        }
    }
    if r.oracle.mean_f1 < paper_f1 - SHORTFALL_F1 {
        why.push(format!(
            "even the per-pose CMA-ES oracle reaches only F1 {:.2} here ({} episodes, at most {} rollouts each), so the simulated task itself (cloth physics, grasp, reward) is harder than in the paper's PyBullet scene: no policy trained on this data can close the gap; the physics is what would have to change",
            r.oracle.mean_f1, r.oracle.episodes, budget.oracle_rollouts
        ));
    } else {
        why.push(format!(
            "the oracle reaches F1 {:.2}, so the task is solvable here and the gap is the supervised policy's: more collection rollouts (pose coverage) and more pairs above the filter would close it",
            r.oracle.mean_f1
        ));
    }
    if budget.quick {
        why.push("this is a smoke-run budget".into());
    }
    Some(format!(
        "- **{}, supervised**: F1 {} against the paper's {paper_f1:.2}: {}.",
        r.target,
        ours.map_or("-".into(), |f| format!("{f:.2}")),
        why.join("; ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collect::CollectConfig;
    use crate::pipeline::budget::BudgetRequest;
    use crate::pipeline::results::fixtures::{result, stats};
    use human::Target;

    #[test]
    fn shortfall_notes_blame_the_task_when_the_oracle_also_falls_short() {
        let budget = Budget::new(&BudgetRequest::default(), &CollectConfig::default()).unwrap();
        // Within 0.05 of the paper (0.96): no note.
        assert!(shortfall_note(&result(Target::UpperBody, Some(0.93), 0.98), &budget).is_none());
        let policy_gap =
            shortfall_note(&result(Target::LowerLegs, Some(0.5), 0.99), &budget).unwrap();
        assert!(
            policy_gap.contains("the gap is the supervised policy's"),
            "{policy_gap}"
        );
        assert!(
            policy_gap.contains("the all-poses preset on the same data reaches F1 0.51"),
            "{policy_gap}"
        );
        let task_gap =
            shortfall_note(&result(Target::RightLowerLeg, Some(0.3), 0.4), &budget).unwrap();
        assert!(
            task_gap.contains("even the per-pose CMA-ES oracle"),
            "{task_gap}"
        );
        let no_model = shortfall_note(&result(Target::LeftArm, None, 0.3), &budget).unwrap();
        assert!(no_model.contains("no policy was trained"), "{no_model}");
        // Targets outside the paper's table get no comparison.
        assert!(shortfall_note(&result(Target::RightArm, Some(0.1), 0.1), &budget).is_none());
    }

    #[test]
    fn ppo_shortfall_notes_name_the_budget_the_oracle_and_a_failed_training() {
        let budget = Budget::new(&BudgetRequest::default(), &CollectConfig::default()).unwrap();
        let r = result(Target::LowerLegs, Some(0.9), 0.99);
        // Tuned reaches 0.5 against the paper's PPO 0.86 on 32 of 5000 rollouts, and the oracle solves the task.
        let note = ppo_shortfall_note(&r, &r.ppo[1], &budget).unwrap();
        assert!(
            note.starts_with("- **lower-legs, PPO tuned**: F1 0.50 against the paper's PPO 0.86"),
            "{note}"
        );
        assert!(
            note.contains("32 rollouts (1 x 32 per iteration), 0.6 % of the paper's 5000"),
            "{note}"
        );
        assert!(note.contains("the gap is the PPO policy's"), "{note}");
        assert!(!note.contains("smoke-run"), "{note}");
        // Within 0.05 of the paper's PPO: no note.
        let close = PpoResult {
            original: Some(stats(0.83, 70.0)),
            ..r.ppo[1].clone()
        };
        assert!(ppo_shortfall_note(&r, &close, &budget).is_none());
        let hard = result(Target::RightLowerLeg, Some(0.3), 0.4);
        let note = ppo_shortfall_note(&hard, &hard.ppo[1], &budget).unwrap();
        assert!(
            note.contains("even the per-pose CMA-ES oracle reaches only F1 0.40"),
            "{note}"
        );
        let failed = result(Target::LeftArm, None, 0.3);
        let note = ppo_shortfall_note(&failed, &failed.ppo[0], &budget).unwrap();
        assert!(note.contains("F1 - against the paper's PPO 0.35"), "{note}");
        assert!(
            note.contains("no PPO policy was trained (policy diverged)"),
            "{note}"
        );
        assert!(
            ppo_shortfall_note(
                &result(Target::RightArm, Some(0.1), 0.1),
                &r.ppo[1],
                &budget
            )
            .is_none()
        );
    }
}
