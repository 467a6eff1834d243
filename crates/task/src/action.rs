//! The action: a grasp point and a release point on the bed plane, each in normalised units [-1, 1].
//!
//! Out-of-range or non-finite actions are rejected at this boundary with an [`ActionError`]; they are never clamped
//! silently (docs/REFERENCE.md section 6). The reference environment did not clip either (docs/REFERENCE.md section 6,
//! step 2).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::Bed;

/// Names of the four action components, for error messages.
pub const ACTION_COMPONENTS: [&str; 4] = ["grasp x", "grasp y", "release x", "release y"];

/// A validated action `(grasp x, grasp y, release x, release y)` in normalised bed units, each in [-1, 1].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[f32; 4]", into = "[f32; 4]")]
pub struct Action {
    unit: [f32; 4],
}

/// Why an action was rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// The action did not have exactly four components.
    #[error("expected 4 comma-separated numbers gx,gy,rx,ry, got {0}")]
    WrongCount(usize),
    /// A component was not a number.
    #[error("component {index} ({name}) is {text:?}, not a number")]
    NotANumber {
        /// Zero-based component index.
        index: usize,
        /// Component name.
        name: &'static str,
        /// The offending text.
        text: String,
    },
    /// A component was NaN or infinite.
    #[error("component {index} ({name}) is {value}, not a finite number")]
    NonFinite {
        /// Zero-based component index.
        index: usize,
        /// Component name.
        name: &'static str,
        /// The value.
        value: f32,
    },
    /// A component was outside [-1, 1].
    #[error("component {index} ({name}) is {value}, outside [-1, 1]")]
    OutOfRange {
        /// Zero-based component index.
        index: usize,
        /// Component name.
        name: &'static str,
        /// The value.
        value: f32,
    },
}

impl Action {
    /// Builds an action from normalised components, rejecting non-finite values and values outside [-1, 1].
    pub fn new(unit: [f32; 4]) -> Result<Action, ActionError> {
        for (index, &value) in unit.iter().enumerate() {
            let name = ACTION_COMPONENTS[index];
            if !value.is_finite() {
                return Err(ActionError::NonFinite { index, name, value });
            }
            if !(-1.0..=1.0).contains(&value) {
                return Err(ActionError::OutOfRange { index, name, value });
            }
        }
        Ok(Action { unit })
    }

    /// Builds an action from f64 components (e.g. a CMA-ES candidate), with the same checks as [`Action::new`].
    pub fn from_f64(unit: &[f64]) -> Result<Action, ActionError> {
        if unit.len() != 4 {
            return Err(ActionError::WrongCount(unit.len()));
        }
        Action::new([
            unit[0] as f32,
            unit[1] as f32,
            unit[2] as f32,
            unit[3] as f32,
        ])
    }

    /// The normalised components.
    pub fn unit(&self) -> [f32; 4] {
        self.unit
    }

    /// The commanded grasp point on the bed plane, metres: (0.44 gx, 1.05 gy) for the default bed.
    pub fn grasp_m(&self, bed: &Bed) -> [f32; 2] {
        bed.unit_to_m(self.unit[0], self.unit[1])
    }

    /// The release point on the bed plane, metres.
    pub fn release_m(&self, bed: &Bed) -> [f32; 2] {
        bed.unit_to_m(self.unit[2], self.unit[3])
    }
}

impl TryFrom<[f32; 4]> for Action {
    type Error = ActionError;
    fn try_from(unit: [f32; 4]) -> Result<Self, Self::Error> {
        Action::new(unit)
    }
}

impl From<Action> for [f32; 4] {
    fn from(a: Action) -> Self {
        a.unit
    }
}

impl FromStr for Action {
    type Err = ActionError;

    /// Parses `gx,gy,rx,ry` (white space around numbers allowed).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 4 {
            return Err(ActionError::WrongCount(if s.trim().is_empty() {
                0
            } else {
                parts.len()
            }));
        }
        let mut unit = [0.0f32; 4];
        for (index, text) in parts.iter().enumerate() {
            let name = ACTION_COMPONENTS[index];
            // Rust's float parser accepts "inf" and "NaN"; those reach the finiteness check below.
            unit[index] = text.parse::<f32>().map_err(|_| ActionError::NotANumber {
                index,
                name,
                text: text.to_string(),
            })?;
        }
        Action::new(unit)
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [a, b, c, d] = self.unit;
        write!(f, "{a},{b},{c},{d}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_four_numbers() {
        let a: Action = "0.3, 0.5,0,-1".parse().unwrap();
        assert_eq!(a.unit(), [0.3, 0.5, 0.0, -1.0]);
    }

    #[test]
    fn rejects_out_of_range_nan_inf_text_and_count() {
        assert!(matches!(
            "1.5,0,0,0".parse::<Action>(),
            Err(ActionError::OutOfRange { index: 0, .. })
        ));
        assert!(matches!(
            "0,NaN,0,0".parse::<Action>(),
            Err(ActionError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            "0,0,inf,0".parse::<Action>(),
            Err(ActionError::NonFinite { index: 2, .. })
        ));
        assert!(matches!(
            "0,0,0,x".parse::<Action>(),
            Err(ActionError::NotANumber { index: 3, .. })
        ));
        assert!(matches!(
            "0,0,0".parse::<Action>(),
            Err(ActionError::WrongCount(3))
        ));
        assert!(matches!(
            "".parse::<Action>(),
            Err(ActionError::WrongCount(0))
        ));
    }

    #[test]
    fn scales_to_bed_metres() {
        let a = Action::new([1.0, -1.0, 0.5, 0.5]).unwrap();
        let bed = Bed::default();
        assert_eq!(a.grasp_m(&bed), [0.44, -1.05]);
        assert_eq!(a.release_m(&bed), [0.22, 0.525]);
    }

    proptest::proptest! {
        #[test]
        fn parsing_arbitrary_text_never_panics(text in ".{0,64}") {
            let _ = text.parse::<Action>();
        }

        #[test]
        fn any_in_range_action_round_trips_through_text(u in proptest::array::uniform4(-1.0f32..=1.0)) {
            let a = Action::new(u).unwrap();
            proptest::prop_assert_eq!(a.to_string().parse::<Action>().unwrap(), a);
        }
    }

    #[test]
    fn display_round_trips() {
        let a = Action::new([0.25, -0.125, 1.0, -1.0]).unwrap();
        assert_eq!(a.to_string().parse::<Action>().unwrap(), a);
    }
}
