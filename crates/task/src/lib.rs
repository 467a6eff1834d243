//! The `task` crate of bedding.
