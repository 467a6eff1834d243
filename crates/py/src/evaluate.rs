//! `bedding._native.evaluate`: a policy over seeded evaluation poses, as `bedding eval` runs it (same defaults,
//! the same report, the same messages), through [`bedding::evaluate`].

use std::path::PathBuf;

use bedding::evaluate::{EvalConfig, evaluate as evaluate_policy, oracle};
use bedding::policy::{Policy, RandomPolicy};
use pyo3::prelude::*;

use crate::backend;
use crate::config::PyConfig;
use crate::errors::{catch, to_py};
use crate::progress::Reporter;

/// The report of `bedding --json eval` (without `timing`) for these arguments.
#[allow(clippy::too_many_arguments)]
fn report_json(
    mut config: bedding::config::Config,
    model: Option<&PathBuf>,
    episodes: u32,
    vary_blanket: bool,
    vary_body: bool,
    policy: &str,
    target: Option<&str>,
    oracle_rollouts: u32,
    sample: bool,
    reporter: &Reporter,
) -> anyhow::Result<serde_json::Value> {
    config.validate()?;
    let eval_config = EvalConfig {
        episodes,
        vary_blanket,
        vary_body,
    };
    eval_config
        .validate()
        .map_err(|e| anyhow::anyhow!("--episodes: {e}"))?;
    if !matches!(policy, "model" | "random" | "oracle") {
        anyhow::bail!(
            "--policy: invalid value '{policy}' (possible values: model, random, oracle)"
        );
    }
    if sample && policy != "model" {
        anyhow::bail!("--sample needs --policy model with a PPO model");
    }
    let policy: Box<dyn Policy> = match (policy, model) {
        ("model", None) => {
            anyhow::bail!(bedding::messages::MODEL_POLICY_NEEDS_A_MODEL)
        }
        ("model", Some(path)) => {
            backend::load_model_policy(path, target, sample, Some(config.rollout.action_space))?
        }
        (_, Some(_)) => anyhow::bail!("--model is only used with --policy model"),
        (kind, None) => {
            if let Some(t) = target {
                config.target = bedding::messages::parse_target(t)?;
            }
            if kind == "oracle" {
                Box::new(
                    oracle(&config.collect, oracle_rollouts)
                        .map_err(|e| anyhow::anyhow!("--oracle-rollouts: {e}"))?,
                )
            } else {
                Box::new(RandomPolicy {
                    space: config.rollout.action_space,
                })
            }
        }
    };
    // A conditioned model serves several targets: it is evaluated on `target` (which its loader required).
    let requested = target.map(bedding::messages::parse_target).transpose()?;
    let target = policy.target().or(requested).unwrap_or(config.target);
    let report = evaluate_policy(
        &config.task(),
        target,
        policy.as_ref(),
        &eval_config,
        config.seed,
        &|e| {
            reporter.report(|d| {
                d.set_item("episode", e.episode)?;
                d.set_item("pose_seed", e.pose_seed)?;
                d.set_item("reward", e.reward.total)?;
                d.set_item("f1", e.metrics.f1)
            })
        },
    )?;
    let mut v = serde_json::to_value(&report.summary)?;
    v["model"] = serde_json::json!(model.map(|p| p.display().to_string()));
    v["episode_results"] = serde_json::to_value(&report.episodes)?;
    Ok(v)
}

/// Evaluates a policy exactly as `bedding [--seed SEED] eval ...` does and returns the report of `bedding --json
/// eval` (the summary, `model` and `episode_results`) without its `timing`.
///
/// `policy` is "model" (the file `model`), "random" (the floor) or "oracle" (CMA-ES per pose with
/// `oracle_rollouts`, the ceiling). `progress(dict)` is called as each episode finishes (`{"episode", "pose_seed",
/// "reward", "f1"}`, in completion order: episodes run in parallel). The episodes are not interruptible one by one:
/// Ctrl-C, or an exception raised by `progress`, is raised when the evaluation ends.
#[pyfunction]
#[pyo3(signature = (model=None, *, episodes=100, vary_blanket=false, vary_body=false, policy="model",
    target=None, oracle_rollouts=300, sample=false, seed=None, config=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<'py>(
    py: Python<'py>,
    model: Option<PathBuf>,
    episodes: u32,
    vary_blanket: bool,
    vary_body: bool,
    policy: &str,
    target: Option<&Bound<'_, PyAny>>,
    oracle_rollouts: u32,
    sample: bool,
    seed: Option<u64>,
    config: Option<PyRef<'_, PyConfig>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let settings = crate::config::call_settings(config, seed);
    let target = target.map(|t| t.str().map(|s| s.to_string())).transpose()?;
    let reporter = Reporter::new(progress);
    let policy = policy.to_string();
    let report = py.detach(|| {
        catch(|| {
            report_json(
                settings,
                model.as_ref(),
                episodes,
                vary_blanket,
                vary_body,
                &policy,
                target.as_deref(),
                oracle_rollouts,
                sample,
                &reporter,
            )
        })
    })?;
    reporter.finish(py)?;
    let report = report.map_err(to_py)?;
    py.import("json")?
        .call_method1("loads", (report.to_string(),))
}
