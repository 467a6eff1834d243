//! The 47 revolute joints of the reference body, the nominal pose and the random pose.
//!
//! The joint table is docs/REFERENCE.md section 2.2 (names, axes, limits in degrees, parents in
//! PyBullet's depth-first link order). Axes are in the *body* frame of the standing model:
//! body x = the person's left, body y = backward, body z = up. Lying supine in the bed frame
//! (docs/REFERENCE.md section 1.3) body x maps to bed -x, body y to bed -z and body z to bed -y, so
//!
//! * a [`JointAxis::BodyY`] rotation turns its subtree **in the bed plane** (about the vertical);
//!   a positive angle turns it clockwise seen from above (bed heading decreases by the angle),
//!   which is why `+20 deg` on `right_shoulder_x` swings the right arm toward +x;
//! * [`JointAxis::BodyX`] rotations (flexion: knees, elbows, hip/shoulder flexion, nodding,
//!   bending forward) lift segments off the mattress;
//! * [`JointAxis::BodyZ`] rotations are twists about the long axis of the body or of a limb.
//!
//! What each angle does to the settled layout is given per joint by
//! [`RevoluteJoint::effect`]; see [`crate::body`] for the settle itself.
//!
//! The random pose (docs/REFERENCE.md section 2.5 step 4): every one of the 47 angles gets an
//! independent `U(-noise, +noise)` rad offset from the nominal pose, drawn in joint-index order,
//! then is clamped to the joint's limits, so knees and elbows (which start at a limit) only flex
//! by `0..noise`.

use std::f32::consts::PI;

use rand::RngExt;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{ConfigError, check_range};

/// Number of revolute joints in the reference body.
pub const N_JOINTS: usize = 47;

/// Axis of a revolute joint in the standing body frame (x = left, y = backward, z = up).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum JointAxis {
    /// Lateral axis: flexion and extension. Lifts segments off the bed when supine.
    BodyX,
    /// Front-back axis: abduction and side bending. Vertical when supine, so it turns
    /// segments within the bed plane.
    BodyY,
    /// Longitudinal axis: twist about the body's or the limb's own long axis.
    BodyZ,
}

/// What a joint angle does to the kinematically settled body ([`crate::Body::settle`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LayoutEffect {
    /// Turns the joint's subtree about the vertical through the joint (bed heading changes by
    /// minus the angle). The settle keeps the angle unless it must clamp it to keep the body
    /// on the mattress and the limbs out of the torso.
    InPlane,
    /// Turns the head about its own long axis: only the phase of the head's point rings
    /// changes, the head tube does not move.
    HeadTurn,
    /// Would lift a segment off the mattress (or twist a segment whose flexion is flattened):
    /// the settle lays the segment flat, so the angle has no effect and is reported as 0 in
    /// [`crate::Body::settled_pose`].
    Flattened,
}

/// One revolute joint of the reference body (docs/REFERENCE.md section 2.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RevoluteJoint {
    /// The reference's joint name, e.g. `"right_shoulder_x"` (note: the `*_shoulder_x` joints turn
    /// about body y and the `*_shoulder_y` joints about body x, as in the reference).
    pub name: &'static str,
    /// Index of the parent joint, `None` for children of the pelvis base.
    pub parent: Option<usize>,
    /// Rotation axis in the standing body frame.
    pub axis: JointAxis,
    /// Lower limit, degrees.
    pub lower_deg: f32,
    /// Upper limit, degrees.
    pub upper_deg: f32,
    /// What the angle does to the settled layout.
    pub effect: LayoutEffect,
}

impl RevoluteJoint {
    /// Lower limit, radians.
    pub fn lower_rad(&self) -> f32 {
        self.lower_deg.to_radians()
    }

    /// Upper limit, radians.
    pub fn upper_rad(&self) -> f32 {
        self.upper_deg.to_radians()
    }

    /// `angle_rad` clamped to the joint limits.
    pub fn clamp_rad(&self, angle_rad: f32) -> f32 {
        angle_rad.clamp(self.lower_rad(), self.upper_rad())
    }
}

