//! `bedding._native.Scene`: a settled body with the dropped blanket, built from a seed exactly as
//! `bedding sim --seed S` builds it, and its read-only arrays (numpy copies).

use std::sync::Arc;

use human::PointClass;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use task::{PoseMode, Scene, SceneSpec};

use crate::arrays::{array_n3, picture_array};
use crate::backend;
use crate::config::PyConfig;
use crate::errors::{catch, to_py, value_error};
use crate::parallel::{PyThreadPool, map_interruptible};
use crate::rollout::{PyRollout, counts_dict, parse_action, parse_actions, rollout_many};
pub use crate::scene_value::PyScene;

/// Class codes of `Scene.point_classes`: 0 target, 1 non-target, 2 head.
pub fn class_code(class: PointClass) -> u8 {
    match class {
        PointClass::Target => 0,
        PointClass::NonTarget => 1,
        PointClass::Head => 2,
    }
}

/// Parses `"random"` / `"nominal"`.
pub fn parse_pose(pose: &str) -> PyResult<PoseMode> {
    match pose {
        "random" => Ok(PoseMode::Random),
        "nominal" => Ok(PoseMode::Nominal),
        other => Err(value_error(format!(
            "--pose: invalid value '{other}' (possible values: nominal, random)"
        ))),
    }
}

/// The spec `bedding sim` builds from its flags.
pub fn scene_spec(
    config: &PyConfig,
    pose: PoseMode,
    vary_blanket: bool,
    vary_body: bool,
) -> SceneSpec {
    SceneSpec {
        target: backend::settings_target(&config.settings),
        pose,
        vary_blanket,
        vary_body,
    }
}

/// Builds one scene (no GIL needed).
pub fn build_scene(config: &PyConfig, spec: SceneSpec, seed: u64) -> anyhow::Result<Scene> {
    Ok(Scene::build(
        &backend::task_config(&config.settings),
        spec,
        seed,
    )?)
}

/// Builds one scene per seed on the pool, in parallel, with the GIL released (Ctrl-C stops it between chunks); the
/// results are in seed order and do not depend on the thread count.
pub fn build_many(
    py: Python<'_>,
    config: &PyConfig,
    spec: SceneSpec,
    seeds: &[u64],
    pool: Option<&PyThreadPool>,
) -> PyResult<Vec<PyScene>> {
    let built = map_interruptible(py, pool, seeds, |&seed| build_scene(config, spec, seed))?;
    built
        .into_iter()
        .map(|r| {
            r.map(|scene| PyScene {
                scene: Arc::new(scene),
            })
            .map_err(to_py)
        })
        .collect()
}

fn points_xyz(positions: &[cloth::Vec3]) -> Vec<f32> {
    positions.iter().flat_map(|p| p.to_array()).collect()
}

#[pymethods]
impl PyScene {
    /// Builds the scene of `bedding sim --seed SEED` (with the configuration's target; `pose` is "random" or
    /// "nominal"). The GIL is released while it runs.
    #[staticmethod]
    #[pyo3(signature = (config, seed, *, pose="random", vary_blanket=false, vary_body=false))]
    fn build(
        py: Python<'_>,
        config: &PyConfig,
        seed: u64,
        pose: &str,
        vary_blanket: bool,
        vary_body: bool,
    ) -> PyResult<PyScene> {
        let spec = scene_spec(config, parse_pose(pose)?, vary_blanket, vary_body);
        let scene = py
            .detach(|| catch(|| build_scene(config, spec, seed)))?
            .map_err(to_py)?;
        Ok(PyScene {
            scene: Arc::new(scene),
        })
    }

    /// The seed the scene was built from.
    #[getter]
    fn seed(&self) -> u64 {
        self.scene.seed
    }

