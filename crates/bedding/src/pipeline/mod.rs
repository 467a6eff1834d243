//! The paper's whole pipeline for each of its targets (docs/REFERENCE.md §14.1): collect CMA-ES rollouts, train the
//! supervised policy (the paper's protocol, then each supervised preset on the same data), train the PPO policy of
//! each preset (`paper`, `tuned`), evaluate every policy (original
//! conditions, varied blanket, varied body) beside the random floor and the CMA-ES oracle ceiling, and write
//! `DIR/RESULTS.md` with our table beside the paper's (its CMA-ES-data and PPO columns), the budget, the wall time
//! of every stage, the exact command, a typical rollout picture per target and the plots.
//!
//! Every stage goes through the same library call as its own subcommand (so its files equal what
//! `bedding collect`, `bedding train` and `bedding train --algo ppo` write, and an interrupted collection or PPO
//! run resumes from its file or checkpoint when the same job is run again; a finished PPO checkpoint of the same
//! budget is reused, and so is an evaluation report whose inputs are unchanged); evaluation calls
//! [`crate::evaluate::evaluate`] and writes the report `bedding eval --json` would print (PPO with its
//! deterministic mean action). The policies and the random and oracle bounds use the same seeded evaluation
//! poses, so they are paired; the oracle (CMA-ES per pose, up to its rollout budget per episode) is costly and
//! has its own episode count.
//!
//! Layout of DIR: `RESULTS.md`, `results.json`, `summary.png`, and per target `<target>/collect.jsonl`,
//! `model.safetensors`, `model.train.csv`, `eval-<condition>.json`, per supervised preset
//! `model-<preset>.safetensors`, `model-<preset>.train.csv`, `eval-supervised-<preset>-<condition>.json`, per PPO
//! preset `ppo-<preset>.safetensors`,
//! `ppo-<preset>.train.csv`, `ppo-<preset>.ckpt.json`, `eval-ppo-<preset>-<condition>.json`, then
//! `rollout.png` and the plots `*.png`.
//!
//! The caller owns printing: [`reproduce`] reports each stage as a [`PipelineEvent`] and returns the results.

pub mod budget;
pub mod eval;
pub mod events;
pub mod figures;
pub mod paper;
pub mod results;
pub mod supervised_presets;
pub mod targets;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use human::Target;

use crate::config::Config;
use crate::pipeline::budget::Budget;
use crate::pipeline::events::PipelineEvent;
use crate::pipeline::figures::{summary_figure, write_figure};
use crate::pipeline::results::TargetResult;
use crate::pipeline::targets::{Stopped, run_target};
use crate::report::json::results_json;
use crate::report::markdown::results_markdown;
use crate::stop::StopToken;

/// One reproduction run.
#[derive(Clone, Debug)]
pub struct ReproduceJob {
    /// The task configuration and seed (its target is replaced by each of `targets`).
    pub config: Config,
    /// The targets, in order.
    pub targets: Vec<Target>,
    /// The counts.
    pub budget: Budget,
    /// The output directory (created if missing).
    pub out: PathBuf,
    /// The command line that regenerates this run, quoted in the reports.
    pub command: String,
    /// Master seeds the whole pipeline runs with, in order (at least one). The first writes into `out`, each
    /// further seed S into `out/seed-S`; with several, `out/RESULTS.md` and `out/results.json` end with their spread.
    pub seeds: Vec<u64>,
    /// Which seeds train and evaluate the budget's PPO presets: all of them, or only the first (the further seeds
    /// then run the supervised pipeline, the random floor and the oracle, which is a fraction of the cost).
    pub ppo_seeds: PpoSeeds,
}

/// Which master seeds of a several-seed run train PPO (`bedding reproduce --seeds-ppo`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PpoSeeds {
    /// Every seed runs the whole pipeline, PPO included.
    #[default]
    All,
    /// Only the first seed trains PPO; the spread of the PPO rows then has that one value.
    First,
}

impl PpoSeeds {
    /// Parses `all` or `first`.
    pub fn parse(name: &str) -> Result<PpoSeeds> {
        match name {
            "all" => Ok(PpoSeeds::All),
            "first" => Ok(PpoSeeds::First),
            other => anyhow::bail!("--seeds-ppo {other:?}: expected all or first"),
        }
    }

    /// The budget seed `seed` runs with: `budget` itself, or without its PPO presets for a further seed when
    /// only the first trains PPO.
    pub fn budget_of(self, budget: &Budget, first_seed: u64, seed: u64) -> Budget {
        match self {
            PpoSeeds::First if seed != first_seed => Budget {
                ppo_presets: Vec::new(),
                ..budget.clone()
            },
            _ => budget.clone(),
        }
    }
}

impl std::fmt::Display for PpoSeeds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PpoSeeds::All => "all",
            PpoSeeds::First => "first",
        })
    }
}

/// How a reproduction run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum ReproduceEnd {
    /// Every target is done; the reports are written.
    Finished {
        /// Per target, in order.
        results: Vec<TargetResult>,
        /// The run's wall time, seconds.
        wall_s: f64,
        /// The Markdown report written.
        results_md: PathBuf,
    },
    /// The stop token was raised during `target`'s collection or PPO training; running the same job again
    /// resumes it (the reports hold the targets finished before it).
    Stopped {
        /// The target that was stopped.
        target: Target,
    },
}

