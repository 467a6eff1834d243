//! The branch-free collision passes over all vertices in structure-of-arrays form: the broad-phase cell of every
//! vertex and its candidate flag for the capsule pass, and one pass per box, half-space and the gripper sphere. Each
//! pass computes, lane by lane, the same IEEE operations in the same order as the per-vertex projection of
//! [`super::scalar`], so results are bit-identical; every pass is compiled for AVX-512, AVX2 and SSE2 by
//! `multiversion` and dispatched to the widest the machine has.

use glam::Vec3;

use super::broad_phase::{BROAD_PHASE_CELL_M, CapsuleGrid, NO_CELL};
#[cfg(doc)]
use super::scalar::{apply_friction, resolve_box, resolve_plane, resolve_sphere};
use super::shapes::{BoxCollider, Plane, SphereMotion};
use crate::soa::Coords;

/// `f as u32` (truncation) for `f` in [0, 2^23), in float arithmetic that vectorises (an `as` cast saturates, which
/// SSE2 to AVX-512 code generation does lane by lane): adding and subtracting 2^23 rounds `f` to the nearest integer
/// r exactly, r - 1 if that rounded up is the floor, and the bits of r + 2^23 hold r in their mantissa. Any value
/// for other inputs (the caller discards those lanes).
#[inline(always)]
pub(super) fn small_floor(f: f32) -> u32 {
    const TWO_23: f32 = 8_388_608.0;
    let r = (f + TWO_23) - TWO_23;
    let r = if r > f { r - 1.0 } else { r };
    (r + TWO_23).to_bits().wrapping_sub(TWO_23.to_bits())
}

/// For every vertex: its cell of `g` (the expressions of [`CapsuleGrid::cell`], so NaN coordinates fail too) if the
/// vertex is free (`w > 0`) and inside the grid, else [`NO_CELL`]. Branch-free and gather-free, so the loop is SIMD.
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn vertex_cells(g: &CapsuleGrid, px: &[f32], py: &[f32], w: &[f32], out: &mut [u32]) {
    let n = out.len();
    let (px, py, w) = (&px[..n], &py[..n], &w[..n]);
    let (n_cx, n_cy) = (g.n_cx as f32, g.n_cy as f32);
    let (ox, oy) = (g.origin.x, g.origin.y);
    let row = g.n_cx as u32;
    for i in 0..n {
        let fx = (px[i] - ox) / BROAD_PHASE_CELL_M;
        let fy = (py[i] - oy) / BROAD_PHASE_CELL_M;
        let inside = (fx >= 0.0) & (fy >= 0.0) & (fx < n_cx) & (fy < n_cy);
        // Equal to `CapsuleGrid::cell`'s casts when inside; wrapping arithmetic for the discarded lanes.
        let cell = small_floor(fy)
            .wrapping_mul(row)
            .wrapping_add(small_floor(fx));
        out[i] = if (w[i] > 0.0) & inside { cell } else { NO_CELL };
    }
}

/// For every vertex: 1 if it has a cell and is not strictly above the cell's capsule bound `cell_top_z_m + margin`
/// (as in the scalar path, a NaN z is not above it), else 0. The bound is gathered lane by lane (SIMD gathers where
/// the machine has them).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn candidate_flags(
    cell_top_z_m: &[f32],
    cells: &[u32],
    pz: &[f32],
    margin: f32,
    out: &mut [u32],
) {
    let n = out.len();
    let (cells, pz) = (&cells[..n], &pz[..n]);
    // The grid has at least one cell, so `min(last)` is in bounds (and the loop has no bounds check).
    let Some(last) = cell_top_z_m.len().checked_sub(1) else {
        return out.fill(0);
    };
    let cell_top_z_m = &cell_top_z_m[..=last];
    for i in 0..n {
        let cell = cells[i];
        let above = pz[i] > cell_top_z_m[(cell as usize).min(last)] + margin;
        out[i] = ((cell != NO_CELL) & !above) as u32;
    }
}

/// Vertices per block of the collision passes' early-out test.
pub(super) const BLOCK: usize = 32;

