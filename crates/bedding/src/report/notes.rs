//! The notes under RESULTS.md's table: why a target's best policy of a pipeline falls short of the paper's cell
//! (any shortfall, however small), from what was measured: the data count, every variant tried with its F1, the
//! PPO budget and last training batch, clipped grasps and uncovered points, and the oracle.

use crate::pipeline::budget::Budget;
use crate::pipeline::paper::{PAPER_PPO_ROLLOUTS, paper_ppo_row, paper_row};
use crate::pipeline::results::{EvalStats, PpoResult, TargetResult};

/// `text` with its first letter capitalised (the notes' clauses begin a sentence).
fn sentence(text: &str) -> String {
    let mut chars = text.chars();
    chars
        .next()
        .map_or(String::new(), |c| c.to_uppercase().chain(chars).collect())
}

/// Whether an F1 meets a paper cell as the table shows both: to two decimal places (the paper's precision).
fn meets(f1: f64, paper_f1: f64) -> bool {
    (f1 * 100.0).round() >= (paper_f1 * 100.0).round()
}

/// The oracle's verdict: where the search on each evaluation pose ends against the paper's cell. The oracle
/// maximises the reward, not F1, so its F1 bounds nothing (a policy can reach a higher F1 at a lower reward); and it
/// is a budgeted search from the collection's start (the bed centre), so its reward bounds a policy's only as far
/// as the search reaches: when a policy of the same run scores a higher reward on the same poses, the note says so.
fn oracle_clause(
    r: &TargetResult,
    paper_f1: f64,
    budget: &Budget,
    best: f64,
    learner: &str,
) -> String {
    let o = &r.oracle;
    let measured = format!(
        "the oracle (CMA-ES on each evaluation pose itself, {} episodes of at most {} rollouts) reaches F1 {:.2} \
         at reward {:.1}",
        o.episodes, budget.oracle_rollouts, o.mean_f1, o.mean_reward
    );
    if o.mean_f1 >= paper_f1 {
        return format!(
            "{measured}, {:.2} above the best policy: the task is solvable on these poses, and the gap lies between \
             what a search finds per pose and what one {learner} policy generalises over poses",
            o.mean_f1 - best
        );
    }
    let verdict = match best_reward_policy(r) {
        Some((name, e)) if e.mean_reward > o.mean_reward => format!(
            "the {name} policy scores more on the same poses (reward {:.1}, F1 {:.2}), so the oracle's search stops \
             short of the reward's maximum here and bounds nothing",
            e.mean_reward, e.mean_f1
        ),
        _ => "no policy of this run scores a higher reward, so the run cannot tell whether the task is harder here \
              or the search stops short (a search started at a policy's action instead: docs/beyond/BEYOND.md, \
              \"Run-time planner\")"
            .to_string(),
    };
    format!(
        "{measured}, below the paper's cell; the oracle maximises the reward, not F1, from the bed centre with a \
         budget, and {verdict}"
    )
}

/// The policy of the run with the highest mean reward in the original conditions (the paper protocol, the
/// supervised presets, the PPO presets), with its name.
fn best_reward_policy(r: &TargetResult) -> Option<(String, &EvalStats)> {
    let protocol = r
        .original
        .iter()
        .map(|e| ("supervised (paper protocol)".to_string(), e));
    let presets = r.supervised_presets.iter().filter_map(|p| {
        p.original
            .as_ref()
            .map(|e| (format!("supervised {}", p.preset), e))
    });
    let ppo = r.ppo.iter().filter_map(|p| {
        p.original
            .as_ref()
            .map(|e| (format!("PPO {}", p.preset), e))
    });
    protocol
        .chain(presets)
        .chain(ppo)
        .max_by(|a, b| a.1.mean_reward.total_cmp(&b.1.mean_reward))
}

/// One evaluation's measured facts: F1, reward, clipped grasps and uncovered target points.
fn eval_facts(e: &EvalStats) -> String {
    let mut facts = format!(
        "F1 {:.2}, reward {:.1}, {} of {} grasps clipped, {:.0} target points uncovered per episode",
        e.mean_f1, e.mean_reward, e.clipped, e.episodes, e.mean_tp
    );
    if e.mean_tp < 1.0 {
        facts += " (it uncovers nothing: a collapsed policy)";
    }
    facts
}

