//! The 12-number observation a policy sees (docs/REFERENCE.md section 8).
//!
//! Order: right knee, left knee, right elbow, left elbow; for each `(x, y, yaw)`. Positions are joint centres in
//! the bed frame, metres. Yaw is the heading of the shin (knee to ankle) or forearm (elbow to wrist) in the bed plane
//! plus 90 degrees, wrapped to (-pi, pi], which equals the reference's link-frame yaw for these supine links. Raw
//! radians, no normalisation, with the reference's wrap-around near +-pi kept as is.

use human::{Body, Joint, limb_yaw_rad};
use serde::{Deserialize, Serialize};

/// Number of observation components.
pub const OBSERVATION_LEN: usize = 12;

/// Names of the observation components, in order.
pub const OBSERVATION_NAMES: [&str; OBSERVATION_LEN] = [
    "right_knee_x_m",
    "right_knee_y_m",
    "right_shin_yaw_rad",
    "left_knee_x_m",
    "left_knee_y_m",
    "left_shin_yaw_rad",
    "right_elbow_x_m",
    "right_elbow_y_m",
    "right_forearm_yaw_rad",
    "left_elbow_x_m",
    "left_elbow_y_m",
    "left_forearm_yaw_rad",
];

/// The pose observation of a settled body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Observation(pub [f32; OBSERVATION_LEN]);

impl Observation {
    /// Observes a settled body.
    pub fn of(body: &Body) -> Observation {
        let mut o = [0.0f32; OBSERVATION_LEN];
        let limbs = [
            (Joint::RightKnee, Joint::RightAnkle),
            (Joint::LeftKnee, Joint::LeftAnkle),
            (Joint::RightElbow, Joint::RightWrist),
            (Joint::LeftElbow, Joint::LeftWrist),
        ];
        for (k, (proximal, distal)) in limbs.into_iter().enumerate() {
            let p = body.joint(proximal);
            let d = body.joint(distal);
            o[3 * k] = p.x;
            o[3 * k + 1] = p.y;
            o[3 * k + 2] = limb_yaw_rad(p, d);
        }
        Observation(o)
    }

    /// The components as a slice.
    pub fn as_slice(&self) -> &[f32] {
        &self.0
    }
}
