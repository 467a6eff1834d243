//! `bedding merge OUT FILE...`: joins the shard files of one collection plan in pose order.
//!
//! The files must hold one plan: equal format, format version, bedding version, target, seed, limit,
//! randomisation and config hash, one shard count N, and shard indices 0..N each exactly once. Every shard must
//! be finished: its records are replayed through CMA-ES (no simulation) and must be the whole shard plan. The
//! output is the header with shard 0/1 and the records sorted by pose (stable, so generation and candidate order
//! is kept); for a pose-count plan it is byte-identical to the unsharded file. Written atomically; an existing
//! OUT is an error.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use bedding::collect::replay;
use bedding::dataset::Header;
use serde_json::json;

use bedding::config::Config;
use bedding::dataset::{read_complete, to_bytes};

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
    if args.out.exists() {
        bail!(
            "{} exists; merge never overwrites a file",
            args.out.display()
        );
    }
    let mut shards: Vec<(PathBuf, Header, Vec<bedding::dataset::RolloutRecord>)> = Vec::new();
    let mut first_line = String::new();
    for path in &args.files {
        let c = read_complete(path)?;
        if shards.is_empty() {
            first_line = c.header_line;
        }
        shards.push((path.clone(), c.header, c.records));
    }
    let (first_path, first, _) = &shards[0];
    let count = first.shard[1];
    for (path, h, _) in &shards[1..] {
        let mut a = h.clone();
        // Same plan: every field but the shard index.
        a.shard[0] = first.shard[0];
        if let Some(field) = a.first_difference(first) {
            bail!(
                "{} and {} belong to different plans ({field} differs)",
                path.display(),
                first_path.display()
            );
        }
    }
    let mut seen = vec![None::<&PathBuf>; count as usize];
    for (path, h, _) in &shards {
        let k = h.shard[0] as usize;
        if k >= seen.len() {
            bail!(
                "{}: shard {} of {} is out of range",
                path.display(),
                h.shard[0],
                count
            );
        }
        if let Some(other) = seen[k] {
            bail!(
                "{} and {} are both shard {k}/{count}",
                other.display(),
                path.display()
            );
        }
        seen[k] = Some(path);
    }
    if let Some(k) = seen.iter().position(Option::is_none) {
        bail!(
            "shard {k}/{count} is missing ({} of {count} files given)",
            shards.len()
        );
    }
    // The collect parameters are those of the stored config (its hash is equal for all files).
    let config: Config = serde_json::from_value(first.config.clone()).map_err(|e| {
        anyhow::anyhow!(
            "{}: the stored config is unreadable: {e}",
            first_path.display()
        )
    })?;
    for (path, h, records) in &shards {
        let state = replay(&config.collect, &h.plan(), records)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        if !state.complete {
            bail!(
                "{}: shard {}/{count} is unfinished; finish it with `bedding collect --resume`",
                path.display(),
                h.shard[0]
            );
        }
    }
    // The first file's header line with its shard field set to 0/1 (the header is serialised in field order, and
    // `shard` precedes `config`, so the first match is the field itself).
    let field = format!("\"shard\":[{},{}]", first.shard[0], first.shard[1]);
    let Some(at) = first_line.find(&field) else {
        bail!(
            "{}: unexpected header layout (no {field})",
            first_path.display()
        );
    };
    let header_line = format!(
        "{}\"shard\":[0,1]{}",
        &first_line[..at],
        &first_line[at + field.len()..]
    );
    let mut records: Vec<_> = shards.into_iter().flat_map(|(_, _, r)| r).collect();
    records.sort_by_key(|r| r.pose);
    bedding::io::write_file(&args.out, &to_bytes(&header_line, &records)?)?;
    if json_output {
        println!(
            "{}",
            json!({ "out": args.out.display().to_string(), "shards": count, "rollouts": records.len() })
        );
    } else {
        println!(
            "wrote {} ({count} shards, {} rollouts)",
            args.out.display(),
            records.len()
        );
    }
    Ok(ExitCode::SUCCESS)
}
