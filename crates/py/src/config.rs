//! `bedding._native.Config`: the program's configuration (defaults, a TOML file or a dict with the same keys as
//! `bedding config`), with the `--seed`, `--target` and `--substeps` overrides of `bedding sim`.

use std::path::PathBuf;

use pyo3::prelude::*;

use crate::backend::{self, Settings};
use crate::errors::to_py;

/// The whole configuration of `bedding` (immutable; the `with_*` methods return a changed copy).
#[pyclass(frozen, module = "bedding._native", name = "Config")]
#[derive(Clone)]
pub struct PyConfig {
    /// The configuration, validated.
    pub settings: Settings,
}

/// The settings a pipeline call runs with, as the command line takes them: the given configuration (or the
/// defaults, as with no `--config`) with `seed` over it (as `--seed`).
pub fn call_settings(config: Option<PyRef<'_, PyConfig>>, seed: Option<u64>) -> Settings {
    let mut settings = config.map_or_else(Settings::default, |c| c.settings.clone());
    if let Some(s) = seed {
        settings.seed = s;
    }
    settings
}

impl PyConfig {
    fn checked(settings: Settings) -> PyResult<PyConfig> {
        backend::validate_settings(&settings).map_err(to_py)?;
        Ok(PyConfig { settings })
    }
}

#[pymethods]
impl PyConfig {
    /// The built-in defaults (what `bedding config` prints).
    #[staticmethod]
    fn default() -> PyConfig {
        PyConfig {
            settings: backend::default_settings(),
        }
    }

    /// Reads a TOML file over the defaults, as `bedding --config PATH` does (OSError if it cannot be read,
    /// ValueError if a key is unknown or a value invalid).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<PyConfig> {
        PyConfig::checked(backend::load_settings(&path).map_err(to_py)?)
    }

    /// Reads the JSON text of a dict with the same keys and tables as the TOML file.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<PyConfig> {
        PyConfig::checked(backend::settings_from_json(text).map_err(to_py)?)
    }

    /// The configuration as TOML text, in the format of `bedding config`.
    fn to_toml(&self) -> PyResult<String> {
        backend::settings_toml(&self.settings).map_err(to_py)
    }

    /// The master seed.
    #[getter]
    fn seed(&self) -> u64 {
        backend::settings_seed(&self.settings)
    }

    /// The target's name.
    #[getter]
    fn target(&self) -> String {
        backend::settings_target(&self.settings).name().to_string()
    }

    /// Half the mattress's width and length, metres.
    #[getter]
    fn bed_half_extent_m(&self) -> (f32, f32) {
        let bed = &backend::task_config(&self.settings).bed;
        (bed.half_width_m, bed.half_length_m)
    }

    /// The action space (`rollout.action_space`): `pull`, `via-point` or `two-pulls` (docs/ACTIONS.md).
    #[getter]
    fn action_space(&self) -> String {
        backend::task_config(&self.settings)
            .rollout
            .action_space
            .to_string()
    }

    /// Numbers in one action of the action space: 4, 6 or 8.
    #[getter]
    fn action_dim(&self) -> usize {
        backend::task_config(&self.settings)
            .rollout
            .action_space
            .dim()
    }

    /// A copy with the target (a name, an alias or a code 0-15), the master seed and the XPBD substeps per
    /// control step replaced where given, validated.
    #[pyo3(signature = (*, target=None, seed=None, substeps=None))]
    fn with_overrides(
        &self,
        target: Option<&Bound<'_, PyAny>>,
        seed: Option<u64>,
        substeps: Option<u32>,
    ) -> PyResult<PyConfig> {
        let mut settings = self.settings.clone();
        if let Some(t) = target {
            let text = t.str()?.to_string();
            let target = bedding::messages::parse_target(&text).map_err(to_py)?;
            backend::set_settings_target(&mut settings, target);
        }
        if let Some(s) = seed {
            backend::set_settings_seed(&mut settings, s);
        }
        if let Some(n) = substeps {
            backend::set_settings_substeps(&mut settings, n);
        }
        PyConfig::checked(settings)
    }

    fn __repr__(&self) -> String {
        format!(
            "Config(target={:?}, seed={})",
            self.target(),
            backend::settings_seed(&self.settings)
        )
    }
}
