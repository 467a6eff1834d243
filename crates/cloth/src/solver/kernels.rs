//! The solver's SIMD kernels: the projection of one distance constraint and the sweeps over runs of independent
//! constraints, the prediction and the velocity update, each compiled three times by `multiversion` (AVX-512, AVX2,
//! SSE2) and dispatched to the widest the machine has; every width computes the same bits.

use multiversion::multiversion;

use super::plan::SweepKind;
use crate::soa::Coords;

/// The instruction set the solver's SIMD loops were dispatched to on this machine: `"avx512"`, `"avx2"` or
/// `"sse2"` (the x86-64 baseline, also any other architecture's scalar build). Every choice computes the same bits.
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub fn simd_target() -> &'static str {
    multiversion::target::match_target! {
        "x86_64+avx512f" => "avx512",
        "x86_64+avx2" => "avx2",
        _ => "sse2",
    }
}

/// Rest length and alpha / h^2 of one stencil for the current substep.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Coeffs {
    /// Rest length l0 in m.
    pub(super) rest_m: f32,
    /// alpha / h^2 in 1/kg.
    pub(super) alpha_tilde: f32,
}

/// Projects one distance constraint C = |x_i - x_j| - l0 from lambda = 0 (Macklin et al. 2016 eq. 18):
/// dlambda = -C / (w_i + w_j + alpha / h^2), x_i += w_i dlambda n, x_j -= w_j dlambda n.
#[inline(always)]
pub(super) fn project(
    xi: &mut f32,
    yi: &mut f32,
    zi: &mut f32,
    wi: f32,
    xj: &mut f32,
    yj: &mut f32,
    zj: &mut f32,
    wj: f32,
    c: Coeffs,
) {
    let (dx, dy, dz) = (*xi - *xj, *yi - *yj, *zi - *zj);
    // |d|, summed in the order of glam's Vec3::length.
    let len = (dx * dx + dy * dy + dz * dz).sqrt();
    let denom_w = wi + wj;
    // s = dlambda / |d|, so that the correction along n = d / |d| is d * s.
    let s = -(len - c.rest_m) / ((denom_w + c.alpha_tilde) * len);
    // Both ends kinematic, or coincident ends (no direction): no correction. A select, so the loop stays SIMD.
    // (NaN lengths pass, as in the reference, so a blow-up still propagates to the divergence check.)
    let s = if denom_w != 0.0 && (len > 1e-9 || len.is_nan()) {
        s
    } else {
        0.0
    };
    let (si, sj) = (s * wi, s * wj);
    *xi += dx * si;
    *yi += dy * si;
    *zi += dz * si;
    *xj -= dx * sj;
    *yj -= dy * sj;
    *zj -= dz * sj;
}

/// The two disjoint runs `v[start..start + len]` and `v[start + off..start + off + len]` (`off >= len`).
#[inline]
fn split_runs(v: &mut [f32], start: usize, off: usize, len: usize) -> (&mut [f32], &mut [f32]) {
    let (lo, hi) = v.split_at_mut(start + off);
    (&mut lo[start..start + len], &mut hi[..len])
}

/// One sweep over independent constraints (see [`SweepKind`]).
pub(super) fn run_sweep(p: &mut Coords, w: &[f32], flags: &[f32], kind: SweepKind, c: Coeffs) {
    let (start, off, len, on) = match kind {
        SweepKind::Offset { start, off, len } => (start, off, len, None),
        SweepKind::MaskedOffset {
            start,
            off,
            len,
            flags_at,
        } => (
            start,
            off,
            len,
            Some(&flags[flags_at as usize..(flags_at + len) as usize]),
        ),
    };
    let (start, off, len) = (start as usize, off as usize, len as usize);
    let (xa, xb) = split_runs(&mut p.x, start, off, len);
    let (ya, yb) = split_runs(&mut p.y, start, off, len);
    let (za, zb) = split_runs(&mut p.z, start, off, len);
    let wa = &w[start..start + len];
    let wb = &w[start + off..start + off + len];
    match on {
        None => sweep_runs(xa, ya, za, wa, xb, yb, zb, wb, c),
        Some(on) => sweep_masked_runs(xa, ya, za, wa, xb, yb, zb, wb, on, c),
    }
}

/// Constraints between `a[k]` and `b[k]` for every k (the slices are disjoint, so the loop is SIMD). Not inlined:
/// the slice parameters carry the no-alias guarantee the vectoriser needs.
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn sweep_runs(
    xa: &mut [f32],
    ya: &mut [f32],
    za: &mut [f32],
    wa: &[f32],
    xb: &mut [f32],
    yb: &mut [f32],
    zb: &mut [f32],
    wb: &[f32],
    c: Coeffs,
) {
    let len = xa.len();
    let (ya, za, wa) = (&mut ya[..len], &mut za[..len], &wa[..len]);
    let (xb, yb, zb, wb) = (&mut xb[..len], &mut yb[..len], &mut zb[..len], &wb[..len]);
    for k in 0..len {
        project(
            &mut xa[k], &mut ya[k], &mut za[k], wa[k], &mut xb[k], &mut yb[k], &mut zb[k], wb[k], c,
        );
    }
}

