//! Supervised training of the [`Mlp`] on collected observation-action pairs (docs/REFERENCE.md §10, docs/NETWORKS.md
//! §4).
//!
//! The paper's recipe: pairs with reward > 90, MSE on the normalised action (mean over the 4 outputs and the batch,
//! as Keras's `mse`), Adam (lr 1e-3, β1 0.9, β2 0.999, ε 1e-7), batch 8, 100 epochs, shuffled every epoch. Added
//! here: a seeded held-out split by pose, optional input standardisation, an optional best-action-per-pose filter.
//!
//! Conditioning: a pair may carry numbers appended to its observation ([`Pair::condition`], a target-conditioned
//! policy's one-hot); the network then reads `12 + condition.len()` inputs. Pairs may come in groups (one per data
//! file, [`train_groups`]): each group is split by pose on its own, from a fresh split stream of the seed, so each
//! group holds out exactly the poses [`train`] on that group alone holds out.
//!
//! Determinism: the initialisation, the split and the shuffles draw from three ChaCha8 streams of the seed
//! ([`TrainStreams`]), and all candle work runs on a private one-thread rayon
//! pool, so the same pairs, configuration and seed give the same weights bit for bit whatever the caller's thread
//! count.

use std::ops::ControlFlow;

use candle_core::{Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::mlp::{INPUT_DIM, InputNormalisation, Mlp, MlpError, OUTPUT_DIM};

use crate::random::shuffle;

/// How one group of pairs (one data file) was split.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GroupSplit {
    /// Pairs of the group (after the caller's filter).
    pub pairs: usize,
    /// Pairs trained on.
    pub pairs_train: usize,
    /// Pairs held out.
    pub pairs_holdout: usize,
    /// Distinct training poses.
    pub poses_train: usize,
    /// Distinct held-out poses.
    pub poses_holdout: usize,
}

/// The ChaCha8 stream ids of the training seed's three draws (the caller's registry owns the ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrainStreams {
    /// Stream of the weight initialisation.
    pub init: u64,
    /// Stream of the held-out split.
    pub split: u64,
    /// Stream of the per-epoch shuffles.
    pub shuffle: u64,
}
/// Fewest training pairs a model is trained on.
pub const MIN_TRAIN_PAIRS: usize = 2;

/// Hyperparameters of the supervised training (the `[train]` settings; defaults are the paper's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Passes over the training pairs (default: 100).
    pub epochs: u32,
    /// Pairs per Adam step; the last batch of an epoch may be smaller (default: 8).
    pub batch_size: u32,
    /// Adam learning rate (default: 1e-3).
    pub learning_rate: f64,
    /// Adam first-moment decay β1 (default: 0.9).
    pub beta1: f64,
    /// Adam second-moment decay β2 (default: 0.999).
    pub beta2: f64,
    /// Adam ε (default: 1e-7).
    pub epsilon: f64,
    /// Pairs are kept when their reward is strictly above this, reward points (default: 90).
    pub min_reward: f32,
    /// Keep only the best-rewarded actions of each pose (default: false).
    pub best_per_pose: bool,
    /// With `best_per_pose`, how many of each pose's best actions are kept (default: 1). Left out of the model's
    /// metadata at 1, so a model trained before the setting existed keeps its bytes.
    #[serde(skip_serializing_if = "is_one")]
    pub pairs_per_pose: u32,
    /// Standardise the inputs with the training statistics (default: false).
    pub standardise: bool,
    /// Fraction of the poses held out for validation, in [0, 1) (default: 0.1).
    pub holdout_fraction: f64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            // Paper: "100 epochs", consistent with the shipped models' Adam step counters (docs/REFERENCE.md §9).
            epochs: 100,
            // Paper: batch size 8.
            batch_size: 8,
            // Keras 2.3 Adam defaults as stored in the shipped model (docs/NETWORKS.md §4).
            learning_rate: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-7,
            // The paper keeps pairs "with reward > 90".
            min_reward: 90.0,
            best_per_pose: false,
            pairs_per_pose: 1,
            // The paper feeds the raw observation (docs/REFERENCE.md §8).
            standardise: false,
            // The paper states no split; one pose in ten measures generalisation to unseen poses.
            holdout_fraction: 0.1,
        }
    }
}

/// Serde's test for leaving [`TrainConfig::pairs_per_pose`] out at its default.
fn is_one(n: &u32) -> bool {
    *n == 1
}

