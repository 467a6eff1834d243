//! `bedding._native`: the native core of the `bedding` Python package (PyO3, stable ABI for Python >= 3.10).
//!
//! - [`config`]: `Config`, the program's configuration (defaults, TOML file, dict), as the command line reads it;
//! - [`scene`]: `Scene`, built from a seed exactly as `bedding sim --seed S` builds it, with its arrays;
//! - [`rollout`]: `Rollout`, one action's result, and the parallel rollout of many;
//! - [`parallel`]: `ThreadPool`, a private rayon pool;
//! - [`trained_policy`]: `Policy`, a trained model file and its actions (`load_policy`);
//! - [`errors`]: bad input as `ValueError` / `OSError` with the command line's one-line message, panics as
//!   `RuntimeError`;
//! - [`collect`], [`train`], [`train_ppo`], [`evaluate`]: `bedding collect`, `bedding train [--algo ppo]` and `bedding eval` as functions (the
//!   same files and reports), with a `progress` callback and Ctrl-C through [`progress`]; [`mod@merge`]: `bedding merge`;
//! - [`arrays`]: simulator values as numpy arrays; [`scene_value`]: the `Scene` class's value;
//! - [`backend`]: the glue over the `bedding` library (configuration, target parser, picture, model loader).
//!
//! Heavy calls release the GIL (`Python::detach`). The Gymnasium environments are Python code over this module
//! (`python/bedding`).

#![forbid(unsafe_code)]

pub mod arrays;
pub mod backend;
pub mod collect;
pub mod config;
pub mod errors;
pub mod evaluate;
pub mod merge;
pub mod parallel;
pub mod progress;
pub mod rollout;
pub mod scene;
pub mod scene_value;
pub mod train;
pub mod train_ppo;
pub mod trained_policy;

use pyo3::prelude::*;

/// The names of the 16 targets, in code order 0-15.
#[pyfunction]
fn target_names() -> Vec<&'static str> {
    human::Target::ALL.iter().map(|t| t.name()).collect()
}

/// The canonical name of a target given by name, alias or code (ValueError with the command line's message).
#[pyfunction]
fn target_name(target: &Bound<'_, PyAny>) -> PyResult<&'static str> {
    let text = target.str()?.to_string();
    Ok(bedding::messages::parse_target(&text)
        .map_err(errors::to_py)?
        .name())
}

/// The names of the 12 observation components, in order.
#[pyfunction]
fn observation_names() -> Vec<&'static str> {
    task::OBSERVATION_NAMES.to_vec()
}

/// The scene seed of episode `episode` of `bedding eval --seed SEED` (poses never used by a collection with that
/// seed): `env.reset(seed=eval_pose_seed(seed, k))` builds that episode's scene.
#[pyfunction]
fn eval_pose_seed(seed: u64, episode: u64) -> u64 {
    bedding::evaluate::eval_pose_seed(seed, episode)
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<config::PyConfig>()?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<rollout::PyRollout>()?;
    m.add_class::<parallel::PyThreadPool>()?;
    m.add_class::<trained_policy::PyPolicy>()?;
    m.add_function(wrap_pyfunction!(trained_policy::load_policy, m)?)?;
    m.add_function(wrap_pyfunction!(scene::build_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(collect::collect, m)?)?;
    m.add_function(wrap_pyfunction!(merge::merge, m)?)?;
    m.add_function(wrap_pyfunction!(train::train, m)?)?;
    m.add_function(wrap_pyfunction!(train_ppo::train_ppo, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(rollout::rollout_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(target_names, m)?)?;
    m.add_function(wrap_pyfunction!(target_name, m)?)?;
    m.add_function(wrap_pyfunction!(observation_names, m)?)?;
    m.add_function(wrap_pyfunction!(eval_pose_seed, m)?)?;
    m.add("OBSERVATION_LEN", task::OBSERVATION_LEN)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
