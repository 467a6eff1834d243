//! The capsule body of bedding: a supine 50th-percentile female lying on the mattress, made of
//! capsules, with the reference's body points and targets.
//!
//! This crate owns the human side of the task (docs/REFERENCE.md sections 2-4 and 8): the 20
//! [`Part`]s (16 carry points, hips, shoulders and neck only collide), the 47 revolute
//! [`JOINTS`] with the nominal and random [`Pose`], a kinematic settle ([`Body::settle`]) that
//! lays the posed skeleton onto the mattress, the [`BodyShape`] used for the vary-body
//! generalisation, the 1775 [`BodyPoints`] and the 16 [`Target`]s. It knows nothing of cloth.
//!
//! Main types:
//! - [`Part`], [`Target`], [`PointClass`]: what the points are and how they count;
//! - [`PoseConfig`], [`Pose`], [`JOINTS`]: the reference joint table and pose sampling;
//! - [`BodyShape`], [`Dimensions`]: sizes (module [`shape`] documents every number);
//! - [`Body`], [`Joint`]: the settled capsules and joint centres (module [`body`] documents the
//!   settle and which angles move the layout);
//! - [`BodyPoints`]: the coverage probes (module [`points`] documents the rule);
//! - [`limb_yaw_rad`]: the observation's yaw formula.
//!
//! Frame: SI units, z up, the bed centre at x = y = 0, head toward -y, feet toward +y, the
//! person's right toward +x, mattress top at z = 0.58 by default.
//!
//! ```
//! use human::{Body, BodyShape, Joint, Part, Pose, PoseConfig, Target, PointClass};
//! use rand::SeedableRng;
//!
//! let cfg = PoseConfig::default();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let pose = Pose::sample(&cfg, &mut rng);
//! let body = Body::settle(&BodyShape::default(), &pose, &cfg);
//! let points = body.points();
//! assert_eq!(points.len(), 1775);
//! assert_eq!(points.count(Part::Head), 85);
//! let classes = points.classify(Target::RightLowerLeg);
//! assert_eq!(classes.iter().filter(|c| **c == PointClass::Target).count(), 214);
//! let knee = body.joint(Joint::RightKnee);
//! assert!(knee.x > 0.0 && knee.y > 0.0); // right side, toward the feet
//! ```
//!
//! Invariants:
//! - knows nothing of cloth, beds beyond the mattress rectangle and top height, or rewards;
//! - randomness only from a `&mut impl rand::Rng` passed in; same inputs give bit-identical
//!   bodies and points; no I/O, no printing.

#![forbid(unsafe_code)]

pub mod body;
mod error;
mod geometry;
mod part;
pub mod points;
pub mod pose;
pub mod shape;
mod target;

pub use body::{Body, Joint};
pub use error::ConfigError;
pub use geometry::limb_yaw_rad;
pub use part::Part;
pub use points::{BodyPoints, PointGrid};
pub use pose::{
    JOINTS, JointAxis, LayoutEffect, N_JOINTS, Pose, PoseConfig, RevoluteJoint, joint_index,
    joint_index_of,
};
pub use shape::{BodyShape, DEFAULT_HEIGHT_M, Dimensions};
pub use target::{ParseTargetError, PointClass, Target};
