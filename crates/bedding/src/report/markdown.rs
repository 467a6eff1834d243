//! RESULTS.md: our table beside the paper's (its CMA-ES-data and PPO columns), the budget, the wall time of every
//! stage, the exact command, the shortfall notes, a typical rollout picture per target and links to the plots.

use std::fmt::Write as _;

use human::Target;
use policy::ppo::PpoConfig;

use crate::config::Config;
use crate::pipeline::budget::{Budget, ppo_iterations};
use crate::pipeline::paper::{
    PAPER_COLLECT_ROLLOUTS, PAPER_EPISODES, PAPER_PPO_ROLLOUTS, paper_ppo_row, paper_row,
};
use crate::pipeline::results::{EvalStats, TargetResult, ppo_of, supervised_of};
use crate::report::notes::{ppo_shortfall_note, shortfall_note};

/// Why a run has no PPO: the flag that skips it, or a further seed of `--seeds-ppo first`.
const NO_PPO_WHY: &str = "(--ppo-presets none, or a seed after the first with --seeds-ppo first)";

/// The F1 cell of an evaluation: its mean F1 to two places, `-` without one.
pub fn f1_cell(e: &Option<EvalStats>) -> String {
    e.as_ref()
        .map_or("-".into(), |e| format!("{:.2}", e.mean_f1))
}

/// The F1 cell of the model in the original conditions, marked (b) for a best-per-pose fallback model.
fn model_f1_cell(r: &TargetResult) -> String {
    let cell = f1_cell(&r.original);
    if r.fallback.is_some() && r.original.is_some() {
        format!("{cell} (b)")
    } else {
        cell
    }
}

fn reward_cell(e: &EvalStats) -> String {
    format!("{:.1} (+-{:.1})", e.mean_reward, e.std_reward)
}

