//! Supervised training of the policy network on a collection file: read the file with the one reader, select the
//! pairs, fit ([`policy::supervised::train`]), and write the `.safetensors` model plus its per-epoch log CSV.
//!
//! [`train_conditioned`] trains one target-conditioned model on several collection files ([`ConditionedJob`]): each
//! file's pairs carry the one-hot of the file's target, the pair filter applies per file, and each file is split by
//! pose on its own, holding out the poses a per-target training of that file with the same seed holds out
//! ([`policy::supervised::train_groups`]). Its rules: at least one file; no file twice (by path or
//! by content); one file per target (pool one target's collections with `bedding merge` first); one action space.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::PathBuf;

use anyhow::{Context, Result};
use policy::supervised::{EpochLog, Pair, TrainConfig, TrainStreams, Trained, train, train_groups};
use task::OutcomeKind;

use crate::dataset::{RolloutRecord, fnv1a_hex, fnv1a_hex_of_parts, read_complete};
use crate::model::{DataFile, DataProvenance, Model, ModelMetadata, one_hot};
use crate::stop::StopToken;

/// The training pairs of `records`: completed rollouts with reward strictly above `min_reward`, in file order;
/// with `best_per_pose`, only the best `per_pose` of each pose (highest reward first, the earlier of equal rewards
/// first), in pose order.
pub fn select_pairs(
    records: &[RolloutRecord],
    min_reward: f32,
    best_per_pose: bool,
    per_pose: u32,
) -> Vec<Pair> {
    let kept = records
        .iter()
        .filter(|r| r.outcome == OutcomeKind::Completed && r.reward.total > min_reward)
        .map(|r| Pair {
            pose: r.pose,
            observation: r.observation,
            condition: Vec::new(),
            action: r.action.clone(),
            reward: r.reward.total,
        });
    if !best_per_pose {
        return kept.collect();
    }
    let mut by_pose: BTreeMap<u64, Vec<Pair>> = BTreeMap::new();
    for p in kept {
        by_pose.entry(p.pose).or_default().push(p);
    }
    by_pose
        .into_values()
        .flat_map(|mut pairs| {
            // A stable sort keeps file order among equal rewards.
            pairs.sort_by(|a, b| b.reward.total_cmp(&a.reward));
            pairs.truncate(per_pose as usize);
            pairs
        })
        .collect()
}

/// The pairs of `records` under `config`'s filter ([`select_pairs`]).
fn pairs_of(records: &[RolloutRecord], config: &TrainConfig) -> Vec<Pair> {
    select_pairs(
        records,
        config.min_reward,
        config.best_per_pose,
        config.pairs_per_pose,
    )
}

/// What a supervised training reads and writes.
#[derive(Clone, Debug)]
pub struct SupervisedJob {
    /// The collection file.
    pub data: PathBuf,
    /// The model file to write; the log goes beside it ([`super::log_path`]).
    pub out: PathBuf,
    /// The hyperparameters and the pair filter.
    pub config: TrainConfig,
    /// Seed of the initialisation, split and shuffles.
    pub seed: u64,
}

/// What a supervised training produced.
#[derive(Debug)]
pub struct SupervisedOutcome {
    /// The model written to [`SupervisedJob::out`].
    pub model: Model,
    /// The fit (network, per-epoch log, split, Adam steps).
    pub trained: Trained,
    /// Records in the data file.
    pub records: usize,
    /// The log CSV written beside the model.
    pub log_path: PathBuf,
}