/// A block of vertices as a collision pass reads it, every slice of the block's length: the positions `p` (m) and
/// the positions at the substep start `x_prev` (m), one slice per coordinate, and the inverse masses `inv_mass`
/// (1/kg; 0 for a grasped vertex, which no pass moves).
#[derive(Clone, Copy)]
pub(super) struct BlockLanes<'a> {
    /// x, y and z of the positions, m.
    pub(super) p: [&'a [f32]; 3],
    /// x, y and z of the positions at the substep start, m.
    pub(super) x_prev: [&'a [f32]; 3],
    /// Inverse masses, 1/kg.
    pub(super) inv_mass: &'a [f32],
}

/// The positions in m a collision pass writes for a block, one slice per coordinate, each of the block's length.
/// The pass hands the three slices to its lane loop as separate parameters: that tells the vectoriser they alias
/// nothing else (a slice read out of a struct carries no such guarantee, and the loop would be versioned on run-time
/// overlap checks).
pub(super) struct BlockOut<'a> {
    /// x coordinates, m.
    pub(super) x: &'a mut [f32],
    /// y coordinates, m.
    pub(super) y: &'a mut [f32],
    /// z coordinates, m.
    pub(super) z: &'a mut [f32],
}

/// Runs one collision pass block by block from `x` into `spare` and swaps them: a block for which `maybe` (given
/// the block's positions) is false, where no vertex can touch the collider, is copied; any other block goes through
/// `resolve` (the block read from `x`, `x_prev` and `w`, and its output slices of `spare`). Returns the contacts.
#[inline]
pub(super) fn blockwise(
    x: &mut Coords,
    spare: &mut Coords,
    x_prev: &Coords,
    w: &[f32],
    maybe: impl Fn([&[f32]; 3]) -> bool,
    resolve: impl Fn(BlockLanes<'_>, BlockOut<'_>) -> u32,
) -> u32 {
    let n = x.x.len();
    let mut contacts = 0;
    for start in (0..n).step_by(BLOCK) {
        let r = start..(start + BLOCK).min(n);
        let (px, py, pz) = (&x.x[r.clone()], &x.y[r.clone()], &x.z[r.clone()]);
        let (ox, oy, oz) = (
            &mut spare.x[r.clone()],
            &mut spare.y[r.clone()],
            &mut spare.z[r.clone()],
        );
        if maybe([px, py, pz]) {
            let block = BlockLanes {
                p: [px, py, pz],
                x_prev: [
                    &x_prev.x[r.clone()],
                    &x_prev.y[r.clone()],
                    &x_prev.z[r.clone()],
                ],
                inv_mass: &w[r],
            };
            contacts += resolve(
                block,
                BlockOut {
                    x: ox,
                    y: oy,
                    z: oz,
                },
            );
        } else {
            ox.copy_from_slice(px);
            oy.copy_from_slice(py);
            oz.copy_from_slice(pz);
        }
    }
    std::mem::swap(x, spare);
    contacts
}

/// Whether any vertex lies strictly inside the box `lo..hi` (the margin-inflated box).
#[inline(never)]
pub(super) fn any_inside_box(
    px: &[f32],
    py: &[f32],
    pz: &[f32],
    lo: [f32; 3],
    hi: [f32; 3],
) -> bool {
    let mut any = false;
    for ((&x, &y), &z) in px.iter().zip(py).zip(pz) {
        any |= (x > lo[0]) & (y > lo[1]) & (z > lo[2]) & (x < hi[0]) & (y < hi[1]) & (z < hi[2]);
    }
    any
}

/// Whether any vertex is closer than `margin` to the half-space `pl` (same expression as [`resolve_plane`]).
#[inline(never)]
pub(super) fn any_below_plane(px: &[f32], py: &[f32], pz: &[f32], pl: &Plane, margin: f32) -> bool {
    let nrm = pl.normal;
    let mut any = false;
    for ((&x, &y), &z) in px.iter().zip(py).zip(pz) {
        any |= nrm.x * x + nrm.y * y + nrm.z * z - pl.offset_m - margin < 0.0;
    }
    any
}

/// Whether any vertex is closer than `reach` to `centre` (same expression as [`resolve_sphere`]).
#[inline(never)]
pub(super) fn any_in_sphere(px: &[f32], py: &[f32], pz: &[f32], centre: Vec3, reach: f32) -> bool {
    let mut any = false;
    for ((&x, &y), &z) in px.iter().zip(py).zip(pz) {
        let (dx, dy, dz) = (x - centre.x, y - centre.y, z - centre.z);
        any |= dx * dx + dy * dy + dz * dz < reach * reach;
    }
    any
}

/// Whether any free vertex (`w > 0`, the only ones [`resolve_plane_soa`] moves) is closer than `margin` to the
/// half-space `pl`, over the whole cloth (same expression as [`resolve_plane`]; a NaN position is not).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn any_free_below_plane(
    px: &[f32],
    py: &[f32],
    pz: &[f32],
    w: &[f32],
    pl: &Plane,
    margin: f32,
) -> bool {
    let n = w.len();
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let nrm = pl.normal;
    let mut any = false;
    for i in 0..n {
        let gap = nrm.x * px[i] + nrm.y * py[i] + nrm.z * pz[i] - pl.offset_m - margin;
        any |= (w[i] > 0.0) & (gap < 0.0);
    }
    any
}

