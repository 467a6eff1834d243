//! The bridge between a library loop's progress callback and Python: each report is handed to the caller's
//! `progress` function (with the GIL re-acquired), Ctrl-C is checked at every report, and the first Python error
//! (a `KeyboardInterrupt` from Ctrl-C or raised by the callback, or any other exception) sets the loop's stop token,
//! so the library stops cleanly at its next step boundary; [`Reporter::finish`] then raises that error.

use std::sync::Mutex;

use bedding::stop::StopToken;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The Python side of one long call: the optional callback, the stop token the library polls and the first error.
pub struct Reporter {
    callback: Option<Py<PyAny>>,
    stop: StopToken,
    error: Mutex<Option<PyErr>>,
}

impl Reporter {
    /// A reporter calling `callback` (when given) with one dict per report.
    pub fn new(callback: Option<Py<PyAny>>) -> Reporter {
        Reporter {
            callback,
            stop: StopToken::new(),
            error: Mutex::new(None),
        }
    }

    /// The token the library loop polls.
    pub fn stop(&self) -> &StopToken {
        &self.stop
    }

    /// Reports one step: checks for Ctrl-C, then calls the callback with the dict `fill` writes. Called from the
    /// library loop, without the GIL; after the first error it does nothing (the loop is stopping).
    pub fn report(&self, fill: impl FnOnce(&Bound<'_, PyDict>) -> PyResult<()>) {
        if self.stop.is_requested() {
            return;
        }
        let result = Python::attach(|py| -> PyResult<()> {
            py.check_signals()?;
            if let Some(callback) = &self.callback {
                let d = PyDict::new(py);
                fill(&d)?;
                callback.bind(py).call1((d,))?;
            }
            Ok(())
        });
        if let Err(e) = result {
            self.fail(e);
        }
    }

    /// Records an error and asks the loop to stop.
    fn fail(&self, error: PyErr) {
        let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_none() {
            *slot = Some(error);
        }
        self.stop.request();
    }

    /// After the loop: the recorded error, if any (to raise instead of the loop's result), else checks Ctrl-C one
    /// last time.
    pub fn finish(self, py: Python<'_>) -> PyResult<()> {
        let error = self.error.into_inner().unwrap_or_else(|p| p.into_inner());
        match error {
            Some(e) => Err(e),
            None => py.check_signals(),
        }
    }
}
