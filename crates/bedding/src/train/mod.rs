//! Training loops: the supervised MLP on a collection file ([`supervised`]) and the checkpointed PPO run with its
//! resume rule ([`ppo`]). Both take a [`crate::stop::StopToken`] and a progress callback, write their files
//! through [`crate::io`], and print nothing.

pub mod ppo;
pub mod supervised;

use std::path::{Path, PathBuf};

/// The log CSV path beside a model: `model.safetensors` → `model.train.csv`.
pub fn log_path(model: &Path) -> PathBuf {
    model.with_extension("train.csv")
}
