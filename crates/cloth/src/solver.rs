//! Small-step XPBD (Macklin et al. 2016, 2019): one Gauss-Seidel pass over the distance constraints per substep,
//! then collisions with friction, then velocities from positions (physics.md 3.8).
//!
//! One substep of length h, for every vertex with inverse mass w > 0:
//! 1. v <- (v + g h) max(0, 1 - c h); x_prev <- x; x <- x + v h  (symplectic Euler prediction with linear damping);
//! 2. grasped vertices are placed at the gripper's position for this substep plus their offsets (w = 0);
//! 3. each constraint C = |x_i - x_j| - l0, colour by colour, with lambda starting at 0 (one iteration, so no
//!    lambda storage): dlambda = -C / (w_i + w_j + alpha / h^2) (XPBD eq. 18 with lambda = 0),
//!    x_i += w_i dlambda n, x_j -= w_j dlambda n, n = (x_i - x_j) / |x_i - x_j|;
//! 4. collisions (boxes, planes, capsules, gripper sphere) with position-level friction, see [`crate::collide`];
//! 5. v <- (x - x_prev) / h; non-finite values or a speed above `max_speed_m_s` end the step with [`Divergence`].
//!
//! # How it is made fast
//! The solver works on its own structure-of-arrays copy of the state (one `f32` array per coordinate), loaded at the
//! start of [`Solver::step`] and stored back at its end, and exploits the regular grid: every constraint family is
//! a fixed stencil between vertex `(i, j)` and a neighbour, with one rest length per family, so no index lists are
//! read. Each family is split into colours whose constraints share no vertex (physics.md 3.1, 4), so the
//! constraints of one colour are independent and one Gauss-Seidel pass over a colour equals a Jacobi pass over it;
//! the compiler then turns each colour into SIMD loops, compiled three times by `multiversion` (AVX-512, AVX2 and
//! the x86-64 baseline SSE2; no per-machine build flags) and dispatched once to the widest the machine has
//! ([`simd_target`]). Short loops cost more per constraint than long ones (loop set-up and remainder lanes: a 39-lane
//! shear row cost about 1.1 ns per constraint, a 1,060-lane run 0.7 ns), and loops over interleaved pairs cost more
//! than loops over two separate ranges (the compiler de-interleaves them with shuffles), so the vertices are stored in
//! a layout in which every colour is a few long runs `a[k]`-`a[k + off]` over two disjoint ranges
//! ([`memory_slots`]): grouped by column class `i mod 4`, then by row in the order of the row classes
//! `j mod 4` = 0, 2, 1, 3, then by `i / 4`. A colour pairs `(i, j)` with `(i + di, j + dj)` for the vertices of some
//! column and row classes, so in this layout it pairs whole classes in step; [`push_runs`] turns each colour's pairs
//! into at most a handful of runs of 100 to 530 lanes (a lane that would bridge the end of a row is masked off,
//! [`SweepKind::MaskedOffset`]).
//!
//! The colours, in solver order:
//! - stretch x `(i, j)-(i+1, j)`: even i, odd i;
//! - stretch y `(i, j)-(i, j+1)`: even j, odd j;
//! - shear `(i, j)-(i+1, j+1)` for even j, odd j, then `(i+1, j)-(i, j+1)` for even j, odd j;
//! - bend x `(i, j)-(i+2, j)`: `i mod 4` in {0, 1}, then in {2, 3};
//! - bend y `(i, j)-(i, j+2)`: `j mod 4` in {0, 1}, then in {2, 3}.
//!
//! Every constraint is projected exactly once per substep with its family's compliance, as in the sequential order
//! of the mesh's constraint list; only the order differs (the original order is kept by
//! [`crate::reference::ReferenceSolver`], which the tests compare against). Collisions first test every vertex
//! against every collider's bounds in branch-free passes and only run the exact projection for candidates.
//! Every lane computes the same IEEE operations in the same order at every SIMD width on any x86-64 machine (no FMA,
//! no approximate reciprocal square roots, reductions only by exact max), so results are bit-identical across
//! machines and runs (tests/integration/determinism.rs checks the bits the SSE2-only build recorded).