/// Why training could not run.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A configuration value is out of range; the message names the field.
    #[error("invalid train config: {0}")]
    InvalidConfig(String),
    /// A setting is out of range: the field (as named in the configuration) and what is wrong with it, so a front
    /// end can name its own flag for the field.
    #[error("invalid train config: {field} {problem}")]
    InvalidSetting {
        /// The field, as named in the configuration.
        field: &'static str,
        /// What is wrong, starting with a verb ("must be at least 1", "is 0, must be ...").
        problem: String,
    },
    /// Too few pairs remain after the filter and the split.
    #[error(
        "only {train} training pair(s) (of {selected} selected, {holdout} held out) pass the filter {filter}; at least {MIN_TRAIN_PAIRS} are needed"
    )]
    TooFewPairs {
        /// Pairs left for training.
        train: usize,
        /// Pairs that passed the filter.
        selected: usize,
        /// Pairs held out.
        holdout: usize,
        /// The filter, in words.
        filter: String,
    },
    /// A pair holds a non-finite or out-of-range value.
    #[error("pair {index} (pose {pose}): {problem}")]
    BadPair {
        /// Index of the pair.
        index: usize,
        /// Its pose.
        pose: u64,
        /// What is wrong.
        problem: String,
    },
    /// The network failed.
    #[error(transparent)]
    Mlp(#[from] MlpError),
    /// The caller's epoch callback asked to stop.
    #[error("training stopped by the caller")]
    Stopped,
}

impl From<candle_core::Error> for TrainError {
    fn from(e: candle_core::Error) -> Self {
        TrainError::Mlp(MlpError::Candle(e))
    }
}

impl TrainConfig {
    /// Rejects nonsense values.
    pub fn validate(&self) -> Result<(), TrainError> {
        let bad = |field: &'static str, problem: String| {
            Err(TrainError::InvalidSetting { field, problem })
        };
        if self.epochs == 0 {
            return bad("epochs", "must be at least 1".into());
        }
        if self.batch_size == 0 {
            return bad("batch_size", "must be at least 1".into());
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad(
                "learning_rate",
                format!("is {}, must be a positive number", self.learning_rate),
            );
        }
        for (name, v) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return bad(name, format!("is {v}, must be in [0, 1)"));
            }
        }
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return bad(
                "epsilon",
                format!("is {}, must be a positive number", self.epsilon),
            );
        }
        if self.pairs_per_pose == 0 {
            return bad("pairs_per_pose", "must be at least 1".into());
        }
        if self.pairs_per_pose > 1 && !self.best_per_pose {
            return bad(
                "pairs_per_pose",
                format!(
                    "is {} without the best-per-pose filter (it counts each pose's best actions)",
                    self.pairs_per_pose
                ),
            );
        }
        if !self.min_reward.is_finite() {
            return bad(
                "min_reward",
                format!("is {}, must be finite", self.min_reward),
            );
        }
        if !(self.holdout_fraction.is_finite() && (0.0..1.0).contains(&self.holdout_fraction)) {
            return bad(
                "holdout_fraction",
                format!("is {}, must be in [0, 1)", self.holdout_fraction),
            );
        }
        Ok(())
    }

    /// The pair filter in words, for messages: `reward > 90`, `reward > 90, best per pose` or
    /// `reward > 0, best 8 per pose`.
    pub fn filter_text(&self) -> String {
        if self.best_per_pose && self.pairs_per_pose > 1 {
            format!(
                "reward > {}, best {} per pose",
                self.min_reward, self.pairs_per_pose
            )
        } else if self.best_per_pose {
            format!("reward > {}, best per pose", self.min_reward)
        } else {
            format!("reward > {}", self.min_reward)
        }
    }
}

/// One training example.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pair {
    /// Pose index in the collection (the split groups by it).
    pub pose: u64,
    /// The 12-number observation (metres, radians).
    pub observation: [f32; INPUT_DIM],
    /// Conditioning numbers read after the observation (a target's one-hot); empty for the paper's network. Every
    /// pair of a training has the same count.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub condition: Vec<f32>,
    /// The normalised action, each component in [-1, 1] (every pair of a training has the same count: the
    /// network's output width).
    pub action: Vec<f32>,
    /// Reward of the rollout, reward points.
    pub reward: f32,
}

