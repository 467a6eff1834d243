//! The configuration error shared by every `validate` of the task (bed, reward, physics, blanket, rollout),
//! and the field checks that make it.

use std::fmt;

/// A configuration value that cannot be used, with the dotted name of the field.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigError {
    /// Dotted field name, e.g. `physics.substeps`.
    pub field: String,
    /// What is wrong, lower case, e.g. `must be positive, got 0`.
    pub problem: String,
}

impl ConfigError {
    /// A new error for `field`.
    pub fn new(field: impl Into<String>, problem: impl Into<String>) -> ConfigError {
        ConfigError {
            field: field.into(),
            problem: problem.into(),
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.field, self.problem)
    }
}

impl std::error::Error for ConfigError {}

/// Err unless `v` is finite and > 0.
pub(crate) fn positive(name: &str, v: f32) -> Result<(), ConfigError> {
    if !v.is_finite() || v <= 0.0 {
        return Err(ConfigError::new(
            name,
            format!("must be a positive finite number, got {v}"),
        ));
    }
    Ok(())
}

/// Err unless `v` is finite and >= 0.
pub(crate) fn non_negative(name: &str, v: f32) -> Result<(), ConfigError> {
    if !v.is_finite() || v < 0.0 {
        return Err(ConfigError::new(
            name,
            format!("must be a finite number >= 0, got {v}"),
        ));
    }
    Ok(())
}

/// Err unless `lo <= hi` and both are finite.
pub(crate) fn range(name: &str, r: [f32; 2]) -> Result<(), ConfigError> {
    if !r[0].is_finite() || !r[1].is_finite() || r[0] > r[1] {
        return Err(ConfigError::new(
            name,
            format!("must be a finite range [low, high] with low <= high, got {r:?}"),
        ));
    }
    Ok(())
}
