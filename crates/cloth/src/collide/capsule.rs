//! Capsule geometry in closed form: the closest point on a capsule's axis, the precomputed [`CapsuleData`] of the
//! collision passes (with its exact bounding-box reject), and the public signed distance and closest surface point
//! (docs/SOLVER.md 3.4).

use glam::Vec3;
use parry3d::shape::Capsule;

/// Extra inflation in m of a capsule's bounding box in [`CapsuleData::may_reach`], far above the rounding error of
/// the narrow phase's distance (about 1e-7 m at bed scale), so the reject never drops a contact.
pub(super) const REACH_SLACK_M: f32 = 1e-4;

/// Closest point to `p` on the segment `a + t ab`, `t` in [0, 1]; `inv_len2` = 1 / |ab|^2 (0 if degenerate).
#[inline]
fn closest_on_segment(p: Vec3, a: Vec3, ab: Vec3, inv_len2: f32) -> Vec3 {
    // t = clamp(dot(p - a, b - a) / |b - a|^2, 0, 1), c = a + t (b - a) (docs/SOLVER.md 3.4).
    let t = ((p - a).dot(ab) * inv_len2).clamp(0.0, 1.0);
    a + ab * t
}

/// A capsule with the quantities its hot-loop test needs precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CapsuleData {
    /// First end of the axis, m.
    pub(super) a: Vec3,
    /// Second end minus first end of the axis, m.
    pub(super) ab: Vec3,
    /// 1 / |ab|^2 in 1/m^2 (0 for a degenerate axis).
    inv_len2: f32,
    /// Radius, m.
    pub(super) radius_m: f32,
    /// Highest z of the capsule surface, m.
    pub(super) top_z_m: f32,
    /// Lower corner of the capsule's bounding box, inflated by [`REACH_SLACK_M`], m.
    bounds_lo_m: Vec3,
    /// Upper corner of the capsule's bounding box, inflated by [`REACH_SLACK_M`], m.
    bounds_hi_m: Vec3,
    /// Contact normal for a vertex exactly under the axis: sideways, perpendicular to the axis (+x for a vertical
    /// axis).
    pub(super) under_axis_normal: Vec3,
}

impl CapsuleData {
    pub(super) fn new(c: &Capsule) -> CapsuleData {
        let (a, b) = (c.segment.a, c.segment.b);
        let ab = b - a;
        let len2 = ab.length_squared();
        CapsuleData {
            a,
            ab,
            inv_len2: if len2 > 0.0 { 1.0 / len2 } else { 0.0 },
            radius_m: c.radius,
            top_z_m: a.z.max(b.z) + c.radius,
            bounds_lo_m: a.min(b) - Vec3::splat(c.radius + REACH_SLACK_M),
            bounds_hi_m: a.max(b) + Vec3::splat(c.radius + REACH_SLACK_M),
            under_axis_normal: Vec3::Z.cross(ab).try_normalize().unwrap_or(Vec3::X),
        }
    }

    /// False only if `p` lies outside the capsule's bounding box inflated by `margin` plus [`REACH_SLACK_M`], where
    /// [`resolve_capsule`](super::scalar::resolve_capsule) is certain to find no contact (its region, under-bulge included, lies inside the box
    /// inflated by `margin`; the slack covers rounding). A cheap exact reject in front of the narrow phase.
    #[inline]
    pub(super) fn may_reach(&self, p: Vec3, margin: f32) -> bool {
        let lo = self.bounds_lo_m - Vec3::splat(margin);
        let hi = self.bounds_hi_m + Vec3::splat(margin);
        (p.x > lo.x) & (p.y > lo.y) & (p.z > lo.z) & (p.x < hi.x) & (p.y < hi.y) & (p.z < hi.z)
    }

    /// The point of the axis closest to `p`, m.
    #[inline]
    pub(super) fn closest_axis_point(&self, p: Vec3) -> Vec3 {
        closest_on_segment(p, self.a, self.ab, self.inv_len2)
    }
}

/// Signed distance in m from `p` to the surface of `capsule` (negative inside), closed form (docs/SOLVER.md 3.4).
pub fn capsule_signed_distance_m(capsule: &Capsule, p: Vec3) -> f32 {
    let d = CapsuleData::new(capsule);
    (p - d.closest_axis_point(p)).length() - d.radius_m
}

/// The point of the surface of `capsule` closest to `p` (inside or outside), closed form. A point exactly on the
/// axis is projected along +z.
pub fn capsule_closest_surface_point(capsule: &Capsule, p: Vec3) -> Vec3 {
    let d = CapsuleData::new(capsule);
    let c = d.closest_axis_point(p);
    let n = (p - c).try_normalize().unwrap_or(Vec3::Z);
    c + n * d.radius_m
}

#[cfg(test)]
mod tests {
    use parry3d::math::Pose;
    use parry3d::query::PointQuery;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::collide::test_support::random_vec;

    #[test]
    fn closed_form_capsule_matches_parry_point_query() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut max_diff = 0.0f32;
        for _ in 0..50 {
            let a = random_vec(&mut rng, 0.5);
            let b = random_vec(&mut rng, 0.5);
            let capsule = Capsule::new(a, b, rng.random_range(0.02..0.15));
            for _ in 0..100 {
                let p = (a + b) * 0.5 + random_vec(&mut rng, 0.6);
                let proj = capsule.project_point(&Pose::IDENTITY, p, false);
                let ours = capsule_closest_surface_point(&capsule, p);
                max_diff = max_diff.max((proj.point - ours).length());
                let sd = capsule_signed_distance_m(&capsule, p);
                let parry_dist = capsule.distance_to_point(&Pose::IDENTITY, p, true);
                if sd >= 0.0 {
                    max_diff = max_diff.max((sd - parry_dist).abs());
                    assert!(!proj.is_inside);
                } else {
                    // Inside: parry's solid distance is 0; the depth equals the distance to the projected surface.
                    assert_eq!(parry_dist, 0.0);
                    assert!(proj.is_inside);
                    max_diff = max_diff.max((-sd - (proj.point - p).length()).abs());
                }
            }
        }
        assert!(max_diff < 1e-5, "max diff {max_diff} m");
    }
}
