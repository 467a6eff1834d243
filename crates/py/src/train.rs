//! `bedding._native.train`: the supervised policy on a collection file, as `bedding train --algo mlp` trains it
//! (same defaults, the same model and log bytes, the same messages), through [`bedding::train::supervised`].

use std::path::PathBuf;

use bedding::train::supervised::{SupervisedJob, train_supervised};
use policy::supervised::TrainConfig;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::PyConfig;
use crate::errors::{catch, to_py};
use crate::progress::Reporter;

/// Trains the supervised policy exactly as `bedding [--seed SEED] train --data DATA ...` does (the same
/// `.safetensors` model and `.train.csv` log for the same arguments) and returns the report of `bedding --json
/// train` without its `timing`.
///
/// `progress(dict)` is called after every epoch (`{"epoch", "train_mse", "holdout_mse"}`). Ctrl-C (or an exception
/// raised by `progress`) stops the training after the epoch in progress, writes nothing, and raises.
#[pyfunction]
#[pyo3(signature = (data, *, out=None, epochs=100, batch_size=8, learning_rate=1e-3, min_reward=90.0,
    best_per_pose=false, pairs_per_pose=1, standardise=false, holdout=0.1, seed=None, config=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn train<'py>(
    py: Python<'py>,
    data: PathBuf,
    out: Option<PathBuf>,
    epochs: u32,
    batch_size: u32,
    learning_rate: f64,
    min_reward: f32,
    best_per_pose: bool,
    pairs_per_pose: u32,
    standardise: bool,
    holdout: f64,
    seed: Option<u64>,
    config: Option<PyRef<'_, PyConfig>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let seed = seed.unwrap_or_else(|| {
        config.as_ref().map_or_else(
            || bedding::config::Config::default().seed,
            |c| c.settings.seed,
        )
    });
    let train_config = TrainConfig {
        epochs,
        batch_size,
        learning_rate,
        min_reward,
        best_per_pose,
        pairs_per_pose,
        standardise,
        holdout_fraction: holdout,
        ..TrainConfig::default()
    };
    train_config
        .validate()
        .map_err(|e| to_py(bedding::messages::train_error(e)))?;
    let out = out.unwrap_or_else(|| data.with_extension("safetensors"));
    if out == data {
        return Err(to_py(anyhow::anyhow!(
            "--out {} would overwrite the data file",
            out.display()
        )));
    }
    let job = SupervisedJob {
        data: data.clone(),
        out: out.clone(),
        config: train_config,
        seed,
    };
    let reporter = Reporter::new(progress);
    let done = py.detach(|| {
        catch(|| {
            train_supervised(&job, reporter.stop(), |e| {
                reporter.report(|d| {
                    d.set_item("epoch", e.epoch)?;
                    d.set_item("train_mse", e.train_mse)?;
                    d.set_item("holdout_mse", e.holdout_mse)
                })
            })
        })
    })?;
    reporter.finish(py)?;
    let done = done
        .map_err(bedding::messages::supervised_error)
        .map_err(to_py)?;
    let (model, trained) = (&done.model, &done.trained);
    let last = *trained.log.last().expect("at least one epoch");
    let meta = model.metadata();
    let json = py.import("json")?;
    let as_py = |v: serde_json::Value| -> PyResult<Bound<'py, PyAny>> {
        json.call_method1("loads", (v.to_string(),))
    };
    let d = PyDict::new(py);
    d.set_item("model", out.display().to_string())?;
    d.set_item("log", done.log_path.display().to_string())?;
    d.set_item("target", meta.target.name())?;
    d.set_item("seed", seed)?;
    d.set_item(
        "data",
        as_py(
            serde_json::to_value(&meta.data)
                .map_err(anyhow::Error::new)
                .map_err(to_py)?,
        )?,
    )?;
    d.set_item(
        "training",
        as_py(
            serde_json::to_value(&meta.training)
                .map_err(anyhow::Error::new)
                .map_err(to_py)?,
        )?,
    )?;
    d.set_item(
        "normalisation",
        as_py(
            serde_json::to_value(&meta.normalisation)
                .map_err(anyhow::Error::new)
                .map_err(to_py)?,
        )?,
    )?;
    d.set_item("steps", trained.steps)?;
    d.set_item("final_train_mse", last.train_mse)?;
    d.set_item("final_holdout_mse", last.holdout_mse)?;
    Ok(d)
}
