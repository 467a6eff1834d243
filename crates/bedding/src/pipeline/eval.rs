//! The evaluations of a reproduction run: each written as the report `bedding eval --json` prints plus the
//! fingerprint of its inputs, with its histogram plot; a report on disk with the same inputs is reused instead
//! of being computed again.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use human::Target;
use serde_json::json;
use task::TaskConfig;
use viz::plot::figures::eval_figure;

use crate::canonical::canonical;
use crate::collect::CollectConfig;
use crate::config::Config;
use crate::dataset::fnv1a_hex;
use crate::evaluate::{EvalConfig, EvalReport, evaluate};
use crate::pipeline::events::PipelineEvent;
use crate::pipeline::figures::{evaluation, write_figure};
use crate::policy::Policy;

/// The evaluation conditions of every policy: file name, varied blanket, varied body.
pub const CONDITIONS: [(&str, bool, bool); 3] = [
    ("original", false, false),
    ("vary-blanket", true, false),
    ("vary-body", false, true),
];

/// Writes the report `bedding eval --json` prints for `report`, plus `inputs_fnv1a`, the fingerprint of what
/// produced it (see [`eval_inputs_fnv1a`]).
fn write_eval_json(
    path: &Path,
    report: &EvalReport,
    models: &[&Path],
    seconds: f64,
    inputs_fnv1a: &str,
) -> Result<()> {
    let mut v = serde_json::to_value(&report.summary)?;
    let shown: Vec<String> = models.iter().map(|p| p.display().to_string()).collect();
    // No model: null; one: its path; an ensemble: the list of its members' paths.
    v["model"] = match shown.as_slice() {
        [] => serde_json::Value::Null,
        [one] => json!(one),
        many => json!(many),
    };
    v["episode_results"] = serde_json::to_value(&report.episodes)?;
    v["timing"] = json!({ "seconds": seconds });
    v["inputs_fnv1a"] = json!(inputs_fnv1a);
    crate::io::write_file(path, serde_json::to_string_pretty(&v)?.as_bytes())
}

/// Fingerprint of everything an evaluation's result depends on: the bedding version, the task configuration, the
/// target, the seed, the evaluation settings, the policy kind and its parameters (the model files' bytes, or the
/// oracle's CMA-ES budget).
fn eval_inputs_fnv1a(
    config: &Config,
    target: Target,
    policy: &dyn Policy,
    oracle: Option<&CollectConfig>,
    eval: &EvalConfig,
    models: &[&Path],
) -> Result<String> {
    let hashes = models
        .iter()
        .map(|p| {
            std::fs::read(p)
                .map(|bytes| fnv1a_hex(&bytes))
                .with_context(|| format!("cannot read {}", p.display()))
        })
        .collect::<Result<Vec<String>>>()?;
    // As before ensembles existed: null without a model, one model's hash as a string.
    let model_fnv1a = match hashes.as_slice() {
        [] => serde_json::Value::Null,
        [one] => json!(one),
        many => json!(many),
    };
    let oracle = oracle.map(serde_json::to_value).transpose()?;
    let inputs = json!({
        "version": env!("CARGO_PKG_VERSION"),
        "task": canonical(&serde_json::to_value(config.task())?, &serde_json::to_value(TaskConfig::default())?),
        "target": target,
        "seed": config.seed,
        "eval": eval,
        "policy": policy.name(),
        "model_fnv1a": model_fnv1a,
        "oracle": oracle,
    });
    Ok(fnv1a_hex(serde_json::to_string(&inputs)?.as_bytes()))
}

/// The report in `path` if it was written by [`write_eval_json`] for the same `inputs_fnv1a`.
fn reusable_eval(path: &Path, inputs_fnv1a: &str) -> Option<EvalReport> {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()?;
    if v.get("inputs_fnv1a")?.as_str()? != inputs_fnv1a {
        return None;
    }
    let episodes = serde_json::from_value(v.get("episode_results")?.clone()).ok()?;
    let summary = serde_json::from_value(v).ok()?;
    Some(EvalReport { summary, episodes })
}

/// One evaluation, timed, written as `eval-<name>.json` with its histogram plot `eval-<name>.png`. A report
/// already in `eval-<name>.json` with the same inputs (an earlier run of the same command) is reused; its time
/// then counts as 0, like a resumed collection.
pub fn run_eval(
    config: &Config,
    target: Target,
    policy: &dyn Policy,
    oracle: Option<&CollectConfig>,
    eval: EvalConfig,
    dir: &Path,
    name: &str,
    models: &[&Path],
    progress: &mut dyn FnMut(PipelineEvent),
) -> Result<(EvalReport, f64)> {
    let path = dir.join(format!("eval-{name}.json"));
    let inputs = eval_inputs_fnv1a(config, target, policy, oracle, &eval, models)?;
    let reused = reusable_eval(&path, &inputs);
    progress(PipelineEvent::Evaluating {
        policy: policy.name().to_string(),
        name: name.to_string(),
        episodes: eval.episodes,
        reused: reused.is_some(),
    });
    let (report, seconds) = match reused {
        Some(report) => (report, 0.0),
        None => {
            let t0 = Instant::now();
            let report = evaluate(&config.task(), target, policy, &eval, config.seed, &|_| {})
                .with_context(|| format!("{target}: eval {name}"))?;
            let seconds = t0.elapsed().as_secs_f64();
            write_eval_json(&path, &report, models, seconds, &inputs)?;
            (report, seconds)
        }
    };
    write_figure(
        &dir.join(format!("eval-{name}.png")),
        &eval_figure(
            &format!("{target}/eval-{name}.json"),
            &evaluation(&report.summary, &report.episodes),
        ),
    )?;
    Ok((report, seconds))
}
