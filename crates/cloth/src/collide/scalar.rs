//! The per-vertex projections: one vertex pushed out of one box, half-space, capsule or the gripper sphere, with
//! position-level friction (the maths is in the [`crate::collide`] module doc). The SIMD passes of
//! [`super::simd`] compute exactly these operations lane by lane.

use glam::Vec3;

use super::capsule::CapsuleData;
use super::shapes::{BoxCollider, Plane};

/// Position-level Coulomb friction ([`crate::collide`] module doc): `surface_motion` is the collider's displacement over the substep.
#[inline]
pub(super) fn apply_friction(
    p: &mut Vec3,
    x_prev: Vec3,
    surface_motion: Vec3,
    normal: Vec3,
    depth: f32,
    mu: f32,
) {
    let dx = *p - x_prev - surface_motion;
    let dx_t = dx - normal * dx.dot(normal);
    let limit = mu * depth;
    let lt2 = dx_t.length_squared();
    if lt2 <= limit * limit {
        // Static friction: |dx_t| <= mu * depth, remove the tangential displacement.
        *p -= dx_t;
    } else {
        // Kinetic friction: shorten the tangential displacement by mu * depth.
        *p -= dx_t * (limit / lt2.sqrt());
    }
}

/// Box: push out through the face the vertex entered by (the face of the inflated box first crossed by the segment
/// `x_prev -> p`, ray-slab test), or through the nearest face if `x_prev` was already inside.
#[inline]
pub(super) fn resolve_box(
    b: &BoxCollider,
    p: &mut Vec3,
    x_prev: Vec3,
    margin: f32,
    mu: f32,
) -> bool {
    let lo = b.min - Vec3::splat(margin);
    let hi = b.max + Vec3::splat(margin);
    if !(p.cmpgt(lo).all() && p.cmplt(hi).all()) {
        return false;
    }
    let (pc, pp) = (p.to_array(), x_prev.to_array());
    let (lo_a, hi_a) = (lo.to_array(), hi.to_array());
    // (axis, +1 for the upper face / -1 for the lower face, entry parameter t).
    let mut face: Option<(usize, f32, f32)> = None;
    for k in 0..3 {
        let candidate = if pp[k] <= lo_a[k] {
            // pc > lo >= pp, so the denominator is positive.
            Some((k, -1.0, (lo_a[k] - pp[k]) / (pc[k] - pp[k])))
        } else if pp[k] >= hi_a[k] {
            Some((k, 1.0, (pp[k] - hi_a[k]) / (pp[k] - pc[k])))
        } else {
            None
        };
        if let Some(c) = candidate
            && face.is_none_or(|f| c.2 > f.2)
        {
            face = Some(c);
        }
    }
    let (axis, side) = match face {
        Some((k, s, _)) => (k, s),
        None => {
            // Already inside at the substep start: nearest face of the current position (first axis wins ties).
            let mut best = (0usize, -1.0f32, f32::INFINITY);
            for k in 0..3 {
                let d_lo = pc[k] - lo_a[k];
                let d_hi = hi_a[k] - pc[k];
                if d_lo < best.2 {
                    best = (k, -1.0, d_lo);
                }
                if d_hi < best.2 {
                    best = (k, 1.0, d_hi);
                }
            }
            (best.0, best.1)
        }
    };
    let target = if side > 0.0 { hi_a[axis] } else { lo_a[axis] };
    let depth = (target - pc[axis]).abs();
    let mut q = pc;
    q[axis] = target;
    *p = Vec3::from_array(q);
    let mut normal = [0.0f32; 3];
    normal[axis] = side;
    apply_friction(p, x_prev, Vec3::ZERO, Vec3::from_array(normal), depth, mu);
    true
}

/// Half-space: push out along its normal to `margin` above the surface.
#[inline]
pub(super) fn resolve_plane(pl: &Plane, p: &mut Vec3, x_prev: Vec3, margin: f32, mu: f32) -> bool {
    let gap = pl.normal.dot(*p) - pl.offset_m - margin;
    if gap >= 0.0 {
        return false;
    }
    *p -= pl.normal * gap;
    apply_friction(p, x_prev, Vec3::ZERO, pl.normal, -gap, mu);
    true
}

/// Static capsule with the under-bulge treated as solid: for a vertex below the closest axis point (but above the
/// capsule's bottom) only the horizontal offset counts, so the contact normal has n_z >= 0 (docs/SOLVER.md 3.4).
#[inline(always)]
pub(super) fn resolve_capsule(
    c: &CapsuleData,
    p: &mut Vec3,
    x_prev: Vec3,
    margin: f32,
    mu: f32,
) -> bool {
    push_out_of_capsule(c, p, x_prev, margin, mu).is_some()
}

/// [`resolve_capsule`], returning the penetration depth in m of a contact.
#[inline(always)]
pub(super) fn push_out_of_capsule(
    c: &CapsuleData,
    p: &mut Vec3,
    x_prev: Vec3,
    margin: f32,
    mu: f32,
) -> Option<f32> {
    let reach = c.radius_m + margin;
    let axis_point = c.closest_axis_point(*p);
    let mut delta = *p - axis_point;
    let clamped = delta.z < 0.0 && delta.z >= -reach;
    if clamped {
        delta.z = 0.0;
    }
    let dist2 = delta.length_squared();
    if dist2 >= reach * reach {
        return None;
    }
    let dist = dist2.sqrt();
    let normal = if dist > 1e-9 {
        delta / dist
    } else if clamped {
        // Exactly under the axis: leave sideways, perpendicular to the axis (or along +x for a vertical axis).
        c.under_axis_normal
    } else {
        Vec3::Z
    };
    let depth = reach - dist;
    *p += normal * depth;
    apply_friction(p, x_prev, Vec3::ZERO, normal, depth, mu);
    Some(depth)
}

