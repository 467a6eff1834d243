//! `bedding._native.Rollout`: the result of one action on a scene (reward terms, counts, metrics, outcome, the
//! blanket after it), and the parallel rollout of many (scene, action) pairs.

use std::sync::Arc;

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use task::{Action, ActionSpace, Counts, Outcome, Phase, Rollout, Scene};

use crate::arrays::{array_n3, picture_array};
use crate::errors::value_error;
use crate::parallel::{PyThreadPool, map_interruptible};
use crate::scene_value::PyScene;

/// Parses one action of `space` with the command line's message (`--action: ...`).
pub fn parse_action(action: &Bound<'_, PyAny>, space: ActionSpace) -> PyResult<Action> {
    let values: Vec<f32> = action.extract().or_else(|_| {
        // A numpy array of another dtype or shape: let numpy flatten and convert it.
        let np = action.py().import("numpy")?;
        np.call_method1("ravel", (action,))?
            .call_method1("astype", ("float32",))?
            .call_method0("tolist")?
            .extract()
    })?;
    Action::in_space(space, &values).map_err(|e| value_error(format!("--action: {e}")))
}

/// Parses an N x D array of actions of `space` (D its dimension); a bad row names its index.
pub fn parse_actions(actions: &Bound<'_, PyAny>, space: ActionSpace) -> PyResult<Vec<Action>> {
    let np = actions.py().import("numpy")?;
    let array = np.call_method1("ascontiguousarray", (actions, "float32"))?;
    let ndim: usize = array.getattr("ndim")?.extract()?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if ndim != 2 || shape[1] != space.dim() {
        return Err(value_error(format!(
            "actions: expected an N x {} array ({} per row, action space {space}), got shape {shape:?}",
            space.dim(),
            space.usage()
        )));
    }
    let array: PyReadonlyArray2<'_, f32> = array.extract()?;
    let view = array.as_array();
    view.rows()
        .into_iter()
        .enumerate()
        .map(|(i, row)| {
            Action::in_space(space, &row.to_vec())
                .map_err(|e| value_error(format!("actions row {i}: {e}")))
        })
        .collect()
}

/// Rolls out `actions[i]` on `scenes[i]` for every i, in parallel on the pool with the GIL released (Ctrl-C stops it
/// between chunks).
pub fn rollout_many(
    py: Python<'_>,
    scenes: &[Arc<Scene>],
    actions: &[Action],
    pool: Option<&PyThreadPool>,
) -> PyResult<Vec<PyRollout>> {
    let pairs: Vec<(&Arc<Scene>, &Action)> = scenes.iter().zip(actions).collect();
    let results = map_interruptible(py, pool, &pairs, |(scene, action)| {
        task::rollout(scene, action)
    })?;
    Ok(scenes
        .iter()
        .zip(results)
        .map(|(scene, r)| PyRollout::new(Arc::clone(scene), r))
        .collect())
}

/// Rolls out `actions[i]` on `scenes[i]` for every i, in parallel (GIL released); the list is in order.
#[pyfunction]
#[pyo3(signature = (scenes, actions, *, pool=None))]
pub fn rollout_pairs(
    py: Python<'_>,
    scenes: Vec<PyRef<'_, PyScene>>,
    actions: &Bound<'_, PyAny>,
    pool: Option<&PyThreadPool>,
) -> PyResult<Vec<PyRollout>> {
    // Every scene must take actions of one space, the rows' width.
    let space = scenes
        .first()
        .map(|s| s.scene.config.rollout.action_space)
        .unwrap_or_default();
    if let Some(other) = scenes
        .iter()
        .map(|s| s.scene.config.rollout.action_space)
        .find(|&o| o != space)
    {
        return Err(value_error(format!(
            "scenes: action spaces {space} and {other} mixed; one batch takes actions of one space"
        )));
    }
    let actions = parse_actions(actions, space)?;
    if actions.len() != scenes.len() {
        return Err(value_error(format!(
            "actions: {} rows for {} scenes",
            actions.len(),
            scenes.len()
        )));
    }
    let scenes: Vec<Arc<Scene>> = scenes.iter().map(|s| Arc::clone(&s.scene)).collect();
    rollout_many(py, &scenes, &actions, pool)
}

/// The counts as a dict (the `counts` object of `bedding sim --json`).
pub fn counts_dict<'py>(py: Python<'py>, c: &Counts) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("target_total", c.target_total)?;
    d.set_item("target_uncovered", c.target_uncovered)?;
    d.set_item("nontarget_total", c.nontarget_total)?;
    d.set_item("nontarget_uncovered", c.nontarget_uncovered)?;
    d.set_item("head_total", c.head_total)?;
    d.set_item("head_covered", c.head_covered)?;
    d.set_item("nontarget_pruned", c.nontarget_pruned)?;
    d.set_item("head_pruned", c.head_pruned)?;
    Ok(d)
}

fn phase_name(phase: Phase) -> &'static str {
    match phase {
        Phase::Lift => "lift",
        Phase::Move => "move",
        Phase::Hold => "hold",
        Phase::Settle => "settle",
    }
}

/// One rollout's result (immutable).
#[pyclass(frozen, module = "bedding._native", name = "Rollout")]
pub struct PyRollout {
    scene: Arc<Scene>,
    result: Rollout,
}