/// Whether any free vertex (`w > 0`, the only ones [`resolve_sphere_soa`] moves) is closer than `reach` to
/// `centre`, over the whole cloth (same expression as [`resolve_sphere`]).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn any_free_in_sphere(
    px: &[f32],
    py: &[f32],
    pz: &[f32],
    w: &[f32],
    centre: Vec3,
    reach: f32,
) -> bool {
    let n = w.len();
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let mut any = false;
    for i in 0..n {
        let (dx, dy, dz) = (px[i] - centre.x, py[i] - centre.y, pz[i] - centre.z);
        any |= (w[i] > 0.0) & (dx * dx + dy * dy + dz * dz < reach * reach);
    }
    any
}

/// Friction of [`apply_friction`] for one lane, after the push-out to `q`: `dx` is the displacement relative to the
/// surface, `n` the unit normal. Returns the corrected position.
#[inline(always)]
fn friction_lane(q: [f32; 3], dx: [f32; 3], n: [f32; 3], depth: f32, mu: f32) -> [f32; 3] {
    // dx_t = dx - (dx . n) n, with glam's summation order for the dot product.
    let dot = dx[0] * n[0] + dx[1] * n[1] + dx[2] * n[2];
    let t = [dx[0] - n[0] * dot, dx[1] - n[1] * dot, dx[2] - n[2] * dot];
    let limit = mu * depth;
    let lt2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
    // Static friction removes dx_t, kinetic friction shortens it by mu * depth (both lanes computed, one selected).
    let scale = limit / lt2.sqrt();
    let stick = lt2 <= limit * limit;
    let k = |a: usize| {
        if stick {
            q[a] - t[a]
        } else {
            q[a] - t[a] * scale
        }
    };
    [k(0), k(1), k(2)]
}

/// [`resolve_box`] for every free vertex of `block`, branch-free, written to `out` (non-contacts copied unchanged).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn resolve_box_soa(
    b: &BoxCollider,
    block: BlockLanes<'_>,
    out: BlockOut<'_>,
    margin: f32,
    mu: f32,
) -> u32 {
    let lo = (b.min - Vec3::splat(margin)).to_array();
    let hi = (b.max + Vec3::splat(margin)).to_array();
    let BlockLanes {
        p: [px, py, pz],
        x_prev: [qx, qy, qz],
        inv_mass: w,
    } = block;
    let n = w.len();
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let (qx, qy, qz) = (&qx[..n], &qy[..n], &qz[..n]);
    // The entry parameters t only decide between faces when a vertex inside the box started outside the slabs of
    // two or three axes (it came in over an edge or a corner); otherwise the one such axis, or the nearest face, is
    // taken whatever t is, and the three divisions per vertex can be left out.
    let mut several = false;
    for i in 0..n {
        let (pc, pp) = ([px[i], py[i], pz[i]], [qx[i], qy[i], qz[i]]);
        let inside = (w[i] > 0.0) & strictly_inside(pc, lo, hi);
        let outside = |k: usize| u32::from((pp[k] <= lo[k]) | (pp[k] >= hi[k]));
        several |= inside & (outside(0) + outside(1) + outside(2) >= 2);
    }
    let boxed = BoxBlock {
        lanes: BlockLanes {
            p: [px, py, pz],
            x_prev: [qx, qy, qz],
            inv_mass: w,
        },
        lo,
        hi,
        mu,
    };
    let BlockOut {
        x: ox,
        y: oy,
        z: oz,
    } = out;
    if several {
        box_lanes::<true>(&boxed, ox, oy, oz)
    } else {
        box_lanes::<false>(&boxed, ox, oy, oz)
    }
}

/// Whether `p` lies strictly inside the box `lo..hi` (false for a NaN coordinate), branch-free.
#[inline(always)]
fn strictly_inside(p: [f32; 3], lo: [f32; 3], hi: [f32; 3]) -> bool {
    (p[0] > lo[0])
        & (p[1] > lo[1])
        & (p[2] > lo[2])
        & (p[0] < hi[0])
        & (p[1] < hi[1])
        & (p[2] < hi[2])
}

/// The inputs of [`box_lanes`]: a block of vertices, the inflated box and the friction coefficient.
struct BoxBlock<'a> {
    lanes: BlockLanes<'a>,
    lo: [f32; 3],
    hi: [f32; 3],
    mu: f32,
}