const fn joint(
    name: &'static str,
    parent: Option<usize>,
    axis: JointAxis,
    lower_deg: f32,
    upper_deg: f32,
    effect: LayoutEffect,
) -> RevoluteJoint {
    RevoluteJoint {
        name,
        parent,
        axis,
        lower_deg,
        upper_deg,
        effect,
    }
}

use JointAxis::{BodyX as X, BodyY as Y, BodyZ as Z};
use LayoutEffect::{Flattened as Flat, HeadTurn, InPlane as Plane};

/// The 47 joints in the reference's (depth-first) index order, docs/REFERENCE.md section 2.2.
pub const JOINTS: [RevoluteJoint; N_JOINTS] = [
    joint("waist_x", None, X, -30.0, 75.0, Flat),
    joint("waist_y", Some(0), Y, -30.0, 30.0, Plane),
    joint("waist_z", Some(1), Z, -30.0, 30.0, Flat),
    joint("chest_x", Some(2), X, -30.0, 30.0, Flat),
    joint("chest_y", Some(3), Y, -30.0, 30.0, Plane),
    joint("chest_z", Some(4), Z, -30.0, 30.0, Flat),
    joint("upper_chest_x", Some(5), X, -30.0, 30.0, Flat),
    joint("upper_chest_y", Some(6), Y, -30.0, 30.0, Plane),
    joint("upper_chest_z", Some(7), Z, -30.0, 30.0, Flat),
    joint("right_pecs_x", Some(8), X, -20.0, 20.0, Flat),
    joint("right_pecs_y", Some(9), Y, -20.0, 20.0, Plane),
    joint("right_pecs_z", Some(10), Z, -20.0, 20.0, Flat),
    joint("right_shoulder_x", Some(11), Y, 5.0, 198.0, Plane),
    joint("right_shoulder_y", Some(12), X, -188.0, 61.0, Flat),
    joint("right_shoulder_z", Some(13), Z, -90.0, 90.0, Flat),
    joint("right_elbow", Some(14), X, -128.0, 0.0, Flat),
    joint("right_forearm", Some(15), Z, -90.0, 90.0, Flat),
    joint("right_wrist_x", Some(16), X, -81.0, 90.0, Flat),
    joint("right_wrist_y", Some(17), Y, -27.0, 47.0, Plane),
    joint("left_pecs_x", Some(8), X, -20.0, 20.0, Flat),
    joint("left_pecs_y", Some(19), Y, -20.0, 20.0, Plane),
    joint("left_pecs_z", Some(20), Z, -20.0, 20.0, Flat),
    joint("left_shoulder_x", Some(21), Y, -198.0, -5.0, Plane),
    joint("left_shoulder_y", Some(22), X, -188.0, 61.0, Flat),
    joint("left_shoulder_z", Some(23), Z, -90.0, 90.0, Flat),
    joint("left_elbow", Some(24), X, -128.0, 0.0, Flat),
    joint("left_forearm", Some(25), Z, -90.0, 90.0, Flat),
    joint("left_wrist_x", Some(26), X, -81.0, 90.0, Flat),
    joint("left_wrist_y", Some(27), Y, -47.0, 27.0, Plane),
    joint("neck", Some(8), X, -10.0, 20.0, Flat),
    joint("head_x", Some(29), X, -50.0, 50.0, Flat),
    joint("head_y", Some(30), Y, -34.0, 34.0, Plane),
    joint("head_z", Some(31), Z, -70.0, 70.0, HeadTurn),
    joint("right_hip_x", None, X, -127.0, 30.0, Flat),
    joint("right_hip_y", Some(33), Y, -40.0, 45.0, Plane),
    joint("right_hip_z", Some(34), Z, -45.0, 40.0, Flat),
    joint("right_knee", Some(35), X, 0.0, 130.0, Flat),
    joint("right_ankle_x", Some(36), X, -35.0, 38.0, Flat),
    // The foot points straight up when supine, so a body-y turn is a twist about the
    // upright foot's own axis: no effect on the layout.
    joint("right_ankle_y", Some(37), Y, -23.0, 24.0, Flat),
    joint("right_ankle_z", Some(38), Z, -43.0, 35.0, Flat),
    joint("left_hip_x", None, X, -127.0, 30.0, Flat),
    joint("left_hip_y", Some(40), Y, -45.0, 40.0, Plane),
    joint("left_hip_z", Some(41), Z, -40.0, 45.0, Flat),
    joint("left_knee", Some(42), X, 0.0, 130.0, Flat),
    joint("left_ankle_x", Some(43), X, -35.0, 38.0, Flat),
    joint("left_ankle_y", Some(44), Y, -24.0, 23.0, Flat),
    joint("left_ankle_z", Some(45), Z, -35.0, 43.0, Flat),
];

