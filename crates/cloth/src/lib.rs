//! The `cloth` crate of bedding.