/// As [`sweep_runs`], projecting only the lanes whose flag `on[k]` is not 0; the others keep their vertices bit for
/// bit.
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn sweep_masked_runs(
    xa: &mut [f32],
    ya: &mut [f32],
    za: &mut [f32],
    wa: &[f32],
    xb: &mut [f32],
    yb: &mut [f32],
    zb: &mut [f32],
    wb: &[f32],
    on: &[f32],
    c: Coeffs,
) {
    let len = xa.len();
    let (ya, za, wa, on) = (&mut ya[..len], &mut za[..len], &wa[..len], &on[..len]);
    let (xb, yb, zb, wb) = (&mut xb[..len], &mut yb[..len], &mut zb[..len], &wb[..len]);
    for k in 0..len {
        project_if(
            on[k] != 0.0,
            &mut xa[k],
            &mut ya[k],
            &mut za[k],
            wa[k],
            &mut xb[k],
            &mut yb[k],
            &mut zb[k],
            wb[k],
            c,
        );
    }
}

/// [`project`] if `on`, else nothing: computed into copies and selected, so a SIMD lane can skip it.
#[inline(always)]
fn project_if(
    on: bool,
    xi: &mut f32,
    yi: &mut f32,
    zi: &mut f32,
    wi: f32,
    xj: &mut f32,
    yj: &mut f32,
    zj: &mut f32,
    wj: f32,
    c: Coeffs,
) {
    let (mut xi2, mut yi2, mut zi2, mut xj2, mut yj2, mut zj2) = (*xi, *yi, *zi, *xj, *yj, *zj);
    project(
        &mut xi2, &mut yi2, &mut zi2, wi, &mut xj2, &mut yj2, &mut zj2, wj, c,
    );
    for (dst, new) in [
        (xi, xi2),
        (yi, yi2),
        (zi, zi2),
        (xj, xj2),
        (yj, yj2),
        (zj, zj2),
    ] {
        *dst = if on { new } else { *dst };
    }
}

/// Prediction of one coordinate (docs/SOLVER.md 3.8): x_prev = x, v = (v + g h) damp, x += v h, for every vertex.
/// Kinematic vertices (w = 0) are exactly the grasped ones: their position is overwritten by the gripper right after
/// this and their velocity is recomputed from positions at the end of the substep, so predicting them too changes
/// nothing and keeps the loop free of branches (SIMD).
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn predict_axis(
    x: &mut [f32],
    x_prev: &mut [f32],
    v: &mut [f32],
    g_h: f32,
    damp: f32,
    h: f32,
) {
    let n = x.len();
    let (x_prev, v) = (&mut x_prev[..n], &mut v[..n]);
    for i in 0..n {
        x_prev[i] = x[i];
        let vi = (v[i] + g_h) * damp;
        v[i] = vi;
        x[i] += vi * h;
    }
}

/// 5. Velocities from positions, v = (x - x_prev) / h computed as (x - x_prev) * (1 / h), and in the same pass the
/// largest |v|^2 over all vertices and whether any |v|^2 is not finite (a non-finite position or velocity always
/// gives one). Independent lanes for the maximum; max is exact, so the split does not change the result.
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn velocities_and_max_speed2(
    v: &mut Coords,
    x: &Coords,
    x_prev: &Coords,
    inv_h: f32,
) -> (f32, bool) {
    const LANES: usize = 16;
    let n = v.x.len();
    let mut lane_max = [0.0f32; LANES];
    let mut lane_bad = [0.0f32; LANES];
    // One lane: the velocity, then its running maximum of |v|^2 (glam's summation order) and non-finite flag.
    let lane = |p: [f32; 3], q: [f32; 3], max2: &mut f32, bad: &mut f32| {
        let u = [
            (p[0] - q[0]) * inv_h,
            (p[1] - q[1]) * inv_h,
            (p[2] - q[2]) * inv_h,
        ];
        let s2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        *max2 = if s2 > *max2 { s2 } else { *max2 };
        *bad = if s2 < f32::INFINITY { *bad } else { 1.0 };
        u
    };
    let (vx, _) = v.x[..n].as_chunks_mut::<LANES>();
    let (vy, _) = v.y[..n].as_chunks_mut::<LANES>();
    let (vz, _) = v.z[..n].as_chunks_mut::<LANES>();
    let (px, _) = x.x[..n].as_chunks::<LANES>();
    let (py, _) = x.y[..n].as_chunks::<LANES>();
    let (pz, _) = x.z[..n].as_chunks::<LANES>();
    let (qx, _) = x_prev.x[..n].as_chunks::<LANES>();
    let (qy, _) = x_prev.y[..n].as_chunks::<LANES>();
    let (qz, _) = x_prev.z[..n].as_chunks::<LANES>();
    let chunks = vx.iter_mut().zip(vy.iter_mut()).zip(vz.iter_mut());
    let positions = px.iter().zip(py).zip(pz).zip(qx.iter().zip(qy).zip(qz));
    for (((vx, vy), vz), (((px, py), pz), ((qx, qy), qz))) in chunks.zip(positions) {
        for l in 0..LANES {
            let p = [px[l], py[l], pz[l]];
            let q = [qx[l], qy[l], qz[l]];
            [vx[l], vy[l], vz[l]] = lane(p, q, &mut lane_max[l], &mut lane_bad[l]);
        }
    }
    for i in n / LANES * LANES..n {
        let p = [x.x[i], x.y[i], x.z[i]];
        let q = [x_prev.x[i], x_prev.y[i], x_prev.z[i]];
        [v.x[i], v.y[i], v.z[i]] = lane(p, q, &mut lane_max[0], &mut lane_bad[0]);
    }
    let max2 = lane_max.into_iter().fold(0.0f32, f32::max);
    (max2, lane_bad.into_iter().any(|b| b != 0.0))
}
