//! The spread of a reproduction over several master seeds (`bedding reproduce --seeds N`): per target and policy,
//! the mean F1 in the original conditions, its standard deviation over the seeds and each seed's value. Each seed
//! is the whole pipeline (its own collection poses, training, evaluation poses, oracle).

use std::fmt::Write as _;

use serde_json::{Value, json};

use crate::pipeline::PpoSeeds;
use crate::pipeline::budget::Budget;
use crate::pipeline::results::{EvalStats, TargetResult, ppo_of, supervised_of};

/// One policy's F1 over the seeds: the seeds that have it, in seed order.
#[derive(Clone, Debug, PartialEq)]
struct Spread {
    values: Vec<f64>,
}

impl Spread {
    fn of(values: impl IntoIterator<Item = Option<f64>>) -> Spread {
        Spread {
            values: values.into_iter().flatten().collect(),
        }
    }

    fn mean(&self) -> Option<f64> {
        (!self.values.is_empty())
            .then(|| self.values.iter().sum::<f64>() / self.values.len() as f64)
    }

    /// The sample standard deviation (n - 1 in the denominator), from two values on.
    fn std(&self) -> Option<f64> {
        let m = self.mean()?;
        let n = self.values.len();
        (n >= 2).then(|| {
            (self.values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64).sqrt()
        })
    }

    fn cell(&self) -> String {
        match (self.mean(), self.std()) {
            (None, _) => "-".into(),
            (Some(m), std) => {
                let each: Vec<String> = self.values.iter().map(|v| format!("{v:.2}")).collect();
                format!(
                    "{m:.2} +- {} ({})",
                    std.map_or("-".into(), |s| format!("{s:.2}")),
                    each.join(", ")
                )
            }
        }
    }

    fn json(&self) -> Value {
        json!({"mean_f1": self.mean(), "std_f1": self.std(), "per_seed_f1": self.values})
    }
}

fn f1(e: Option<&EvalStats>) -> Option<f64> {
    e.map(|e| e.mean_f1)
}

/// The rows of one target: (policy label, JSON key path, spread), in table order.
fn target_rows(
    runs: &[(u64, Vec<TargetResult>)],
    index: usize,
    budget: &Budget,
) -> Vec<(String, Spread)> {
    let at = |run: &(u64, Vec<TargetResult>)| run.1.get(index).cloned();
    let results: Vec<Option<TargetResult>> = runs.iter().map(at).collect();
    let mut rows = vec![(
        "supervised".to_string(),
        Spread::of(
            results
                .iter()
                .map(|r| f1(r.as_ref().and_then(|r| r.original.as_ref()))),
        ),
    )];
    for &p in &budget.supervised_presets {
        rows.push((
            format!("supervised {p}"),
            Spread::of(results.iter().map(|r| {
                r.as_ref()
                    .and_then(|r| supervised_of(r, p).and_then(|x| f1(x.original.as_ref())))
            })),
        ));
    }
    for &p in &budget.ppo_presets {
        rows.push((
            format!("PPO {p}"),
            Spread::of(results.iter().map(|r| {
                r.as_ref()
                    .and_then(|r| ppo_of(r, p).and_then(|x| f1(x.original.as_ref())))
            })),
        ));
    }
    rows.push((
        "random".into(),
        Spread::of(results.iter().map(|r| r.as_ref().map(|r| r.random.mean_f1))),
    ));
    rows.push((
        "oracle".into(),
        Spread::of(results.iter().map(|r| r.as_ref().map(|r| r.oracle.mean_f1))),
    ));
    rows
}

/// The RESULTS.md section of the spread over `runs` (seed, its results per target, the targets in the same order).
pub fn seeds_markdown(
    runs: &[(u64, Vec<TargetResult>)],
    budget: &Budget,
    ppo_seeds: PpoSeeds,
) -> String {
    let seeds: Vec<String> = runs.iter().map(|(s, _)| s.to_string()).collect();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Seeds (the whole pipeline with master seeds {})\n",
        seeds.join(", ")
    );
    let _ = writeln!(
        md,
        "Mean F1 in the original conditions +- its standard deviation over the seeds (n - 1 in the denominator), \
         then each seed's value in seed order. Every seed has its own collection poses, training, evaluation poses \
         and oracle; the tables above are the first seed's, and seed S's own report is seed-S/RESULTS.md.\n"
    );
    if ppo_seeds == PpoSeeds::First && !budget.ppo_presets.is_empty() && runs.len() > 1 {
        let _ = writeln!(
            md,
            "PPO was trained on the first seed only (`--seeds-ppo first`), so its columns hold that one value; the \
             further seeds ran the supervised pipeline, the random floor and the oracle.\n"
        );
    }
    let Some((_, first)) = runs.first() else {
        return md;
    };
    let heads: Vec<String> = target_rows(runs, 0, budget)
        .into_iter()
        .map(|(label, _)| format!("{label} F1"))
        .collect();
    let _ = writeln!(
        md,
        "| target | {} |\n|---|{}",
        heads.join(" | "),
        "---|".repeat(heads.len())
    );
    for (i, r) in first.iter().enumerate() {
        let cells: Vec<String> = target_rows(runs, i, budget)
            .into_iter()
            .map(|(_, s)| s.cell())
            .collect();
        let _ = writeln!(md, "| {} | {} |", r.target, cells.join(" | "));
    }
    md
}