use glam::Vec3;
use multiversion::multiversion;

use crate::collide::{CapsuleScratch, CollisionWorld, SphereMotion};
use crate::diagnostics::{Divergence, DivergenceReason};
use crate::gripper::Gripper;
use crate::mesh::ClothMesh;
use crate::params::ClothParams;
use crate::soa::Coords;
use crate::state::ClothState;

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

/// What one call to [`step`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Substeps taken.
    pub substeps: u32,
    /// Largest vertex speed in m/s at the end of the step.
    pub max_speed_m_s: f32,
    /// Vertex-collider contacts resolved in the last substep (a vertex touching two colliders counts twice).
    pub contacts_last_substep: u32,
}

/// The five grid stencils; each is one [`crate::ConstraintFamily`] restricted to one direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stencil {
    /// `(i, j)-(i+1, j)`, stretch family.
    StretchX,
    /// `(i, j)-(i, j+1)`, stretch family.
    StretchY,
    /// Both cell diagonals, shear family.
    Shear,
    /// `(i, j)-(i+2, j)`, bend family.
    BendX,
    /// `(i, j)-(i, j+2)`, bend family.
    BendY,
}

impl Stencil {
    /// Index into the per-substep coefficient table.
    fn index(self) -> usize {
        self as usize
    }
}

/// How one sweep addresses its independent constraints in the solver's vertex arrays ([`memory_slots`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SweepKind {
    /// Vertices `start + k` and `start + off + k` for `k < len` (`off >= len`, so the two ranges are disjoint).
    Offset { start: u32, off: u32, len: u32 },
    /// As `Offset`, but only the lanes `k` whose flag `ColourPlan::pair_flags[flags_at + k]` is set (a run that
    /// bridges lanes of no constraint, e.g. at the end of a row).
    MaskedOffset {
        start: u32,
        off: u32,
        len: u32,
        flags_at: u32,
    },
}

/// The sweeps of one Gauss-Seidel pass, in solver order, the lane flags of the masked sweeps, and the memory layout
/// they address.
#[derive(Clone, Debug, Default, PartialEq)]
struct ColourPlan {
    /// Memory index of every grid vertex (row-major `v = j n_x + i`), [`memory_slots`].
    slot_of_vertex: Vec<u32>,
    sweeps: Vec<Sweep>,
    /// One flag per lane of every `MaskedOffset` run, 1 if its constraint is projected, else 0 (`f32`, so the SIMD
    /// select needs no conversion).
    pair_flags: Vec<f32>,
}

impl ColourPlan {
    /// Memory index of grid vertex `v` (row-major `v = j n_x + i`).
    #[inline]
    fn slot(&self, v: usize) -> usize {
        self.slot_of_vertex[v] as usize
    }
}

/// One run of constraints of one stencil that share no vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Sweep {
    stencil: Stencil,
    kind: SweepKind,
}

/// Rest length and alpha / h^2 of one stencil for the current substep.
#[derive(Clone, Copy, Debug, Default)]
struct Coeffs {
    /// Rest length l0 in m.
    rest_m: f32,
    /// alpha / h^2 in 1/kg.
    alpha_tilde: f32,
}

/// Order of the residues mod 4 of the rows (and of the columns) in memory: 0, 2, 1, 3.
const CLASS_ORDER: [usize; 4] = [0, 2, 1, 3];

/// Memory index of every vertex `(i, j)` of an `n_x` x `n_y` grid in the solver's arrays: the vertices are grouped
/// by column class `i mod 4` (in the order 0, 1, 2, 3), within a group by row, the rows in the order of their class
/// `j mod 4` = 0, 2, 1, 3 (each class in increasing `j`), and within a row by `i / 4`. Every colour pairs vertex
/// `(i, j)` with `(i + di, j + dj)` for `(i mod 4, j mod 4)` in a fixed set, so in this layout its pairs line up into
/// a few long runs `a[k]`-`a[k + off]` (e.g. stretch x, even i: all of column class 0 against all of class 1, then 2
/// against 3), with a masked lane where a run bridges the end of a row; in row-major order most colours were one short
/// run per row.
fn memory_slots(nx: usize, ny: usize) -> Vec<u32> {
    let mut row_slot = vec![0usize; ny];
    let mut next = 0;
    for class in CLASS_ORDER {
        for j in (class..ny).step_by(4) {
            row_slot[j] = next;
            next += 1;
        }
    }
    let count = |b: usize| if nx > b { (nx - 1 - b) / 4 + 1 } else { 0 };
    let mut base = [0usize; 4];
    for b in 1..4 {
        base[b] = base[b - 1] + ny * count(b - 1);
    }
    let mut slot = vec![0u32; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            let b = i % 4;
            slot[j * nx + i] = (base[b] + row_slot[j] * count(b) + i / 4) as u32;
        }
    }
    slot
}

