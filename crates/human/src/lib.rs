//! The `human` crate of bedding.
