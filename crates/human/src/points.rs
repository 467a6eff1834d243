//! Body points: the coverage probes on the settled body (docs/REFERENCE.md sections 3.1-3.3).
//!
//! # Generation rule
//!
//! * Tubes (forearms, upper arms, feet, shins, thighs, waist, chest, upper chest, head): for a
//!   tube of length `L` and radius `r` starting at `start` along the unit `axis`, there are
//!   `n = floor(L / 0.03)` rings at `k L / (n + 1)`, `k = 1..n`, from the start (no points on the
//!   ends or caps), each of `m = floor(2 pi r / 0.03)` points at angles `j * 0.03 / r`
//!   (`j = 0..m`), i.e. at an arc spacing of exactly 3 cm, so the ring does not close.
//!   The point at angle `a` is `start + axis s + r (cos a u + sin a (axis x u))`, `u` = the
//!   frame's zero direction.
//!   - Limbs: the tube is the collision capsule's axis from the proximal joint, so the points
//!     lie on the capsule surface; `u` = world up projected off the axis (angle 0 points up, as
//!     in the reference), angles increase toward the person's right for a limb pointing to the
//!     feet. Lengths: forearm 0.225, upper arm 0.255, shin 0.375, thigh 0.375 (the reference's
//!     part lengths).
//!   - Feet: the tube runs straight up from the heel end of the foot capsule; `u` points back
//!     along the leg (toward the head), which is where the reference's rotated foot frame puts
//!     angle 0.
//!   - Head: from the head joint toward the crown, `L = head_length`, `r = head_length / 1.8`,
//!     `u` straight down (the reference's local +y), turned about the axis by `head_z`.
//!   - Torso (waist, chest, upper chest): a lateral tube (along the part's rotated lateral axis)
//!     of length `0.8 L` centred on the midline at the part's centre, radius = the part's radius,
//!     coaxial with the collision capsule, `u` = up; the rings are in the plane across the body.
//!     This drops the reference's hand-tuned world offsets (x -0.15, y -0.03..-0.06,
//!     z 0..0.025 m) and Euler corrections, including the chest's 22.5 deg in-plane twist
//!     (docs/REFERENCE.md 13 item 12): they were tuned to put the points of its particular link
//!     frames back onto its torso, which ours need not, and the twist is almost certainly a bug.
//!     Because the tube (0.8 L) is longer than the collision cylinder (L - 2r), its outer rings
//!     lie beyond the capsule's caps, off its surface (as in the reference); every torso point is
//!     still at or above the mattress top.
//! * Hands: 20 points on the hand sphere by the golden-angle spiral: for `i = 0..20`,
//!   `h = 1 - 2 i / 19`, ring radius `sqrt(1 - h^2)`, angle `i pi (3 - sqrt 5)`, local point
//!   `r (ring cos, h, ring sin)`, with local x = the person's left of the hand axis, local y =
//!   down, local z = back toward the wrist (the reference hand link's axes when supine).
//!
//! # Varied shapes (docs/REFERENCE.md 3.3, commit d425b3c)
//!
//! For any shape other than the default one, each tube keeps the default body's ring count and
//! points per ring (so the total stays 1775), spread evenly over the new length (`k L / (n + 1)`)
//! and over the full circle (angle step `2 pi / m`, so these rings close).

use std::f32::consts::{PI, TAU};

use glam::Vec3;

use crate::part::Part;
use crate::shape::{BodyShape, Dimensions};
use crate::target::{PointClass, Target};

/// Ring and arc spacing of the reference's point rule, metres.
pub const POINT_SPACING_M: f32 = 0.03;

/// Number of points on each hand sphere.
pub const HAND_POINTS: usize = 20;

/// The body points of a settled body, as a structure of arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyPoints {
    /// Point positions, bed frame, metres.
    pub positions: Vec<Vec3>,
    /// The part each point belongs to (same length as `positions`), grouped by part in
    /// [`Part::POINT_PARTS`] order.
    pub parts: Vec<Part>,
}

impl BodyPoints {
    /// Number of points on `part`.
    pub fn count(&self, part: Part) -> usize {
        self.parts.iter().filter(|p| **p == part).count()
    }

    /// Total number of points.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The class of every point for `target`, in point order.
    pub fn classify(&self, target: Target) -> Vec<PointClass> {
        self.parts.iter().map(|p| target.classify(*p)).collect()
    }

    /// Number of points of class `class` for `target`.
    pub fn count_class(&self, target: Target, class: PointClass) -> usize {
        self.parts
            .iter()
            .filter(|p| target.classify(**p) == class)
            .count()
    }
}

/// Rings along and points around a tube part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PointGrid {
    /// Number of rings along the tube.
    pub rings: usize,
    /// Number of points on each ring.
    pub points_per_ring: usize,
}

