//! Learners of bedding and their glue to the task.
//!
//! - [`cmaes`]: a native CMA-ES with pycma 4.6 parity (ask/tell, bounds, restarts).
//! - [`data`]: the records of a data-collection file.
//!
//! Every routine is deterministic: randomness comes only from the `rand::Rng` or seed the caller passes in, so
//! the same seed gives bit-identical results whatever the thread count.

#![forbid(unsafe_code)]

pub mod cmaes;
pub mod data;
