//! Body shape (height and girth) and the body dimensions derived from it.
//!
//! # Default dimensions and where they come from
//!
//! The reference sizes its capsules from an SMPL-X mesh we do not have (docs/REFERENCE.md 2.1), so
//! the default body is assembled from the numbers we do have:
//!
//! * Point-carrying segments: docs/REFERENCE.md 2.3(d), the midpoints of the ranges the shipped point
//!   counts allow: forearm r 0.031 L 0.225; upper arm r 0.050 L 0.255; thigh r 0.083 L 0.375;
//!   shin r 0.060 L 0.375; foot r 0.050 L 0.225; waist r 0.131; chest r 0.107; upper chest
//!   r 0.122; head length 0.152 (point radius 0.152 / 1.8); hand sphere r 0.0355. Torso lateral
//!   lengths 0.32 / 0.28 / 0.32 m give point tubes of 0.8 L = 0.256 / 0.224 / 0.256 m, i.e.
//!   8 / 7 / 8 rings.
//! * The wrist sits `forearm_length + forearm_radius / 2` from the elbow, as in the reference's
//!   link offsets (docs/REFERENCE.md 2.2).
//! * Collision-only parts (chosen here, no reference number exists for the default body):
//!   - hips: radius 0.125 m (the classic Assistive Gym female has 0.127, docs/REFERENCE.md 2.3(c)),
//!     a lateral segment spanning the two hip joints (+-0.065 m), centred 0.06 m toward the feet
//!     from the pelvis, so the pelvis is 0.38 m wide overall (a 50th-percentile female hip
//!     breadth is about 0.37 m);
//!   - shoulders ("pecs"): radius 0.065 m (4/3 of a pecs radius of about 0.049 m, the
//!     reference's rule), a lateral segment from the collar (+-0.075 m) to the shoulder joint;
//!   - neck: radius 0.052 m (neck circumference about 0.33 m), from the neck joint to the head
//!     joint;
//!   - head: a capsule coaxial with the head point tube, segment 0.045..0.075 m from the head
//!     joint toward the crown, radius 0.090 m. It spans -0.045..+0.165 m along the axis and is
//!     0.18 m across, matching the reference head mesh's measured extent (-0.047..+0.165 m along
//!     the axis, 0.17 x 0.20 m across, docs/REFERENCE.md 2.3 table) better than the 0.095 m sphere
//!     stand-in, whose top would sit only 0.155 m from the joint.
//! * Skeleton (bed-plane offsets of the straight body, metres; +y toward the feet): pelvis to
//!   waist joint 0.013 (the reference's 0.012857), waist to chest joint 0.10, chest to
//!   upper-chest joint 0.12, upper-chest joint to collar (+-0.075, 0.13), collar to shoulder
//!   (+-0.095, 0.017), upper-chest joint to neck joint 0.235, neck joint to head joint 0.092
//!   (neck length 0.122 minus the reference's 0.03 head-joint drop), pelvis to hip joint
//!   (+-0.065, +0.075) (the reference's -0.075 hip drop). Torso capsule centres: waist 0.047 m,
//!   chest 0.057 m and upper chest 0.047 m headward of their joints. With the pelvis at
//!   (0, -0.2) these put the shoulders at (+-0.17, -0.58), the head joint at y -0.76 and the
//!   crown at -0.925, matching the nominal layout of docs/REFERENCE.md 2.5.
//!
//! # Height
//!
//! [`DEFAULT_HEIGHT_M`] = crown above the pelvis (0.56 + 0.165) + pelvis to hip joint (0.075) +
//! thigh (0.375) + shin (0.375) + standing ankle height (0.065) = 1.615 m, the stature of the
//! straight default body.
//!
//! # Scaling
//!
//! With `s = height_m / DEFAULT_HEIGHT_M` and `g = girth_scale`: every length and every skeleton
//! offset (including lateral ones such as the hip and shoulder joint spacing) is multiplied by
//! `s`; every radius by `g`, except the head's: the head (point tube and collider) scales as a
//! whole by `s`, like the reference's head mesh (uniform scale `head_length / 0.152`) and head
//! point radius (`head_length / 1.8`). So the straight body's stature is exactly `height_m`. The torso collision cylinders are `length - 2 radius`, floored at 0
//! as in the reference.

