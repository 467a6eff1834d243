//! `bedding._native.ThreadPool`: a private rayon pool, so that a vector environment's thread count is its own
//! (the results never depend on it: every scene and rollout is computed by one thread, alone).

use std::sync::Arc;

use pyo3::prelude::*;

use crate::errors::{catch, value_error};

/// A pool of worker threads for parallel scene builds and rollouts.
#[pyclass(frozen, module = "bedding._native", name = "ThreadPool")]
pub struct PyThreadPool {
    pool: Arc<rayon::ThreadPool>,
}

#[pymethods]
impl PyThreadPool {
    /// A pool of `num_threads` threads (at least 1).
    #[new]
    fn new(num_threads: usize) -> PyResult<PyThreadPool> {
        if num_threads == 0 {
            return Err(value_error("--threads must be at least 1"));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(num_threads)
            .thread_name(|i| format!("bedding-{i}"))
            .build()
            .map_err(|e| value_error(format!("cannot start {num_threads} threads: {e}")))?;
        Ok(PyThreadPool {
            pool: Arc::new(pool),
        })
    }

    /// The number of threads.
    #[getter]
    fn num_threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    fn __repr__(&self) -> String {
        format!("ThreadPool(num_threads={})", self.num_threads())
    }
}

/// Runs `f` on the pool (rayon's global pool when there is none).
pub fn run_in<T: Send>(pool: Option<&PyThreadPool>, f: impl FnOnce() -> T + Send) -> T {
    match pool {
        Some(p) => p.pool.install(f),
        None => f(),
    }
}

/// Maps `f` over `items` on the pool, in parallel with the GIL released, a few items per thread at a time: between
/// two such chunks the GIL is taken back to check for signals, so Ctrl-C stops a long batch with
/// `KeyboardInterrupt` after the chunk in progress. The results are in item order and do not depend on the pool.
pub fn map_interruptible<I: Sync, T: Send>(
    py: Python<'_>,
    pool: Option<&PyThreadPool>,
    items: &[I],
    f: impl Fn(&I) -> T + Sync + Send,
) -> PyResult<Vec<T>> {
    use rayon::prelude::*;
    let threads = match pool {
        Some(p) => p.pool.current_num_threads(),
        None => rayon::current_num_threads(),
    };
    let mut out = Vec::with_capacity(items.len());
    for chunk in items.chunks((4 * threads).max(1)) {
        let done =
            py.detach(|| catch(|| run_in(pool, || chunk.par_iter().map(&f).collect::<Vec<T>>())))?;
        out.extend(done);
        py.check_signals()?;
    }
    Ok(out)
}
