//! Cross-crate integration tests: drop coverage, penetration, convergence with substeps, determinism.

mod integration {
    mod convergence;
    mod determinism;
    mod drop;
    mod penetration;
}