use glam::Vec2;
use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, check_range};

/// Stature of the default (50th-percentile female) body, metres (see the module docs).
pub const DEFAULT_HEIGHT_M: f32 = 1.615;

/// Standing ankle height (ankle joint above the sole), metres; enters only the height definition.
pub const ANKLE_HEIGHT_M: f32 = 0.065;

/// Range of `BodyShape::height_m` accepted by validation and drawn by sampling, metres
/// (the paper's 160 to 185 cm).
pub const HEIGHT_RANGE_M: (f32, f32) = (1.60, 1.85);

/// Range of `BodyShape::girth_scale` accepted by validation.
pub const GIRTH_RANGE: (f32, f32) = (0.8, 1.3);

/// Range of `BodyShape::girth_scale` drawn by [`BodyShape::sample`].
pub const GIRTH_SAMPLE_RANGE: (f32, f32) = (0.9, 1.2);

/// Overall body size: height scales lengths, girth scales radii.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BodyShape {
    /// Stature, metres, within 1.60..=1.85. Default [`DEFAULT_HEIGHT_M`] (1.615).
    pub height_m: f32,
    /// Multiplier on every radius, within 0.8..=1.3. Default 1.0.
    pub girth_scale: f32,
}

impl Default for BodyShape {
    fn default() -> BodyShape {
        BodyShape {
            height_m: DEFAULT_HEIGHT_M,
            girth_scale: 1.0,
        }
    }
}

impl BodyShape {
    /// Rejects heights outside 1.60..=1.85 m and girth scales outside 0.8..=1.3.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_range(
            "height_m",
            self.height_m,
            HEIGHT_RANGE_M.0,
            HEIGHT_RANGE_M.1,
            "m",
        )?;
        check_range(
            "girth_scale",
            self.girth_scale,
            GIRTH_RANGE.0,
            GIRTH_RANGE.1,
            "(dimensionless)",
        )
    }

    /// A random shape for the vary-body generalisation: height `U(1.60, 1.85)` m (the paper's
    /// range), then girth `U(0.9, 1.2)`. The reference draws SMPL-X betas `U(0, 4)`, which make
    /// bodies both taller and heavier; no girth distribution is published, so a modest spread
    /// around the default is used. Two `f32` draws, in that order.
    pub fn sample(rng: &mut impl rand::Rng) -> BodyShape {
        let u_height: f32 = rng.random();
        let u_girth: f32 = rng.random();
        BodyShape {
            height_m: HEIGHT_RANGE_M.0 + (HEIGHT_RANGE_M.1 - HEIGHT_RANGE_M.0) * u_height,
            girth_scale: GIRTH_SAMPLE_RANGE.0
                + (GIRTH_SAMPLE_RANGE.1 - GIRTH_SAMPLE_RANGE.0) * u_girth,
        }
    }

    /// Whether this is exactly the default shape (which uses the reference's 3 cm point rule).
    pub fn is_default(&self) -> bool {
        self.height_m == DEFAULT_HEIGHT_M && self.girth_scale == 1.0
    }

    /// Length multiplier `height_m / DEFAULT_HEIGHT_M`.
    pub fn length_scale(&self) -> f32 {
        self.height_m / DEFAULT_HEIGHT_M
    }

    /// The dimensions of a body of this shape (see the module docs for the scaling rule).
    pub fn dimensions(&self) -> Dimensions {
        Dimensions::default_body().scaled(self.length_scale(), self.girth_scale)
    }
}