/// Why a supervised training did not write a model.
#[derive(Debug, thiserror::Error)]
pub enum SupervisedError {
    /// The output would replace the data file.
    #[error("the model file {0} would overwrite the data file")]
    OutIsData(PathBuf),
    /// The fit refused its configuration, its pairs, or failed.
    #[error("{0}")]
    Train(#[from] policy::supervised::TrainError),
    /// Too few pairs for the filter.
    #[error("{data}: {source} ({records} records)")]
    TooFewPairs {
        /// The data file.
        data: PathBuf,
        /// Records in it.
        records: usize,
        /// The fit's error.
        source: policy::supervised::TrainError,
    },
    /// The stop token was set; nothing was written.
    #[error("stopped before the last epoch; no model written")]
    Stopped,
    /// The data files cannot train one conditioned model (a file twice, a target twice, mixed action spaces).
    #[error("{0}")]
    Data(String),
    /// Reading or writing a file failed.
    #[error(transparent)]
    Io(#[from] anyhow::Error),
}

/// What a conditioned training reads and writes: one model for the targets of several collection files.
#[derive(Clone, Debug)]
pub struct ConditionedJob {
    /// The collection files, one per target, in the order given (each split by pose as a training on it alone
    /// would split it).
    pub data: Vec<PathBuf>,
    /// The model file to write; the log goes beside it ([`super::log_path`]).
    pub out: PathBuf,
    /// The hyperparameters and the pair filter (applied per file).
    pub config: TrainConfig,
    /// Seed of the initialisation, split and shuffles.
    pub seed: u64,
}

/// The streams of the training seed (the registry's ids).
fn streams() -> TrainStreams {
    TrainStreams {
        init: task::seeds::STREAM_TRAIN_INIT,
        split: task::seeds::STREAM_TRAIN_SPLIT,
        shuffle: task::seeds::STREAM_TRAIN_SHUFFLE,
    }
}

/// The file's name for provenance: its path as given (collections are often all named `collect.jsonl`, so the
/// directory is kept).
fn file_name(path: &std::path::Path) -> String {
    path.display().to_string()
}

/// Trains one target-conditioned model on `job.data` (the rules of the [module](self)) and writes `job.out` and
/// its log; `on_epoch` sees each epoch's errors. The stop token is polled after every epoch.
pub fn train_conditioned(
    job: &ConditionedJob,
    stop: &StopToken,
    mut on_epoch: impl FnMut(&EpochLog) + Send,
) -> Result<SupervisedOutcome, SupervisedError> {
    let config = &job.config;
    config.validate()?;
    if job.data.is_empty() {
        return Err(SupervisedError::Data(
            "a conditioned model needs at least one data file".into(),
        ));
    }
    if let Some(d) = job.data.iter().find(|d| **d == job.out) {
        return Err(SupervisedError::OutIsData(d.clone()));
    }
    for (i, a) in job.data.iter().enumerate() {
        if let Some(b) = job.data[..i].iter().find(|b| *b == a) {
            return Err(SupervisedError::Data(format!(
                "data file {} is given twice",
                b.display()
            )));
        }
    }
    let log_file = super::log_path(&job.out);
    crate::io::check_parent_dir(&job.out)?;
    // Every file: its bytes' hash and its header, checked against the earlier files'.
    let mut bytes: Vec<Vec<u8>> = Vec::with_capacity(job.data.len());
    let mut files: Vec<(String, crate::dataset::Header)> = Vec::with_capacity(job.data.len());
    let mut groups: Vec<Vec<Pair>> = Vec::with_capacity(job.data.len());
    let mut records_per_file = Vec::with_capacity(job.data.len());
    for path in &job.data {
        let b =
            std::fs::read(path).with_context(|| format!("cannot read data {}", path.display()))?;
        let hash = fnv1a_hex(&b);
        let complete = read_complete(path)?;
        let header = complete.header;
        for ((earlier_hash, earlier), earlier_path) in files.iter().zip(&job.data) {
            if *earlier_hash == hash {
                return Err(SupervisedError::Data(format!(
                    "data files {} and {} hold the same collection (fnv1a {hash})",
                    earlier_path.display(),
                    path.display()
                )));
            }
            if earlier.target == header.target {
                return Err(SupervisedError::Data(format!(
                    "data files {} and {} are both for target {}: give one file per target (pool one target's collections with bedding merge first)",
                    earlier_path.display(),
                    path.display(),
                    header.target
                )));
            }
            if earlier.action_space != header.action_space {
                return Err(SupervisedError::Data(format!(
                    "data files {} ({}) and {} ({}) act in different action spaces: a model acts in one",
                    earlier_path.display(),
                    earlier.action_space,
                    path.display(),
                    header.action_space
                )));
            }
        }
        // The pair filter applies per file; each pair reads its file's target as a one-hot.
        let hot = one_hot(header.target);
        let mut pairs = pairs_of(&complete.records, config);
        for p in &mut pairs {
            p.condition = hot.clone();
        }
        records_per_file.push(complete.records.len());
        groups.push(pairs);
        bytes.push(b);
        files.push((hash, header));
    }
    let group_refs: Vec<&[Pair]> = groups.iter().map(Vec::as_slice).collect();
    let records_total: usize = records_per_file.iter().sum();
    let trained = train_groups(
        &group_refs,
        config,
        job.seed,
        streams(),
        polled(stop, &mut on_epoch),
    )
    .map_err(|e| fit_error(e, &job.data[0], records_total))?;
    let last = *trained.log.last().expect("at least one epoch");
    let data_files: Vec<DataFile> = job
        .data
        .iter()
        .zip(&files)
        .zip(trained.groups.iter().zip(&records_per_file))
        .map(|((path, (hash, header)), (g, &records))| DataFile {
            name: file_name(path),
            target: header.target,
            file_fnv1a: hash.clone(),
            records: records as u64,
            pairs_selected: g.pairs as u64,
            pairs_train: g.pairs_train as u64,
            pairs_holdout: g.pairs_holdout as u64,
            poses_train: g.poses_train as u64,
            poses_holdout: g.poses_holdout as u64,
            collect_seed: header.seed,
            collect_config_hash: header.config_hash.clone(),
        })
        .collect();
    let sum = |f: fn(&DataFile) -> u64| data_files.iter().map(f).sum::<u64>();
    let parts: Vec<&[u8]> = bytes.iter().map(Vec::as_slice).collect();
    let first = &files[0].1;
    let data = DataProvenance {
        file_fnv1a: fnv1a_hex_of_parts(&parts),
        records: sum(|f| f.records),
        pairs_selected: sum(|f| f.pairs_selected),
        pairs_train: sum(|f| f.pairs_train),
        pairs_holdout: sum(|f| f.pairs_holdout),
        poses_train: sum(|f| f.poses_train),
        poses_holdout: sum(|f| f.poses_holdout),
        collect_seed: first.seed,
        collect_config_hash: first.config_hash.clone(),
        files: data_files,
    };
    let targets: Vec<human::Target> = files.iter().map(|(_, h)| h.target).collect();
    let metadata = ModelMetadata::new(
        first.target,
        trained.mlp.input().clone(),
        config.clone(),
        job.seed,
        data,
        last.train_mse,
        last.holdout_mse,
    )
    .in_space(first.action_space)
    .conditioned_on(&targets);
    write_outcome(&job.out, log_file, trained, metadata, records_total)
}

/// Trains on `job.data` and writes `job.out` and its log; `on_epoch` sees each epoch's errors. The stop token is
/// polled after every epoch (a stopped training writes nothing).
pub fn train_supervised(
    job: &SupervisedJob,
    stop: &StopToken,
    mut on_epoch: impl FnMut(&EpochLog) + Send,
) -> Result<SupervisedOutcome, SupervisedError> {
    let config = &job.config;
    config.validate()?;
    if job.out == job.data {
        return Err(SupervisedError::OutIsData(job.out.clone()));
    }
    let log_file = super::log_path(&job.out);
    // Fail before training, not after.
    crate::io::check_parent_dir(&job.out)?;
    let bytes = std::fs::read(&job.data)
        .with_context(|| format!("cannot read data {}", job.data.display()))?;
    let complete = read_complete(&job.data)?;
    let (header, records) = (complete.header, complete.records);
    let pairs = pairs_of(&records, config);
    let trained = train(
        &pairs,
        config,
        job.seed,
        streams(),
        polled(stop, &mut on_epoch),
    )
    .map_err(|e| fit_error(e, &job.data, records.len()))?;
    let last = *trained.log.last().expect("at least one epoch");
    let split = &trained.split;
    let data = DataProvenance {
        file_fnv1a: fnv1a_hex(&bytes),
        records: records.len() as u64,
        pairs_selected: pairs.len() as u64,
        pairs_train: split.train.len() as u64,
        pairs_holdout: split.holdout.len() as u64,
        poses_train: split.train_poses as u64,
        poses_holdout: split.holdout_poses.len() as u64,
        collect_seed: header.seed,
        collect_config_hash: header.config_hash.clone(),
        files: Vec::new(),
    };
    let metadata = ModelMetadata::new(
        header.target,
        trained.mlp.input().clone(),
        config.clone(),
        job.seed,
        data,
        last.train_mse,
        last.holdout_mse,
    )
    .in_space(header.action_space);
    write_outcome(&job.out, log_file, trained, metadata, records.len())
}

/// The per-epoch callback of a fit: `on_epoch` sees each epoch, then the stop token is polled.
fn polled<'a>(
    stop: &'a StopToken,
    on_epoch: &'a mut (impl FnMut(&EpochLog) + Send),
) -> impl FnMut(&EpochLog) -> ControlFlow<()> + Send + 'a {
    move |e| {
        on_epoch(e);
        if stop.is_requested() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// A fit's error as the training's: too few pairs names the (first) data file and its records.
fn fit_error(
    e: policy::supervised::TrainError,
    data: &std::path::Path,
    records: usize,
) -> SupervisedError {
    match e {
        policy::supervised::TrainError::TooFewPairs { .. } => SupervisedError::TooFewPairs {
            data: data.to_path_buf(),
            records,
            source: e,
        },
        policy::supervised::TrainError::Stopped => SupervisedError::Stopped,
        other => SupervisedError::Train(other),
    }
}

/// Writes the model of `trained` with `metadata` to `out` and its log to `log_path`.
fn write_outcome(
    out: &std::path::Path,
    log_path: PathBuf,
    trained: Trained,
    metadata: ModelMetadata,
    records: usize,
) -> Result<SupervisedOutcome, SupervisedError> {
    let model = Model::new(trained.mlp.clone(), metadata)
        .map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
    crate::io::write_file(out, &model.to_bytes().map_err(anyhow::Error::new)?)?;
    crate::io::write_file(&log_path, log_csv(&trained.log).as_bytes())?;
    Ok(SupervisedOutcome {
        model,
        trained,
        records,
        log_path,
    })
}

/// The per-epoch log as CSV: `epoch,train_mse,holdout_mse` (empty held-out cell without a held-out set).
pub fn log_csv(log: &[EpochLog]) -> String {
    let mut s = String::from("epoch,train_mse,holdout_mse\n");
    for e in log {
        let h = e.holdout_mse.map(|h| format!("{h:e}")).unwrap_or_default();
        let _ = writeln!(s, "{},{:e},{h}", e.epoch, e.train_mse);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use task::{Counts, Reward};

    /// A completed rollout of `pose` with reward `total`, its action's first number `tag` (to tell rollouts apart).
    fn record(pose: u64, total: f32, tag: f32) -> RolloutRecord {
        RolloutRecord {
            pose,
            pose_seed: pose,
            generation: 0,
            candidate: 0,
            evaluation: 0,
            observation: [0.0; 12],
            action: vec![tag, 0.0, 0.0, 0.0],
            reward: Reward {
                total,
                ..Reward::default()
            },
            counts: Counts::default(),
            f1: 0.0,
            outcome: OutcomeKind::Completed,
            diverged_step: None,
            clipped: false,
        }
    }

    fn tags(pairs: &[Pair]) -> Vec<(u64, f32)> {
        pairs.iter().map(|p| (p.pose, p.action[0])).collect()
    }

    #[test]
    fn best_per_pose_keeps_each_poses_best_k_above_the_filter_highest_first_in_pose_order() {
        let records = [
            record(1, 50.0, 0.0),
            record(0, 10.0, 1.0),
            record(1, 80.0, 2.0),
            record(0, 30.0, 3.0),
            record(1, 80.0, 4.0), // ties the earlier 2.0: the earlier stays first
            record(0, -5.0, 5.0), // below the filter
            record(1, 60.0, 6.0),
        ];
        assert_eq!(
            tags(&select_pairs(&records, 0.0, true, 2)),
            [(0, 3.0), (0, 1.0), (1, 2.0), (1, 4.0)]
        );
        // One per pose is the best, the earlier of equal rewards.
        assert_eq!(
            tags(&select_pairs(&records, 0.0, true, 1)),
            [(0, 3.0), (1, 2.0)]
        );
        // More than a pose has keeps all of its pairs above the filter.
        assert_eq!(select_pairs(&records, 0.0, true, 10).len(), 6);
        // Without best-per-pose the count is not read: every pair above the filter, file order.
        assert_eq!(
            tags(&select_pairs(&records, 40.0, false, 2)),
            [(1, 0.0), (1, 2.0), (1, 4.0), (1, 6.0)]
        );
    }
}
