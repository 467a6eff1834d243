//! Supervised training of the policy network on a collection file: read the file with the one reader, select the
//! pairs, fit ([`policy::supervised::train`]), and write the `.safetensors` model plus its per-epoch log CSV.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::PathBuf;

use anyhow::{Context, Result};
use policy::supervised::{EpochLog, Pair, TrainConfig, TrainStreams, Trained, train};
use task::OutcomeKind;

use crate::dataset::{RolloutRecord, fnv1a_hex, read_complete};
use crate::model::{DataProvenance, Model, ModelMetadata};
use crate::stop::StopToken;

/// The training pairs of `records`: completed rollouts with reward strictly above `min_reward`, in file order;
/// with `best_per_pose`, only the best of each pose (the first of equal rewards), in pose order.
pub fn select_pairs(records: &[RolloutRecord], min_reward: f32, best_per_pose: bool) -> Vec<Pair> {
    let kept = records
        .iter()
        .filter(|r| r.outcome == OutcomeKind::Completed && r.reward.total > min_reward)
        .map(|r| Pair {
            pose: r.pose,
            observation: r.observation,
            action: r.action.clone(),
            reward: r.reward.total,
        });
    if !best_per_pose {
        return kept.collect();
    }
    let mut best: BTreeMap<u64, Pair> = BTreeMap::new();
    for p in kept {
        match best.get(&p.pose) {
            Some(b) if b.reward >= p.reward => {}
            _ => {
                best.insert(p.pose, p);
            }
        }
    }
    best.into_values().collect()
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
    /// Reading or writing a file failed.
    #[error(transparent)]
    Io(#[from] anyhow::Error),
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
    let pairs = select_pairs(&records, config.min_reward, config.best_per_pose);
    let streams = TrainStreams {
        init: task::seeds::STREAM_TRAIN_INIT,
        split: task::seeds::STREAM_TRAIN_SPLIT,
        shuffle: task::seeds::STREAM_TRAIN_SHUFFLE,
    };
    let trained = train(&pairs, config, job.seed, streams, |e| {
        on_epoch(e);
        if stop.is_requested() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .map_err(|e| match e {
        policy::supervised::TrainError::TooFewPairs { .. } => SupervisedError::TooFewPairs {
            data: job.data.clone(),
            records: records.len(),
            source: e,
        },
        policy::supervised::TrainError::Stopped => SupervisedError::Stopped,
        other => SupervisedError::Train(other),
    })?;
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
    let model = Model::new(trained.mlp.clone(), metadata)
        .map_err(|e| anyhow::anyhow!("{}: {e}", job.out.display()))?;
    crate::io::write_file(&job.out, &model.to_bytes().map_err(anyhow::Error::new)?)?;
    crate::io::write_file(&log_file, log_csv(&trained.log).as_bytes())?;
    Ok(SupervisedOutcome {
        model,
        trained,
        records: records.len(),
        log_path: log_file,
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