/// Every size and skeleton offset of the body, metres. Offsets are bed-plane vectors of the
/// straight, unrotated body (x toward the person's right, y toward the feet) and are given for
/// the right side; the left side mirrors x.
#[derive(Clone, Debug, PartialEq)]
pub struct Dimensions {
    /// Upper arm radius, m (default 0.050).
    pub upper_arm_radius_m: f32,
    /// Upper arm length, shoulder to elbow, m (default 0.255).
    pub upper_arm_length_m: f32,
    /// Forearm radius, m (default 0.031).
    pub forearm_radius_m: f32,
    /// Forearm point-tube length from the elbow, m (default 0.225).
    pub forearm_length_m: f32,
    /// Elbow to wrist joint distance, m (default 0.225 + 0.031 / 2).
    pub elbow_to_wrist_m: f32,
    /// Hand sphere radius, m (default 0.0355).
    pub hand_radius_m: f32,
    /// Thigh radius, m (default 0.083).
    pub thigh_radius_m: f32,
    /// Thigh length, hip to knee, m (default 0.375).
    pub thigh_length_m: f32,
    /// Shin radius, m (default 0.060).
    pub shin_radius_m: f32,
    /// Shin length, knee to ankle, m (default 0.375).
    pub shin_length_m: f32,
    /// Foot radius, m (default 0.050).
    pub foot_radius_m: f32,
    /// Foot length, heel end to toe end of the foot axis, m (default 0.225).
    pub foot_length_m: f32,
    /// Waist radius, m (default 0.131).
    pub waist_radius_m: f32,
    /// Waist lateral length (point tube 0.8 x this), m (default 0.32).
    pub waist_length_m: f32,
    /// Chest radius, m (default 0.107).
    pub chest_radius_m: f32,
    /// Chest lateral length, m (default 0.28).
    pub chest_length_m: f32,
    /// Upper chest radius, m (default 0.122).
    pub upper_chest_radius_m: f32,
    /// Upper chest lateral length, m (default 0.32).
    pub upper_chest_length_m: f32,
    /// Hips (pelvis) capsule radius, m (default 0.125).
    pub hips_radius_m: f32,
    /// Shoulder ("pecs") capsule radius, m (default 0.065).
    pub shoulder_radius_m: f32,
    /// Neck capsule radius, m (default 0.052).
    pub neck_radius_m: f32,
    /// Head length along its axis (point tube length), m (default 0.152).
    pub head_length_m: f32,
    /// Head point-tube radius, m (default 0.152 / 1.8; scales with height, not girth).
    pub head_point_radius_m: f32,
    /// Head collision capsule radius, m (default 0.090; scales with height, not girth).
    pub head_collider_radius_m: f32,
    /// Head collision segment start and end along the head axis from the head joint, m
    /// (default 0.045, 0.075).
    pub head_collider_span_m: [f32; 2],
    /// Pelvis to waist joint, m (default (0, -0.013)).
    pub pelvis_to_waist_m: Vec2,
    /// Waist joint to chest joint, m (default (0, -0.10)).
    pub waist_to_chest_m: Vec2,
    /// Chest joint to upper-chest joint, m (default (0, -0.12)).
    pub chest_to_upper_chest_m: Vec2,
    /// Upper-chest joint to the right collar, m (default (0.075, -0.13)).
    pub upper_chest_to_collar_m: Vec2,
    /// Right collar to the right shoulder joint, m (default (0.095, -0.017)).
    pub collar_to_shoulder_m: Vec2,
    /// Upper-chest joint to the neck joint, m (default (0, -0.235)).
    pub upper_chest_to_neck_m: Vec2,
    /// Neck joint to head joint, m (default (0, -0.092)).
    pub neck_to_head_m: Vec2,
    /// Pelvis to the right hip joint, m (default (0.065, 0.075)).
    pub pelvis_to_hip_m: Vec2,
    /// Pelvis to the hips capsule centre, m (default (0, 0.06)).
    pub pelvis_to_hips_centre_m: Vec2,
    /// Waist joint to the waist capsule centre, m (default (0, -0.047)).
    pub waist_joint_to_centre_m: Vec2,
    /// Chest joint to the chest capsule centre, m (default (0, -0.057)).
    pub chest_joint_to_centre_m: Vec2,
    /// Upper-chest joint to the upper chest capsule centre, m (default (0, -0.047)).
    pub upper_chest_joint_to_centre_m: Vec2,
}