/// The colour plan of an `n_x` x `n_y` grid: sweeps in solver order (module doc), in the layout of
/// [`memory_slots`]. Within a colour no two constraints share a vertex; colours follow each other, so the plan is
/// one Gauss-Seidel pass.
fn colour_plan(nx: usize, ny: usize) -> ColourPlan {
    let slot = memory_slots(nx, ny);
    let mut plan = ColourPlan {
        slot_of_vertex: slot.clone(),
        ..ColourPlan::default()
    };
    // One colour: vertex (i, j) with (i + di, j + dj) for every (i, j) that `take` admits, both inside the grid.
    let mut colour = |stencil, di: usize, dj: usize, take: &dyn Fn(usize, usize) -> bool| {
        let mut pairs = Vec::new();
        for j in 0..ny.saturating_sub(dj) {
            for i in 0..nx {
                // Shear's second diagonal (i + 1, j)-(i, j + 1) is written with di = usize::MAX (i - 1).
                let i2 = i.wrapping_add(di);
                if i2 < nx && take(i, j) {
                    pairs.push((slot[j * nx + i], slot[(j + dj) * nx + i2]));
                }
            }
        }
        push_runs(&mut plan, stencil, pairs);
    };
    const LEFT: usize = usize::MAX;
    // Stretch x, even i then odd i.
    for first in 0..2 {
        colour(Stencil::StretchX, 1, 0, &|i, _| i % 2 == first);
    }
    // Stretch y, even j then odd j.
    for first in 0..2 {
        colour(Stencil::StretchY, 0, 1, &|_, j| j % 2 == first);
    }
    // Shear (i, j)-(i+1, j+1) for even j, odd j; then (i+1, j)-(i, j+1), written as (i, j)-(i-1, j+1), for even j,
    // odd j.
    for di in [1, LEFT] {
        for first in 0..2 {
            colour(Stencil::Shear, di, 1, &|_, j| j % 2 == first);
        }
    }
    // Bend x: i mod 4 in {0, 1}, then in {2, 3}.
    for first in [0, 2] {
        colour(Stencil::BendX, 2, 0, &|i, _| i % 4 / 2 == first / 2);
    }
    // Bend y: j mod 4 in {0, 1}, then in {2, 3}.
    for first in [0, 2] {
        colour(Stencil::BendY, 0, 2, &|_, j| j % 4 / 2 == first / 2);
    }
    plan
}

/// Longest gap in lanes that a run of [`push_runs`] bridges with masked lanes (a row end leaves one).
const MAX_RUN_GAP: u32 = 4;