/// The pairs split by pose into training and held-out sets.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// Pairs trained on, input order.
    pub train: Vec<Pair>,
    /// Pairs held out, input order.
    pub holdout: Vec<Pair>,
    /// Held-out pose indices, ascending.
    pub holdout_poses: Vec<u64>,
    /// Number of distinct training poses.
    pub train_poses: usize,
}

/// Holds out `round(fraction · poses)` whole poses (at least one when `fraction > 0` and there are two or more
/// poses; never all of them), chosen by a seeded Fisher-Yates shuffle of the sorted pose list.
pub fn split_by_pose(pairs: &[Pair], fraction: f64, rng: &mut impl Rng) -> Split {
    let mut poses: Vec<u64> = pairs.iter().map(|p| p.pose).collect();
    poses.sort_unstable();
    poses.dedup();
    let n = poses.len();
    let mut k = (fraction * n as f64).round() as usize;
    if fraction > 0.0 && n >= 2 {
        k = k.max(1);
    }
    k = k.min(n.saturating_sub(1));
    shuffle(&mut poses, rng);
    let mut held: Vec<u64> = poses[..k].to_vec();
    held.sort_unstable();
    let (holdout, train): (Vec<Pair>, Vec<Pair>) = pairs
        .iter()
        .cloned()
        .partition(|p| held.binary_search(&p.pose).is_ok());
    Split {
        train,
        holdout,
        holdout_poses: held,
        train_poses: n - k,
    }
}

/// The errors after one epoch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    /// Epoch number, from 1.
    pub epoch: u32,
    /// MSE over all training pairs after the epoch (normalised action units squared).
    pub train_mse: f64,
    /// MSE over the held-out pairs after the epoch; `None` without a held-out set.
    pub holdout_mse: Option<f64>,
}

/// A trained network and how it got there.
#[derive(Clone, Debug)]
pub struct Trained {
    /// The network.
    pub mlp: Mlp,
    /// One entry per epoch.
    pub log: Vec<EpochLog>,
    /// The split used (of all groups together: their training pairs, then their held-out pairs, in group order).
    pub split: Split,
    /// How each group was split, in group order (one entry for [`train`]).
    pub groups: Vec<GroupSplit>,
    /// Adam steps taken.
    pub steps: u64,
}

/// Trains the paper's network on `pairs` with `config`; `seed` drives initialisation, split and shuffles.
/// `on_epoch` sees each epoch's errors as they are measured (for progress reports); returning
/// `ControlFlow::Break` stops the training after that epoch with [`TrainError::Stopped`].
pub fn train(
    pairs: &[Pair],
    config: &TrainConfig,
    seed: u64,
    streams: TrainStreams,
    on_epoch: impl FnMut(&EpochLog) -> ControlFlow<()> + Send,
) -> Result<Trained, TrainError> {
    train_groups(&[pairs], config, seed, streams, on_epoch)
}