    /// The target's name.
    #[getter]
    fn target(&self) -> &'static str {
        self.scene.spec.target.name()
    }

    /// "random" or "nominal".
    #[getter]
    fn pose(&self) -> &'static str {
        match self.scene.spec.pose {
            PoseMode::Random => "random",
            PoseMode::Nominal => "nominal",
        }
    }

    /// Whether the blanket's drop pose was drawn.
    #[getter]
    fn vary_blanket(&self) -> bool {
        self.scene.spec.vary_blanket
    }

    /// Whether the body shape was drawn.
    #[getter]
    fn vary_body(&self) -> bool {
        self.scene.spec.vary_body
    }

    /// The 12-number pose observation (float32): x, y (metres) and yaw (radians) of the right knee, left knee,
    /// right elbow and left elbow.
    #[getter]
    fn observation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.scene.observation.0)
    }

    /// The settled blanket's vertices before any action, metres (V x 3 float32, row-major grid order).
    #[getter]
    fn blanket_vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        array_n3(py, points_xyz(&self.scene.cloth.positions))
    }

    /// The blanket's triangles as vertex indices (T x 3 uint32).
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        let flat: Vec<u32> = self
            .scene
            .mesh
            .triangles()
            .iter()
            .flatten()
            .copied()
            .collect();
        let n = flat.len() / 3;
        Array2::from_shape_vec((n, 3), flat)
            .expect("three indices per triangle")
            .into_pyarray(py)
    }

    /// The body points, metres (P x 3 float32).
    #[getter]
    fn body_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        array_n3(py, points_xyz(&self.scene.points.positions))
    }

    /// The class of every body point for the scene's target (P uint8: 0 target, 1 non-target, 2 head).
    #[getter]
    fn point_classes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        let codes: Vec<u8> = self.scene.classes.iter().map(|&c| class_code(c)).collect();
        codes.into_pyarray(py)
    }

    /// Which body points the settled blanket covers (P bool).
    #[getter]
    fn covered<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.scene.covered.clone().into_pyarray(py)
    }

    /// The body's collision capsules (C x 7 float32: end a xyz, end b xyz, radius; metres).
    #[getter]
    fn capsules<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let flat: Vec<f32> = self
            .scene
            .body
            .capsules()
            .iter()
            .flat_map(|(_, c)| {
                let (a, b) = (c.segment.a.to_array(), c.segment.b.to_array());
                [a[0], a[1], a[2], b[0], b[1], b[2], c.radius]
            })
            .collect();
        let n = flat.len() / 7;
        Array2::from_shape_vec((n, 7), flat)
            .expect("seven numbers per capsule")
            .into_pyarray(py)
    }

    /// The scored point sets after pruning, with nothing uncovered yet.
    #[getter]
    fn counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        counts_dict(py, &self.scene.counts)
    }

    /// Control steps the drop and the settling after it took.
    #[getter]
    fn drop_steps(&self) -> u32 {
        self.scene.drop_steps
    }

    /// Rolls out one action of the scene's action space (`(gx, gy, rx, ry)` for the default pull; docs/ACTIONS.md),
    /// each number in [-1, 1] (ValueError otherwise, or for another count), with the GIL released.
    fn rollout(&self, py: Python<'_>, action: &Bound<'_, PyAny>) -> PyResult<PyRollout> {
        let action = parse_action(action, self.scene.config.rollout.action_space)?;
        let scene = Arc::clone(&self.scene);
        let result = py.detach(|| catch(|| task::rollout(&scene, &action)))?;
        Ok(PyRollout::new(scene, result))
    }

    /// Rolls out every row of an N x D array of actions (D the action space's dimension, 4 for a pull) from this
    /// scene, in parallel on `pool` (the global pool when None) with the GIL released; results in row order, the
    /// same whatever the thread count.
    #[pyo3(signature = (actions, *, pool=None))]
    fn rollout_batch(
        &self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        pool: Option<&PyThreadPool>,
    ) -> PyResult<Vec<PyRollout>> {
        let actions = parse_actions(actions, self.scene.config.rollout.action_space)?;
        let scenes = vec![Arc::clone(&self.scene); actions.len()];
        rollout_many(py, &scenes, &actions, pool)
    }

    /// The settled scene as a picture (H x W x 3 uint8; both halves show the scene before any action).
    fn picture<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        picture_array(py, &self.scene, None)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene(target={:?}, seed={}, pose={:?})",
            self.target(),
            self.scene.seed,
            self.pose()
        )
    }
}

/// Builds one scene per seed in parallel (GIL released); the list is in seed order.
#[pyfunction]
#[pyo3(signature = (config, seeds, *, pose="random", vary_blanket=false, vary_body=false, pool=None))]
pub fn build_scenes(
    py: Python<'_>,
    config: &PyConfig,
    seeds: Vec<u64>,
    pose: &str,
    vary_blanket: bool,
    vary_body: bool,
    pool: Option<&PyThreadPool>,
) -> PyResult<Vec<PyScene>> {
    let spec = scene_spec(config, parse_pose(pose)?, vary_blanket, vary_body);
    build_many(py, config, spec, &seeds, pool)
}
