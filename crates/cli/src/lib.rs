//! The `bedding` command line: a thin library behind the binary.