/// Kinematic sphere moving from `centre_prev` to `centre` during the substep; friction acts on the vertex motion
/// relative to the sphere's.
#[inline]
pub(crate) fn resolve_sphere(
    centre_prev: Vec3,
    centre: Vec3,
    radius_m: f32,
    p: &mut Vec3,
    x_prev: Vec3,
    margin: f32,
    mu: f32,
) -> bool {
    let reach = radius_m + margin;
    let delta = *p - centre;
    let dist2 = delta.length_squared();
    if dist2 >= reach * reach {
        return false;
    }
    let dist = dist2.sqrt();
    let normal = if dist > 1e-9 { delta / dist } else { Vec3::Z };
    let depth = reach - dist;
    *p += normal * depth;
    apply_friction(p, x_prev, centre - centre_prev, normal, depth, mu);
    true
}

#[cfg(test)]
mod tests {
    use parry3d::shape::Capsule;

    use super::*;
    use crate::collide::test_support::mattress;

    #[test]
    fn box_pushes_a_vertex_out_through_the_face_it_entered() {
        let b = mattress();
        let m = 0.006;
        // (start just outside the margin shell, motion into the box, expected exit coordinate).
        let cases = [
            (
                Vec3::new(0.3, 0.9, 0.59),
                Vec3::new(0.0, 0.0, -0.02),
                2,
                0.58 + m,
            ), // top, near the +x +y corner
            (
                Vec3::new(0.45, 1.0, 0.44),
                Vec3::new(-0.02, 0.0, 0.0),
                0,
                0.44 + m,
            ), // +x, near the bottom
            (
                Vec3::new(-0.45, -1.0, 0.57),
                Vec3::new(0.02, 0.0, 0.0),
                0,
                -0.44 - m,
            ), // -x
            (
                Vec3::new(0.4, 1.06, 0.5),
                Vec3::new(0.0, -0.03, 0.0),
                1,
                1.05 + m,
            ), // +y, near +x
            (
                Vec3::new(-0.4, -1.06, 0.45),
                Vec3::new(0.0, 0.03, 0.0),
                1,
                -1.05 - m,
            ), // -y
            // Diagonal entry across the top near the +y end: it crosses the top face first.
            (
                Vec3::new(0.0, 1.03, 0.59),
                Vec3::new(0.0, 0.01, -0.03),
                2,
                0.58 + m,
            ),
        ];
        for (start, motion, axis, exit) in cases {
            let mut p = start + motion;
            assert!(
                resolve_box(&b, &mut p, start, m, 0.0),
                "no contact for {start}"
            );
            assert!((p[axis] - exit).abs() < 1e-6, "start {start}: got {p}");
            // Not teleported: with mu = 0 only the normal coordinate changed.
            for k in 0..3 {
                if k != axis {
                    assert!(
                        (p[k] - (start + motion)[k]).abs() < 1e-6,
                        "start {start}: got {p}"
                    );
                }
            }
            assert!((p - start).length() < 0.05);
        }
    }

    #[test]
    fn box_uses_the_nearest_face_when_already_inside() {
        let b = mattress();
        let mut p = Vec3::new(0.43, 0.0, 0.5);
        let p0 = p;
        assert!(resolve_box(&b, &mut p, p0, 0.006, 0.5));
        assert!((p - Vec3::new(0.446, 0.0, 0.5)).length() < 1e-6);
    }

    #[test]
    fn capsule_pushes_under_bulge_sideways_and_top_upward() {
        let c = CapsuleData::new(&Capsule::new(
            Vec3::new(0.0, -0.2, 0.7),
            Vec3::new(0.0, 0.2, 0.7),
            0.05,
        ));
        // Above the axis: pushed radially.
        let mut p = Vec3::new(0.0, 0.0, 0.74);
        let p0 = p;
        assert!(resolve_capsule(&c, &mut p, p0, 0.006, 0.0));
        assert!((p - Vec3::new(0.0, 0.0, 0.756)).length() < 1e-6);
        // Below the axis: pushed horizontally, height kept.
        let mut p = Vec3::new(0.03, 0.0, 0.67);
        let p0 = p;
        assert!(resolve_capsule(&c, &mut p, p0, 0.006, 0.0));
        assert!((p - Vec3::new(0.056, 0.0, 0.67)).length() < 1e-6);
        // Below the capsule's bottom: untouched.
        let mut p = Vec3::new(0.0, 0.0, 0.63);
        let p0 = p;
        assert!(!resolve_capsule(&c, &mut p, p0, 0.006, 0.0));
    }

    #[test]
    fn friction_sticks_below_the_cone_and_slides_above_it() {
        let n = Vec3::Z;
        // Tangential motion 1 mm, depth 4 mm, mu 0.5: limit 2 mm, sticks.
        let mut p = Vec3::new(0.001, 0.0, 0.0);
        apply_friction(&mut p, Vec3::ZERO, Vec3::ZERO, n, 0.004, 0.5);
        assert!(p.length() < 1e-9);
        // Tangential motion 5 mm: shortened by 2 mm.
        let mut p = Vec3::new(0.005, 0.0, 0.0);
        apply_friction(&mut p, Vec3::ZERO, Vec3::ZERO, n, 0.004, 0.5);
        assert!((p.x - 0.003).abs() < 1e-7 && p.y == 0.0 && p.z == 0.0);
    }
}
