//! Body parts: the 16 point-carrying parts of the reference plus four collision-only parts.

use std::fmt;

use serde::{Deserialize, Serialize};

/// One rigid part of the capsule body.
///
/// The first 16 variants carry body points and are listed in the reference's part order
/// (docs/REFERENCE.md section 4): right hand, right forearm, right upper arm, right foot, right shin,
/// right thigh, the same six on the left, waist, chest, upper chest, head. The last four
/// (hips, shoulders, neck) only collide (docs/REFERENCE.md section 3.1: "no points on the
/// pelvis/hips, pecs/shoulder capsules or neck").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Part {
    /// Right hand (a sphere).
    RightHand,
    /// Right forearm, elbow to wrist.
    RightForearm,
    /// Right upper arm, shoulder to elbow.
    RightUpperArm,
    /// Right foot, standing on its heel and pointing straight up.
    RightFoot,
    /// Right shin, knee to ankle.
    RightShin,
    /// Right thigh, hip to knee.
    RightThigh,
    /// Left hand (a sphere).
    LeftHand,
    /// Left forearm, elbow to wrist.
    LeftForearm,
    /// Left upper arm, shoulder to elbow.
    LeftUpperArm,
    /// Left foot, standing on its heel and pointing straight up.
    LeftFoot,
    /// Left shin, knee to ankle.
    LeftShin,
    /// Left thigh, hip to knee.
    LeftThigh,
    /// Waist: the lowest of the three lateral torso capsules.
    Waist,
    /// Chest: the middle lateral torso capsule.
    Chest,
    /// Upper chest: the top lateral torso capsule, between the shoulders.
    UpperChest,
    /// Head: from the head joint toward the crown.
    Head,
    /// Pelvis ("hips"): a lateral capsule spanning the hip joints. Collision only.
    Hips,
    /// Right shoulder ("pecs"): a lateral capsule from the right collar to the right shoulder joint.
    /// Collision only.
    RightShoulder,
    /// Left shoulder ("pecs"): a lateral capsule from the left collar to the left shoulder joint.
    /// Collision only.
    LeftShoulder,
    /// Neck: from the neck joint to the head joint. Collision only.
    Neck,
}

impl Part {
    /// Every part, point-carrying parts first (in the reference's part order), then hips,
    /// right shoulder, left shoulder, neck. `Part::ALL[p.index()] == p`.
    pub const ALL: [Part; 20] = [
        Part::RightHand,
        Part::RightForearm,
        Part::RightUpperArm,
        Part::RightFoot,
        Part::RightShin,
        Part::RightThigh,
        Part::LeftHand,
        Part::LeftForearm,
        Part::LeftUpperArm,
        Part::LeftFoot,
        Part::LeftShin,
        Part::LeftThigh,
        Part::Waist,
        Part::Chest,
        Part::UpperChest,
        Part::Head,
        Part::Hips,
        Part::RightShoulder,
        Part::LeftShoulder,
        Part::Neck,
    ];

    /// The 16 parts that carry body points, in the reference's part order (docs/REFERENCE.md section 4).
    pub const POINT_PARTS: [Part; 16] = [
        Part::RightHand,
        Part::RightForearm,
        Part::RightUpperArm,
        Part::RightFoot,
        Part::RightShin,
        Part::RightThigh,
        Part::LeftHand,
        Part::LeftForearm,
        Part::LeftUpperArm,
        Part::LeftFoot,
        Part::LeftShin,
        Part::LeftThigh,
        Part::Waist,
        Part::Chest,
        Part::UpperChest,
        Part::Head,
    ];

    /// The kebab-case name, e.g. `"right-upper-arm"` (the same string serde uses).
    pub fn name(self) -> &'static str {
        match self {
            Part::RightHand => "right-hand",
            Part::RightForearm => "right-forearm",
            Part::RightUpperArm => "right-upper-arm",
            Part::RightFoot => "right-foot",
            Part::RightShin => "right-shin",
            Part::RightThigh => "right-thigh",
            Part::LeftHand => "left-hand",
            Part::LeftForearm => "left-forearm",
            Part::LeftUpperArm => "left-upper-arm",
            Part::LeftFoot => "left-foot",
            Part::LeftShin => "left-shin",
            Part::LeftThigh => "left-thigh",
            Part::Waist => "waist",
            Part::Chest => "chest",
            Part::UpperChest => "upper-chest",
            Part::Head => "head",
            Part::Hips => "hips",
            Part::RightShoulder => "right-shoulder",
            Part::LeftShoulder => "left-shoulder",
            Part::Neck => "neck",
        }
    }

    /// Whether the part carries body points (false for hips, shoulders and neck).
    pub fn has_points(self) -> bool {
        !matches!(
            self,
            Part::Hips | Part::RightShoulder | Part::LeftShoulder | Part::Neck
        )
    }

    /// Position of the part in [`Part::ALL`] (for point parts, also in [`Part::POINT_PARTS`]).
    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Part {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_matches_position_in_all_and_point_parts_come_first() {
        for (i, part) in Part::ALL.iter().enumerate() {
            assert_eq!(part.index(), i);
            assert_eq!(part.has_points(), i < 16, "{part}");
        }
        assert_eq!(&Part::ALL[..16], &Part::POINT_PARTS[..]);
    }

    #[test]
    fn serde_name_equals_name() {
        for part in Part::ALL {
            let json = serde_json::to_string(&part).unwrap();
            assert_eq!(json, format!("\"{}\"", part.name()));
            let back: Part = serde_json::from_str(&json).unwrap();
            assert_eq!(back, part);
        }
    }
}
