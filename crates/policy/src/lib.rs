//! Learners of bedding: a native CMA-ES with pycma 4.6 parity ([`cmaes`]).
//!
//! Every routine is deterministic: randomness comes only from the `rand::Rng` the caller
//! passes in, so the same seed gives bit-identical results.

#![forbid(unsafe_code)]

pub mod cmaes;
