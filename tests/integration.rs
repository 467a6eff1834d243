//! Cross-crate integration tests: drop coverage, penetration, convergence with substeps, determinism.

#![forbid(unsafe_code)]

mod integration {
    mod convergence;
    mod determinism;
    mod drop;
    mod penetration;
}