impl Dimensions {
    /// The default body (see the module docs for the source of every number).
    pub fn default_body() -> Dimensions {
        let forearm_radius_m = 0.031;
        let forearm_length_m = 0.225;
        let head_length_m = 0.152;
        Dimensions {
            upper_arm_radius_m: 0.050,
            upper_arm_length_m: 0.255,
            forearm_radius_m,
            forearm_length_m,
            // Wrist link offset forearm_length + forearm_radius / 2, docs/REFERENCE.md 2.2.
            elbow_to_wrist_m: forearm_length_m + forearm_radius_m / 2.0,
            hand_radius_m: 0.0355,
            thigh_radius_m: 0.083,
            thigh_length_m: 0.375,
            shin_radius_m: 0.060,
            shin_length_m: 0.375,
            foot_radius_m: 0.050,
            foot_length_m: 0.225,
            waist_radius_m: 0.131,
            waist_length_m: 0.32,
            chest_radius_m: 0.107,
            chest_length_m: 0.28,
            upper_chest_radius_m: 0.122,
            upper_chest_length_m: 0.32,
            hips_radius_m: 0.125,
            shoulder_radius_m: 0.065,
            neck_radius_m: 0.052,
            head_length_m,
            // docs/REFERENCE.md 3.1: head point radius = head_length / 1.8.
            head_point_radius_m: head_length_m / 1.8,
            head_collider_radius_m: 0.090,
            head_collider_span_m: [0.045, 0.075],
            pelvis_to_waist_m: Vec2::new(0.0, -0.013),
            waist_to_chest_m: Vec2::new(0.0, -0.10),
            chest_to_upper_chest_m: Vec2::new(0.0, -0.12),
            upper_chest_to_collar_m: Vec2::new(0.075, -0.13),
            collar_to_shoulder_m: Vec2::new(0.095, -0.017),
            upper_chest_to_neck_m: Vec2::new(0.0, -0.235),
            neck_to_head_m: Vec2::new(0.0, -0.092),
            pelvis_to_hip_m: Vec2::new(0.065, 0.075),
            pelvis_to_hips_centre_m: Vec2::new(0.0, 0.06),
            waist_joint_to_centre_m: Vec2::new(0.0, -0.047),
            chest_joint_to_centre_m: Vec2::new(0.0, -0.057),
            upper_chest_joint_to_centre_m: Vec2::new(0.0, -0.047),
        }
    }

    /// Lengths and offsets times `s`, radii times `g`. The wrist offset's radius term scales
    /// with `g`.
    fn scaled(&self, s: f32, g: f32) -> Dimensions {
        let d = self;
        Dimensions {
            upper_arm_radius_m: d.upper_arm_radius_m * g,
            upper_arm_length_m: d.upper_arm_length_m * s,
            forearm_radius_m: d.forearm_radius_m * g,
            forearm_length_m: d.forearm_length_m * s,
            elbow_to_wrist_m: d.forearm_length_m * s + d.forearm_radius_m * g / 2.0,
            hand_radius_m: d.hand_radius_m * g,
            thigh_radius_m: d.thigh_radius_m * g,
            thigh_length_m: d.thigh_length_m * s,
            shin_radius_m: d.shin_radius_m * g,
            shin_length_m: d.shin_length_m * s,
            foot_radius_m: d.foot_radius_m * g,
            foot_length_m: d.foot_length_m * s,
            waist_radius_m: d.waist_radius_m * g,
            waist_length_m: d.waist_length_m * s,
            chest_radius_m: d.chest_radius_m * g,
            chest_length_m: d.chest_length_m * s,
            upper_chest_radius_m: d.upper_chest_radius_m * g,
            upper_chest_length_m: d.upper_chest_length_m * s,
            hips_radius_m: d.hips_radius_m * g,
            shoulder_radius_m: d.shoulder_radius_m * g,
            neck_radius_m: d.neck_radius_m * g,
            head_length_m: d.head_length_m * s,
            // The head scales as a whole with its length, like the reference's head mesh
            // (uniform scale head_length / 0.152) and point radius (head_length / 1.8).
            head_point_radius_m: d.head_point_radius_m * s,
            head_collider_radius_m: d.head_collider_radius_m * s,
            head_collider_span_m: [d.head_collider_span_m[0] * s, d.head_collider_span_m[1] * s],
            pelvis_to_waist_m: d.pelvis_to_waist_m * s,
            waist_to_chest_m: d.waist_to_chest_m * s,
            chest_to_upper_chest_m: d.chest_to_upper_chest_m * s,
            upper_chest_to_collar_m: d.upper_chest_to_collar_m * s,
            collar_to_shoulder_m: d.collar_to_shoulder_m * s,
            upper_chest_to_neck_m: d.upper_chest_to_neck_m * s,
            neck_to_head_m: d.neck_to_head_m * s,
            pelvis_to_hip_m: d.pelvis_to_hip_m * s,
            pelvis_to_hips_centre_m: d.pelvis_to_hips_centre_m * s,
            waist_joint_to_centre_m: d.waist_joint_to_centre_m * s,
            chest_joint_to_centre_m: d.chest_joint_to_centre_m * s,
            upper_chest_joint_to_centre_m: d.upper_chest_joint_to_centre_m * s,
        }
    }

