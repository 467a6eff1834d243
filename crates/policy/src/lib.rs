//! The `policy` crate of bedding.