/// Named indices into [`JOINTS`] and [`Pose::joint_angles_rad`] for the joints the settle uses.
pub mod joint_index {
    /// Side bend of the waist in the bed plane.
    pub const WAIST_Y: usize = 1;
    /// Side bend of the chest in the bed plane.
    pub const CHEST_Y: usize = 4;
    /// Side bend of the upper chest in the bed plane.
    pub const UPPER_CHEST_Y: usize = 7;
    /// Right collar turn in the bed plane (moves the right shoulder joint).
    pub const RIGHT_PECS_Y: usize = 10;
    /// Right shoulder abduction (about body y).
    pub const RIGHT_SHOULDER_X: usize = 12;
    /// Right elbow flexion.
    pub const RIGHT_ELBOW: usize = 15;
    /// Right wrist deviation in the bed plane.
    pub const RIGHT_WRIST_Y: usize = 18;
    /// Left collar turn in the bed plane.
    pub const LEFT_PECS_Y: usize = 20;
    /// Left shoulder abduction (about body y; negative abducts).
    pub const LEFT_SHOULDER_X: usize = 22;
    /// Left elbow flexion.
    pub const LEFT_ELBOW: usize = 25;
    /// Left wrist deviation in the bed plane.
    pub const LEFT_WRIST_Y: usize = 28;
    /// Head side tilt in the bed plane.
    pub const HEAD_Y: usize = 31;
    /// Head turn about its own long axis.
    pub const HEAD_Z: usize = 32;
    /// Right hip abduction (about body y).
    pub const RIGHT_HIP_Y: usize = 34;
    /// Right knee flexion.
    pub const RIGHT_KNEE: usize = 36;
    /// Left hip abduction (about body y; negative abducts).
    pub const LEFT_HIP_Y: usize = 41;
    /// Left knee flexion.
    pub const LEFT_KNEE: usize = 43;
}

/// Index of the joint called `name` (the reference's name, e.g. `"right_knee"`).
pub fn joint_index_of(name: &str) -> Option<usize> {
    JOINTS.iter().position(|j| j.name == name)
}

/// How the initial pose is made and where the body lies (docs/REFERENCE.md section 2.5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseConfig {
    /// Half-width of the uniform noise added to every joint angle, radians. Default 0.2.
    pub joint_noise_rad: f32,
    /// Nominal shoulder abduction (idx 12 +, idx 22 -), degrees, within 5..=90. Default 20.
    pub shoulder_abduction_deg: f32,
    /// Nominal hip abduction (idx 34 +, idx 41 -), degrees, within 0..=40. Default 10.
    pub hip_abduction_deg: f32,
    /// Height of the mattress top the body lies on, metres. Default 0.58.
    pub mattress_top_z_m: f32,
    /// Bed-frame (x, y) of the pelvis, metres. Default (0, -0.2).
    pub pelvis_xy_m: [f32; 2],
    /// Half extents (x, y) of the mattress top, centred on the bed origin, metres; the settle
    /// keeps every capsule inside. Default (0.44, 1.05).
    pub mattress_half_extents_xy_m: [f32; 2],
}