/// Appends one colour given as memory index pairs (no index twice) as few long runs: the pairs are grouped by the
/// distance between their ends, and within a group consecutive pairs form one run `a[k]`-`a[k + off]` as long as
/// the run stays disjoint from its partner range (`len <= off`) and gaps are short; lanes in a gap are masked off.
/// Ends are swapped so that `a` is the lower index: [`project`] is symmetric in its two ends bit for bit
/// (`x_j - x_i = -(x_i - x_j)` exactly in IEEE arithmetic, and every other operation is mirrored).
fn push_runs(plan: &mut ColourPlan, stencil: Stencil, pairs: Vec<(u32, u32)>) {
    let mut by_off: Vec<(u32, u32)> = pairs
        .into_iter()
        .map(|(a, b)| if a < b { (b - a, a) } else { (a - b, b) })
        .collect();
    by_off.sort_unstable();
    let mut k = 0;
    while k < by_off.len() {
        let (off, start) = by_off[k];
        let mut end = start + 1;
        let mut lanes = vec![start];
        k += 1;
        while k < by_off.len() {
            let (o, a) = by_off[k];
            if o != off || a - start >= off || a - end > MAX_RUN_GAP {
                break;
            }
            lanes.push(a);
            end = a + 1;
            k += 1;
        }
        let len = end - start;
        let kind = if lanes.len() as u32 == len {
            SweepKind::Offset { start, off, len }
        } else {
            let flags_at = plan.pair_flags.len() as u32;
            plan.pair_flags
                .resize(plan.pair_flags.len() + len as usize, 0.0);
            for a in lanes {
                plan.pair_flags[(flags_at + a - start) as usize] = 1.0;
            }
            SweepKind::MaskedOffset {
                start,
                off,
                len,
                flags_at,
            }
        };
        plan.sweeps.push(Sweep { stencil, kind });
    }
}

