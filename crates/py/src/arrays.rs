//! Simulator values as numpy arrays: point sets as `n x 3` float32, the before/after picture as `H x W x 3` uint8.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::prelude::*;
use task::Scene;

use crate::errors::{catch, to_py};

/// An `n x 3` float32 array from row-major data.
pub fn array_n3<'py>(py: Python<'py>, flat: Vec<f32>) -> Bound<'py, PyArray2<f32>> {
    let n = flat.len() / 3;
    Array2::from_shape_vec((n, 3), flat)
        .expect("three numbers per row")
        .into_pyarray(py)
}

/// The picture as an `H x W x 3` uint8 array.
pub fn picture_array<'py>(
    py: Python<'py>,
    scene: &Scene,
    rollout: Option<&task::Rollout>,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let (h, w, rgb) = py
        .detach(|| catch(|| bedding::pipeline::figures::rollout_picture_rgb(scene, rollout)))?
        .map_err(to_py)?;
    Ok(numpy::ndarray::Array3::from_shape_vec((h, w, 3), rgb)
        .expect("three bytes per pixel")
        .into_pyarray(py))
}
