//! The configuration error shared by [`PoseConfig`](crate::PoseConfig),
//! [`BodyShape`](crate::BodyShape) and [`Pose`](crate::Pose) validation.

/// A parameter that makes no sense; the message names the field, e.g.
/// `height_m must be within 1.60..=1.85 m, got 1.5`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field} {reason}")]
pub struct ConfigError {
    /// The offending field, as spelled in the struct (e.g. `"joint_noise_rad"`).
    pub field: &'static str,
    /// What is wrong with it, lower case, no final period.
    pub reason: String,
}

impl ConfigError {
    pub(crate) fn new(field: &'static str, reason: impl Into<String>) -> ConfigError {
        ConfigError {
            field,
            reason: reason.into(),
        }
    }
}

/// Checks that `value` is finite and within `lo..=hi`.
pub(crate) fn check_range(
    field: &'static str,
    value: f32,
    lo: f32,
    hi: f32,
    unit: &str,
) -> Result<(), ConfigError> {
    if !value.is_finite() || value < lo || value > hi {
        return Err(ConfigError::new(
            field,
            format!("must be within {lo}..={hi} {unit}, got {value}"),
        ));
    }
    Ok(())
}
