//! `bedding._native.merge`: `bedding merge OUT FILE...` as a function, through [`bedding::collect::merge_to_file`]
//! (same checks, same bytes, same one-line messages).

use std::path::PathBuf;

use bedding::collect::{MergeError, merge_to_file};
use pyo3::exceptions::PyFileExistsError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{catch, to_py};

/// Joins the finished shard files of one collection plan into the new file `out`, in pose order (for a pose-count
/// plan the bytes of the unsharded collection), and returns the summary of `bedding --json merge`
/// (`{"out", "shards", "rollouts"}`).
///
/// An existing `out` is a `FileExistsError` (an `OSError`) and is left untouched; a shard file that cannot be read
/// an `OSError`; files of different plans, a missing, repeated or unfinished shard a `ValueError`; each with the
/// command line's message.
#[pyfunction]
pub fn merge<'py>(
    py: Python<'py>,
    out: PathBuf,
    files: Vec<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let summary = py
        .detach(|| catch(|| merge_to_file(&out, &files)))?
        .map_err(|e| match e {
            MergeError::Exists { .. } => PyFileExistsError::new_err(e.to_string()),
            other => to_py(other.into()),
        })?;
    let d = PyDict::new(py);
    d.set_item("out", out.display().to_string())?;
    d.set_item("shards", summary.shards)?;
    d.set_item("rollouts", summary.rollouts)?;
    Ok(d)
}