/// Why a target's best PPO policy falls short of the paper's PPO cell: per preset its evaluation, its training
/// budget against the paper's and its last training batch, then the oracle (whether the task is solvable here).
pub fn ppo_shortfall_note(r: &TargetResult, budget: &Budget) -> Option<String> {
    let (paper_f1, _, _) = paper_ppo_row(r.target)?;
    let best = r
        .ppo
        .iter()
        .filter_map(|p| p.original.as_ref().map(|e| (e.mean_f1, p.preset)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    if r.ppo.is_empty() || best.is_some_and(|(f, _)| meets(f, paper_f1)) {
        return None;
    }
    let mut why: Vec<String> = r.ppo.iter().map(ppo_preset_facts).collect();
    why.push(oracle_clause(
        r,
        paper_f1,
        budget,
        best.map_or(0.0, |b| b.0),
        "PPO",
    ));
    if budget.quick {
        why.push("this is a smoke-run budget".into());
    }
    Some(format!(
        "- **{}, PPO**: best {} against the paper's PPO {paper_f1:.2}{}. {}.",
        r.target,
        best.map_or("-".into(), |(f, p)| format!("F1 {f:.2} ({p})")),
        best.map_or(String::new(), |(f, _)| format!(
            ", short by {:.2}",
            paper_f1 - f
        )),
        sentence(&why.join("; "))
    ))
}

/// One PPO preset's measured facts for [`ppo_shortfall_note`].
fn ppo_preset_facts(p: &PpoResult) -> String {
    let share = 100.0 * p.rollouts as f64 / PAPER_PPO_ROLLOUTS as f64;
    let mut facts = match (&p.original, &p.train_error) {
        (_, Some(e)) => format!("preset {}: no policy was trained ({e})", p.preset),
        (Some(e), None) => format!("preset {}: {}", p.preset, eval_facts(e)),
        (None, None) => format!("preset {}: not evaluated", p.preset),
    };
    facts += &format!(
        ", trained on {} rollouts ({} x {} per iteration, {share:.1} % of the paper's {PAPER_PPO_ROLLOUTS})",
        p.rollouts,
        p.iterations,
        p.rollouts / p.iterations.max(1) as u64
    );
    if let Some(m) = p.final_batch_reward {
        facts += &format!(", its last training batch (sampled actions) averaging reward {m:.1}");
    }
    facts
}

/// Why a target's best supervised policy (the paper's protocol or a preset on the same data) falls short of the
/// paper's cell: the data (rollouts, poses, pairs), every variant tried with its F1, and the oracle.
pub fn shortfall_note(r: &TargetResult, budget: &Budget) -> Option<String> {
    let (paper_f1, _, _) = paper_row(r.target)?;
    let mut tried: Vec<(String, Option<f64>)> = vec![(
        "paper protocol".into(),
        r.original.as_ref().map(|e| e.mean_f1),
    )];
    for p in &r.supervised_presets {
        tried.push((
            format!("{} preset", p.preset),
            p.original.as_ref().map(|e| e.mean_f1),
        ));
    }
    let best = tried
        .iter()
        .filter_map(|(name, f)| f.map(|f| (f, name.clone())))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    if best.as_ref().is_some_and(|(f, _)| meets(*f, paper_f1)) {
        return None;
    }
    let c = &r.collect;
    let mut why = vec![format!(
        "data: {} rollouts on {} poses, {:.0} % of the poses reached reward {}, {} rollouts above the training \
         filter {}",
        c.rollouts,
        c.poses,
        100.0 * c.solved_fraction,
        c.reward_threshold,
        c.pairs_above_filter,
        budget.min_reward
    )];
    match (&r.model, &r.train_error) {
        (None, Some(e)) => why.push(format!("the paper protocol trained no policy ({e})")),
        (Some(m), _) => why.push(format!(
            "the paper protocol learned from {} pairs on {} poses{}",
            m.pairs_train,
            m.poses_train,
            if r.fallback.is_some() {
                " (the best action of each pose, as too few rollouts passed the filter)"
            } else {
                ""
            }
        )),
        (None, None) => {}
    }
    let cells: Vec<String> = tried
        .iter()
        .map(|(name, f)| match f {
            Some(f) => format!("{name} {f:.2}"),
            None => format!("{name} no model"),
        })
        .collect();
    why.push(format!(
        "tried on the same data: {} (variants measured outside `reproduce`: docs/NETWORKS.md section 4.1)",
        cells.join(", ")
    ));
    if let Some(e) = &r.original {
        why.push(format!(
            "the paper protocol's evaluation: {}",
            eval_facts(e)
        ));
    }
    why.push(oracle_clause(
        r,
        paper_f1,
        budget,
        best.as_ref().map_or(0.0, |b| b.0),
        "supervised",
    ));
    if budget.quick {
        why.push("this is a smoke-run budget".into());
    }
    Some(format!(
        "- **{}, supervised**: best {} against the paper's {paper_f1:.2}{}. {}.",
        r.target,
        best.as_ref()
            .map_or("-".into(), |(f, name)| format!("F1 {f:.2} ({name})")),
        best.as_ref().map_or(String::new(), |(f, _)| format!(
            ", short by {:.2}",
            paper_f1 - f
        )),
        sentence(&why.join("; "))
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collect::CollectConfig;
    use crate::pipeline::budget::BudgetRequest;
    use crate::pipeline::results::fixtures::{result, stats};
    use human::Target;

    fn budget() -> Budget {
        Budget::new(&BudgetRequest::default(), &CollectConfig::default()).unwrap()
    }

    #[test]
    fn a_supervised_note_appears_for_any_shortfall_of_the_best_variant() {
        // Upper-body's paper cell is 0.96: the protocol 0.96 and the all-poses preset 0.97 meet it, so no note.
        assert!(shortfall_note(&result(Target::UpperBody, Some(0.96), 0.98), &budget()).is_none());
        // 0.93 and 0.94: short by 0.02, which gets a note naming the best variant.
        let note = shortfall_note(&result(Target::UpperBody, Some(0.93), 0.98), &budget()).unwrap();
        assert!(
            note.starts_with(
                "- **upper-body, supervised**: best F1 0.94 (all-poses preset) against the paper's 0.96, short by 0.02."
            ),
            "{note}"
        );
        assert!(note.contains("Data: 150 rollouts on 5 poses, 40 % of the poses reached reward 95, 12 rollouts above the training filter 90"), "{note}");
        assert!(
            note.contains("tried on the same data: paper protocol 0.93, all-poses preset 0.94"),
            "{note}"
        );
        assert!(
            note.contains("0 of 10 grasps clipped, 93 target points uncovered per episode"),
            "{note}"
        );
        assert!(
            note.contains("reaches F1 0.98 at reward 90.0, 0.04 above the best policy"),
            "{note}"
        );
        // Targets outside the paper's table get no comparison.
        assert!(shortfall_note(&result(Target::RightArm, Some(0.1), 0.1), &budget()).is_none());
    }

    #[test]
    fn a_note_says_an_oracle_below_the_paper_bounds_the_reward_not_f1() {
        let note =
            shortfall_note(&result(Target::RightLowerLeg, Some(0.3), 0.4), &budget()).unwrap();
        assert!(
            note.contains("reaches F1 0.40 at reward 90.0, below the paper's cell; the oracle maximises the reward, not F1"),
            "{note}"
        );
        // The fixture's policies score at most 52: none above the oracle's 90, so the note says the run cannot tell.
        assert!(
            note.contains("no policy of this run scores a higher reward"),
            "{note}"
        );
        let no_model = shortfall_note(&result(Target::LeftArm, None, 0.3), &budget()).unwrap();
        assert!(
            no_model.contains("the paper protocol trained no policy (too few pairs)"),
            "{no_model}"
        );
        assert!(no_model.contains("paper protocol no model"), "{no_model}");
    }

    #[test]
    fn a_note_says_when_a_policy_outscores_an_oracle_below_the_paper() {
        let mut r = result(Target::RightLowerLeg, Some(0.3), 0.4);
        r.ppo[1].original = Some(stats(0.35, 95.0));
        let note = shortfall_note(&r, &budget()).unwrap();
        assert!(
            note.contains("the PPO tuned policy scores more on the same poses (reward 95.0, F1 0.35), so the oracle's search stops short"),
            "{note}"
        );
    }

    #[test]
    fn a_ppo_note_covers_the_best_preset_and_names_each_presets_measurements() {
        let r = result(Target::LowerLegs, Some(0.9), 0.99);
        // Paper preset 0.40, tuned 0.50 against the paper's PPO 0.86 on 32 of 5000 rollouts.
        let note = ppo_shortfall_note(&r, &budget()).unwrap();
        assert!(
            note.starts_with("- **lower-legs, PPO**: best F1 0.50 (tuned) against the paper's PPO 0.86, short by 0.36."),
            "{note}"
        );
        assert!(
            note.contains("short by 0.36. Preset paper: F1 0.40, reward 30.0"),
            "{note}"
        );
        assert!(
            note.contains(
                "trained on 32 rollouts (1 x 32 per iteration, 0.6 % of the paper's 5000)"
            ),
            "{note}"
        );
        assert!(
            note.contains("last training batch (sampled actions) averaging reward 20.0"),
            "{note}"
        );
        assert!(!note.contains("smoke-run"), "{note}");
        // A preset at the paper's cell: no note for the target.
        let mut met = r.clone();
        met.ppo[1].original = Some(stats(0.86, 70.0));
        assert!(ppo_shortfall_note(&met, &budget()).is_none());
        // A collapsed preset says so from its uncovered points.
        let mut collapsed = r.clone();
        collapsed.ppo[0].original = Some(stats(0.0, 0.0));
        let note = ppo_shortfall_note(&collapsed, &budget()).unwrap();
        assert!(
            note.contains(
                "0 target points uncovered per episode (it uncovers nothing: a collapsed policy)"
            ),
            "{note}"
        );
        let failed = result(Target::RightLowerLeg, None, 0.3);
        let note = ppo_shortfall_note(&failed, &budget()).unwrap();
        assert!(
            note.contains("Preset paper: no policy was trained (policy diverged)"),
            "{note}"
        );
        assert!(ppo_shortfall_note(&result(Target::RightArm, Some(0.1), 0.1), &budget()).is_none());
    }
}