/// Trains one network on several groups of pairs (one per data file): each group is split by pose on its own
/// ([`split_by_pose`] with a fresh split stream of the seed, so as a training on that group alone splits it), and
/// the network learns from every group's training pairs. One group gives exactly what [`train`] gives. Pair indices in errors count across the
/// groups in order.
pub fn train_groups(
    groups: &[&[Pair]],
    config: &TrainConfig,
    seed: u64,
    streams: TrainStreams,
    on_epoch: impl FnMut(&EpochLog) -> ControlFlow<()> + Send,
) -> Result<Trained, TrainError> {
    config.validate()?;
    let first = groups.iter().flat_map(|g| g.iter()).next();
    let outputs = first.map_or(OUTPUT_DIM, |p| p.action.len());
    let extra = first.map_or(0, |p| p.condition.len());
    for (index, p) in groups.iter().flat_map(|g| g.iter()).enumerate() {
        let bad = |problem: String| {
            Err(TrainError::BadPair {
                index,
                pose: p.pose,
                problem,
            })
        };
        if let Some(i) = p.observation.iter().position(|v| !v.is_finite()) {
            return bad(format!(
                "observation[{i}] is {}, not finite",
                p.observation[i]
            ));
        }
        if p.action.len() != outputs || outputs == 0 {
            return bad(format!(
                "action has {} numbers, the first pair's {outputs}",
                p.action.len()
            ));
        }
        if let Some(i) = p
            .action
            .iter()
            .position(|v| !(v.is_finite() && (-1.0..=1.0).contains(v)))
        {
            return bad(format!("action[{i}] is {}, outside [-1, 1]", p.action[i]));
        }
        if p.condition.len() != extra {
            return bad(format!(
                "{} conditioning inputs, the first pair's {extra}",
                p.condition.len()
            ));
        }
        if let Some(i) = p.condition.iter().position(|v| !v.is_finite()) {
            return bad(format!("condition[{i}] is {}, not finite", p.condition[i]));
        }
    }
    let stream = |s: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(s);
        rng
    };
    // Each group draws its split from a fresh split stream of the seed: it holds out the poses a training on that
    // group alone would hold out.
    let splits: Vec<Split> = groups
        .iter()
        .map(|g| split_by_pose(g, config.holdout_fraction, &mut stream(streams.split)))
        .collect();
    let group_splits = groups
        .iter()
        .zip(&splits)
        .map(|(g, s)| GroupSplit {
            pairs: g.len(),
            pairs_train: s.train.len(),
            pairs_holdout: s.holdout.len(),
            poses_train: s.train_poses,
            poses_holdout: s.holdout_poses.len(),
        })
        .collect();
    let split = merge_splits(splits);
    let selected: usize = groups.iter().map(|g| g.len()).sum();
    if split.train.len() < MIN_TRAIN_PAIRS {
        return Err(TrainError::TooFewPairs {
            train: split.train.len(),
            selected,
            holdout: split.holdout.len(),
            filter: config.filter_text(),
        });
    }
    // candle's CPU matmul hands work to rayon; a private one-thread pool keeps training single-threaded (fastest at
    // batch 8, docs/DEPENDENCIES.md §3) and independent of the global pool.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| TrainError::InvalidConfig(format!("cannot start the training thread: {e}")))?;
    let (mlp, log, steps) = pool.install(|| {
        fit(
            &split,
            INPUT_DIM + extra,
            outputs,
            config,
            &mut stream(streams.init),
            &mut stream(streams.shuffle),
            on_epoch,
        )
    })?;
    Ok(Trained {
        mlp,
        log,
        split,
        groups: group_splits,
        steps,
    })
}

/// The groups' splits as one: their training pairs, then their held-out pairs, in group order; the held-out pose
/// indices of all groups (ascending, distinct) and the sum of their training pose counts. One split is returned as
/// it is.
fn merge_splits(mut splits: Vec<Split>) -> Split {
    if splits.len() == 1 {
        return splits.swap_remove(0);
    }
    let mut merged = Split {
        train: Vec::new(),
        holdout: Vec::new(),
        holdout_poses: Vec::new(),
        train_poses: 0,
    };
    for s in splits {
        merged.train.extend(s.train);
        merged.holdout.extend(s.holdout);
        merged.holdout_poses.extend(s.holdout_poses);
        merged.train_poses += s.train_poses;
    }
    merged.holdout_poses.sort_unstable();
    merged.holdout_poses.dedup();
    merged
}