/// Projects one distance constraint C = |x_i - x_j| - l0 from lambda = 0 (Macklin et al. 2016 eq. 18):
/// dlambda = -C / (w_i + w_j + alpha / h^2), x_i += w_i dlambda n, x_j -= w_j dlambda n.
#[inline(always)]
fn project(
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
fn run_sweep(p: &mut Coords, w: &[f32], flags: &[f32], kind: SweepKind, c: Coeffs) {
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

/// Prediction of one coordinate (physics.md 3.8): x_prev = x, v = (v + g h) damp, x += v h, for every vertex.
/// Kinematic vertices (w = 0) are exactly the grasped ones: their position is overwritten by the gripper right after
/// this and their velocity is recomputed from positions at the end of the substep, so predicting them too changes
/// nothing and keeps the loop free of branches (SIMD).
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn predict_axis(x: &mut [f32], x_prev: &mut [f32], v: &mut [f32], g_h: f32, damp: f32, h: f32) {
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
fn velocities_and_max_speed2(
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

/// Scratch state of the solver, reused across calls so that stepping does not allocate once sized.
#[derive(Clone, Debug, Default)]
pub struct Solver {
    /// Grid size the plan was built for.
    grid: (usize, usize),
    /// Colour plan of that grid.
    plan: ColourPlan,
    /// Inverse vertex masses in 1/kg (0 for grasped vertices). This and the coordinate arrays below hold the
    /// vertices in the plan's memory layout ([`memory_slots`]).
    inv_mass: Vec<f32>,
    /// Positions in m.
    x: Coords,
    /// Positions at the start of the substep in m.
    x_prev: Coords,
    /// Velocities in m/s.
    v: Coords,
    /// Second position buffer in m: the collision passes write into it and swap it with `x`.
    x_spare: Coords,
    /// Buffers of the capsule pass.
    capsule_scratch: CapsuleScratch,
}

impl Solver {
    /// A solver with buffers sized for `mesh` (they are resized on demand if used with another mesh).
    pub fn new(mesh: &ClothMesh) -> Solver {
        let mut solver = Solver::default();
        solver.prepare(mesh);
        solver
    }

    /// Sizes the buffers and builds the colour plan for `mesh` if needed.
    fn prepare(&mut self, mesh: &ClothMesh) {
        let spec = mesh.spec();
        let grid = (spec.n_x, spec.n_y);
        // (A grid without constraints has an empty plan but still a layout, so test the layout.)
        if self.grid != grid || self.plan.slot_of_vertex.is_empty() {
            self.plan = colour_plan(grid.0, grid.1);
            self.grid = grid;
        }
        let n = mesh.n_vertices();
        self.inv_mass.resize(n, 0.0);
        self.x.resize(n);
        self.x_prev.resize(n);
        self.v.resize(n);
        self.x_spare.resize(n);
    }

    /// Same as [`step`], reusing this solver's buffers (no allocation once sized).
    ///
    /// # Panics
    /// If `dt_s` is not finite and positive, `substeps` is 0, `state` does not match `mesh`, or an attached vertex
    /// index is out of range.
    pub fn step(
        &mut self,
        mesh: &ClothMesh,
        state: &mut ClothState,
        world: &CollisionWorld,
        params: &ClothParams,
        mut gripper: Option<(&mut Gripper, Vec3)>,
        dt_s: f32,
        substeps: u32,
    ) -> Result<StepStats, Divergence> {
        let n = mesh.n_vertices();
        assert!(
            dt_s.is_finite() && dt_s > 0.0,
            "dt_s must be finite and > 0, got {dt_s}"
        );
        assert!(substeps > 0, "substeps must be >= 1");
        assert!(
            state.positions.len() == n && state.velocities.len() == n,
            "state has {} positions and {} velocities, mesh has {n} vertices",
            state.positions.len(),
            state.velocities.len()
        );
        debug_assert!(
            params.validate().is_ok(),
            "invalid cloth params: {params:?}"
        );

        self.prepare(mesh);
        self.inv_mass.fill(1.0 / mesh.vertex_mass_kg());
        if let Some((g, _)) = &gripper {
            assert_eq!(
                g.attached.len(),
                g.offsets.len(),
                "gripper attached/offsets length mismatch"
            );
            for &a in &g.attached {
                assert!(
                    (a as usize) < n,
                    "attached vertex {a} out of range ({n} vertices)"
                );
                self.inv_mass[self.plan.slot(a as usize)] = 0.0;
            }
        }
        self.x
            .load_permuted(&state.positions, &self.plan.slot_of_vertex);
        self.v
            .load_permuted(&state.velocities, &self.plan.slot_of_vertex);

        let h = dt_s / substeps as f32;
        let start_centre = gripper.as_ref().map(|(g, _)| g.centre);
        let mut stats = StepStats {
            substeps,
            max_speed_m_s: 0.0,
            contacts_last_substep: 0,
        };
        let mut result = Ok(());
        for k in 1..=substeps {
            // Gripper path: linear from the start centre to the target; exactly the target after the last substep.
            let sphere = match (&mut gripper, start_centre) {
                (Some((g, target)), Some(c0)) => {
                    let prev = g.centre;
                    g.centre = if k == substeps {
                        *target
                    } else {
                        c0 + (*target - c0) * (k as f32 / substeps as f32)
                    };
                    Some((prev, &**g))
                }
                _ => None,
            };
            match self.substep(mesh, world, params, sphere, h, k) {
                Ok((contacts, max_speed)) => {
                    stats.contacts_last_substep = contacts;
                    stats.max_speed_m_s = max_speed;
                }
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        self.x
            .store_permuted(&mut state.positions, &self.plan.slot_of_vertex);
        self.v
            .store_permuted(&mut state.velocities, &self.plan.slot_of_vertex);
        result.map(|()| stats)
    }

    /// One substep of length `h` on the solver's arrays; `sphere` is the gripper's centre at the substep start and
    /// the gripper (already moved to its end-of-substep centre).
    fn substep(
        &mut self,
        mesh: &ClothMesh,
        world: &CollisionWorld,
        params: &ClothParams,
        sphere: Option<(Vec3, &Gripper)>,
        h: f32,
        k: u32,
    ) -> Result<(u32, f32), Divergence> {
        self.predict(params, h);
        // 2. Grasped vertices follow the gripper rigidly.
        if let Some((_, g)) = sphere {
            for (&a, &off) in g.attached.iter().zip(&g.offsets) {
                self.x.set(self.plan.slot(a as usize), g.centre + off);
            }
        }
        self.project_constraints(mesh, params, h);
        let contacts = self.collide(world, params, sphere);
        let max_speed = self.update_velocities(params, h, k)?;
        Ok((contacts, max_speed))
    }

    /// 1. Prediction: v += g h, v *= max(0, 1 - c h), x_prev = x, x += v h (physics.md 3.8).
    fn predict(&mut self, params: &ClothParams, h: f32) {
        let damp = (1.0 - params.damping_per_s * h).max(0.0);
        let g_h = params.gravity_m_s2 * h;
        predict_axis(
            &mut self.x.x,
            &mut self.x_prev.x,
            &mut self.v.x,
            g_h.x,
            damp,
            h,
        );
        predict_axis(
            &mut self.x.y,
            &mut self.x_prev.y,
            &mut self.v.y,
            g_h.y,
            damp,
            h,
        );
        predict_axis(
            &mut self.x.z,
            &mut self.x_prev.z,
            &mut self.v.z,
            g_h.z,
            damp,
            h,
        );
    }

    /// 3. One Gauss-Seidel pass over all distance constraints, colour by colour (module doc).
    fn project_constraints(&mut self, mesh: &ClothMesh, params: &ClothParams, h: f32) {
        let spec = mesh.spec();
        let (dx, dy) = (spec.spacing_x_m(), spec.spacing_y_m());
        let inv_h2 = 1.0 / (h * h);
        let coeffs = |rest_m: f32, alpha: f32| Coeffs {
            rest_m,
            alpha_tilde: alpha * inv_h2,
        };
        // Indexed by Stencil; the rest lengths of the regular grid (physics.md 3.1), one per stencil.
        let table = [
            coeffs(dx, params.stretch_compliance_m_per_n),
            coeffs(dy, params.stretch_compliance_m_per_n),
            coeffs((dx * dx + dy * dy).sqrt(), params.shear_compliance_m_per_n),
            coeffs(2.0 * dx, params.bend_compliance_m_per_n),
            coeffs(2.0 * dy, params.bend_compliance_m_per_n),
        ];
        for sweep in &self.plan.sweeps {
            run_sweep(
                &mut self.x,
                &self.inv_mass,
                &self.plan.pair_flags,
                sweep.kind,
                table[sweep.stencil.index()],
            );
        }
    }

    /// 4. Collisions of the free vertices, friction against x_prev. Returns the number of contacts.
    fn collide(
        &mut self,
        world: &CollisionWorld,
        params: &ClothParams,
        sphere: Option<(Vec3, &Gripper)>,
    ) -> u32 {
        let sphere = sphere.map(|(centre_prev, g)| SphereMotion {
            centre_prev,
            centre: g.centre,
            radius_m: g.radius_m,
        });
        world.resolve_all(
            &mut self.x,
            &mut self.x_spare,
            &mut self.capsule_scratch,
            &self.x_prev,
            &self.inv_mass,
            params.collision_margin_m,
            params.friction,
            sphere,
        )
    }

    /// 5. Velocities from positions, v = (x - x_prev) / h, and the divergence check. Returns the largest speed.
    fn update_velocities(
        &mut self,
        params: &ClothParams,
        h: f32,
        k: u32,
    ) -> Result<f32, Divergence> {
        let (max2, bad) = velocities_and_max_speed2(&mut self.v, &self.x, &self.x_prev, 1.0 / h);
        let max_speed = max2.sqrt();
        if bad || max_speed > params.max_speed_m_s {
            return Err(self.divergence(params, k));
        }
        Ok(max_speed)
    }

    /// The exact divergence report, scanned in vertex order: the first vertex with a non-finite position or
    /// velocity, else the fastest vertex (the first of equals).
    #[cold]
    fn divergence(&self, params: &ClothParams, k: u32) -> Divergence {
        let mut max2 = 0.0f32;
        let mut fastest = 0u32;
        for i in 0..self.inv_mass.len() {
            let m = self.plan.slot(i);
            let (x, v) = (self.x.get(m), self.v.get(m));
            if !(x.is_finite() && v.is_finite()) {
                return Divergence {
                    substep: k,
                    reason: DivergenceReason::NonFinite { vertex: i as u32 },
                };
            }
            let s2 = v.length_squared();
            if s2 > max2 {
                max2 = s2;
                fastest = i as u32;
            }
        }
        Divergence {
            substep: k,
            reason: DivergenceReason::TooFast {
                vertex: fastest,
                speed_m_s: max2.sqrt(),
                limit_m_s: params.max_speed_m_s,
            },
        }
    }
}
/// Advances `state` by `dt_s` in `substeps` equal XPBD substeps (module doc). If `gripper` is given it moves
/// linearly from `gripper.centre` to the target over the substeps (`centre == target` at the end), its attached
/// vertices follow it exactly (inverse mass 0) and the sphere collides with the free vertices.
///
/// `params.area_density_kg_m2` is not read here: the mass is the mesh's ([`ClothMesh::vertex_mass_kg`]). This
/// convenience function allocates two scratch vectors per call; hot loops should keep a [`Solver`] and call
/// [`Solver::step`] instead (same arguments, no allocation).
///
/// # Panics
/// As [`Solver::step`].
pub fn step(
    mesh: &ClothMesh,
    state: &mut ClothState,
    world: &CollisionWorld,
    params: &ClothParams,
    gripper: Option<(&mut Gripper, Vec3)>,
    dt_s: f32,
    substeps: u32,
) -> Result<StepStats, Divergence> {
    Solver::new(mesh).step(mesh, state, world, params, gripper, dt_s, substeps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GridSpec;

    /// The vertex pairs of one sweep, in lane order.
    fn sweep_pairs_of(kind: SweepKind, flags: &[f32]) -> Vec<(u32, u32)> {
        match kind {
            SweepKind::Offset { start, off, len } => {
                (start..start + len).map(|a| (a, a + off)).collect()
            }
            SweepKind::MaskedOffset {
                start,
                off,
                len,
                flags_at,
            } => (start..start + len)
                .filter(|a| flags[(flags_at + a - start) as usize] != 0.0)
                .map(|a| (a, a + off))
                .collect(),
        }
    }

    #[test]
    fn colour_plan_projects_every_mesh_constraint_once_with_independent_lanes() {
        let params = ClothParams::default();
        for (nx, ny) in [
            (40, 53),
            (7, 5),
            (6, 3),
            (5, 6),
            (2, 2),
            (1, 5),
            (5, 1),
            (3, 9),
            (8, 5),
            (12, 7),
            (4, 4),
        ] {
            let spec = GridSpec {
                n_x: nx,
                n_y: ny,
                width_m: 0.7,
                length_m: 0.9,
            };
            let mesh = ClothMesh::grid(&spec, &params).unwrap();
            let (dx, dy) = (spec.spacing_x_m(), spec.spacing_y_m());
            let rest = [dx, dy, (dx * dx + dy * dy).sqrt(), 2.0 * dx, 2.0 * dy];
            let mut planned = Vec::new();
            let plan = colour_plan(nx, ny);
            // Grid vertex of every memory index.
            let mut vertex_at = vec![u32::MAX; mesh.n_vertices()];
            for v in 0..mesh.n_vertices() {
                vertex_at[plan.slot(v)] = v as u32;
            }
            assert!(
                !vertex_at.contains(&u32::MAX),
                "{nx}x{ny}: layout is not a permutation"
            );
            for &sweep in &plan.sweeps {
                let pairs: Vec<(u32, u32)> = sweep_pairs_of(sweep.kind, &plan.pair_flags)
                    .into_iter()
                    .map(|(a, b)| (vertex_at[a as usize], vertex_at[b as usize]))
                    .collect();
                let (SweepKind::Offset { off, len, .. } | SweepKind::MaskedOffset { off, len, .. }) =
                    sweep.kind;
                assert!(off >= len, "{nx}x{ny}: overlapping runs in {sweep:?}");
                // Independent lanes: no vertex twice in one sweep, so the SIMD loop equals sequential projection.
                let mut seen = vec![false; mesh.n_vertices()];
                for &(a, b) in &pairs {
                    for v in [a, b] {
                        assert!(
                            !seen[v as usize],
                            "{nx}x{ny}: vertex {v} twice in {sweep:?}"
                        );
                        seen[v as usize] = true;
                    }
                    // The stencil's rest length is the mesh's rest length of that constraint, up to the rounding of
                    // the two f32 rest positions the mesh subtracts (a few ulps of 0.45 m, ~1e-7 m).
                    let l0 = (mesh.rest_positions()[a as usize]
                        - mesh.rest_positions()[b as usize])
                        .length();
                    let l = rest[sweep.stencil.index()];
                    assert!((l - l0).abs() <= 2.5e-7, "{nx}x{ny}: {a}-{b}: {l} vs {l0}");
                }
                planned.extend(pairs.into_iter().map(|(a, b)| (a.min(b), a.max(b))));
            }
            let mut expected: Vec<(u32, u32)> = mesh
                .constraints()
                .iter()
                .map(|c| (c.i.min(c.j), c.i.max(c.j)))
                .collect();
            planned.sort_unstable();
            expected.sort_unstable();
            assert_eq!(
                planned, expected,
                "{nx}x{ny}: plan differs from the mesh's constraints"
            );
        }
    }

    #[test]
    fn every_colour_of_the_default_grid_is_a_few_long_runs() {
        let plan = colour_plan(40, 53);
        // 12 colours; in the layout each is at most 8 runs (4 column classes x 2 row-class pairs), and masked lanes
        // (row ends) are a small fraction of all lanes.
        assert!(plan.sweeps.len() <= 12 * 8, "{} runs", plan.sweeps.len());
        let lanes: u32 = plan
            .sweeps
            .iter()
            .map(|s| match s.kind {
                SweepKind::Offset { len, .. } | SweepKind::MaskedOffset { len, .. } => len,
            })
            .sum();
        let masked = plan.pair_flags.iter().filter(|&&f| f == 0.0).count() as u32;
        assert!(lanes >= 12_000, "{lanes} lanes");
        assert!(masked * 20 < lanes, "{masked} masked of {lanes} lanes");
        let shortest = plan
            .sweeps
            .iter()
            .map(|s| match s.kind {
                SweepKind::Offset { len, .. } | SweepKind::MaskedOffset { len, .. } => len,
            })
            .min();
        assert!(shortest >= Some(100), "shortest run {shortest:?}");
    }

    #[test]
    fn free_fall_without_contact_follows_symplectic_euler() {
        let spec = GridSpec {
            n_x: 3,
            n_y: 3,
            width_m: 0.1,
            length_m: 0.1,
        };
        let params = ClothParams {
            damping_per_s: 0.0,
            ..ClothParams::default()
        };
        let mesh = ClothMesh::grid(&spec, &params).unwrap();
        let mut state = ClothState::placed(&mesh, Vec3::new(0.0, 0.0, 2.0), 0.0);
        let world = CollisionWorld::new(vec![], vec![], None);
        let stats = step(&mesh, &mut state, &world, &params, None, 0.01, 4).unwrap();
        assert_eq!(stats.substeps, 4);
        assert_eq!(stats.contacts_last_substep, 0);
        // After n substeps of h: v = n g h, dz = g h^2 n (n + 1) / 2. Velocities come from position differences,
        // so their f32 resolution is ulp(2 m) / h ~ 1e-4 m/s.
        let h = 0.0025f32;
        assert!((state.velocities[4].z + 4.0 * 9.81 * h).abs() < 2e-4);
        assert!((state.positions[4].z - (2.0 - 9.81 * h * h * 10.0)).abs() < 1e-6);
        assert!((stats.max_speed_m_s - 4.0 * 9.81 * h).abs() < 1e-4);
    }

    #[test]
    fn a_stretched_constraint_is_projected_by_the_xpbd_formula() {
        // Two vertices, no gravity, rest 1 m, stretched to 1.5 m; one substep of h.
        let spec = GridSpec {
            n_x: 2,
            n_y: 1,
            width_m: 1.0,
            length_m: 1.0,
        };
        let params = ClothParams {
            area_density_kg_m2: 2.0, // 1 kg per vertex
            stretch_compliance_m_per_n: 1e-3,
            damping_per_s: 0.0,
            gravity_m_s2: Vec3::ZERO,
            ..ClothParams::default()
        };
        let mesh = ClothMesh::grid(&spec, &params).unwrap();
        let mut state = ClothState::placed(&mesh, Vec3::ZERO, 0.0);
        state.positions[1].x = 1.0;
        let world = CollisionWorld::new(vec![], vec![], None);
        let h = 0.01f32;
        step(&mesh, &mut state, &world, &params, None, h, 1).unwrap();
        // dlambda = -C / (w1 + w2 + alpha / h^2) = -0.5 / (2 + 10) ; each vertex moves by dlambda.
        let moved = 0.5 / 12.0;
        assert!((state.positions[1].x - (1.0 - moved)).abs() < 1e-6);
        assert!((state.positions[0].x - (-0.5 + moved)).abs() < 1e-6);
    }
}
