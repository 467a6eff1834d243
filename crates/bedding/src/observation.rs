//! Observations typed by a user or read from a robot (`bedding act --obs`, the Python package): the 12 numbers of
//! [`task::Observation`], parsed and checked for finiteness and plausible ranges before a policy sees them.

use task::{OBSERVATION_LEN, OBSERVATION_NAMES, Observation};

/// Why an observation typed by a user (or read from a robot) was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ObservationError {
    /// Not exactly 12 numbers.
    #[error(
        "expected 12 comma-separated numbers (x, y, yaw of right knee, left knee, right elbow, left elbow), got {0}"
    )]
    WrongCount(usize),
    /// A component is not a number.
    #[error("component {index} ({name}) is {text:?}, not a number")]
    NotANumber {
        /// Zero-based component index.
        index: usize,
        /// Component name.
        name: &'static str,
        /// The text.
        text: String,
    },
    /// A component is NaN or infinite.
    #[error("component {index} ({name}) is {value}, not a finite number")]
    NonFinite {
        /// Zero-based component index.
        index: usize,
        /// Component name.
        name: &'static str,
        /// The value.
        value: f32,
    },
    /// A position is far outside the bed, or a yaw outside (-pi, pi] with a small tolerance.
    #[error("component {index} ({name}) is {value}, outside [{min}, {max}]{hint}")]
    OutOfRange {
        /// Zero-based component index.
        index: usize,
        /// Component name.
        name: &'static str,
        /// The value.
        value: f32,
        /// Smallest accepted value.
        min: f32,
        /// Largest accepted value.
        max: f32,
        /// What the limit means.
        hint: &'static str,
    },
}

/// Largest accepted |x| of an observed joint, metres (the mattress is 0.44 m wide each side).
pub const MAX_OBS_ABS_X_M: f32 = 1.0;
/// Largest accepted |y| of an observed joint, metres (the mattress is 1.05 m long each side).
pub const MAX_OBS_ABS_Y_M: f32 = 1.6;
/// Tolerance beyond ±π accepted for a yaw, radians (rounding of a robot's angle estimate).
pub const YAW_TOLERANCE_RAD: f32 = 0.01;

/// Checks an observation: finite, positions within [`MAX_OBS_ABS_X_M`] / [`MAX_OBS_ABS_Y_M`] of the bed centre,
/// yaws within ±(π + [`YAW_TOLERANCE_RAD`]).
pub fn check_observation(values: &[f32]) -> Result<Observation, ObservationError> {
    if values.len() != OBSERVATION_LEN {
        return Err(ObservationError::WrongCount(values.len()));
    }
    for (index, &value) in values.iter().enumerate() {
        let name = OBSERVATION_NAMES[index];
        if !value.is_finite() {
            return Err(ObservationError::NonFinite { index, name, value });
        }
        let (limit, hint) = match index % 3 {
            0 => (MAX_OBS_ABS_X_M, " m: far outside the bed"),
            1 => (MAX_OBS_ABS_Y_M, " m: far outside the bed"),
            _ => (
                std::f32::consts::PI + YAW_TOLERANCE_RAD,
                " rad: a yaw is in (-pi, pi]",
            ),
        };
        if value.abs() > limit {
            return Err(ObservationError::OutOfRange {
                index,
                name,
                value,
                min: -limit,
                max: limit,
                hint,
            });
        }
    }
    Ok(Observation(std::array::from_fn(|i| values[i])))
}

/// Parses `x,y,yaw,...` (12 numbers, spaces allowed) and checks it with [`check_observation`].
pub fn parse_observation(text: &str) -> Result<Observation, ObservationError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != OBSERVATION_LEN {
        return Err(ObservationError::WrongCount(if text.trim().is_empty() {
            0
        } else {
            parts.len()
        }));
    }
    let mut values = Vec::with_capacity(OBSERVATION_LEN);
    for (index, part) in parts.iter().enumerate() {
        let value: f32 = part.parse().map_err(|_| ObservationError::NotANumber {
            index,
            name: OBSERVATION_NAMES[index],
            text: part.to_string(),
        })?;
        values.push(value);
    }
    check_observation(&values)
}