fn fit(
    split: &Split,
    inputs_width: usize,
    outputs: usize,
    config: &TrainConfig,
    init_rng: &mut ChaCha8Rng,
    shuffle_rng: &mut ChaCha8Rng,
    mut on_epoch: impl FnMut(&EpochLog) -> ControlFlow<()>,
) -> Result<(Mlp, Vec<EpochLog>, u64), TrainError> {
    let inputs: Vec<[f32; INPUT_DIM]> = split.train.iter().map(|p| p.observation).collect();
    let normalisation = if config.standardise {
        InputNormalisation::fit(&inputs)
    } else {
        InputNormalisation::None
    };
    let mlp = Mlp::glorot_with_inputs(init_rng, normalisation, inputs_width, outputs)?;
    // Plain Adam is AdamW with zero weight decay (Loshchilov & Hutter 2019, alg. 2 with λ = 0).
    let mut adam = AdamW::new(
        mlp.vars(),
        ParamsAdamW {
            lr: config.learning_rate,
            beta1: config.beta1,
            beta2: config.beta2,
            eps: config.epsilon,
            weight_decay: 0.0,
        },
    )?;
    let conditions =
        |pairs: &[Pair]| -> Vec<Vec<f32>> { pairs.iter().map(|p| p.condition.clone()).collect() };
    // A 12-wide network builds the very tensor it built before conditioning existed (the same bits).
    let train_x = mlp.input_tensor_with(&inputs, &conditions(&split.train))?;
    let train_y = targets(&split.train, outputs)?;
    let holdout = if split.holdout.is_empty() {
        None
    } else {
        let obs: Vec<[f32; INPUT_DIM]> = split.holdout.iter().map(|p| p.observation).collect();
        Some((
            mlp.input_tensor_with(&obs, &conditions(&split.holdout))?,
            targets(&split.holdout, outputs)?,
        ))
    };
    let n = split.train.len();
    let batch = config.batch_size as usize;
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut log = Vec::with_capacity(config.epochs as usize);
    let mut steps = 0u64;
    for epoch in 1..=config.epochs {
        shuffle(&mut order, shuffle_rng);
        for chunk in order.chunks(batch) {
            let idx = Tensor::from_slice(chunk, chunk.len(), &Device::Cpu)?;
            let x = train_x.index_select(&idx, 0)?;
            let y = train_y.index_select(&idx, 0)?;
            // Keras `mse`: mean over the batch and the outputs (4 for a pull).
            let loss = candle_nn::loss::mse(&mlp.forward_transformed(&x)?, &y)?;
            adam.backward_step(&loss)?;
            steps += 1;
        }
        let mse = |x: &Tensor, y: &Tensor| -> Result<f64, TrainError> {
            Ok(candle_nn::loss::mse(&mlp.forward_transformed(x)?, y)?.to_scalar::<f32>()? as f64)
        };
        let entry = EpochLog {
            epoch,
            train_mse: mse(&train_x, &train_y)?,
            holdout_mse: holdout.as_ref().map(|(x, y)| mse(x, y)).transpose()?,
        };
        let flow = on_epoch(&entry);
        log.push(entry);
        if flow.is_break() {
            return Err(TrainError::Stopped);
        }
    }
    Ok((mlp, log, steps))
}

