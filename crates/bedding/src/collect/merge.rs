//! Merging the shard files of one collection plan (`bedding merge OUT FILE...`, `bedding.merge`).
//!
//! The files must hold one plan: equal format, format version, bedding version, target, seed, limit,
//! randomisation and config hash, one shard count N, and shard indices 0..N each exactly once. Every shard must
//! be finished: its records are replayed through CMA-ES (no simulation, [`super::replay`]) and must be the whole
//! shard plan. The result is the first file's header line with its shard field set to 0/1, then the records sorted
//! by pose (stable, so generation and candidate order is kept); for a pose-count plan it is byte-identical to the
//! unsharded file. [`merge_to_file`] writes it with [`crate::io::write_new_file`]: atomically, and never over an
//! existing path.

use std::path::{Path, PathBuf};

use super::config::CollectError;
use super::protocol::replay;
use crate::config::Config;
use crate::dataset::{Header, RolloutRecord, read_complete, to_bytes};

/// Why shard files could not be merged; each message is the one line `bedding merge` prints after `error: `.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// The output path exists (merge never overwrites).
    #[error("{} exists; merge never overwrites a file", .out.display())]
    Exists {
        /// The output path.
        out: PathBuf,
    },
    /// No shard file was given.
    #[error("merge needs at least one shard file")]
    NoFiles,
    /// A shard file could not be read, or is not a finished collection file (a torn last line, a bad line, another
    /// format); the error chain holds the [`std::io::Error`] of a failed read.
    #[error(transparent)]
    Read(anyhow::Error),
    /// Two files belong to different plans.
    #[error("{} and {} belong to different plans ({field} differs)", .path.display(), .first.display())]
    DifferentPlans {
        /// The file that differs.
        path: PathBuf,
        /// The first file given.
        first: PathBuf,
        /// The first header field that differs.
        field: &'static str,
    },
    /// A file's shard index is not below the plan's shard count.
    #[error("{}: shard {index} of {count} is out of range", .path.display())]
    OutOfRange {
        /// The file.
        path: PathBuf,
        /// Its shard index.
        index: u32,
        /// The plan's shard count.
        count: u32,
    },
    /// Two files hold the same shard.
    #[error("{} and {} are both shard {index}/{count}", .first.display(), .second.display())]
    Duplicate {
        /// The earlier file.
        first: PathBuf,
        /// The later file.
        second: PathBuf,
        /// The shard index.
        index: u32,
        /// The shard count.
        count: u32,
    },
    /// A shard of the plan has no file.
    #[error("shard {index}/{count} is missing ({given} of {count} files given)")]
    Missing {
        /// The first missing shard index.
        index: usize,
        /// The shard count.
        count: u32,
        /// How many files were given.
        given: usize,
    },
    /// The configuration stored in the first file's header does not parse.
    #[error("{}: the stored config is unreadable: {message}", .path.display())]
    Config {
        /// The first file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A file's records are not a prefix of its shard plan.
    #[error("{}: {error}", .path.display())]
    Replay {
        /// The file.
        path: PathBuf,
        /// What the replay found.
        error: CollectError,
    },
    /// A file's records are a correct but unfinished part of its shard plan.
    #[error("{}: shard {index}/{count} is unfinished; finish it with `bedding collect --resume`", .path.display())]
    Unfinished {
        /// The file.
        path: PathBuf,
        /// Its shard index.
        index: u32,
        /// The shard count.
        count: u32,
    },
    /// The files were collected from a warm start, which is never sharded ([`super::CollectJob::warm_start`]).
    #[error("{}: a warm-started collection is never sharded, so there is nothing to merge", .path.display())]
    WarmStarted {
        /// The first file.
        path: PathBuf,
    },
    /// The first file's header line does not hold its `shard` field as this version writes it.
    #[error("{}: unexpected header layout (no {field})", .path.display())]
    HeaderLayout {
        /// The first file.
        path: PathBuf,
        /// The field text looked for.
        field: String,
    },
    /// The merged file could not be written; the error chain holds the [`std::io::Error`].
    #[error(transparent)]
    Write(anyhow::Error),
}

