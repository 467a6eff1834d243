//! Cross-crate integration tests: the solid bed, drop coverage, penetration, convergence with substeps, determinism.

#![forbid(unsafe_code)]

mod integration {
    mod bed;
    mod convergence;
    mod determinism;
    mod drop;
    mod penetration;
}
