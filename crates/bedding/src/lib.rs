//! The bedding library both front ends (the `bedding` command line and the Python package) call.
//!
//! - [`config`]: the whole configuration tree (defaults, TOML, validation) and its hash; [`canonical`]: the form of a
//!   configuration every fingerprint hashes.
//! - [`dataset`]: collection files: records, and the file side (append a generation at a time, lock, resume with
//!   torn-line repair, the one reader).
//! - [`collect`]: the paper's per-pose CMA-ES data collection, resumable, and the merge of its shard files.
//! - [`model`], [`ppo_model`]: the model files of the two learners, both through [`model_codec`], the one
//!   safetensors codec; [`ensemble`]: several supervised models of one target acting as their mean.
//! - [`observation`]: an observation typed by a user or read from a robot, parsed and checked.
//! - [`policy`]: the [`policy::Policy`] trait (MLP, PPO, random, oracle) and the one loader of model files.
//! - [`pose_file`]: the pose file, an observed person (joint angles and body shape) as JSON.
//! - [`plan`]: the run-time planner, CMA-ES over the simulated scene warm-started at a policy's action, and
//!   [`plan::Planner`], the planner as a policy.
//! - [`train`]: the supervised training and the checkpointed PPO loop with its resume rule.
//! - [`evaluate`]: seeded evaluation of a policy over fresh poses.
//! - [`pipeline`]: the paper's whole reproduction (collect, train, PPO, evaluate, pictures) per target.
//! - [`report`]: its reports, `RESULTS.md` and `results.json`.
//! - [`messages`]: the one-line messages both front ends give for refused input, in the command line's words.
//! - [`io`]: output files (atomic replacement, write-through for FIFOs and devices, atomic creation of new files).
//! - [`stop`]: the stop token long loops poll between their steps.
//!
//! The library owns the loops and their resume logic; the caller owns storage paths, cancellation (it sets the
//! [`stop::StopToken`]) and display (it receives progress callbacks). Nothing here prints, parses flags or
//! installs signal handlers.

#![forbid(unsafe_code)]

pub mod canonical;
pub mod collect;
pub mod config;
pub mod dataset;
pub mod ensemble;
pub mod evaluate;
pub mod io;
pub mod messages;
pub mod model;
pub mod model_codec;
pub mod observation;
pub mod pipeline;
pub mod plan;
pub mod policy;
pub mod pose_file;
pub mod ppo_model;
pub mod report;
pub mod stop;
pub mod train;

/// The build: the git commit this library was compiled from (12 hex digits, `-dirty` when its sources differed
/// from it), or `unknown` outside a git checkout (set by `build.rs`).
pub const BUILD: &str = env!("BEDDING_BUILD");

// The networks of the `policy` crate are built for the task's observation and action widths.
const _: () = assert!(::policy::OBSERVATION_DIM == task::OBSERVATION_LEN);
const _: () = assert!(::policy::ACTION_DIM == task::ACTION_COMPONENTS.len());