/// The Markdown report.
pub fn results_markdown(
    results: &[TargetResult],
    budget: &Budget,
    command: &str,
    config: &Config,
    total_s: f64,
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Bodies Uncovered, reproduced: results\n");
    if budget.quick {
        let _ = writeln!(
            md,
            "> **Smoke run (`--quick`).** The collection budget below is cut {:.0}-fold from the paper's, {}the \
             evaluation {:.0}-fold, so these numbers show that the pipeline works end to end, not what the method \
             achieves. The full run is the same command without `--quick`.\n",
            PAPER_COLLECT_ROLLOUTS as f64 / budget.collect_rollouts.max(1) as f64,
            if budget.ppo_presets.is_empty() {
                String::new()
            } else {
                format!(
                    "PPO training {:.0}-fold and ",
                    PAPER_PPO_ROLLOUTS as f64 / budget.ppo_rollouts.max(1) as f64
                )
            },
            PAPER_EPISODES as f64 / budget.episodes.max(1) as f64
        );
    }
    let _ = writeln!(md, "Regenerate with:\n\n```sh\n{command}\n```\n");
    let default_config = *config
        == Config {
            seed: config.seed,
            target: config.target,
            ..Config::default()
        };
    let _ = writeln!(
        md,
        "bedding {} (build {}), seed {}, configuration {} (FNV-1a {}), blanket {} x {} vertices, {} substeps per \
         10 ms step. Evaluation poses are seeded; the model, the random floor and the oracle see the same poses.\n",
        env!("CARGO_PKG_VERSION"),
        crate::BUILD,
        config.seed,
        if default_config {
            "the defaults"
        } else {
            "custom (--config)"
        },
        crate::config::config_hash(&config.to_json()),
        config.grid.n_x,
        config.grid.n_y,
        config.physics.substeps
    );
    let _ = writeln!(md, "## Budget\n");
    let _ = writeln!(md, "| item | this run | paper |\n|---|---|---|");
    let _ = writeln!(
        md,
        "| CMA-ES collection rollouts per target | {} | {PAPER_COLLECT_ROLLOUTS} |",
        budget.collect_rollouts
    );
    let _ = writeln!(
        md,
        "| CMA-ES rollouts per pose during collection, at most | {} | 300 |",
        budget.rollouts_per_pose
    );
    let _ = writeln!(
        md,
        "| evaluation episodes per condition (model, random) | {} | {PAPER_EPISODES} |",
        budget.episodes
    );
    let _ = writeln!(
        md,
        "| oracle episodes (original conditions) | {} | - |",
        budget.oracle_episodes
    );
    let _ = writeln!(
        md,
        "| oracle rollouts per episode, at most | {} | - |",
        budget.oracle_rollouts
    );
    let _ = writeln!(
        md,
        "| training | {} epochs, batch 8, Adam 1e-3, pairs with reward > {}, 10 % of poses held out | 100 epochs, batch 8, Adam 1e-3, reward > 90 |",
        budget.epochs, budget.min_reward
    );
    for &p in &budget.supervised_presets {
        let c = p.train_config(&policy::supervised::TrainConfig {
            epochs: budget.epochs,
            min_reward: budget.min_reward,
            ..policy::supervised::TrainConfig::default()
        });
        let _ = writeln!(
            md,
            "| training, supervised preset {p} (same collection) | {} epochs, batch {}, Adam {:e}, pairs with reward > {}, {:.0} % of poses held out{}{}{} | - |",
            c.epochs,
            c.batch_size,
            c.learning_rate,
            c.min_reward,
            100.0 * c.holdout_fraction,
            if c.standardise {
                ", inputs standardised"
            } else {
                ""
            },
            if c.best_per_pose {
                ", best action per pose"
            } else {
                ""
            },
            match p.training_seeds(0).len() {
                1 => String::new(),
                n => format!(
                    ", the mean action of {n} networks (training seeds s to s + {})",
                    n - 1
                ),
            }
        );
    }
    if budget.ppo_presets.is_empty() {
        let _ = writeln!(
            md,
            "| PPO training rollouts per target and preset | none {NO_PPO_WHY} | {PAPER_PPO_ROLLOUTS} |"
        );
    }
    for &p in &budget.ppo_presets {
        let c = PpoConfig::preset(p);
        let iterations = ppo_iterations(budget.ppo_rollouts, p).unwrap_or(u32::MAX);
        let _ = writeln!(
            md,
            "| PPO training rollouts per target, preset {p} | {} ({iterations} x {} per iteration, {} epochs, lr {:e}) | {PAPER_PPO_ROLLOUTS} (157 x 32 = 5,024 in its checkpoints, 50 epochs, lr 5e-5) |",
            iterations as u64 * c.rollouts_per_iteration as u64,
            c.rollouts_per_iteration,
            c.epochs,
            c.learning_rate
        );
    }
    let _ = writeln!(md);

    let _ = writeln!(md, "## Against the paper (original conditions)\n");
    let ppo_text = if budget.ppo_presets.is_empty() {
        format!("PPO was not run {NO_PPO_WHY}.")
    } else {
        format!(
            "Paper PPO: its PPO policy (docs/REFERENCE.md §14.1, 100 trials, 5,000 training rollouts). Ours PPO: the \
             deterministic mean action of the policy trained with each preset ({}) on {} rollouts (rounded up to \
             whole iterations, see the budget), on the same episodes.",
            budget
                .ppo_presets
                .iter()
                .map(|p| p.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            budget.ppo_rollouts
        )
    };
    let _ = writeln!(
        md,
        "Paper supervised: the CMA-ES-data policy of docs/REFERENCE.md §14.1 (100 trials). Ours supervised: mean \
         over {} seeded episodes. {ppo_text} Random: uniform actions, {} episodes. Oracle: CMA-ES on each evaluation pose \
         itself (the ceiling of the data), {} episodes of at most {} rollouts. Rewards as mean (+-population std).\n",
        budget.episodes, budget.episodes, budget.oracle_episodes, budget.oracle_rollouts
    );
    let ppo_heads: String = budget
        .ppo_presets
        .iter()
        .map(|p| format!(" ours PPO {p} F1 |"))
        .collect();
    let ppo_paper_head = if budget.ppo_presets.is_empty() {
        ""
    } else {
        " paper PPO F1 |"
    };
    let columns = 5
        + budget.supervised_presets.len()
        + budget.ppo_presets.len()
        + usize::from(!budget.ppo_presets.is_empty());
    let supervised_heads: String = budget
        .supervised_presets
        .iter()
        .map(|p| format!(" ours supervised {p} F1 |"))
        .collect();
    let _ = writeln!(
        md,
        "| target | paper supervised F1 | ours supervised F1 |{supervised_heads}{ppo_paper_head}{ppo_heads} random F1 | oracle F1 |\n|{}",
        "---|".repeat(columns)
    );
    for r in results {
        let mut row = format!(
            "| {} | {} | {} |",
            r.target,
            paper_row(r.target).map_or("-".into(), |p| format!("{:.2}", p.0)),
            model_f1_cell(r)
        );
        for &p in &budget.supervised_presets {
            let _ = write!(
                row,
                " {} |",
                f1_cell(&supervised_of(r, p).and_then(|x| x.original.clone()))
            );
        }
        if !budget.ppo_presets.is_empty() {
            let _ = write!(
                row,
                " {} |",
                paper_ppo_row(r.target).map_or("-".into(), |p| format!("{:.2}", p.0))
            );
            for &p in &budget.ppo_presets {
                let _ = write!(
                    row,
                    " {} |",
                    f1_cell(&ppo_of(r, p).and_then(|x| x.original.clone()))
                );
            }
        }
        let _ = writeln!(
            md,
            "{row} {:.2} | {:.2} |",
            r.random.mean_f1, r.oracle.mean_f1
        );
    }
    if results.iter().any(|r| r.fallback.is_some()) {
        let _ = writeln!(
            md,
            "\n(b): fewer than two rollouts passed the filter reward > {} (or all of them fell in the held-out \
             poses), so this model was trained on the best action of each pose instead (the best-per-pose option, \
             reward filter off). It is not the paper's recipe.",
            budget.min_reward
        );
    }
    let ppo_heads: String = budget
        .ppo_presets
        .iter()
        .map(|p| format!(" ours PPO {p} reward |"))
        .collect();
    let ppo_paper_head = if budget.ppo_presets.is_empty() {
        ""
    } else {
        " paper PPO reward |"
    };
    let supervised_heads: String = budget
        .supervised_presets
        .iter()
        .map(|p| format!(" ours supervised {p} reward |"))
        .collect();
    let _ = writeln!(
        md,
        "\n| target | paper supervised reward | ours supervised reward |{supervised_heads}{ppo_paper_head}{ppo_heads} random reward | oracle reward |\n|{}",
        "---|".repeat(columns)
    );
    let paper_reward =
        |p: Option<(f64, f64, f64)>| p.map_or("-".into(), |(_, m, s)| format!("{m:.1} (+-{s:.1})"));
    for r in results {
        let mut row = format!(
            "| {} | {} | {} |",
            r.target,
            paper_reward(paper_row(r.target)),
            r.original.as_ref().map_or("-".into(), reward_cell)
        );
        for &p in &budget.supervised_presets {
            let _ = write!(
                row,
                " {} |",
                supervised_of(r, p)
                    .and_then(|x| x.original.as_ref())
                    .map_or("-".into(), reward_cell)
            );
        }
        if !budget.ppo_presets.is_empty() {
            let _ = write!(row, " {} |", paper_reward(paper_ppo_row(r.target)));
            for &p in &budget.ppo_presets {
                let _ = write!(
                    row,
                    " {} |",
                    ppo_of(r, p)
                        .and_then(|x| x.original.as_ref())
                        .map_or("-".into(), reward_cell)
                );
            }
        }
        let _ = writeln!(
            md,
            "{row} {} | {} |",
            reward_cell(&r.random),
            reward_cell(&r.oracle)
        );
    }
    let _ = writeln!(
        md,
        "\n## Robustness (each policy under varied conditions)\n"
    );
    let _ = writeln!(
        md,
        "| target | policy | original F1 | varied blanket F1 | varied body F1 | original reward | varied blanket reward | varied body reward |\n|---|---|---|---|---|---|---|---|"
    );
    for r in results {
        let t = r.target;
        robustness_row(
            &mut md,
            t,
            "supervised",
            [&r.original, &r.vary_blanket, &r.vary_body],
        );
        for p in &r.supervised_presets {
            let label = format!("supervised {}", p.preset);
            robustness_row(
                &mut md,
                t,
                &label,
                [&p.original, &p.vary_blanket, &p.vary_body],
            );
        }
        for p in &r.ppo {
            let label = format!("PPO {}", p.preset);
            robustness_row(
                &mut md,
                t,
                &label,
                [&p.original, &p.vary_blanket, &p.vary_body],
            );
        }
    }
    let _ = writeln!(md, "\n## Data and training\n");
    let _ = writeln!(
        md,
        "| target | rollouts | poses | poses reaching the stop reward | rollouts with reward > {} | train / held-out pairs | final train MSE | final held-out MSE |\n|---|---|---|---|---|---|---|---|",
        budget.min_reward
    );
    for r in results {
        let c = &r.collect;
        let (pairs, train_mse, holdout_mse) = match &r.model {
            Some(m) => (
                format!("{} / {}", m.pairs_train, m.pairs_holdout),
                format!("{:.4}", m.final_train_mse),
                m.final_holdout_mse
                    .map_or("-".into(), |h| format!("{h:.4}")),
            ),
            None => ("no model".into(), "-".into(), "-".into()),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.0} % (>= {}) | {} | {pairs} | {train_mse} | {holdout_mse} |",
            r.target,
            c.rollouts,
            c.poses,
            100.0 * c.solved_fraction,
            c.reward_threshold,
            c.pairs_above_filter
        );
    }
    if !budget.ppo_presets.is_empty() {
        let _ = writeln!(
            md,
            "\nPPO (`bedding train --algo ppo`, fresh random poses each iteration; the paper: {PAPER_PPO_ROLLOUTS} \
             rollouts, 5,024 in its checkpoints):\n\n\
             | target | preset | iterations | rollouts | resumed from iteration | last batch mean reward (sampled) | train s (this run) | eval s |\n|---|---|---|---|---|---|---|---|"
        );
        for r in results {
            for p in &r.ppo {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {} | {} | {:.1} | {:.1} |",
                    r.target,
                    p.preset,
                    p.iterations,
                    p.rollouts,
                    p.resumed_iterations,
                    match (&p.train_error, p.final_batch_reward) {
                        (Some(e), _) => format!("no model: {e}"),
                        (None, Some(m)) => format!("{m:.1}"),
                        (None, None) => "-".into(),
                    },
                    p.train_s,
                    p.eval_s
                );
            }
        }
    }
    let _ = writeln!(md, "\n## Wall time per stage (seconds)\n");
    let _ = writeln!(
        md,
        "| target | collect | train | eval (3 conditions) | PPO train (all presets) | PPO eval (all presets, 3 conditions) | random | oracle | pictures | total |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in results {
        let t = &r.times;
        let _ = writeln!(
            md,
            "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
            r.target,
            t.collect_s,
            t.train_s,
            t.eval_s,
            t.ppo_train_s,
            t.ppo_eval_s,
            t.random_s,
            t.oracle_s,
            t.pictures_s,
            t.total_s()
        );
    }
    let _ = writeln!(
        md,
        "\nWhole run: {total_s:.0} s ({:.1} min) on {} threads. A resumed collection or PPO checkpoint counts only the \
         part simulated in this run, a reused evaluation report (same inputs) 0.\n",
        total_s / 60.0,
        rayon::current_num_threads()
    );
    let notes: Vec<String> = results
        .iter()
        .flat_map(|r| [shortfall_note(r, budget), ppo_shortfall_note(r, budget)])
        .flatten()
        .collect();
    let _ = writeln!(md, "## Where we fall short of the paper\n");
    if notes.is_empty() {
        let _ = writeln!(
            md,
            "On every target the best supervised policy meets or beats the paper's CMA-ES cell and the best PPO \
             policy the paper's PPO cell.\n"
        );
    } else {
        let _ = writeln!(
            md,
            "One note per target and pipeline whose best policy (over the paper protocol and the presets) is below \
             the paper's cell, with what was measured.\n"
        );
        for n in notes {
            let _ = writeln!(md, "{n}");
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "## Figures\n");
    let _ = writeln!(
        md,
        "![F1 and reward per target: paper, ours, the bounds](summary.png)\n"
    );
    for r in results {
        let t = r.target;
        let _ = writeln!(md, "### {t}\n");
        match &r.picture {
            Some(p) => {
                let _ = writeln!(
                    md,
                    "Typical rollout: {p}.\n\n![{t}: typical rollout]({t}/rollout.png)\n"
                );
            }
            None => {
                let _ = writeln!(md, "No rollout picture (no episodes).\n");
            }
        }
        let _ = write!(md, "Plots: [collection]({t}/collect.png)");
        if r.model.is_some() {
            let _ = write!(
                md,
                ", [training]({t}/train.png), [eval original]({t}/eval-original.png), \
                 [eval varied blanket]({t}/eval-vary-blanket.png), [eval varied body]({t}/eval-vary-body.png)"
            );
        }
        for p in &r.supervised_presets {
            let pr = p.preset;
            if p.original.is_some() {
                let _ = write!(
                    md,
                    ", [supervised {pr} original]({t}/eval-supervised-{pr}-original.png), \
                     [supervised {pr} varied blanket]({t}/eval-supervised-{pr}-vary-blanket.png), \
                     [supervised {pr} varied body]({t}/eval-supervised-{pr}-vary-body.png)"
                );
            }
        }
        for p in &r.ppo {
            let pr = p.preset;
            if p.original.is_some() {
                let _ = write!(
                    md,
                    ", [PPO {pr} training]({t}/train-ppo-{pr}.png), [PPO {pr} original]({t}/eval-ppo-{pr}-original.png), \
                     [PPO {pr} varied blanket]({t}/eval-ppo-{pr}-vary-blanket.png), \
                     [PPO {pr} varied body]({t}/eval-ppo-{pr}-vary-body.png)"
                );
            }
        }
        let _ = writeln!(
            md,
            ", [random]({t}/eval-random.png), [oracle]({t}/eval-oracle.png).\n"
        );
    }
    md
}