impl PyRollout {
    /// Wraps a result with the scene it started from.
    pub fn new(scene: Arc<Scene>, result: Rollout) -> PyRollout {
        PyRollout { scene, result }
    }
}

#[pymethods]
impl PyRollout {
    /// The reward (`reward.total` of `bedding sim --json`), as the float32 the simulator computed, widened.
    #[getter]
    fn reward(&self) -> f32 {
        self.result.reward.total
    }

    /// The action, normalised (4 float32).
    #[getter]
    fn action<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, self.result.action.unit())
    }

    /// Whether the rollout ran to the end ("completed") or blew up ("diverged").
    #[getter]
    fn outcome(&self) -> &'static str {
        self.result.outcome.kind().as_str()
    }

    /// The blanket's vertices after the rollout, metres (V x 3 float32).
    #[getter]
    fn blanket_vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        array_n3(
            py,
            self.result
                .cloth
                .positions
                .iter()
                .flat_map(|p| p.to_array())
                .collect(),
        )
    }

    /// Which body points the blanket covers after the rollout (P bool).
    #[getter]
    fn covered<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.result.covered.clone().into_pyarray(py)
    }

    /// The scene the rollout started from.
    #[getter]
    fn scene(&self) -> PyScene {
        PyScene {
            scene: Arc::clone(&self.scene),
        }
    }

    /// Everything `bedding sim --json` reports about the rollout, as a new dict: `reward` (total and the four
    /// terms), `counts`, `tp`, `fp`, `fn`, `f1`, `outcome`, `diverged` (step, phase, reason; or None), `clipped`,
    /// `grasp_m`, `grasped_vertex_m`, `release_m`, `nearest_vertex_m` (of the first pull), `action_space`, `pulls`
    /// (per pull: `grasp_m`, `grasped_vertex_m`, `via_m` or None, `release_m`, `clipped`, `nearest_vertex_m`),
    /// `steps`, `seed`, `target`.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.result;
        let d = PyDict::new(py);
        let reward = PyDict::new(py);
        reward.set_item("total", r.reward.total)?;
        reward.set_item("uncover_target", r.reward.uncover_target)?;
        reward.set_item("uncover_nontarget", r.reward.uncover_nontarget)?;
        reward.set_item("cover_head", r.reward.cover_head)?;
        reward.set_item("distance", r.reward.distance)?;
        d.set_item("reward", reward)?;
        d.set_item("counts", counts_dict(py, &r.counts)?)?;
        d.set_item("tp", r.metrics.tp)?;
        d.set_item("fp", r.metrics.fp)?;
        d.set_item("fn", r.metrics.fn_)?;
        d.set_item("f1", r.metrics.f1)?;
        d.set_item("outcome", self.outcome())?;
        match &r.outcome {
            Outcome::Completed => d.set_item("diverged", py.None())?,
            Outcome::Diverged {
                step,
                phase,
                reason,
            } => {
                let div = PyDict::new(py);
                div.set_item("step", step)?;
                div.set_item("phase", phase_name(*phase))?;
                div.set_item("reason", reason)?;
                d.set_item("diverged", div)?;
            }
        }
        d.set_item("clipped", r.clipped)?;
        d.set_item("grasp_m", PyArray1::from_slice(py, &r.grasp_m))?;
        d.set_item(
            "grasped_vertex_m",
            PyArray1::from_slice(py, &r.grasped_vertex_m),
        )?;
        d.set_item("release_m", PyArray1::from_slice(py, &r.release_m))?;
        d.set_item("nearest_vertex_m", r.nearest_vertex_m)?;
        d.set_item("action_space", r.action.space().as_str())?;
        let pulls = r
            .pulls
            .iter()
            .map(|p| {
                let pull = PyDict::new(py);
                pull.set_item("grasp_m", PyArray1::from_slice(py, &p.grasp_m))?;
                pull.set_item(
                    "grasped_vertex_m",
                    PyArray1::from_slice(py, &p.grasped_vertex_m),
                )?;
                match p.via_m {
                    Some(v) => pull.set_item("via_m", PyArray1::from_slice(py, &v))?,
                    None => pull.set_item("via_m", py.None())?,
                }
                pull.set_item("release_m", PyArray1::from_slice(py, &p.release_m))?;
                pull.set_item("clipped", p.clipped)?;
                pull.set_item("nearest_vertex_m", p.nearest_vertex_m)?;
                Ok(pull)
            })
            .collect::<PyResult<Vec<_>>>()?;
        d.set_item("pulls", pulls)?;
        let steps = PyDict::new(py);
        steps.set_item("lift", r.steps.lift)?;
        steps.set_item("move", r.steps.r#move)?;
        steps.set_item("hold", r.steps.hold)?;
        steps.set_item("settle", r.steps.settle)?;
        d.set_item("steps", steps)?;
        d.set_item("seed", self.scene.seed)?;
        d.set_item("target", self.scene.spec.target.name())?;
        Ok(d)
    }

    /// The before/after picture of `bedding sim --png` (H x W x 3 uint8).
    fn picture<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        picture_array(py, &self.scene, Some(&self.result))
    }

    fn __repr__(&self) -> String {
        format!(
            "Rollout(seed={}, action={}, reward={:.3}, outcome={:?})",
            self.scene.seed,
            self.result.action,
            self.result.reward.total,
            self.outcome()
        )
    }
}
