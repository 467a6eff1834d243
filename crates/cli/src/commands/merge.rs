//! `bedding merge OUT FILE...`: joins the shard files of one collection plan in pose order, through
//! [`bedding::collect::merge_to_file`] (the checks, the replay and the atomic, never-overwriting write are there).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use serde_json::json;

/// Flags of `bedding merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The merged file to write (must not exist).
    pub out: PathBuf,
    /// The shard files, in any order.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

/// Runs `bedding merge`.
pub fn run(args: &MergeArgs, json_output: bool) -> Result<ExitCode> {
    let summary = bedding::collect::merge_to_file(&args.out, &args.files)?;
    let (count, rollouts) = (summary.shards, summary.rollouts);
    if json_output {
        println!(
            "{}",
            json!({ "out": args.out.display().to_string(), "shards": count, "rollouts": rollouts })
        );
    } else {
        println!(
            "wrote {} ({count} shards, {rollouts} rollouts)",
            args.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
