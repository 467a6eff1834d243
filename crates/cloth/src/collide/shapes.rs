//! The collider shapes of a [`CollisionWorld`](super::CollisionWorld) besides the capsules: axis-aligned boxes,
//! half-spaces, and the gripper sphere's motion over one substep.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Axis-aligned box collider (the mattress). All six faces collide.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxCollider {
    /// Lower corner in m.
    pub min: Vec3,
    /// Upper corner in m.
    pub max: Vec3,
}

/// A solid half-space `{p : normal . p < offset_m}` (the floor, or an incline in tests).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Outward unit normal (pointing out of the solid).
    pub normal: Vec3,
    /// Signed distance of the surface from the origin along `normal`, in m.
    pub offset_m: f32,
}

impl Plane {
    /// The plane through `point` with outward normal `normal` (normalised here).
    ///
    /// # Panics
    /// If `normal` has zero or non-finite length.
    pub fn new(normal: Vec3, point: Vec3) -> Plane {
        let n = normal
            .try_normalize()
            .expect("plane normal must be finite and non-zero");
        Plane {
            normal: n,
            offset_m: n.dot(point),
        }
    }

    /// The horizontal plane z = `z_m` with the solid below.
    pub fn floor(z_m: f32) -> Plane {
        Plane {
            normal: Vec3::Z,
            offset_m: z_m,
        }
    }
}

/// The gripper sphere's motion during one substep, for [`CollisionWorld::resolve_all`](super::CollisionWorld::resolve_all).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SphereMotion {
    /// Centre at the substep start, m.
    pub(crate) centre_prev: Vec3,
    /// Centre at the substep end, m.
    pub(crate) centre: Vec3,
    /// Radius, m.
    pub(crate) radius_m: f32,
}