    /// Stature of the straight body: crown above the pelvis plus pelvis to sole
    /// (see the module docs), given the shape's length scale. Equals the shape's `height_m`.
    pub fn stature_m(&self, length_scale: f32) -> f32 {
        let head_joint_above_pelvis = -(self.pelvis_to_waist_m.y
            + self.waist_to_chest_m.y
            + self.chest_to_upper_chest_m.y
            + self.upper_chest_to_neck_m.y
            + self.neck_to_head_m.y);
        let crown =
            head_joint_above_pelvis + self.head_collider_span_m[1] + self.head_collider_radius_m;
        crown
            + self.pelvis_to_hip_m.y
            + self.thigh_length_m
            + self.shin_length_m
            + ANKLE_HEIGHT_M * length_scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn default_height_is_the_stature_of_the_default_dimensions() {
        let d = Dimensions::default_body();
        assert!((d.stature_m(1.0) - DEFAULT_HEIGHT_M).abs() < 1e-5);
        let tall = BodyShape {
            height_m: 1.85,
            girth_scale: 1.3,
        };
        assert!((tall.dimensions().stature_m(tall.length_scale()) - 1.85).abs() < 1e-4);
    }

    #[test]
    fn validate_rejects_out_of_range_height_and_girth() {
        assert!(BodyShape::default().validate().is_ok());
        for h in [1.5, 1.9, f32::NAN] {
            let err = BodyShape {
                height_m: h,
                girth_scale: 1.0,
            }
            .validate()
            .unwrap_err();
            assert_eq!(err.field, "height_m");
        }
        for g in [0.5, 1.5, f32::INFINITY] {
            let err = BodyShape {
                height_m: 1.7,
                girth_scale: g,
            }
            .validate()
            .unwrap_err();
            assert_eq!(err.field, "girth_scale");
        }
        assert!(
            BodyShape {
                height_m: 1.60,
                girth_scale: 0.8
            }
            .validate()
            .is_ok()
        );
        assert!(
            BodyShape {
                height_m: 1.85,
                girth_scale: 1.3
            }
            .validate()
            .is_ok()
        );
    }

    #[test]
    fn sampled_shapes_are_valid_and_deterministic() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let shapes: Vec<BodyShape> = (0..100).map(|_| BodyShape::sample(&mut rng)).collect();
        for s in &shapes {
            s.validate().unwrap();
            assert!((GIRTH_SAMPLE_RANGE.0..=GIRTH_SAMPLE_RANGE.1).contains(&s.girth_scale));
        }
        let again = BodyShape::sample(&mut ChaCha8Rng::seed_from_u64(11));
        assert_eq!(again, shapes[0]);
        assert_ne!(shapes[0], shapes[1]);
    }

    #[test]
    fn scaling_multiplies_lengths_by_height_and_radii_by_girth() {
        let base = Dimensions::default_body();
        let shape = BodyShape {
            height_m: 1.8,
            girth_scale: 1.2,
        };
        let d = shape.dimensions();
        let s = 1.8 / DEFAULT_HEIGHT_M;
        assert!((d.thigh_length_m - base.thigh_length_m * s).abs() < 1e-6);
        assert!((d.pelvis_to_hip_m.x - base.pelvis_to_hip_m.x * s).abs() < 1e-6);
        assert!((d.thigh_radius_m - base.thigh_radius_m * 1.2).abs() < 1e-6);
        assert!((d.head_point_radius_m - base.head_point_radius_m * s).abs() < 1e-6);
        assert_eq!(BodyShape::default().dimensions(), base);
        assert!(BodyShape::default().is_default());
        assert!(!shape.is_default());
    }
}