/// What a merge produced.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MergeSummary {
    /// The plan's shard count N (every shard was given).
    pub shards: u32,
    /// Rollout records in the merged file.
    pub rollouts: usize,
    /// Distinct poses in the merged file.
    pub poses: usize,
}

/// A merged collection in memory.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The bytes of the merged collection file.
    pub bytes: Vec<u8>,
    /// Its summary.
    pub summary: MergeSummary,
}

/// Checks that `files` are the finished shards of one plan and joins them in pose order (the module docs).
pub fn merge_shards<P: AsRef<Path>>(files: &[P]) -> Result<Merged, MergeError> {
    let mut shards: Vec<(&Path, Header, Vec<RolloutRecord>)> = Vec::with_capacity(files.len());
    let mut first_line = String::new();
    for path in files {
        let path = path.as_ref();
        let c = read_complete(path).map_err(MergeError::Read)?;
        if shards.is_empty() {
            first_line = c.header_line;
        }
        shards.push((path, c.header, c.records));
    }
    let Some((first_path, first, _)) = shards.first() else {
        return Err(MergeError::NoFiles);
    };
    let (first_path, count) = (*first_path, first.shard[1]);
    if first.warm_start.is_some() {
        return Err(MergeError::WarmStarted {
            path: first_path.to_path_buf(),
        });
    }
    for (path, h, _) in &shards[1..] {
        let mut a = h.clone();
        // Same plan: every field but the shard index.
        a.shard[0] = first.shard[0];
        if let Some(field) = a.first_difference(first) {
            return Err(MergeError::DifferentPlans {
                path: path.to_path_buf(),
                first: first_path.to_path_buf(),
                field,
            });
        }
    }
    let mut seen = vec![None::<&Path>; count as usize];
    for (path, h, _) in &shards {
        let index = h.shard[0];
        let Some(slot) = seen.get_mut(index as usize) else {
            return Err(MergeError::OutOfRange {
                path: path.to_path_buf(),
                index,
                count,
            });
        };
        if let Some(other) = slot {
            return Err(MergeError::Duplicate {
                first: other.to_path_buf(),
                second: path.to_path_buf(),
                index,
                count,
            });
        }
        *slot = Some(path);
    }
    if let Some(index) = seen.iter().position(Option::is_none) {
        return Err(MergeError::Missing {
            index,
            count,
            given: shards.len(),
        });
    }
    // The collect parameters are those of the stored config (its hash is equal for all files).
    let config: Config =
        serde_json::from_value(first.config.clone()).map_err(|e| MergeError::Config {
            path: first_path.to_path_buf(),
            message: e.to_string(),
        })?;
    for (path, h, records) in &shards {
        let state = replay(
            &config.collect,
            config.rollout.action_space,
            &h.plan(),
            records,
            None,
        )
        .map_err(|error| MergeError::Replay {
            path: path.to_path_buf(),
            error,
        })?;
        if !state.complete {
            return Err(MergeError::Unfinished {
                path: path.to_path_buf(),
                index: h.shard[0],
                count,
            });
        }
    }
    // The first file's header line with its shard field set to 0/1 (the header is serialised in field order, and
    // `shard` precedes `config`, so the first match is the field itself).
    let field = format!("\"shard\":[{},{}]", first.shard[0], first.shard[1]);
    let Some(at) = first_line.find(&field) else {
        return Err(MergeError::HeaderLayout {
            path: first_path.to_path_buf(),
            field,
        });
    };
    let header_line = format!(
        "{}\"shard\":[0,1]{}",
        &first_line[..at],
        &first_line[at + field.len()..]
    );
    let mut records: Vec<_> = shards.into_iter().flat_map(|(_, _, r)| r).collect();
    records.sort_by_key(|r| r.pose);
    let poses = records.chunk_by(|a, b| a.pose == b.pose).count();
    let bytes = to_bytes(&header_line, &records).map_err(MergeError::Write)?;
    Ok(Merged {
        bytes,
        summary: MergeSummary {
            shards: count,
            rollouts: records.len(),
            poses,
        },
    })
}