fn targets(pairs: &[Pair], outputs: usize) -> candle_core::Result<Tensor> {
    let flat: Vec<f32> = pairs
        .iter()
        .flat_map(|p| p.action.iter().copied())
        .collect();
    Tensor::from_vec(flat, (pairs.len(), outputs), &Device::Cpu)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    /// The ids bedding's registry (`task::seeds`) gives these streams.
    const STREAMS: TrainStreams = TrainStreams {
        init: 11,
        split: 12,
        shuffle: 13,
    };

    /// Pairs from a fixed random teacher y = tanh(A x), one pair per pose.
    fn teacher_pairs(n: usize, seed: u64) -> Vec<Pair> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a: Vec<f32> = (0..OUTPUT_DIM * INPUT_DIM)
            .map(|_| rng.random_range(-0.5f32..0.5))
            .collect();
        (0..n)
            .map(|i| {
                let observation: [f32; INPUT_DIM] =
                    std::array::from_fn(|_| rng.random_range(-1.0f32..1.0));
                let action: [f32; OUTPUT_DIM] = std::array::from_fn(|r| {
                    (0..INPUT_DIM)
                        .map(|c| a[r * INPUT_DIM + c] * observation[c])
                        .sum::<f32>()
                        .tanh()
                });
                Pair {
                    pose: i as u64,
                    observation,
                    condition: Vec::new(),
                    action: action.to_vec(),
                    reward: 95.0,
                }
            })
            .collect()
    }

    fn quick(epochs: u32) -> TrainConfig {
        TrainConfig {
            epochs,
            ..TrainConfig::default()
        }
    }

    #[test]
    fn training_drives_the_loss_down_on_a_teacher_mapping() {
        let pairs = teacher_pairs(200, 1);
        let t = train(
            &pairs,
            &quick(40),
            7,
            STREAMS,
            |_| ControlFlow::Continue(()),
        )
        .unwrap();
        let first = t.log[0];
        let last = *t.log.last().unwrap();
        assert!(
            last.train_mse < 0.2 * first.train_mse,
            "train {} -> {}",
            first.train_mse,
            last.train_mse
        );
        assert!(last.train_mse < 0.01, "final train MSE {}", last.train_mse);
        let (h0, h1) = (first.holdout_mse.unwrap(), last.holdout_mse.unwrap());
        assert!(
            h1 < 0.3 * h0,
            "held-out {h0} -> {h1}: the net generalises to unseen poses"
        );
        // 180 training pairs in batches of 8 → 23 steps per epoch.
        assert_eq!(t.split.train.len(), 180);
        assert_eq!(t.steps, 40 * 23);
    }

    #[test]
    fn one_group_trains_exactly_as_train_and_groups_split_by_pose_each() {
        let pairs = teacher_pairs(40, 9);
        let run = |t: Trained| t.mlp.parameters().unwrap();
        let plain = train(&pairs, &quick(2), 3, STREAMS, |_| ControlFlow::Continue(())).unwrap();
        let grouped = train_groups(&[&pairs], &quick(2), 3, STREAMS, |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!(plain.split, grouped.split);
        assert_eq!(run(plain), run(grouped));
        // Two groups of conditioned pairs (a 2-wide one-hot) over the same pose indices.
        let tag = |mut v: Vec<Pair>, hot: usize| {
            for p in &mut v {
                p.condition = (0..2).map(|k| if k == hot { 1.0 } else { 0.0 }).collect();
            }
            v
        };
        let (a, b) = (tag(pairs[..20].to_vec(), 0), tag(pairs[20..].to_vec(), 1));
        let t = train_groups(&[&a, &b], &quick(2), 3, STREAMS, |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!(t.mlp.inputs(), 14);
        assert_eq!(t.groups.len(), 2);
        for g in &t.groups {
            assert_eq!((g.pairs, g.pairs_train + g.pairs_holdout), (20, 20));
            assert_eq!(g.poses_holdout, 2, "each group holds out its own poses");
        }
        // Each group splits as it would alone.
        for (k, g) in [&a, &b].into_iter().enumerate() {
            let alone = train(g, &quick(1), 3, STREAMS, |_| ControlFlow::Continue(())).unwrap();
            assert_eq!(alone.groups[0], t.groups[k]);
        }
        let mut bad = b.clone();
        bad[3].condition.pop();
        let e = train_groups(&[&a, &bad], &quick(1), 3, STREAMS, |_| {
            ControlFlow::Continue(())
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("pair 23") && e.contains("conditioning inputs"),
            "{e}"
        );
    }

    #[test]
    fn same_seed_gives_identical_weights_and_another_seed_does_not() {
        let pairs = teacher_pairs(40, 2);
        let run = |seed| {
            train(&pairs, &quick(3), seed, STREAMS, |_| {
                ControlFlow::Continue(())
            })
            .unwrap()
            .mlp
            .parameters()
            .unwrap()
        };
        let a = run(5);
        assert_eq!(a, run(5));
        assert_ne!(a, run(6));
    }

    #[test]
    fn training_in_a_busy_two_thread_pool_gives_the_same_bits() {
        let pairs = teacher_pairs(40, 3);
        let alone = train(&pairs, &quick(3), 1, STREAMS, |_| ControlFlow::Continue(()))
            .unwrap()
            .mlp
            .parameters()
            .unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let in_pool = pool.install(|| {
            train(&pairs, &quick(3), 1, STREAMS, |_| ControlFlow::Continue(()))
                .unwrap()
                .mlp
                .parameters()
                .unwrap()
        });
        assert_eq!(alone, in_pool);
    }

    #[test]
    fn the_split_holds_out_whole_poses_deterministically() {
        let mut pairs = teacher_pairs(20, 4);
        for (i, p) in pairs.iter_mut().enumerate() {
            p.pose = (i / 2) as u64; // two pairs per pose, ten poses
        }
        let s = split_by_pose(&pairs, 0.2, &mut ChaCha8Rng::seed_from_u64(9));
        assert_eq!(s.holdout_poses.len(), 2);
        assert_eq!(s.holdout.len(), 4);
        assert_eq!(s.train.len(), 16);
        assert_eq!(s.train_poses, 8);
        assert!(s.train.iter().all(|p| !s.holdout_poses.contains(&p.pose)));
        assert_eq!(
            s,
            split_by_pose(&pairs, 0.2, &mut ChaCha8Rng::seed_from_u64(9))
        );
        let none = split_by_pose(&pairs, 0.0, &mut ChaCha8Rng::seed_from_u64(9));
        assert!(none.holdout.is_empty() && none.train.len() == 20);
        // A tiny fraction still holds out one pose, and never every pose.
        assert_eq!(
            split_by_pose(&pairs, 0.01, &mut ChaCha8Rng::seed_from_u64(9))
                .holdout_poses
                .len(),
            1
        );
        assert_eq!(
            split_by_pose(&pairs[..2], 0.9, &mut ChaCha8Rng::seed_from_u64(9))
                .holdout_poses
                .len(),
            0
        );
    }

    #[test]
    fn too_few_pairs_is_an_error_naming_the_count_and_the_filter() {
        let pairs = teacher_pairs(2, 5);
        let e = train(&pairs, &quick(1), 1, STREAMS, |_| ControlFlow::Continue(()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("only 1 training pair(s)") && e.contains("reward > 90"),
            "{e}"
        );
        let cfg = TrainConfig {
            holdout_fraction: 0.0,
            best_per_pose: true,
            ..quick(1)
        };
        let e = train(&pairs[..1], &cfg, 1, STREAMS, |_| ControlFlow::Continue(()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("only 1") && e.contains("best per pose"), "{e}");
        assert!(
            train(
                &pairs,
                &TrainConfig {
                    holdout_fraction: 0.0,
                    ..quick(1)
                },
                1,
                STREAMS,
                |_| ControlFlow::Continue(())
            )
            .is_ok()
        );
    }

    #[test]
    fn bad_pairs_and_bad_configs_are_refused() {
        let mut pairs = teacher_pairs(4, 6);
        pairs[2].observation[3] = f32::NAN;
        let e = train(&pairs, &quick(1), 1, STREAMS, |_| ControlFlow::Continue(()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("pair 2") && e.contains("observation[3]"), "{e}");
        pairs[2].observation[3] = 0.0;
        pairs[1].action[0] = 1.5;
        assert!(
            train(&pairs, &quick(1), 1, STREAMS, |_| ControlFlow::Continue(()))
                .unwrap_err()
                .to_string()
                .contains("action[0]")
        );
        for (cfg, field) in [
            (
                TrainConfig {
                    epochs: 0,
                    ..TrainConfig::default()
                },
                "epochs",
            ),
            (
                TrainConfig {
                    batch_size: 0,
                    ..TrainConfig::default()
                },
                "batch_size",
            ),
            (
                TrainConfig {
                    learning_rate: -1.0,
                    ..TrainConfig::default()
                },
                "learning_rate",
            ),
            (
                TrainConfig {
                    beta2: 1.0,
                    ..TrainConfig::default()
                },
                "beta2",
            ),
            (
                TrainConfig {
                    epsilon: 0.0,
                    ..TrainConfig::default()
                },
                "epsilon",
            ),
            (
                TrainConfig {
                    min_reward: f32::NAN,
                    ..TrainConfig::default()
                },
                "min_reward",
            ),
            (
                TrainConfig {
                    holdout_fraction: 1.0,
                    ..TrainConfig::default()
                },
                "holdout_fraction",
            ),
            (
                TrainConfig {
                    best_per_pose: true,
                    pairs_per_pose: 0,
                    ..TrainConfig::default()
                },
                "pairs_per_pose",
            ),
            (
                TrainConfig {
                    pairs_per_pose: 3,
                    ..TrainConfig::default()
                },
                "pairs_per_pose",
            ),
        ] {
            let e = cfg.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
    }

    #[test]
    fn standardised_training_stores_the_training_statistics() {
        let mut pairs = teacher_pairs(30, 8);
        for p in &mut pairs {
            p.observation[0] = p.observation[0] * 0.1 + 3.0; // far from zero, narrow
        }
        let cfg = TrainConfig {
            standardise: true,
            holdout_fraction: 0.0,
            ..quick(2)
        };
        let t = train(&pairs, &cfg, 1, STREAMS, |_| ControlFlow::Continue(())).unwrap();
        let InputNormalisation::Standardise { mean, std } = t.mlp.input() else {
            panic!("standardised")
        };
        assert!(
            (mean[0] - 3.0).abs() < 0.05 && std[0] < 0.1,
            "{mean:?} {std:?}"
        );
    }

    #[test]
    fn pairs_per_pose_is_written_only_when_it_is_not_one() {
        let paper = serde_json::to_value(TrainConfig::default()).unwrap();
        assert!(paper.get("pairs_per_pose").is_none(), "{paper}");
        let back: TrainConfig = serde_json::from_value(paper).unwrap();
        assert_eq!(back.pairs_per_pose, 1);
        let eight = TrainConfig {
            best_per_pose: true,
            pairs_per_pose: 8,
            ..TrainConfig::default()
        };
        let v = serde_json::to_value(&eight).unwrap();
        assert_eq!(v["pairs_per_pose"], 8);
        assert_eq!(serde_json::from_value::<TrainConfig>(v).unwrap(), eight);
        assert_eq!(eight.filter_text(), "reward > 90, best 8 per pose");
    }
}