impl Default for PoseConfig {
    fn default() -> PoseConfig {
        PoseConfig {
            // docs/REFERENCE.md 2.5 step 4: U(-0.2, +0.2) rad on all 47 joints.
            joint_noise_rad: 0.2,
            // docs/REFERENCE.md 2.5 step 2.
            shoulder_abduction_deg: 20.0,
            hip_abduction_deg: 10.0,
            // Mattress top surface, docs/REFERENCE.md 1.2.
            mattress_top_z_m: 0.58,
            // Pelvis base position, docs/REFERENCE.md 2.5 step 3.
            pelvis_xy_m: [0.0, -0.2],
            // Mattress box x in [-0.44, 0.44], y in [-1.05, 1.05], docs/REFERENCE.md 1.2.
            mattress_half_extents_xy_m: [0.44, 1.05],
        }
    }
}

impl PoseConfig {
    /// Rejects non-finite values, negative noise, abduction outside the modelled range and a
    /// pelvis off the mattress.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_range("joint_noise_rad", self.joint_noise_rad, 0.0, PI, "rad")?;
        check_range(
            "shoulder_abduction_deg",
            self.shoulder_abduction_deg,
            5.0,
            90.0,
            "deg",
        )?;
        check_range(
            "hip_abduction_deg",
            self.hip_abduction_deg,
            0.0,
            40.0,
            "deg",
        )?;
        check_range("mattress_top_z_m", self.mattress_top_z_m, 0.0, 10.0, "m")?;
        let [hx, hy] = self.mattress_half_extents_xy_m;
        for h in [hx, hy] {
            if !h.is_finite() || h <= 0.2 {
                return Err(ConfigError::new(
                    "mattress_half_extents_xy_m",
                    format!("must be finite and above 0.2 m, got ({hx}, {hy})"),
                ));
            }
        }
        let [px, py] = self.pelvis_xy_m;
        if !px.is_finite() || !py.is_finite() || px.abs() >= hx || py.abs() >= hy {
            return Err(ConfigError::new(
                "pelvis_xy_m",
                format!("must be finite and on the mattress, got ({px}, {py})"),
            ));
        }
        Ok(())
    }
}

/// The 47 joint angles of the body, in [`JOINTS`] order, radians.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// Joint angles, radians, in [`JOINTS`] order.
    pub joint_angles_rad: [f32; N_JOINTS],
}

impl Pose {
    /// The nominal pose: all joints at 0 except shoulder abduction (idx 12 `+a`, idx 22 `-a`) and
    /// hip abduction (idx 34 `+h`, idx 41 `-h`), each clamped to its limits
    /// (docs/REFERENCE.md 2.5 step 2).
    pub fn nominal(cfg: &PoseConfig) -> Pose {
        let mut angles = [0.0; N_JOINTS];
        let a = cfg.shoulder_abduction_deg.to_radians();
        let h = cfg.hip_abduction_deg.to_radians();
        angles[joint_index::RIGHT_SHOULDER_X] = a;
        angles[joint_index::LEFT_SHOULDER_X] = -a;
        angles[joint_index::RIGHT_HIP_Y] = h;
        angles[joint_index::LEFT_HIP_Y] = -h;
        for (angle, j) in angles.iter_mut().zip(JOINTS.iter()) {
            *angle = j.clamp_rad(*angle);
        }
        Pose {
            joint_angles_rad: angles,
        }
    }

    /// The random pose: the nominal pose plus an independent `U(-noise, +noise)` offset on every
    /// joint (drawn in joint-index order, exactly one `f32` draw per joint whatever the noise),
    /// each result clamped to the joint's limits (docs/REFERENCE.md 2.5 step 4).
    pub fn sample(cfg: &PoseConfig, rng: &mut impl rand::Rng) -> Pose {
        let mut pose = Pose::nominal(cfg);
        for (angle, j) in pose.joint_angles_rad.iter_mut().zip(JOINTS.iter()) {
            // u in [0, 1) maps to an offset in [-noise, +noise).
            let u: f32 = rng.random();
            *angle = j.clamp_rad(*angle + cfg.joint_noise_rad * (2.0 * u - 1.0));
        }
        pose
    }

