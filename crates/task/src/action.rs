//! The action: normalised bed coordinates in [-1, 1], as many as its [`ActionSpace`] has (4 for the default
//! `pull`: a grasp point and a release point).
//!
//! Out-of-range or non-finite actions are rejected at this boundary with an [`ActionError`]; they are never clamped
//! silently (docs/REFERENCE.md section 6). The reference environment did not clip either (docs/REFERENCE.md section 6,
//! step 2).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::Bed;
use crate::action_space::{ActionSpace, MAX_ACTION_DIM, PullPath};

/// Names of the four components of a `pull` action, for error messages.
pub const ACTION_COMPONENTS: [&str; 4] = ["grasp x", "grasp y", "release x", "release y"];

/// A validated action of one [`ActionSpace`]: its [`ActionSpace::dim`] components in normalised bed units, each in
/// [-1, 1]. Serialised as the bare list of numbers; the count names the space (4, 6 or 8).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<f32>", into = "Vec<f32>")]
pub struct Action {
    space: ActionSpace,
    /// The components; those past the space's dimension are 0.
    unit: [f32; MAX_ACTION_DIM],
}

/// Why an action was rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// The action did not have the space's number of components.
    #[error("expected {} comma-separated numbers {}, got {got}", .space.dim(), count_hint(*.space))]
    WrongCount {
        /// The space the action was meant for.
        space: ActionSpace,
        /// How many components it had.
        got: usize,
    },
    /// A list of numbers whose length is no space's dimension.
    #[error("expected 4, 6 or 8 numbers (action spaces pull, via-point, two-pulls), got {0}")]
    NoSuchDimension(usize),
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

/// The part of a count error after the count: the pull's message is the one the paper-era tools printed.
fn count_hint(space: ActionSpace) -> String {
    match space {
        ActionSpace::Pull => space.usage().to_string(),
        _ => format!("for action space {space} ({})", space.usage()),
    }
}

impl Action {
    /// Builds a `pull` action from normalised components, rejecting non-finite values and values outside [-1, 1].
    pub fn new(unit: [f32; 4]) -> Result<Action, ActionError> {
        Action::in_space(ActionSpace::Pull, &unit)
    }

    /// Builds an action of `space` from its normalised components, with the checks of [`Action::new`] and a count
    /// check.
    pub fn in_space(space: ActionSpace, unit: &[f32]) -> Result<Action, ActionError> {
        if unit.len() != space.dim() {
            return Err(ActionError::WrongCount {
                space,
                got: unit.len(),
            });
        }
        let mut stored = [0.0f32; MAX_ACTION_DIM];
        for (index, &value) in unit.iter().enumerate() {
            let name = space.components()[index];
            if !value.is_finite() {
                return Err(ActionError::NonFinite { index, name, value });
            }
            if !(-1.0..=1.0).contains(&value) {
                return Err(ActionError::OutOfRange { index, name, value });
            }
            stored[index] = value;
        }
        Ok(Action {
            space,
            unit: stored,
        })
    }

    /// Builds an action of `space` from f64 components (e.g. a CMA-ES candidate), with the same checks as
    /// [`Action::in_space`].
    pub fn from_f64(space: ActionSpace, unit: &[f64]) -> Result<Action, ActionError> {
        let unit: Vec<f32> = unit.iter().map(|&v| v as f32).collect();
        Action::in_space(space, &unit)
    }

    /// Parses `space.dim()` comma-separated numbers (white space around numbers allowed), e.g. `gx,gy,rx,ry` for
    /// `pull`.
    pub fn parse(space: ActionSpace, s: &str) -> Result<Action, ActionError> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != space.dim() {
            let got = if s.trim().is_empty() { 0 } else { parts.len() };
            return Err(ActionError::WrongCount { space, got });
        }
        let mut unit = Vec::with_capacity(parts.len());
        for (index, text) in parts.iter().enumerate() {
            let name = space.components()[index];
            // Rust's float parser accepts "inf" and "NaN"; those reach the finiteness check in `in_space`.
            unit.push(text.parse::<f32>().map_err(|_| ActionError::NotANumber {
                index,
                name,
                text: text.to_string(),
            })?);
        }
        Action::in_space(space, &unit)
    }

    /// The space this action belongs to.
    pub fn space(&self) -> ActionSpace {
        self.space
    }

    /// The normalised components ([`ActionSpace::dim`] of them).
    pub fn unit(&self) -> &[f32] {
        &self.unit[..self.space.dim()]
    }

    /// The pulls this action commands, in bed metres (one for `pull` and `via-point`, two for `two-pulls`).
    pub fn pulls(&self, bed: &Bed) -> Vec<PullPath> {
        self.space.pulls(self.unit(), bed)
    }

    /// The commanded grasp point of the first pull on the bed plane, metres: (0.44 gx, 1.05 gy) for the default
    /// bed.
    pub fn grasp_m(&self, bed: &Bed) -> [f32; 2] {
        bed.unit_to_m(self.unit[0], self.unit[1])
    }

    /// The action reflected across the bed's long centre line (x = 0): every point's x component negated, y kept.
    /// The bed is symmetric about that line, and so is a supine person up to the pose's randomisation, so the mirror
    /// of a good pull is a natural second guess (the planner's `mirror_start`, docs/beyond/BEYOND.md).
    pub fn mirrored(&self) -> Action {
        let mut unit = self.unit;
        // Components alternate x, y in every space (ActionSpace's component names).
        for x in unit.iter_mut().step_by(2) {
            *x = -*x;
        }
        Action {
            space: self.space,
            unit,
        }
    }

    /// The release point of the first pull on the bed plane, metres.
    pub fn release_m(&self, bed: &Bed) -> [f32; 2] {
        self.pulls(bed)[0].release_m
    }
}

