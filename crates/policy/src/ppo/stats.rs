//! Batch statistics of the trainer: the running reward moments of the scaled critic (Welford), the batch mean
//! and standard deviation, and the exact decimal form of f64 in JSON.

use serde::{Deserialize, Serialize};

/// Running mean and variance of the rewards (Welford), for the scaled critic.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunningStats {
    /// Samples seen.
    pub count: u64,
    /// Mean, reward points (a decimal string in JSON, so it reads back bit-exactly).
    #[serde(with = "exact_f64")]
    pub mean: f64,
    /// Sum of squared deviations, reward points² (a decimal string in JSON).
    #[serde(with = "exact_f64")]
    pub m2: f64,
}

impl RunningStats {
    /// Adds a sample (Welford 1962).
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        let d = x - self.mean;
        self.mean += d / self.count as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Population standard deviation, at least 1e-8 and 1 before two samples.
    pub fn std(&self) -> f64 {
        if self.count < 2 {
            1.0
        } else {
            (self.m2 / self.count as f64).sqrt().max(1e-8)
        }
    }
}

pub(super) fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n;
    (m, var.sqrt())
}

/// f64 as its shortest round-trip decimal string: serde_json's default float parser may be off by one ulp, Rust's
/// `str::parse` is exact, so checkpoints resume bit-identically.
pub(super) mod exact_f64 {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `v` as a string.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{v:e}"))
    }

    /// Reads a string written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        let text = String::deserialize(d)?;
        text.parse::<f64>().map_err(serde::de::Error::custom)
    }
}
