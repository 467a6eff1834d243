//! Small geometric helpers: bed-plane rotation, segment-segment distance, limb yaw.

use std::f32::consts::{FRAC_PI_2, PI, TAU};

use glam::{Vec2, Vec3};

/// Rotates `v` counter-clockwise (seen from +z) by `angle_rad`.
pub(crate) fn rotate_xy(v: Vec2, angle_rad: f32) -> Vec2 {
    let (s, c) = angle_rad.sin_cos();
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Mirrors a right-side offset to the left side (x -> -x).
pub(crate) fn mirror_x(v: Vec2) -> Vec2 {
    Vec2::new(-v.x, v.y)
}

/// Lifts a bed-plane point to 3-D at height `z`.
pub(crate) fn at_z(p: Vec2, z: f32) -> Vec3 {
    Vec3::new(p.x, p.y, z)
}

/// A capsule as two axis end points and a radius (the settle's working type).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cap {
    pub a: Vec3,
    pub b: Vec3,
    pub r: f32,
}

impl Cap {
    pub fn new(a: Vec3, b: Vec3, r: f32) -> Cap {
        Cap { a, b, r }
    }

    /// Signed gap between two capsules' surfaces (negative = penetration depth).
    pub fn gap(&self, other: &Cap) -> f32 {
        segment_distance(self.a, self.b, other.a, other.b) - self.r - other.r
    }

    /// Whether the capsule lies within `|x| <= half.x`, `|y| <= half.y` (bed-frame rectangle
    /// centred on the origin).
    pub fn inside_xy(&self, half: Vec2) -> bool {
        self.a.x.abs().max(self.b.x.abs()) + self.r <= half.x
            && self.a.y.abs().max(self.b.y.abs()) + self.r <= half.y
    }
}

/// Distance between segments `p1 q1` and `p2 q2`: the closest-point computation of
/// Ericson, *Real-Time Collision Detection* (2005), section 5.1.9 (`ClosestPtSegmentSegment`),
/// evaluated in f64 so that nearly parallel segments (ill-conditioned `denom`) stay accurate.
pub(crate) fn segment_distance(p1: Vec3, q1: Vec3, p2: Vec3, q2: Vec3) -> f32 {
    const EPS: f64 = 1e-18;
    let (p1, q1, p2, q2) = (p1.as_dvec3(), q1.as_dvec3(), p2.as_dvec3(), q2.as_dvec3());
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.dot(d1);
    let e = d2.dot(d2);
    let f = d2.dot(r);
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            // Non-parallel: closest point on the infinite lines, clamped to segment 1;
            // parallel: any s works, take 0.
            let mut s = if denom > 1e-14 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            // t = (b s + f) / e; if t leaves [0, 1], clamp it and recompute s.
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).length() as f32
}

/// Observation yaw of a limb segment (docs/REFERENCE.md section 8): the bed-plane heading of the
/// direction `from -> to` (knee to ankle, elbow to wrist) plus 90 degrees, wrapped to
/// `(-pi, pi]`. Equals PyBullet's link yaw `atan2(R[1][0], R[0][0])` for these supine links.
/// A limb pointing straight toward +y gives exactly `pi`.
pub fn limb_yaw_rad(from: Vec3, to: Vec3) -> f32 {
    let d = to - from;
    // atan2 is in (-pi, pi], so the sum is in (-pi/2, 3 pi/2]: one wrap suffices.
    let yaw = d.y.atan2(d.x) + FRAC_PI_2;
    if yaw > PI { yaw - TAU } else { yaw }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d::math::Pose;
    use parry3d::shape::Capsule;

    #[test]
    fn rotation_is_counter_clockwise() {
        let v = rotate_xy(Vec2::X, FRAC_PI_2);
        assert!((v - Vec2::Y).length() < 1e-6);
    }

    /// Minimum over a grid of n x n point pairs: never below the true distance, and above it
    /// by at most about the grid step.
    fn brute_force(p1: Vec3, q1: Vec3, p2: Vec3, q2: Vec3, n: usize) -> f32 {
        let mut best = f32::INFINITY;
        for i in 0..=n {
            let a = p1.lerp(q1, i as f32 / n as f32);
            for j in 0..=n {
                let b = p2.lerp(q2, j as f32 / n as f32);
                best = best.min((a - b).length());
            }
        }
        best
    }

    #[test]
    fn segment_distance_matches_brute_force_and_parry() {
        let mut seed = 12345u32;
        let mut next = || {
            // A small LCG keeps the test free of RNG plumbing.
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        let id = Pose::IDENTITY;
        for case in 0..200 {
            // Every fourth case is a nearly parallel pair, the hard case for the closed form.
            let p1 = Vec3::new(next(), next(), next());
            let q1 = Vec3::new(next(), next(), next());
            let p2 = Vec3::new(next(), next(), next()) * 0.5 + Vec3::X * 0.3;
            let q2 = if case % 4 == 0 {
                p2 + (q1 - p1) * 0.7 + Vec3::new(next(), next(), next()) * 1e-3
            } else {
                Vec3::new(next(), next(), next()) * 0.5 + Vec3::X * 0.3
            };
            let ours = segment_distance(p1, q1, p2, q2);
            let brute = brute_force(p1, q1, p2, q2, 300);
            assert!(ours <= brute + 1e-5, "{ours} above the brute-force {brute}");
            assert!(
                brute - ours < 4e-3,
                "{ours} far below the brute-force {brute}"
            );
            // parry's capsule distance is iterative and good to about 1e-3.
            let c1 = Capsule::new(p1, q1, 0.0);
            let c2 = Capsule::new(p2, q2, 0.0);
            let theirs = parry3d::query::distance(&id, &c1, &id, &c2)
                .unwrap()
                .distance;
            assert!((ours - theirs).abs() < 1.5e-3, "{ours} vs parry {theirs}");
        }
        // Degenerate (point) segments and parallel segments.
        assert!((segment_distance(Vec3::ZERO, Vec3::ZERO, Vec3::X, Vec3::X) - 1.0).abs() < 1e-6);
        let d = segment_distance(Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Y + Vec3::X);
        assert!((d - 1.0).abs() < 1e-6);
    }

    #[test]
    fn yaw_is_heading_plus_quarter_turn_wrapped() {
        let o = Vec3::ZERO;
        assert_eq!(limb_yaw_rad(o, Vec3::Y), PI);
        assert!((limb_yaw_rad(o, Vec3::X) - FRAC_PI_2).abs() < 1e-6);
        assert!((limb_yaw_rad(o, -Vec3::Y)).abs() < 1e-6);
        let left_of_straight = Vec3::new(-0.01, 1.0, 0.0);
        assert!(limb_yaw_rad(o, left_of_straight) < -3.1);
        let right_of_straight = Vec3::new(0.01, 1.0, 0.0);
        assert!(limb_yaw_rad(o, right_of_straight) > 3.1);
    }
}