/// Length and radius of the point tube of `part`, metres (`None` for hands and collision-only
/// parts).
pub fn point_tube_size(part: Part, d: &Dimensions) -> Option<(f32, f32)> {
    use Part::*;
    Some(match part {
        RightForearm | LeftForearm => (d.forearm_length_m, d.forearm_radius_m),
        RightUpperArm | LeftUpperArm => (d.upper_arm_length_m, d.upper_arm_radius_m),
        RightFoot | LeftFoot => (d.foot_length_m, d.foot_radius_m),
        RightShin | LeftShin => (d.shin_length_m, d.shin_radius_m),
        RightThigh | LeftThigh => (d.thigh_length_m, d.thigh_radius_m),
        // Torso point tubes are 0.8 x the part length (docs/REFERENCE.md 3.1 table).
        Waist => (0.8 * d.waist_length_m, d.waist_radius_m),
        Chest => (0.8 * d.chest_length_m, d.chest_radius_m),
        UpperChest => (0.8 * d.upper_chest_length_m, d.upper_chest_radius_m),
        Head => (d.head_length_m, d.head_point_radius_m),
        RightHand | LeftHand | Hips | RightShoulder | LeftShoulder | Neck => return None,
    })
}

/// The 3 cm rule: `floor(L / 0.03)` rings of `floor(2 pi r / 0.03)` points.
pub fn three_cm_grid(length_m: f32, radius_m: f32) -> PointGrid {
    PointGrid {
        rings: (length_m / POINT_SPACING_M).floor() as usize,
        points_per_ring: (TAU * radius_m / POINT_SPACING_M).floor() as usize,
    }
}

/// The default body's grid for a tube part (the counts every shape keeps, docs/REFERENCE.md 3.3).
pub fn default_grid(part: Part) -> Option<PointGrid> {
    point_tube_size(part, &Dimensions::default_body()).map(|(l, r)| three_cm_grid(l, r))
}

/// Where the points of one part go (built by the settle).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum PointFrame {
    /// A tube: rings along `axis` from `start`.
    Tube {
        start: Vec3,
        axis: Vec3,
        zero_direction: Vec3,
        length_m: f32,
        radius_m: f32,
    },
    /// A hand sphere; `axis` is the hand's direction away from the wrist.
    Sphere {
        centre: Vec3,
        radius_m: f32,
        axis: Vec3,
    },
}

impl PointFrame {
    /// A limb tube from `proximal` toward `distal`, with angle 0 pointing up.
    pub(crate) fn limb_tube(
        proximal: Vec3,
        distal: Vec3,
        length_m: f32,
        radius_m: f32,
    ) -> PointFrame {
        let axis = (distal - proximal).normalize();
        // World up with its along-axis part removed: the limbs are never vertical.
        let zero_direction = (Vec3::Z - axis * axis.dot(Vec3::Z)).normalize();
        PointFrame::Tube {
            start: proximal,
            axis,
            zero_direction,
            length_m,
            radius_m,
        }
    }
}

/// Generates the points of every point part, in [`Part::POINT_PARTS`] order.
pub(crate) fn generate(frames: &[PointFrame], shape: &BodyShape) -> BodyPoints {
    let mut positions = Vec::with_capacity(1775);
    let mut parts = Vec::with_capacity(1775);
    let default_shape = shape.is_default();
    for (part, frame) in Part::POINT_PARTS.iter().zip(frames) {
        let before = positions.len();
        match *frame {
            PointFrame::Sphere {
                centre,
                radius_m,
                axis,
            } => {
                let up = Vec3::Z;
                let side = axis.cross(up);
                // Local axes of the reference hand link when supine (points.rs module docs).
                let (lx, ly, lz) = (-side, -up, -axis);
                let golden = PI * (3.0 - 5f32.sqrt());
                for i in 0..HAND_POINTS {
                    // docs/REFERENCE.md 3.1: h = 1 - 2 i / 19, ring radius sqrt(1 - h^2), angle i pi (3 - sqrt 5).
                    let h = 1.0 - 2.0 * i as f32 / (HAND_POINTS - 1) as f32;
                    let ring = (1.0 - h * h).max(0.0).sqrt();
                    let (s, c) = (i as f32 * golden).sin_cos();
                    positions.push(centre + radius_m * (ring * c * lx + h * ly + ring * s * lz));
                }
            }
            PointFrame::Tube {
                start,
                axis,
                zero_direction,
                length_m,
                radius_m,
            } => {
                let (grid, angle_step) = if default_shape {
                    // The 3 cm rule: arc spacing exactly 0.03 m, the ring stays open.
                    (
                        three_cm_grid(length_m, radius_m),
                        POINT_SPACING_M / radius_m,
                    )
                } else {
                    let grid = default_grid(*part).expect("every tube part has a default grid");
                    (grid, TAU / grid.points_per_ring as f32)
                };
                let u = zero_direction;
                let v = axis.cross(u);
                for k in 1..=grid.rings {
                    let along = k as f32 * length_m / (grid.rings + 1) as f32;
                    let centre = start + axis * along;
                    for j in 0..grid.points_per_ring {
                        let (s, c) = (j as f32 * angle_step).sin_cos();
                        positions.push(centre + radius_m * (c * u + s * v));
                    }
                }
            }
        }
        parts.extend(std::iter::repeat_n(*part, positions.len() - before));
    }
    BodyPoints { positions, parts }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torso_tubes_have_8_7_8_rings() {
        assert_eq!(default_grid(Part::Waist).unwrap().rings, 8);
        assert_eq!(default_grid(Part::Chest).unwrap().rings, 7);
        assert_eq!(default_grid(Part::UpperChest).unwrap().rings, 8);
        assert_eq!(
            default_grid(Part::Head).unwrap(),
            PointGrid {
                rings: 5,
                points_per_ring: 17
            }
        );
        assert_eq!(default_grid(Part::RightHand), None);
    }
}
