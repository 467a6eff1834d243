//! The action spaces: how many numbers an action has and what the gripper does with them.
//!
//! - `pull` (4 numbers, the default and the paper's): grasp, lift, one straight move to the release point, hold,
//!   release, settle (docs/REFERENCE.md section 6).
//! - `via-point` (6 numbers): the same, but the move goes through a via point, along two straight segments at the
//!   pull's gripper speed (docs/ACTIONS.md, "via-point").
//! - `two-pulls` (8 numbers): the pull's whole schedule twice; the second grasp is made on the blanket the first
//!   pull left (docs/ACTIONS.md, "two-pulls").
//!
//! Every component is a normalised bed coordinate in [-1, 1], scaled to metres as the pull's are
//! (docs/REFERENCE.md 6, step 1). A space's dimension is unique, so a bare list of numbers names its space.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::Bed;

/// The largest dimension of any action space (`two-pulls`).
pub const MAX_ACTION_DIM: usize = 8;

/// Which action space the actions live in (`rollout.action_space`; default `pull`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActionSpace {
    /// `(grasp x, grasp y, release x, release y)`: one straight pull (the paper's).
    #[default]
    Pull,
    /// `(grasp x, grasp y, via x, via y, release x, release y)`: one pull through a via point.
    ViaPoint,
    /// `(grasp 1 x, grasp 1 y, release 1 x, release 1 y, grasp 2 x, grasp 2 y, release 2 x, release 2 y)`: two
    /// pulls, one after the other.
    TwoPulls,
}

/// Component names of the `pull` space.
const PULL: [&str; 4] = ["grasp x", "grasp y", "release x", "release y"];
/// Component names of the `via-point` space.
const VIA_POINT: [&str; 6] = [
    "grasp x",
    "grasp y",
    "via x",
    "via y",
    "release x",
    "release y",
];
/// Component names of the `two-pulls` space.
const TWO_PULLS: [&str; 8] = [
    "grasp 1 x",
    "grasp 1 y",
    "release 1 x",
    "release 1 y",
    "grasp 2 x",
    "grasp 2 y",
    "release 2 x",
    "release 2 y",
];

impl ActionSpace {
    /// Every space, default first.
    pub const ALL: [ActionSpace; 3] = [
        ActionSpace::Pull,
        ActionSpace::ViaPoint,
        ActionSpace::TwoPulls,
    ];

    /// Number of components of an action: 4, 6 or 8.
    pub fn dim(self) -> usize {
        self.components().len()
    }

    /// Names of the components, in order, for error messages and tables.
    pub fn components(self) -> &'static [&'static str] {
        match self {
            ActionSpace::Pull => &PULL,
            ActionSpace::ViaPoint => &VIA_POINT,
            ActionSpace::TwoPulls => &TWO_PULLS,
        }
    }

    /// The short form of the components, as typed on a command line.
    pub fn usage(self) -> &'static str {
        match self {
            ActionSpace::Pull => "gx,gy,rx,ry",
            ActionSpace::ViaPoint => "gx,gy,vx,vy,rx,ry",
            ActionSpace::TwoPulls => "gx1,gy1,rx1,ry1,gx2,gy2,rx2,ry2",
        }
    }

    /// The space whose actions have `dim` components, if any (dimensions are unique).
    pub fn from_dim(dim: usize) -> Option<ActionSpace> {
        ActionSpace::ALL.into_iter().find(|s| s.dim() == dim)
    }

    /// `pull`, `via-point` or `two-pulls`, as in the configuration and the files.
    pub fn as_str(self) -> &'static str {
        match self {
            ActionSpace::Pull => "pull",
            ActionSpace::ViaPoint => "via-point",
            ActionSpace::TwoPulls => "two-pulls",
        }
    }

    /// True for the default space (serialisers use it to leave the field out of older formats).
    pub fn is_pull(&self) -> bool {
        *self == ActionSpace::Pull
    }

    /// The pulls an action of this space commands, in bed metres, from its normalised components (`unit` has
    /// [`ActionSpace::dim`] values; each point scales as in docs/REFERENCE.md 6, step 1).
    pub fn pulls(self, unit: &[f32], bed: &Bed) -> Vec<PullPath> {
        let point = |i: usize| bed.unit_to_m(unit[i], unit[i + 1]);
        match self {
            ActionSpace::Pull => vec![PullPath {
                grasp_m: point(0),
                via_m: None,
                release_m: point(2),
            }],
            ActionSpace::ViaPoint => vec![PullPath {
                grasp_m: point(0),
                via_m: Some(point(2)),
                release_m: point(4),
            }],
            ActionSpace::TwoPulls => vec![
                PullPath {
                    grasp_m: point(0),
                    via_m: None,
                    release_m: point(2),
                },
                PullPath {
                    grasp_m: point(4),
                    via_m: None,
                    release_m: point(6),
                },
            ],
        }
    }
}

