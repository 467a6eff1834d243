//! `bedding._native.collect`: the paper's CMA-ES data collection into a resumable JSON Lines file, as
//! `bedding collect` runs it (same plan, same file bytes, same messages), through [`bedding::collect`].

use std::path::PathBuf;

use bedding::collect::{CollectEnd, CollectProgress, CollectRequest, collect_to_file};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::PyConfig;
use crate::errors::{catch, to_py};
use crate::progress::Reporter;

/// Collects into a JSON Lines file exactly as `bedding [--seed SEED] collect ...` does (the same bytes for the
/// same arguments) and returns the summary of `bedding --json collect` without its timing fields.
///
/// `progress(dict)` is called once the file is open (`{"event": "opened", "stored_rollouts", "warnings"}`) and
/// after every written generation (`{"event": "generation", "pose", "pose_seed", "generations", "best_reward",
/// "rollouts_done", "poses_begun"}`). Ctrl-C (or an exception raised by `progress`) stops the collection after the
/// generation in progress is written, then raises: the file holds whole generations and `resume=True` continues it.
#[pyfunction]
#[pyo3(signature = (*, target=None, rollouts=None, poses=None, out=None, resume=false, vary_blanket=false,
    vary_body=false, shard=None, warm_start=None, seed=None, config=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn collect<'py>(
    py: Python<'py>,
    target: Option<&Bound<'_, PyAny>>,
    rollouts: Option<u64>,
    poses: Option<u64>,
    out: Option<PathBuf>,
    resume: bool,
    vary_blanket: bool,
    vary_body: bool,
    shard: Option<String>,
    warm_start: Option<PathBuf>,
    seed: Option<u64>,
    config: Option<PyRef<'_, PyConfig>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let settings = crate::config::call_settings(config, seed);
    let target = target.map(|t| t.str().map(|s| s.to_string())).transpose()?;
    let request = CollectRequest {
        target,
        rollouts,
        poses,
        out,
        resume,
        vary_blanket,
        vary_body,
        shard,
        warm_start,
    };
    let job = request.into_job(settings).map_err(to_py)?;
    let reporter = Reporter::new(progress);
    let end = py.detach(|| {
        catch(|| {
            collect_to_file(&job, reporter.stop(), |p| match p {
                CollectProgress::Opened {
                    stored_rollouts,
                    warnings,
                } => reporter.report(|d| {
                    d.set_item("event", "opened")?;
                    d.set_item("stored_rollouts", stored_rollouts)?;
                    d.set_item("warnings", warnings.to_vec())
                }),
                CollectProgress::Generation(g) => reporter.report(|d| {
                    d.set_item("event", "generation")?;
                    d.set_item("pose", g.pose.pose)?;
                    d.set_item("pose_seed", g.pose.pose_seed)?;
                    d.set_item("generations", g.pose.generations)?;
                    d.set_item("best_reward", g.pose.best_reward)?;
                    d.set_item("rollouts_done", g.rollouts_done)?;
                    d.set_item("poses_begun", g.poses_begun)
                }),
            })
        })
    })?;
    reporter.finish(py)?;
    let summary = match end.map_err(to_py)? {
        CollectEnd::Finished(s) => s,
        CollectEnd::Stopped { stored_rollouts } => {
            // Only the reporter stops the loop, and it has raised above; kept for completeness.
            return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(format!(
                "{} holds {stored_rollouts} rollouts in whole generations; call again with resume=True to continue",
                job.out.display()
            )));
        }
    };
    let config = &job.config;
    let d = PyDict::new(py);
    d.set_item("out", job.out.display().to_string())?;
    d.set_item("target", config.target.name())?;
    d.set_item("seed", config.seed)?;
    d.set_item("shard", vec![job.shard.index, job.shard.count])?;
    d.set_item("poses", summary.poses.len())?;
    d.set_item("solved_fraction", summary.solved_fraction())?;
    d.set_item("reward_threshold", config.collect.reward_threshold)?;
    d.set_item("median_best_reward", summary.median_best_reward())?;
    d.set_item("rollouts", summary.rollouts)?;
    d.set_item("rollouts_simulated", summary.rollouts_simulated)?;
    Ok(d)
}
