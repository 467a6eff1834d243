//! Targets: which body parts the robot must uncover (docs/REFERENCE.md section 4).

use std::fmt;
use std::str::FromStr;

use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::part::Part;

/// A target limb set, with the reference's numeric codes as discriminants (docs/REFERENCE.md section 4).
///
/// Serialised as its kebab-case [`name`](Target::name); deserialised from a name, an alias
/// (`legs`, `both-lower-legs`), a numeric code as a string (`"12"`) or an integer code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    /// Code 0: the right hand.
    RightHand = 0,
    /// Code 1 ("Right Lower Arm"): right hand and forearm.
    RightForearm = 1,
    /// Code 2: right hand, forearm and upper arm.
    RightArm = 2,
    /// Code 3: the right foot.
    RightFoot = 3,
    /// Code 4 (paper): right foot and shin.
    RightLowerLeg = 4,
    /// Code 5: right foot, shin and thigh.
    RightLeg = 5,
    /// Code 6: the left hand.
    LeftHand = 6,
    /// Code 7: left hand and forearm.
    LeftForearm = 7,
    /// Code 8 (paper): left hand, forearm and upper arm.
    LeftArm = 8,
    /// Code 9: the left foot.
    LeftFoot = 9,
    /// Code 10: left foot and shin.
    LeftLowerLeg = 10,
    /// Code 11: left foot, shin and thigh.
    LeftLeg = 11,
    /// Code 12 (paper, "both lower legs"): both feet and shins.
    LowerLegs = 12,
    /// Code 13 (paper): both arms (hands, forearms, upper arms) plus waist, chest and upper chest.
    UpperBody = 13,
    /// Code 14 (paper): both legs (feet, shins, thighs).
    LowerBody = 14,
    /// Code 15 (paper): all 15 non-head point parts.
    EntireBody = 15,
}

/// How one body point counts for a given target.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PointClass {
    /// The point belongs to a target part: uncovering it is rewarded.
    Target,
    /// The point belongs to a non-target, non-head part: uncovering it is penalised.
    NonTarget,
    /// The point is on the head: never a target, scored by its own penalty.
    Head,
}

/// Error returned when a string names no target.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown target {given:?}: expected one of {} (or a code 0..=15, or the aliases legs, both-lower-legs)",
    valid_names()
)]
pub struct ParseTargetError {
    /// The string that was given.
    pub given: String,
}

fn valid_names() -> String {
    Target::ALL
        .iter()
        .map(|t| t.name())
        .collect::<Vec<_>>()
        .join(", ")
}

impl Target {
    /// All 16 targets in code order (`Target::ALL[c].code() == c`).
    pub const ALL: [Target; 16] = [
        Target::RightHand,
        Target::RightForearm,
        Target::RightArm,
        Target::RightFoot,
        Target::RightLowerLeg,
        Target::RightLeg,
        Target::LeftHand,
        Target::LeftForearm,
        Target::LeftArm,
        Target::LeftFoot,
        Target::LeftLowerLeg,
        Target::LeftLeg,
        Target::LowerLegs,
        Target::UpperBody,
        Target::LowerBody,
        Target::EntireBody,
    ];

    /// The six targets evaluated in the paper (codes 4, 8, 12, 13, 14, 15).
    pub const PAPER: [Target; 6] = [
        Target::RightLowerLeg,
        Target::LeftArm,
        Target::LowerLegs,
        Target::UpperBody,
        Target::LowerBody,
        Target::EntireBody,
    ];