/// The lanes of [`resolve_box_soa`]; `ENTRY_T` = false computes every entry parameter as 0 (valid when no vertex
/// inside the box started outside two slabs, see there).
#[inline(always)]
fn box_lanes<const ENTRY_T: bool>(
    b: &BoxBlock,
    ox: &mut [f32],
    oy: &mut [f32],
    oz: &mut [f32],
) -> u32 {
    let BoxBlock {
        lanes:
            BlockLanes {
                p: [px, py, pz],
                x_prev: [qx, qy, qz],
                inv_mass: w,
            },
        lo,
        hi,
        mu,
    } = *b;
    let n = w.len();
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let (qx, qy, qz) = (&qx[..n], &qy[..n], &qz[..n]);
    let (ox, oy, oz) = (&mut ox[..n], &mut oy[..n], &mut oz[..n]);
    let mut contacts = 0u32;
    for i in 0..n {
        let pc = [px[i], py[i], pz[i]];
        let pp = [qx[i], qy[i], qz[i]];
        let inside = (w[i] > 0.0) & strictly_inside(pc, lo, hi);
        // Entry face: the largest entry parameter t of the slab test over the axes x_prev lies outside of.
        let mut has = false;
        let mut best_t = 0.0f32;
        let mut entry_axis = 0u32;
        let mut entry_side = 0.0f32;
        // Nearest face of the current position, for a vertex that started inside (first axis wins ties).
        let mut near_d = f32::INFINITY;
        let mut near_axis = 0u32;
        let mut near_side = -1.0f32;
        for k in 0..3 {
            let below = pp[k] <= lo[k];
            let above = pp[k] >= hi[k];
            let t = if !ENTRY_T {
                0.0
            } else if below {
                (lo[k] - pp[k]) / (pc[k] - pp[k])
            } else {
                (pp[k] - hi[k]) / (pp[k] - pc[k])
            };
            let take = (below | above) & (!has | (t > best_t));
            best_t = if take { t } else { best_t };
            entry_axis = if take { k as u32 } else { entry_axis };
            entry_side = if take {
                if below { -1.0 } else { 1.0 }
            } else {
                entry_side
            };
            has |= below | above;
            let d_lo = pc[k] - lo[k];
            let take_lo = d_lo < near_d;
            near_d = if take_lo { d_lo } else { near_d };
            near_axis = if take_lo { k as u32 } else { near_axis };
            near_side = if take_lo { -1.0 } else { near_side };
            let d_hi = hi[k] - pc[k];
            let take_hi = d_hi < near_d;
            near_d = if take_hi { d_hi } else { near_d };
            near_axis = if take_hi { k as u32 } else { near_axis };
            near_side = if take_hi { 1.0 } else { near_side };
        }
        let axis = if has { entry_axis } else { near_axis };
        let side = if has { entry_side } else { near_side };
        let mut q = pc;
        let mut normal = [0.0f32; 3];
        let mut depth = 0.0f32;
        for k in 0..3 {
            let on = axis == k as u32;
            let target = if side > 0.0 { hi[k] } else { lo[k] };
            depth = if on { (target - pc[k]).abs() } else { depth };
            q[k] = if on { target } else { pc[k] };
            normal[k] = if on { side } else { 0.0 };
        }
        let dx = [q[0] - pp[0], q[1] - pp[1], q[2] - pp[2]];
        let r = friction_lane(q, dx, normal, depth, mu);
        ox[i] = if inside { r[0] } else { pc[0] };
        oy[i] = if inside { r[1] } else { pc[1] };
        oz[i] = if inside { r[2] } else { pc[2] };
        contacts += inside as u32;
    }
    contacts
}

/// [`resolve_plane`] for every free vertex of `block`, branch-free, written to `out` (non-contacts copied
/// unchanged).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn resolve_plane_soa(
    pl: &Plane,
    block: BlockLanes<'_>,
    out: BlockOut<'_>,
    margin: f32,
    mu: f32,
) -> u32 {
    let BlockOut { x, y, z } = out;
    plane_lanes(pl, &block, margin, mu, x, y, z)
}

