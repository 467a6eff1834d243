//! The value of the `bedding._native.Scene` class (a settled scene shared with its rollouts); its methods are in
//! `scene.rs`. A file of its own so that rollouts can return their scene without `rollout.rs` and `scene.rs` using
//! each other.

use std::sync::Arc;

use pyo3::prelude::*;
use task::Scene;

/// A settled scene (immutable; every rollout starts from it).
#[pyclass(frozen, module = "bedding._native", name = "Scene")]
#[derive(Clone)]
pub struct PyScene {
    /// The scene, shared with its rollouts.
    pub scene: Arc<Scene>,
}