    /// The kebab-case name, e.g. `"right-lower-leg"`, `"lower-legs"`, `"entire-body"`.
    pub fn name(self) -> &'static str {
        match self {
            Target::RightHand => "right-hand",
            Target::RightForearm => "right-forearm",
            Target::RightArm => "right-arm",
            Target::RightFoot => "right-foot",
            Target::RightLowerLeg => "right-lower-leg",
            Target::RightLeg => "right-leg",
            Target::LeftHand => "left-hand",
            Target::LeftForearm => "left-forearm",
            Target::LeftArm => "left-arm",
            Target::LeftFoot => "left-foot",
            Target::LeftLowerLeg => "left-lower-leg",
            Target::LeftLeg => "left-leg",
            Target::LowerLegs => "lower-legs",
            Target::UpperBody => "upper-body",
            Target::LowerBody => "lower-body",
            Target::EntireBody => "entire-body",
        }
    }

    /// The reference's numeric target code (0..=15).
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The target with the given reference code, if any.
    pub fn from_code(code: u8) -> Option<Target> {
        Target::ALL.get(usize::from(code)).copied()
    }

    /// The target reflected across the body's midline: right and left swap (right-arm <-> left-arm, ...); the
    /// four two-sided targets (lower-legs, upper-body, lower-body, entire-body) are their own mirror image.
    pub fn mirror_image(self) -> Target {
        match self.code() {
            // Codes 0-5 are the right side's targets, 6-11 the same targets on the left, in the same order.
            c @ 0..=5 => Target::ALL[usize::from(c) + 6],
            c @ 6..=11 => Target::ALL[usize::from(c) - 6],
            _ => self,
        }
    }

    /// The parts whose points are targets (docs/REFERENCE.md section 4, "target parts").
    pub fn parts(self) -> &'static [Part] {
        use Part::*;
        match self {
            Target::RightHand => &[RightHand],
            Target::RightForearm => &[RightHand, RightForearm],
            Target::RightArm => &[RightHand, RightForearm, RightUpperArm],
            Target::RightFoot => &[RightFoot],
            Target::RightLowerLeg => &[RightFoot, RightShin],
            Target::RightLeg => &[RightFoot, RightShin, RightThigh],
            Target::LeftHand => &[LeftHand],
            Target::LeftForearm => &[LeftHand, LeftForearm],
            Target::LeftArm => &[LeftHand, LeftForearm, LeftUpperArm],
            Target::LeftFoot => &[LeftFoot],
            Target::LeftLowerLeg => &[LeftFoot, LeftShin],
            Target::LeftLeg => &[LeftFoot, LeftShin, LeftThigh],
            Target::LowerLegs => &[RightFoot, RightShin, LeftFoot, LeftShin],
            Target::UpperBody => &[
                RightHand,
                RightForearm,
                RightUpperArm,
                LeftHand,
                LeftForearm,
                LeftUpperArm,
                Waist,
                Chest,
                UpperChest,
            ],
            Target::LowerBody => &[
                RightFoot, RightShin, RightThigh, LeftFoot, LeftShin, LeftThigh,
            ],
            Target::EntireBody => &[
                RightHand,
                RightForearm,
                RightUpperArm,
                RightFoot,
                RightShin,
                RightThigh,
                LeftHand,
                LeftForearm,
                LeftUpperArm,
                LeftFoot,
                LeftShin,
                LeftThigh,
                Waist,
                Chest,
                UpperChest,
            ],
        }
    }

    /// How points on `part` count for this target: the head is always [`PointClass::Head`],
    /// the target's parts are [`PointClass::Target`], everything else (including the point-less
    /// hips, shoulders and neck) is [`PointClass::NonTarget`].
    pub fn classify(self, part: Part) -> PointClass {
        if part == Part::Head {
            PointClass::Head
        } else if self.parts().contains(&part) {
            PointClass::Target
        } else {
            PointClass::NonTarget
        }
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Target {
    type Err = ParseTargetError;

    /// Accepts a name (`right-lower-leg`), a numeric code (`4`) or an alias
    /// (`legs`, `both-lower-legs` for [`Target::LowerLegs`]). Case-insensitive; `_` and `-` are
    /// interchangeable; surrounding whitespace is ignored.
    fn from_str(s: &str) -> Result<Target, ParseTargetError> {
        let normalised = s.trim().to_ascii_lowercase().replace('_', "-");
        if let Some(target) = normalised.parse::<u8>().ok().and_then(Target::from_code) {
            return Ok(target);
        }
        if normalised == "legs" || normalised == "both-lower-legs" {
            return Ok(Target::LowerLegs);
        }
        Target::ALL
            .iter()
            .copied()
            .find(|t| t.name() == normalised)
            .ok_or_else(|| ParseTargetError {
                given: s.to_string(),
            })
    }
}

impl Serialize for Target {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Target {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Target, D::Error> {
        deserializer.deserialize_any(TargetVisitor)
    }
}

struct TargetVisitor;

impl Visitor<'_> for TargetVisitor {
    type Value = Target;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a target name ({}) or a code 0..=15", valid_names())
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Target, E> {
        v.parse().map_err(E::custom)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Target, E> {
        u8::try_from(v)
            .ok()
            .and_then(Target::from_code)
            .ok_or_else(|| E::custom(format!("target code {v} is not in 0..=15")))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Target, E> {
        u8::try_from(v)
            .ok()
            .and_then(Target::from_code)
            .ok_or_else(|| E::custom(format!("target code {v} is not in 0..=15")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_follow_all_order() {
        for (i, t) in Target::ALL.iter().enumerate() {
            assert_eq!(usize::from(t.code()), i);
            assert_eq!(Target::from_code(t.code()), Some(*t));
        }
        assert_eq!(Target::from_code(16), None);
        let paper: Vec<u8> = Target::PAPER.iter().map(|t| t.code()).collect();
        assert_eq!(paper, [4, 8, 12, 13, 14, 15]);
    }

    #[test]
    fn the_mirror_image_swaps_right_and_left_parts_and_keeps_two_sided_targets() {
        let swapped = |name: String| {
            name.replace("Right", "\0")
                .replace("Left", "Right")
                .replace('\0', "Left")
        };
        for t in Target::ALL {
            let m = t.mirror_image();
            assert_eq!(m.mirror_image(), t);
            let mut want: Vec<String> = t
                .parts()
                .iter()
                .map(|p| swapped(format!("{p:?}")))
                .collect();
            let mut got: Vec<String> = m.parts().iter().map(|p| format!("{p:?}")).collect();
            want.sort();
            got.sort();
            assert_eq!(got, want, "{t}");
        }
        assert_eq!(Target::LeftArm.mirror_image(), Target::RightArm);
        assert_eq!(Target::RightLowerLeg.mirror_image(), Target::LeftLowerLeg);
        assert_eq!(Target::EntireBody.mirror_image(), Target::EntireBody);
    }

    #[test]
    fn names_and_codes_round_trip_through_from_str() {
        for t in Target::ALL {
            assert_eq!(t.name().parse::<Target>(), Ok(t));
            assert_eq!(t.code().to_string().parse::<Target>(), Ok(t));
            assert_eq!(t.name().to_uppercase().replace('-', "_").parse(), Ok(t));
        }
        assert_eq!("right-lower-leg".parse(), Ok(Target::RightLowerLeg));
        assert_eq!("left-arm".parse(), Ok(Target::LeftArm));
        assert_eq!("upper-body".parse(), Ok(Target::UpperBody));
        assert_eq!("lower-body".parse(), Ok(Target::LowerBody));
        assert_eq!("entire-body".parse(), Ok(Target::EntireBody));
    }

    #[test]
    fn aliases_name_lower_legs() {
        assert_eq!("legs".parse(), Ok(Target::LowerLegs));
        assert_eq!("both-lower-legs".parse(), Ok(Target::LowerLegs));
        assert_eq!("lower-legs".parse(), Ok(Target::LowerLegs));
        assert_eq!("12".parse(), Ok(Target::LowerLegs));
    }

    #[test]
    fn unknown_name_is_an_error_listing_valid_names() {
        for bad in ["elbow", "16", "-1", ""] {
            let err = bad.parse::<Target>().unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains(&format!("{bad:?}")), "{msg}");
            for t in Target::ALL {
                assert!(msg.contains(t.name()), "{msg} lacks {}", t.name());
            }
            assert!(msg.contains("legs"));
        }
    }

    #[test]
    fn serde_uses_the_kebab_name_and_accepts_codes() {
        for t in Target::ALL {
            let json = serde_json::to_string(&t).unwrap();
            assert_eq!(json, format!("\"{}\"", t.name()));
            assert_eq!(serde_json::from_str::<Target>(&json).unwrap(), t);
            let code = t.code().to_string();
            assert_eq!(serde_json::from_str::<Target>(&code).unwrap(), t);
        }
        assert_eq!(
            serde_json::from_str::<Target>("\"legs\"").unwrap(),
            Target::LowerLegs
        );
        assert!(serde_json::from_str::<Target>("16").is_err());
        assert!(serde_json::from_str::<Target>("\"torso\"").is_err());
    }

    #[test]
    fn head_is_never_a_target() {
        for t in Target::ALL {
            assert_eq!(t.classify(Part::Head), PointClass::Head);
            assert!(!t.parts().contains(&Part::Head));
            for p in t.parts() {
                assert!(p.has_points());
                assert_eq!(t.classify(*p), PointClass::Target);
            }
            assert_eq!(t.classify(Part::Hips), PointClass::NonTarget);
        }
        assert_eq!(Target::EntireBody.parts().len(), 15);
    }
}