    /// The angle of joint `idx`, radians.
    pub fn angle_rad(&self, idx: usize) -> f32 {
        self.joint_angles_rad[idx]
    }

    /// Whether every angle is finite and within its joint's limits (with `tolerance_rad` slack).
    pub fn within_limits(&self, tolerance_rad: f32) -> bool {
        self.joint_angles_rad
            .iter()
            .zip(JOINTS.iter())
            .all(|(a, j)| {
                a.is_finite()
                    && *a >= j.lower_rad() - tolerance_rad
                    && *a <= j.upper_rad() + tolerance_rad
            })
    }

    /// Rejects non-finite angles and angles outside their joint's limits (1e-5 rad slack).
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (a, j) in self.joint_angles_rad.iter().zip(JOINTS.iter()) {
            if !a.is_finite() || *a < j.lower_rad() - 1e-5 || *a > j.upper_rad() + 1e-5 {
                return Err(ConfigError::new(
                    "joint_angles_rad",
                    format!(
                        "joint {} must be finite and within {}..={} deg, got {} rad",
                        j.name, j.lower_deg, j.upper_deg, a
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl Serialize for Pose {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        // serde implements arrays only up to 32 elements, so go through a slice.
        self.joint_angles_rad[..].serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for Pose {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Pose, D::Error> {
        let angles = Vec::<f32>::deserialize(deserializer)?;
        let joint_angles_rad: [f32; N_JOINTS] = angles.try_into().map_err(|v: Vec<f32>| {
            serde::de::Error::custom(format!("expected {N_JOINTS} joint angles, got {}", v.len()))
        })?;
        Ok(Pose { joint_angles_rad })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn joint_table_is_depth_first_with_named_indices() {
        for (i, j) in JOINTS.iter().enumerate() {
            if let Some(p) = j.parent {
                assert!(p < i, "{} has parent {p}", j.name);
            }
            assert!(j.lower_deg < j.upper_deg, "{}", j.name);
            assert_eq!(joint_index_of(j.name), Some(i));
        }
        use joint_index::*;
        assert_eq!(JOINTS[RIGHT_SHOULDER_X].name, "right_shoulder_x");
        assert_eq!(JOINTS[RIGHT_SHOULDER_X].axis, JointAxis::BodyY);
        assert_eq!(JOINTS[LEFT_SHOULDER_X].name, "left_shoulder_x");
        assert_eq!(JOINTS[RIGHT_HIP_Y].name, "right_hip_y");
        assert_eq!(JOINTS[LEFT_HIP_Y].name, "left_hip_y");
        assert_eq!(JOINTS[RIGHT_KNEE].name, "right_knee");
        assert_eq!(JOINTS[LEFT_ELBOW].name, "left_elbow");
        assert_eq!(JOINTS[HEAD_Z].name, "head_z");
        assert_eq!(JOINTS[WAIST_Y].name, "waist_y");
        // Roots: waist, both hips.
        let roots: Vec<usize> = (0..N_JOINTS)
            .filter(|&i| JOINTS[i].parent.is_none())
            .collect();
        assert_eq!(roots, [0, 33, 40]);
    }

    #[test]
    fn nominal_pose_sets_the_four_abduction_joints() {
        let pose = Pose::nominal(&PoseConfig::default());
        for (i, a) in pose.joint_angles_rad.iter().enumerate() {
            let expected = match i {
                12 => 20f32.to_radians(),
                22 => -20f32.to_radians(),
                34 => 10f32.to_radians(),
                41 => -10f32.to_radians(),
                _ => 0.0,
            };
            assert_eq!(*a, expected, "joint {i}");
        }
        assert!(pose.within_limits(0.0));
    }

    #[test]
    fn sampled_angles_respect_limits_and_noise() {
        let cfg = PoseConfig::default();
        let nominal = Pose::nominal(&cfg);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut knee_flexed = false;
        for _ in 0..200 {
            let pose = Pose::sample(&cfg, &mut rng);
            assert!(pose.within_limits(0.0));
            pose.validate().unwrap();
            for i in 0..N_JOINTS {
                let d = pose.joint_angles_rad[i] - nominal.joint_angles_rad[i];
                assert!(d.abs() <= cfg.joint_noise_rad + 1e-6);
            }
            // Knees flex only (0..0.2), elbows only (-0.2..0).
            let k = pose.angle_rad(joint_index::RIGHT_KNEE);
            assert!((0.0..=0.2).contains(&k));
            knee_flexed |= k > 0.1;
            let e = pose.angle_rad(joint_index::LEFT_ELBOW);
            assert!((-0.2..=0.0).contains(&e));
        }
        assert!(knee_flexed);
    }

    #[test]
    fn sampling_is_deterministic_per_seed() {
        let cfg = PoseConfig::default();
        let a = Pose::sample(&cfg, &mut ChaCha8Rng::seed_from_u64(3));
        let b = Pose::sample(&cfg, &mut ChaCha8Rng::seed_from_u64(3));
        let c = Pose::sample(&cfg, &mut ChaCha8Rng::seed_from_u64(4));
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn zero_noise_gives_the_nominal_pose() {
        let cfg = PoseConfig {
            joint_noise_rad: 0.0,
            ..PoseConfig::default()
        };
        let pose = Pose::sample(&cfg, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(pose, Pose::nominal(&cfg));
    }

    #[test]
    fn validate_rejects_nonsense() {
        assert!(PoseConfig::default().validate().is_ok());
        let bad = [
            PoseConfig {
                joint_noise_rad: -0.1,
                ..PoseConfig::default()
            },
            PoseConfig {
                joint_noise_rad: f32::NAN,
                ..PoseConfig::default()
            },
            PoseConfig {
                shoulder_abduction_deg: 120.0,
                ..PoseConfig::default()
            },
            PoseConfig {
                pelvis_xy_m: [0.5, 0.0],
                ..PoseConfig::default()
            },
            PoseConfig {
                mattress_half_extents_xy_m: [0.0, 1.0],
                ..PoseConfig::default()
            },
        ];
        let fields = [
            "joint_noise_rad",
            "joint_noise_rad",
            "shoulder_abduction_deg",
            "pelvis_xy_m",
            "mattress_half_extents_xy_m",
        ];
        for (cfg, field) in bad.iter().zip(fields) {
            let err = cfg.validate().unwrap_err();
            assert_eq!(err.field, field);
            assert!(err.to_string().starts_with(field));
        }
        let mut pose = Pose::nominal(&PoseConfig::default());
        pose.joint_angles_rad[36] = -0.5;
        assert!(
            pose.validate()
                .unwrap_err()
                .to_string()
                .contains("right_knee")
        );
    }

    #[test]
    fn pose_config_and_pose_serde_round_trip() {
        let cfg = PoseConfig::default();
        let text = serde_json::to_string(&cfg).unwrap();
        assert_eq!(serde_json::from_str::<PoseConfig>(&text).unwrap(), cfg);
        assert!(serde_json::from_str::<PoseConfig>("{\"noise\": 1}").is_err());
        let partial: PoseConfig = serde_json::from_str("{\"joint_noise_rad\": 0.1}").unwrap();
        assert_eq!(partial.hip_abduction_deg, 10.0);
        let pose = Pose::sample(&cfg, &mut ChaCha8Rng::seed_from_u64(9));
        let text = serde_json::to_string(&pose).unwrap();
        assert_eq!(serde_json::from_str::<Pose>(&text).unwrap(), pose);
        assert!(serde_json::from_str::<Pose>("[0.0, 1.0]").is_err());
    }
}