/// The lanes of [`resolve_plane_soa`], writing `ox`, `oy`, `oz` (separate parameters, see [`BlockOut`]).
#[inline(always)]
fn plane_lanes(
    pl: &Plane,
    block: &BlockLanes,
    margin: f32,
    mu: f32,
    ox: &mut [f32],
    oy: &mut [f32],
    oz: &mut [f32],
) -> u32 {
    let BlockLanes {
        p: [px, py, pz],
        x_prev: [qx, qy, qz],
        inv_mass: w,
    } = *block;
    let nrm = pl.normal.to_array();
    let n = w.len();
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let (qx, qy, qz) = (&qx[..n], &qy[..n], &qz[..n]);
    let (ox, oy, oz) = (&mut ox[..n], &mut oy[..n], &mut oz[..n]);
    let mut contacts = 0u32;
    for i in 0..n {
        let pc = [px[i], py[i], pz[i]];
        let pp = [qx[i], qy[i], qz[i]];
        let gap = nrm[0] * pc[0] + nrm[1] * pc[1] + nrm[2] * pc[2] - pl.offset_m - margin;
        let hit = (w[i] > 0.0) & (gap < 0.0);
        let q = [
            pc[0] - nrm[0] * gap,
            pc[1] - nrm[1] * gap,
            pc[2] - nrm[2] * gap,
        ];
        let dx = [q[0] - pp[0], q[1] - pp[1], q[2] - pp[2]];
        let r = friction_lane(q, dx, nrm, -gap, mu);
        ox[i] = if hit { r[0] } else { pc[0] };
        oy[i] = if hit { r[1] } else { pc[1] };
        oz[i] = if hit { r[2] } else { pc[2] };
        contacts += hit as u32;
    }
    contacts
}

/// [`resolve_sphere`] for every free vertex of `block`, branch-free, written to `out` (non-contacts copied
/// unchanged).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn resolve_sphere_soa(
    s: &SphereMotion,
    block: BlockLanes<'_>,
    out: BlockOut<'_>,
    margin: f32,
    mu: f32,
) -> u32 {
    let BlockOut { x, y, z } = out;
    sphere_lanes(s, &block, margin, mu, x, y, z)
}

/// The lanes of [`resolve_sphere_soa`], writing `ox`, `oy`, `oz` (separate parameters, see [`BlockOut`]).
#[inline(always)]
fn sphere_lanes(
    s: &SphereMotion,
    block: &BlockLanes,
    margin: f32,
    mu: f32,
    ox: &mut [f32],
    oy: &mut [f32],
    oz: &mut [f32],
) -> u32 {
    let BlockLanes {
        p: [px, py, pz],
        x_prev: [qx, qy, qz],
        inv_mass: w,
    } = *block;
    let reach = s.radius_m + margin;
    let c = s.centre.to_array();
    let motion = (s.centre - s.centre_prev).to_array();
    let n = w.len();
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let (qx, qy, qz) = (&qx[..n], &qy[..n], &qz[..n]);
    let (ox, oy, oz) = (&mut ox[..n], &mut oy[..n], &mut oz[..n]);
    let mut contacts = 0u32;
    for i in 0..n {
        let pc = [px[i], py[i], pz[i]];
        let pp = [qx[i], qy[i], qz[i]];
        let d = [pc[0] - c[0], pc[1] - c[1], pc[2] - c[2]];
        let dist2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let hit = (w[i] > 0.0) & (dist2 < reach * reach);
        let dist = dist2.sqrt();
        let away = dist > 1e-9;
        let nrm = [
            if away { d[0] / dist } else { 0.0 },
            if away { d[1] / dist } else { 0.0 },
            if away { d[2] / dist } else { 1.0 },
        ];
        let depth = reach - dist;
        let q = [
            pc[0] + nrm[0] * depth,
            pc[1] + nrm[1] * depth,
            pc[2] + nrm[2] * depth,
        ];
        // Relative to the sphere's own motion: dx = (p - x_prev) - (centre - centre_prev).
        let dx = [
            q[0] - pp[0] - motion[0],
            q[1] - pp[1] - motion[1],
            q[2] - pp[2] - motion[2],
        ];
        let r = friction_lane(q, dx, nrm, depth, mu);
        ox[i] = if hit { r[0] } else { pc[0] };
        oy[i] = if hit { r[1] } else { pc[1] };
        oz[i] = if hit { r[2] } else { pc[2] };
        contacts += hit as u32;
    }
    contacts
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    #[test]
    fn small_floor_truncates_like_a_cast_on_the_grid_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut values: Vec<f32> = vec![
            0.0,
            0.5,
            0.999_999_94,
            1.0,
            2.5,
            3.5,
            8_388_607.0,
            8_388_607.5,
        ];
        for k in 0..2000u32 {
            let f = k as f32;
            values.extend([f, f.next_up(), f.next_down().max(0.0), f + 0.5]);
        }
        values.extend((0..10_000).map(|_| rng.random_range(0.0..200.0f32)));
        for f in values {
            assert_eq!(small_floor(f), f as u32, "{f}");
        }
    }
}
