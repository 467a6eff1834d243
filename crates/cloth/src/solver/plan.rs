//! The solver's memory layout and colour plan: where every grid vertex lives in the solver's arrays
//! ([`memory_slots`]), and the constraint colours of one Gauss-Seidel pass as long runs of independent constraints
//! over that layout ([`colour_plan`]; the [`crate::solver`] module doc explains the layout and lists the colours).

/// The five grid stencils; each is one [`crate::ConstraintFamily`] restricted to one direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Stencil {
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
    pub(super) fn index(self) -> usize {
        self as usize
    }
}

/// How one sweep addresses its independent constraints in the solver's vertex arrays ([`memory_slots`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum SweepKind {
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
pub(super) struct ColourPlan {
    /// Memory index of every grid vertex (row-major `v = j n_x + i`), [`memory_slots`].
    pub(super) slot_of_vertex: Vec<u32>,
    /// The sweeps in solver order.
    pub(super) sweeps: Vec<Sweep>,
    /// One flag per lane of every `MaskedOffset` run, 1 if its constraint is projected, else 0 (`f32`, so the SIMD
    /// select needs no conversion).
    pub(super) pair_flags: Vec<f32>,
}

impl ColourPlan {
    /// Memory index of grid vertex `v` (row-major `v = j n_x + i`).
    #[inline]
    pub(super) fn slot(&self, v: usize) -> usize {
        self.slot_of_vertex[v] as usize
    }
}

/// One run of constraints of one stencil that share no vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Sweep {
    /// The stencil of every constraint of the run.
    pub(super) stencil: Stencil,
    /// Where the run's vertices are.
    pub(super) kind: SweepKind,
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
pub(super) fn memory_slots(nx: usize, ny: usize) -> Vec<u32> {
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

/// The colour plan of an `n_x` x `n_y` grid: sweeps in solver order ([`crate::solver`] module doc), in the layout of
/// [`memory_slots`]. Within a colour no two constraints share a vertex; colours follow each other, so the plan is
/// one Gauss-Seidel pass.
pub(super) fn colour_plan(nx: usize, ny: usize) -> ColourPlan {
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
/// Ends are swapped so that `a` is the lower index: [`project`](super::kernels::project) is symmetric in its two ends bit for bit
/// (`x_j - x_i = -(x_i - x_j)` exactly in IEEE arithmetic, and every other operation is mirrored).
pub(super) fn push_runs(plan: &mut ColourPlan, stencil: Stencil, pairs: Vec<(u32, u32)>) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ClothMesh, ClothParams, GridSpec};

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
}
