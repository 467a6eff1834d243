//! Errors and panics as Python exceptions: a file that cannot be read or written is an `OSError`, every other bad
//! input a `ValueError`, each with the command line's one-line message; a Rust panic (a bug) is a `RuntimeError`,
//! never an abort of the interpreter.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::PyErr;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};

/// Converts an error with the command line's message (`{e:#}`, as `bedding` prints it after `error: `).
pub fn to_py(error: anyhow::Error) -> PyErr {
    let message = format!("{error:#}");
    if error.chain().any(|cause| cause.is::<std::io::Error>()) {
        PyOSError::new_err(message)
    } else {
        PyValueError::new_err(message)
    }
}

/// A `ValueError` with this message.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// Runs `f`, turning a panic into a `RuntimeError` that names it (the interpreter keeps running).
pub fn catch<T>(f: impl FnOnce() -> T) -> Result<T, PyErr> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        PyRuntimeError::new_err(format!("internal error (a bug in bedding): {what}"))
    })
}
