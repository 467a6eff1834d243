//! The `bedding` command line: a thin library behind the binary.
//!
//! The front end of the `bedding` library: flags, signals to stop tokens, progress bars, printing and exit codes.
//! Each subcommand lives in `commands/` as a thin adapter over the library; [`run`] parses the flags, loads the
//! configuration and dispatches.

#![forbid(unsafe_code)]

mod args;
mod commands;
mod signals;

/// The configuration tree (the library's; re-exported for the tests and scripts that load configs).
pub use bedding::config;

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
                    // One line: clap's first line names the problem; when it ends in a colon (missing
                    // arguments), the indented lines after it name them.
                    let text = e.to_string();
                    let mut lines = text.lines();
                    let mut message = lines
                        .next()
                        .unwrap_or("invalid arguments")
                        .trim_start_matches("error: ")
                        .to_string();
                    if message.ends_with(':') {
                        let names: Vec<&str> = lines
                            .take_while(|l| l.starts_with(' '))
                            .map(str::trim)
                            .collect();
                        message = format!("{} {}", message, names.join(", "));
                    }
                    Err(anyhow::anyhow!("{message} (see bedding --help)"))
                }
            };
        }
    };
    commands::dispatch(args)
}
