//! `bedding._native.Policy`: a trained model file (`bedding train`, supervised or PPO) and its actions, as
//! `bedding act` computes them.

use std::path::PathBuf;

use numpy::PyArray1;
use pyo3::prelude::*;

use crate::backend::{self, LoadedPolicy};
use crate::errors::{catch, to_py};

/// A trained policy (immutable).
#[pyclass(frozen, module = "bedding._native", name = "Policy")]
pub struct PyPolicy {
    policy: LoadedPolicy,
    path: PathBuf,
}

#[pymethods]
impl PyPolicy {
    /// The target the policy acts for: the model's, or for a conditioned model the one it was loaded for.
    #[getter]
    fn target(&self) -> &'static str {
        self.policy.target().name()
    }

    /// A conditioned model's trained targets (code order); None for a per-target model.
    #[getter]
    fn targets(&self) -> Option<Vec<&'static str>> {
        self.policy
            .targets()
            .map(|t| t.iter().map(|t| t.name()).collect())
    }

    /// "mlp" (supervised) or "ppo".
    #[getter]
    fn kind(&self) -> &'static str {
        self.policy.kind()
    }

    /// The action (4 float32 in [-1, 1]) for a 12-number observation; with `sample`, a PPO model draws it from a
    /// stream of `seed` (as `bedding --seed SEED act --sample`).
    #[pyo3(signature = (observation, *, sample=false, seed=1))]
    fn act<'py>(
        &self,
        py: Python<'py>,
        observation: Vec<f32>,
        sample: bool,
        seed: u64,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let action = py
            .detach(|| catch(|| self.policy.act(&observation, sample, seed)))?
            .map_err(to_py)?;
        Ok(PyArray1::from_slice(py, action.unit()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Policy(path={:?}, kind={:?}, target={:?})",
            self.path.display().to_string(),
            self.kind(),
            self.target()
        )
    }
}

/// Reads a model file written by `bedding train` (either format); with `target`, refuses a model of another one. A
/// conditioned model (trained on several targets) needs `target`, one of its trained targets, and acts for it.
/// OSError if the file cannot be read, ValueError if it is not a valid model.
#[pyfunction]
#[pyo3(signature = (path, *, target=None))]
pub fn load_policy(path: PathBuf, target: Option<&str>) -> PyResult<PyPolicy> {
    let policy = backend::load_policy(&path, target).map_err(to_py)?;
    Ok(PyPolicy { policy, path })
}