/// One row of the robustness table: `policy`'s F1 and reward in the original, varied-blanket and varied-body
/// conditions.
fn robustness_row(md: &mut String, target: Target, policy: &str, evals: [&Option<EvalStats>; 3]) {
    let rw = |e: &Option<EvalStats>| e.as_ref().map_or("-".into(), reward_cell);
    let _ = writeln!(
        md,
        "| {target} | {policy} | {} | {} | {} | {} | {} | {} |",
        f1_cell(evals[0]),
        f1_cell(evals[1]),
        f1_cell(evals[2]),
        rw(evals[0]),
        rw(evals[1]),
        rw(evals[2])
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collect::CollectConfig;
    use crate::pipeline::budget::BudgetRequest;
    use crate::pipeline::results::fixtures::result;
    use human::Target;

    fn quick_request() -> BudgetRequest {
        BudgetRequest {
            quick: true,
            ..BudgetRequest::default()
        }
    }

    #[test]
    fn the_markdown_holds_the_table_the_budget_and_the_smoke_run_warning() {
        let results = [
            result(Target::UpperBody, Some(0.95), 0.98),
            result(Target::LeftArm, None, 0.3),
        ];
        let quick = Budget::new(&quick_request(), &CollectConfig::default()).unwrap();
        let md = results_markdown(
            &results,
            &quick,
            "bedding reproduce --quick",
            &Config::default(),
            12.0,
        );
        assert!(md.contains("**Smoke run (`--quick`).**"));
        assert!(
            md.contains("cut 33-fold from the paper's, PPO training 156-fold and"),
            "{md}"
        );
        for row in [
            // F1: paper supervised, ours supervised (paper protocol, all-poses preset), paper PPO, ours PPO paper
            // and tuned, random, oracle.
            "| target | paper supervised F1 | ours supervised F1 | ours supervised all-poses F1 | ours supervised ensemble F1 | paper PPO F1 | ours PPO paper F1 | ours PPO tuned F1 | random F1 | oracle F1 |\n|---|---|---|---|---|---|---|---|---|---|",
            "| upper-body | 0.96 | 0.95 | 0.96 | - | 0.96 | 0.45 | 0.50 | 0.20 | 0.98 |",
            "| left-arm | 0.20 | - | - | - | 0.35 | - | 0.50 | 0.20 | 0.30 |",
            "| upper-body | 91.5 (+-4.6) | 50.0 (+-1.0) | 52.0 (+-1.0) | - | 92.9 (+-3.4) | 30.0 (+-1.0) | 30.0 (+-1.0) | -100.0 (+-1.0) | 90.0 (+-1.0) |",
            "| training, supervised preset ensemble (same collection) | 100 epochs, batch 8, Adam 1e-3, pairs with reward > 90, 0 % of poses held out, the mean action of 5 networks (training seeds s to s + 4) | - |",
            "| upper-body | supervised all-poses | 0.96 | 0.95 | 0.95 | 52.0 (+-1.0) | 41.0 (+-1.0) | 46.0 (+-1.0) |",
            "| training, supervised preset all-poses (same collection) | 100 epochs, batch 8, Adam 1e-3, pairs with reward > 90, 0 % of poses held out | - |",
            "[supervised all-poses original](upper-body/eval-supervised-all-poses-original.png)",
            "| upper-body | PPO tuned | 0.50 | 0.50 | 0.50 | 30.0 (+-1.0) | 20.0 (+-1.0) | 25.0 (+-1.0) |",
            "| PPO training rollouts per target, preset tuned | 32 (1 x 32 per iteration, 50 epochs, lr 5e-5) | 5000 (157 x 32 = 5,024 in its checkpoints, 50 epochs, lr 5e-5) |",
            "| upper-body | paper | 1 | 32 | 0 | 20.0 | 1.0 | 1.0 |",
            "| left-arm | paper | 1 | 32 | 0 | no model: policy diverged | 1.0 | 1.0 |",
            "| target | collect | train | eval (3 conditions) | PPO train (all presets) | PPO eval (all presets, 3 conditions) |",
            "- **upper-body, PPO**: best F1 0.50 (tuned) against the paper's PPO 0.96, short by 0.46.",
            "[PPO tuned original](upper-body/eval-ppo-tuned-original.png)",
        ] {
            assert!(md.contains(row), "lacks {row:?}:\n{md}");
        }
        // No PPO links for a preset without a model.
        assert!(!md.contains("left-arm/eval-ppo-paper-original.png"), "{md}");
        assert!(md.contains("configuration the defaults"));
        let no_ppo = Budget::new(
            &BudgetRequest {
                ppo_presets: vec![],
                ..quick_request()
            },
            &CollectConfig::default(),
        )
        .unwrap();
        let results_no_ppo = results.clone().map(|r| TargetResult { ppo: vec![], ..r });
        let md = results_markdown(&results_no_ppo, &no_ppo, "c", &Config::default(), 1.0);
        assert!(
            md.contains("| upper-body | 0.96 | 0.95 | 0.96 | - | 0.20 | 0.98 |"),
            "{md}"
        );
        assert!(
            md.contains(
                "| PPO training rollouts per target and preset | none (--ppo-presets none, or a seed after the first with --seeds-ppo first) | 5000 |"
            ),
            "{md}"
        );
        assert!(!md.contains("paper PPO"), "{md}");
        assert!(
            md.contains("cut 33-fold from the paper's, the evaluation 10-fold"),
            "{md}"
        );
        let full = Budget::new(&BudgetRequest::default(), &CollectConfig::default()).unwrap();
        let md = results_markdown(
            &results,
            &full,
            "bedding reproduce",
            &Config::default(),
            12.0,
        );
        assert!(!md.contains("Smoke run"));
    }
}