/// Merges `files` ([`merge_shards`]) into the new file `out`: refused before anything is read if `out` exists,
/// and written atomically without ever replacing an entry that appeared meanwhile ([`crate::io::write_new_file`]).
pub fn merge_to_file<P: AsRef<Path>>(out: &Path, files: &[P]) -> Result<MergeSummary, MergeError> {
    let exists = || MergeError::Exists {
        out: out.to_path_buf(),
    };
    // `symlink_metadata`: a dangling symbolic link exists too.
    if out.symlink_metadata().is_ok() {
        return Err(exists());
    }
    let merged = merge_shards(files)?;
    crate::io::write_new_file(out, &merged.bytes).map_err(|e| {
        let already = e
            .chain()
            .filter_map(|c| c.downcast_ref::<std::io::Error>())
            .any(|io| io.kind() == std::io::ErrorKind::AlreadyExists);
        if already {
            exists()
        } else {
            MergeError::Write(e)
        }
    })?;
    Ok(merged.summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collect::{CollectEnd, CollectJob, Limit, Shard, collect_to_file};
    use crate::stop::StopToken;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("bedding-merge-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A small, fast collection config (coarse blanket, few rollouts per pose).
    fn config(seed: u64) -> Config {
        let mut c = Config {
            seed,
            ..Config::default()
        };
        c.physics.substeps = 3;
        c.grid.n_x = 20;
        c.grid.n_y = 27;
        c.collect.max_rollouts_per_pose = 8;
        c
    }

    fn collect(out: &Path, seed: u64, poses: u64, shard: Shard) {
        let job = CollectJob {
            config: config(seed),
            limit: Limit::Poses(poses),
            shard,
            vary_blanket: false,
            vary_body: false,
            out: out.to_path_buf(),
            resume: false,
            warm_start: None,
        };
        let end = collect_to_file(&job, &StopToken::new(), |_| {}).unwrap();
        assert!(matches!(end, CollectEnd::Finished(_)));
    }

    #[test]
    fn merged_shards_are_the_unsharded_file_and_bad_sets_are_refused() {
        let d = dir("shards");
        let whole = d.join("whole.jsonl");
        collect(&whole, 5, 3, Shard::WHOLE);
        let s: Vec<PathBuf> = (0..2).map(|k| d.join(format!("s{k}.jsonl"))).collect();
        for (k, path) in s.iter().enumerate() {
            collect(
                path,
                5,
                3,
                Shard {
                    index: k as u32,
                    count: 2,
                },
            );
        }
        let merged = merge_shards(&[&s[1], &s[0]]).unwrap();
        assert_eq!(merged.bytes, std::fs::read(&whole).unwrap());
        assert_eq!(merged.summary.shards, 2);
        assert_eq!(merged.summary.poses, 3);
        assert_eq!(
            merged.summary.rollouts,
            merged.bytes.iter().filter(|&&b| b == b'\n').count() - 1
        );

        let out = d.join("merged.jsonl");
        assert_eq!(merge_to_file(&out, &s).unwrap(), merged.summary);
        assert_eq!(std::fs::read(&out).unwrap(), merged.bytes);
        let again = merge_to_file(&out, &s).unwrap_err();
        assert!(matches!(again, MergeError::Exists { .. }), "{again}");
        assert!(
            again
                .to_string()
                .ends_with("exists; merge never overwrites a file")
        );

        let message = |r: Result<Merged, MergeError>| r.unwrap_err().to_string();
        assert_eq!(
            message(merge_shards(&[&s[0]])),
            "shard 1/2 is missing (1 of 2 files given)"
        );
        assert!(message(merge_shards(&[&s[0], &s[0]])).ends_with("are both shard 0/2"));
        assert!(matches!(
            merge_shards::<&Path>(&[]),
            Err(MergeError::NoFiles)
        ));
        let other = d.join("other.jsonl");
        collect(&other, 6, 3, Shard { index: 1, count: 2 });
        assert!(message(merge_shards(&[&s[0], &other])).ends_with("(seed differs)"));
        let missing = merge_shards(&[&s[0], &d.join("missing.jsonl")]).unwrap_err();
        let io = anyhow::Error::from(missing);
        assert!(io.chain().any(|c| c.is::<std::io::Error>()), "{io:#}");
        assert!(format!("{io:#}").starts_with("cannot read "), "{io:#}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