/// The `seeds` entry of results.json: the seeds, which of them trained PPO (`ppo_seeds`: `all` or `first`), and
/// per target and policy the mean, standard deviation and per-seed F1.
pub fn seeds_json(
    runs: &[(u64, Vec<TargetResult>)],
    budget: &Budget,
    ppo_seeds: PpoSeeds,
) -> Value {
    let targets: Vec<Value> = runs
        .first()
        .map(|(_, first)| {
            first
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let policies: serde_json::Map<String, Value> = target_rows(runs, i, budget)
                        .into_iter()
                        .map(|(label, s)| (label, s.json()))
                        .collect();
                    json!({"target": r.target, "policies": policies})
                })
                .collect()
        })
        .unwrap_or_default();
    json!({
        "seeds": runs.iter().map(|(s, _)| *s).collect::<Vec<u64>>(),
        "ppo_seeds": ppo_seeds.to_string(),
        "targets": targets,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collect::CollectConfig;
    use crate::pipeline::budget::BudgetRequest;
    use crate::pipeline::results::fixtures::result;
    use human::Target;

    fn budget() -> Budget {
        Budget::new(&BudgetRequest::default(), &CollectConfig::default()).unwrap()
    }

    #[test]
    fn the_spread_is_the_mean_and_sample_std_over_the_seeds() {
        let s = Spread::of([Some(0.8), Some(0.9), None, Some(1.0)]);
        assert!((s.mean().unwrap() - 0.9).abs() < 1e-12);
        assert!((s.std().unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(s.cell(), "0.90 +- 0.10 (0.80, 0.90, 1.00)");
        assert_eq!(Spread::of([Some(0.5)]).cell(), "0.50 +- - (0.50)");
        assert_eq!(Spread::of([None]).cell(), "-");
    }

    #[test]
    fn the_seeds_section_has_a_row_per_target_and_a_column_per_policy() {
        let runs = vec![
            (1, vec![result(Target::UpperBody, Some(0.9), 0.98)]),
            (2, vec![result(Target::UpperBody, Some(0.8), 0.96)]),
        ];
        let md = seeds_markdown(&runs, &budget(), PpoSeeds::All);
        assert!(
            md.contains("## Seeds (the whole pipeline with master seeds 1, 2)"),
            "{md}"
        );
        assert!(
            md.contains(
                "| target | supervised F1 | supervised all-poses F1 | supervised ensemble F1 | PPO paper F1 | PPO tuned F1 | random F1 | oracle F1 |"
            ),
            "{md}"
        );
        // Supervised 0.9 and 0.8; the oracle 0.98 and 0.96.
        assert!(
            md.contains("| upper-body | 0.85 +- 0.07 (0.90, 0.80) |"),
            "{md}"
        );
        assert!(md.contains("| 0.97 +- 0.01 (0.98, 0.96) |"), "{md}");
        assert!(!md.contains("--seeds-ppo first"), "{md}");
        let v = seeds_json(&runs, &budget(), PpoSeeds::All);
        assert_eq!(v["ppo_seeds"], "all");
        assert_eq!(v["seeds"], json!([1, 2]));
        assert_eq!(v["targets"][0]["target"], "upper-body");
        assert_eq!(
            v["targets"][0]["policies"]["supervised"]["per_seed_f1"],
            json!([0.9, 0.8])
        );
    }

    #[test]
    fn ppo_on_the_first_seed_only_is_said_and_its_spread_is_that_one_value() {
        let mut second = result(Target::UpperBody, Some(0.8), 0.96);
        second.ppo.clear();
        let runs = vec![
            (1, vec![result(Target::UpperBody, Some(0.9), 0.98)]),
            (2, vec![second]),
        ];
        let md = seeds_markdown(&runs, &budget(), PpoSeeds::First);
        assert!(
            md.contains("PPO was trained on the first seed only (`--seeds-ppo first`)"),
            "{md}"
        );
        let rows = target_rows(&runs, 0, &budget());
        let ppo: Vec<&Spread> = rows
            .iter()
            .filter(|(label, _)| label.starts_with("PPO "))
            .map(|(_, s)| s)
            .collect();
        assert_eq!(ppo.len(), 2, "{rows:?}");
        for s in ppo {
            assert_eq!(s.values.len(), 1, "{s:?}");
            assert_eq!(s.std(), None);
        }
        assert_eq!(
            seeds_json(&runs, &budget(), PpoSeeds::First)["ppo_seeds"],
            "first"
        );
    }
}
