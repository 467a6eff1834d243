//! Cross-crate integration tests: determinism, golden digests, pipeline.
