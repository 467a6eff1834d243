//! The `bedding` binary.
fn main() {}