impl TryFrom<Vec<f32>> for Action {
    type Error = ActionError;
    /// The space is the one whose dimension is the list's length.
    fn try_from(unit: Vec<f32>) -> Result<Self, Self::Error> {
        let space =
            ActionSpace::from_dim(unit.len()).ok_or(ActionError::NoSuchDimension(unit.len()))?;
        Action::in_space(space, &unit)
    }
}

impl From<Action> for Vec<f32> {
    fn from(a: Action) -> Self {
        a.unit().to_vec()
    }
}

impl FromStr for Action {
    type Err = ActionError;

    /// Parses a `pull` action `gx,gy,rx,ry` ([`Action::parse`] takes the other spaces).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Action::parse(ActionSpace::Pull, s)
    }
}

impl fmt::Display for Action {
    /// The components, comma-separated (what [`Action::parse`] reads back).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, v) in self.unit().iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            write!(f, "{v}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_four_numbers() {
        let a: Action = "0.3, 0.5,0,-1".parse().unwrap();
        assert_eq!(a.unit(), [0.3, 0.5, 0.0, -1.0]);
        assert_eq!(a.space(), ActionSpace::Pull);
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
            Err(ActionError::WrongCount { got: 3, .. })
        ));
        assert!(matches!(
            "".parse::<Action>(),
            Err(ActionError::WrongCount { got: 0, .. })
        ));
    }

    #[test]
    fn the_pull_count_error_is_unchanged_and_the_others_name_their_space() {
        assert_eq!(
            "0,0,0".parse::<Action>().unwrap_err().to_string(),
            "expected 4 comma-separated numbers gx,gy,rx,ry, got 3"
        );
        assert_eq!(
            Action::parse(ActionSpace::ViaPoint, "0,0,0,0")
                .unwrap_err()
                .to_string(),
            "expected 6 comma-separated numbers for action space via-point (gx,gy,vx,vy,rx,ry), got 4"
        );
        assert_eq!(
            Action::in_space(ActionSpace::TwoPulls, &[0.0; 6])
                .unwrap_err()
                .to_string(),
            "expected 8 comma-separated numbers for action space two-pulls \
             (gx1,gy1,rx1,ry1,gx2,gy2,rx2,ry2), got 6"
        );
    }

    #[test]
    fn a_component_error_names_the_component_of_its_space() {
        let e = Action::parse(ActionSpace::TwoPulls, "0,0,0,0,0,2,0,0").unwrap_err();
        assert_eq!(
            e.to_string(),
            "component 5 (grasp 2 y) is 2, outside [-1, 1]"
        );
    }

    #[test]
    fn scales_to_bed_metres() {
        let a = Action::new([1.0, -1.0, 0.5, 0.5]).unwrap();
        let bed = Bed::default();
        assert_eq!(a.grasp_m(&bed), [0.44, -1.05]);
        assert_eq!(a.release_m(&bed), [0.22, 0.525]);
    }

    #[test]
    fn the_mirror_negates_every_x_and_keeps_every_y_in_every_space() {
        let bed = Bed::default();
        let pull = Action::new([0.5, -0.25, -1.0, 0.75]).unwrap();
        let m = pull.mirrored();
        assert_eq!(m.unit(), &[-0.5, -0.25, 1.0, 0.75]);
        assert_eq!(m.grasp_m(&bed), [-0.22, -0.2625]);
        assert_eq!(m.mirrored(), pull);
        let via = Action::in_space(ActionSpace::ViaPoint, &[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]).unwrap();
        assert_eq!(via.mirrored().unit(), &[-0.1, 0.2, -0.3, 0.4, -0.5, 0.6]);
        let two = Action::in_space(
            ActionSpace::TwoPulls,
            &[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8],
        )
        .unwrap();
        assert_eq!(
            two.mirrored().unit(),
            &[-0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7, 0.8]
        );
        assert_eq!(two.mirrored().space(), ActionSpace::TwoPulls);
    }

    #[test]
    fn a_list_of_numbers_deserialises_into_the_space_of_its_length() {
        let a: Action = serde_json::from_str("[0.1,0.2,0.3,0.4,0.5,0.6]").unwrap();
        assert_eq!(a.space(), ActionSpace::ViaPoint);
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            "[0.1,0.2,0.3,0.4,0.5,0.6]"
        );
        let pull: Action = serde_json::from_str("[0.1,0.2,0.3,0.4]").unwrap();
        assert_eq!(pull, Action::new([0.1, 0.2, 0.3, 0.4]).unwrap());
        assert!(serde_json::from_str::<Action>("[0.1,0.2,0.3]").is_err());
    }

    proptest::proptest! {
        #[test]
        fn parsing_arbitrary_text_never_panics(text in ".{0,64}") {
            for space in ActionSpace::ALL {
                let _ = Action::parse(space, &text);
            }
        }

        #[test]
        fn any_in_range_action_round_trips_through_text(u in proptest::array::uniform8(-1.0f32..=1.0)) {
            for space in ActionSpace::ALL {
                let a = Action::in_space(space, &u[..space.dim()]).unwrap();
                proptest::prop_assert_eq!(Action::parse(space, &a.to_string()).unwrap(), a);
            }
        }
    }

    #[test]
    fn display_round_trips() {
        let a = Action::new([0.25, -0.125, 1.0, -1.0]).unwrap();
        assert_eq!(a.to_string().parse::<Action>().unwrap(), a);
    }
}