/// One grasp-lift-move-hold-release-settle of an action, in bed metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PullPath {
    /// Commanded grasp point, metres.
    pub grasp_m: [f32; 2],
    /// The point the move passes through on its way to the release point (`via-point` only), metres.
    pub via_m: Option<[f32; 2]>,
    /// Release point, metres.
    pub release_m: [f32; 2],
}

impl PullPath {
    /// The points the move heads for in turn, metres: the via point (if any), then the release point.
    pub fn waypoints_m(&self) -> Vec<[f32; 2]> {
        self.via_m.into_iter().chain([self.release_m]).collect()
    }
}

/// An unknown action-space name.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown action space {0:?} (expected pull, via-point or two-pulls)")]
pub struct UnknownActionSpace(pub String);

impl FromStr for ActionSpace {
    type Err = UnknownActionSpace;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ActionSpace::ALL
            .into_iter()
            .find(|space| space.as_str() == s)
            .ok_or_else(|| UnknownActionSpace(s.to_string()))
    }
}

impl fmt::Display for ActionSpace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dimensions_are_four_six_and_eight_and_name_their_space() {
        let dims: Vec<usize> = ActionSpace::ALL.iter().map(|s| s.dim()).collect();
        assert_eq!(dims, [4, 6, 8]);
        for space in ActionSpace::ALL {
            assert_eq!(ActionSpace::from_dim(space.dim()), Some(space));
            assert_eq!(space.usage().split(',').count(), space.dim());
        }
        assert_eq!(ActionSpace::from_dim(5), None);
        assert_eq!(MAX_ACTION_DIM, ActionSpace::TwoPulls.dim());
    }

    #[test]
    fn names_round_trip_and_unknown_names_are_refused() {
        for space in ActionSpace::ALL {
            assert_eq!(space.to_string().parse::<ActionSpace>().unwrap(), space);
            let json = serde_json::to_string(&space).unwrap();
            assert_eq!(json, format!("\"{space}\""));
        }
        assert_eq!(
            "via".parse::<ActionSpace>().unwrap_err().to_string(),
            "unknown action space \"via\" (expected pull, via-point or two-pulls)"
        );
    }

    #[test]
    fn two_pulls_split_into_their_grasps_and_releases_in_order() {
        let bed = Bed::default();
        let unit = [1.0, -1.0, 0.5, 0.5, -1.0, 1.0, 0.0, 0.0];
        let pulls = ActionSpace::TwoPulls.pulls(&unit, &bed);
        assert_eq!(pulls.len(), 2);
        assert_eq!(pulls[0].grasp_m, [0.44, -1.05]);
        assert_eq!(pulls[0].release_m, [0.22, 0.525]);
        assert_eq!(pulls[1].grasp_m, [-0.44, 1.05]);
        assert_eq!(pulls[1].waypoints_m(), vec![[0.0, 0.0]]);
        let via = ActionSpace::ViaPoint.pulls(&unit[..6], &bed);
        assert_eq!(via[0].waypoints_m(), vec![[0.22, 0.525], [-0.44, 1.05]]);
    }
}
