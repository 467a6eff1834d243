//! The `bedding` command line: a thin library behind the binary.
//!
//! This is the only crate that touches files, stdout, stderr, threads or the environment. Each subcommand lives in
//! `commands/`; [`run`] parses the flags, loads and validates the configuration and dispatches.

#![forbid(unsafe_code)]

mod args;
mod commands;
pub mod config;
pub mod io;
pub mod render;

use std::ffi::OsString;
use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;

pub use args::{Args, Command};

/// Runs the program on `argv` (program name first). Returns the exit code; an `Err` means exit code 2.
pub fn run(argv: impl IntoIterator<Item = OsString>) -> Result<ExitCode> {
    let args = match Args::try_parse_from(argv) {
        Ok(a) => a,
        Err(e) => {
            use clap::error::ErrorKind;
            return match e.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
                    print!("{e}");
                    Ok(ExitCode::SUCCESS)
                }
                _ => {
                    // One line: clap's first line names the problem.
                    let text = e.to_string();
                    let first = text.lines().next().unwrap_or("invalid arguments").trim_start_matches("error: ");
                    Err(anyhow::anyhow!("{first} (see bedding --help)"))
                }
            };
        }
    };
    commands::dispatch(args)
}
