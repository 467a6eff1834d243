//! `bedding._native.train_ppo`: PPO on fresh random poses, as `bedding train --algo ppo` trains it (same defaults,
//! the same model, log and checkpoint bytes, the same messages), through [`bedding::train::ppo`].

use std::path::PathBuf;

use bedding::train::ppo::{PpoEnd, PpoRequest, train_ppo as run_ppo};
use policy::ppo::Preset;
use pyo3::prelude::*;

use crate::config::PyConfig;
use crate::errors::{catch, to_py, value_error};
use crate::progress::Reporter;

/// Trains PPO exactly as `bedding [--seed SEED] train --algo ppo ...` does and returns the report of `bedding --json
/// train --algo ppo` without its `timing`.
///
/// `preset` is "tuned" or "paper". `progress(dict)` is called after the run is created or resumed and after every
/// iteration (`{"iteration", "rollouts", "mean_reward", "mean_f1", "policy_std"}`). Ctrl-C (or an exception raised
/// by `progress`) stops before the next iteration, writes a checkpoint of the whole iterations so far (so
/// `resume=True` continues), and raises.
#[pyfunction]
#[pyo3(signature = (*, target=None, rollouts=5000, out=None, preset="tuned", batch_rollouts=None,
    ppo_epochs=None, entropy_coeff=None, checkpoint_every=10, resume=false, seed=None, config=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn train_ppo<'py>(
    py: Python<'py>,
    target: Option<&Bound<'_, PyAny>>,
    rollouts: u64,
    out: Option<PathBuf>,
    preset: &str,
    batch_rollouts: Option<u32>,
    ppo_epochs: Option<u32>,
    entropy_coeff: Option<f64>,
    checkpoint_every: u32,
    resume: bool,
    seed: Option<u64>,
    config: Option<PyRef<'_, PyConfig>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let settings = crate::config::call_settings(config, seed);
    let preset = match preset {
        "tuned" => Preset::Tuned,
        "paper" => Preset::Paper,
        other => {
            return Err(value_error(format!(
                "--preset: invalid value '{other}' (possible values: paper, tuned)"
            )));
        }
    };
    let target = target.map(|t| t.str().map(|s| s.to_string())).transpose()?;
    let job = PpoRequest {
        target,
        preset,
        batch_rollouts,
        ppo_epochs,
        entropy_coeff,
        rollouts,
        checkpoint_every,
        out,
        resume,
    }
    .into_job(settings)
    .map_err(to_py)?;
    let reporter = Reporter::new(progress);
    let done = py.detach(|| {
        catch(|| {
            run_ppo(&job, reporter.stop(), |run| {
                reporter.report(|d| {
                    d.set_item("iteration", run.iteration())?;
                    d.set_item("rollouts", run.rollouts())?;
                    if let Some(l) = run.log().last() {
                        d.set_item("mean_reward", l.mean_reward)?;
                        d.set_item("mean_f1", l.mean_f1)?;
                        d.set_item("policy_std", l.policy_std)?;
                    }
                    Ok(())
                })
            })
        })
    })?;
    reporter.finish(py)?;
    let done = done.map_err(|e| to_py(bedding::messages::ppo_job_error(e)))?;
    if done.end == PpoEnd::Stopped {
        return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(format!(
            "{} holds {} iterations; call again with resume=True to continue",
            done.checkpoint_path.display(),
            done.run.iteration()
        )));
    }
    let v = serde_json::json!({
        "model": job.out.display().to_string(),
        "log": done.log_path.display().to_string(),
        "checkpoint": done.checkpoint_path.display().to_string(),
        "target": job.target,
        "seed": job.seed,
        "preset": job.preset,
        "config": job.config,
        "iterations": done.run.iteration(),
        "rollouts": done.run.rollouts(),
        "final": done.run.log().last().cloned(),
    });
    py.import("json")?.call_method1("loads", (v.to_string(),))
}