/// Runs the pipeline of every target of `job` for each of its seeds, reporting each stage to `progress`; after
/// every target the seed's `RESULTS.md`, `summary.png` and `results.json` are rewritten, so a long run shows its
/// progress; with several seeds the first seed's reports end with the spread over all of them
/// ([`crate::report::seeds`]).
pub fn reproduce(
    job: &ReproduceJob,
    stop: &StopToken,
    mut progress: impl FnMut(PipelineEvent),
) -> Result<ReproduceEnd> {
    job.config.validate()?;
    job.config.collect.validate()?;
    let Some(&first_seed) = job.seeds.first() else {
        anyhow::bail!("--seeds must be at least 1");
    };
    let t0 = Instant::now();
    let mut runs: Vec<(u64, Vec<TargetResult>)> = Vec::new();
    for &seed in &job.seeds {
        let out = seed_dir(&job.out, first_seed, seed);
        let config = Config {
            seed,
            ..job.config.clone()
        };
        if job.seeds.len() > 1 {
            progress(PipelineEvent::SeedStarted {
                seed,
                out: out.clone(),
            });
        }
        let budget = job.ppo_seeds.budget_of(&job.budget, first_seed, seed);
        match reproduce_seed(job, &budget, &config, &out, stop, &mut progress)? {
            Ok(results) => runs.push((seed, results)),
            Err(target) => return Ok(ReproduceEnd::Stopped { target }),
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    let (_, results) = runs[0].clone();
    if runs.len() > 1 {
        let md_path = job.out.join("RESULTS.md");
        let mut md = std::fs::read_to_string(&md_path)
            .with_context(|| format!("cannot read {}", md_path.display()))?;
        md.push_str(&crate::report::seeds::seeds_markdown(
            &runs,
            &job.budget,
            job.ppo_seeds,
        ));
        crate::io::write_file(&md_path, md.as_bytes())?;
        let json_path = job.out.join("results.json");
        let mut v: serde_json::Value = serde_json::from_slice(
            &std::fs::read(&json_path)
                .with_context(|| format!("cannot read {}", json_path.display()))?,
        )?;
        v["seeds"] = crate::report::seeds::seeds_json(&runs, &job.budget, job.ppo_seeds);
        crate::io::write_file(&json_path, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    Ok(ReproduceEnd::Finished {
        results,
        wall_s,
        results_md: job.out.join("RESULTS.md"),
    })
}

/// Where the run of `seed` writes: `out` for the first seed, `out/seed-<seed>` for the others.
pub fn seed_dir(out: &Path, first_seed: u64, seed: u64) -> PathBuf {
    if seed == first_seed {
        out.to_path_buf()
    } else {
        out.join(format!("seed-{seed}"))
    }
}

/// The pipeline of every target of `job` with `budget` and `config`'s seed into `out`; the results, or the target
/// that was stopped.
fn reproduce_seed(
    job: &ReproduceJob,
    budget: &Budget,
    config: &Config,
    out: &Path,
    stop: &StopToken,
    progress: &mut impl FnMut(PipelineEvent),
) -> Result<Result<Vec<TargetResult>, Target>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let command = job.command.as_str();
    let t0 = Instant::now();
    let mut results = Vec::new();
    for (i, &target) in job.targets.iter().enumerate() {
        progress(PipelineEvent::TargetStarted {
            index: i + 1,
            count: job.targets.len(),
            target,
        });
        let dir = out.join(target.to_string());
        match run_target(config, target, budget, &dir, stop, progress)? {
            Ok(r) => results.push(r),
            Err(Stopped) => return Ok(Err(target)),
        }
        let total_s = t0.elapsed().as_secs_f64();
        let md = results_markdown(&results, budget, command, config, total_s);
        crate::io::write_file(&out.join("RESULTS.md"), md.as_bytes())?;
        write_figure(&out.join("summary.png"), &summary_figure(&results, budget))?;
        let v = results_json(
            command,
            budget,
            &results,
            total_s,
            i + 1 == job.targets.len(),
        );
        crate::io::write_file(
            &out.join("results.json"),
            serde_json::to_string_pretty(&v)?.as_bytes(),
        )?;
    }
    Ok(Ok(results))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collect::CollectConfig;
    use crate::pipeline::budget::BudgetRequest;

    #[test]
    fn with_ppo_on_the_first_seed_only_the_further_seeds_have_no_ppo_presets() {
        let budget = Budget::new(&BudgetRequest::default(), &CollectConfig::default()).unwrap();
        assert_eq!(budget.ppo_presets.len(), 2);
        assert_eq!(PpoSeeds::First.budget_of(&budget, 1, 1), budget);
        let further = PpoSeeds::First.budget_of(&budget, 1, 2);
        assert!(further.ppo_presets.is_empty());
        assert_eq!(
            Budget {
                ppo_presets: budget.ppo_presets.clone(),
                ..further
            },
            budget,
            "only the PPO presets differ"
        );
        assert_eq!(PpoSeeds::All.budget_of(&budget, 1, 2), budget);
    }

    #[test]
    fn seeds_ppo_parses_all_and_first_and_names_the_flag_otherwise() {
        assert_eq!(PpoSeeds::parse("all").unwrap(), PpoSeeds::All);
        assert_eq!(PpoSeeds::parse("first").unwrap(), PpoSeeds::First);
        let e = PpoSeeds::parse("some").unwrap_err().to_string();
        assert!(e.starts_with("--seeds-ppo \"some\""), "{e}");
        assert_eq!(PpoSeeds::First.to_string(), "first");
    }
}
