//! The capsule broad phase: a uniform 2-D grid over the capsules' inflated x-y bounds, built once per
//! [`CollisionWorld`](super::CollisionWorld), listing per cell the capsules that may touch it with a bound on the
//! height they reach there.

use glam::{Vec2, Vec3};

use super::capsule::{CapsuleData, REACH_SLACK_M};

/// Side of the broad-phase grid cells over the capsules, in m. docs/SOLVER.md 3.4 proposed 10 cm; 1.5 cm cells (smaller
/// than the blanket's 3.2 cm spacing) list fewer capsules per cell and give tighter per-cell z bounds (measured
/// against 1, 1.25, 2 and 2.5 cm in docs/PERFORMANCE.md section 4). Results do not depend on it: the capsule pass
/// equals testing every capsule.
pub const BROAD_PHASE_CELL_M: f32 = 0.015;

/// Extra inflation in m of every capsule's x-y bounds in the broad phase. Collision margins up to this value use the
/// broad phase; larger margins fall back to testing every capsule (correct, slower). 1.5 cm: 2.5 times the default
/// margin of 6 mm, so that a push chain rarely leaves a cell's reach, and short cell lists (3 cm listed about 2.4
/// capsules per candidate vertex, 1.5 cm about 1.9; 4 % off a rollout, docs/PERFORMANCE.md section 4).
pub const BROAD_PHASE_SLACK_M: f32 = 0.015;

/// Marks a vertex without a broad-phase cell in [`CapsuleScratch::cells`](super::CapsuleScratch).
pub(super) const NO_CELL: u32 = u32::MAX;

/// One capsule of a broad-phase cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CellItem {
    /// Index into the world's capsules.
    pub(super) capsule: u32,
    /// Bound in m on the z of any point of the cell this capsule (with margin m) can touch, minus m (see
    /// `CapsuleGrid::build`).
    pub(super) top_z_m: f32,
}

/// 2-D uniform grid over the capsules' inflated x-y bounds: per cell the ids of capsules that may touch it.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct CapsuleGrid {
    /// Lower x-y corner of cell 0, m.
    pub(super) origin: Vec2,
    /// Number of cells along x.
    pub(super) n_cx: usize,
    /// Number of cells along y.
    pub(super) n_cy: usize,
    /// CSR offsets: the capsules of cell `k` are `items[cell_start[k]..cell_start[k + 1]]`.
    cell_start: Vec<u32>,
    /// The capsules of every cell, cell by cell.
    items: Vec<CellItem>,
    /// Per cell, a bound in m on the z of any point of the cell that a capsule (with margin m) can touch, minus m:
    /// below the capsules' tops beside their axes (see `build`); `-inf` for an empty cell.
    pub(super) cell_top_z_m: Vec<f32>,
}

impl CapsuleGrid {
    /// The grid over `caps`, indexed like them; an empty grid without cells if there are none.
    pub(super) fn build(caps: &[CapsuleData]) -> CapsuleGrid {
        if caps.is_empty() {
            return CapsuleGrid {
                origin: Vec2::ZERO,
                n_cx: 0,
                n_cy: 0,
                cell_start: vec![0],
                items: Vec::new(),
                cell_top_z_m: Vec::new(),
            };
        }
        let bounds: Vec<(Vec2, Vec2)> = caps
            .iter()
            .map(|c| {
                let b = c.a + c.ab;
                let r = c.radius_m + BROAD_PHASE_SLACK_M;
                (
                    c.a.min(b).truncate() - Vec2::splat(r),
                    c.a.max(b).truncate() + Vec2::splat(r),
                )
            })
            .collect();
        let lo = bounds
            .iter()
            .fold(Vec2::splat(f32::INFINITY), |m, b| m.min(b.0));
        let hi = bounds
            .iter()
            .fold(Vec2::splat(f32::NEG_INFINITY), |m, b| m.max(b.1));
        let n_cx = (((hi.x - lo.x) / BROAD_PHASE_CELL_M).ceil() as usize).max(1);
        let n_cy = (((hi.y - lo.y) / BROAD_PHASE_CELL_M).ceil() as usize).max(1);
        let cell_of = |v: f32, o: f32, n: usize| {
            (((v - o) / BROAD_PHASE_CELL_M).floor().max(0.0) as usize).min(n - 1)
        };
        let mut per_cell: Vec<Vec<CellItem>> = vec![Vec::new(); n_cx * n_cy];
        let mut cell_top_z_m = vec![f32::NEG_INFINITY; n_cx * n_cy];
        // Half the diagonal of a cell: a cell whose centre is farther than this plus the inflated radius from a
        // capsule's axis (projected on x-y) holds no point within the inflated radius of it.
        let half_diagonal = BROAD_PHASE_CELL_M * std::f32::consts::FRAC_1_SQRT_2;
        for (k, (bmin, bmax)) in bounds.iter().enumerate() {
            let c = &caps[k];
            let (a, ab) = (c.a.truncate(), c.ab.truncate());
            let ab_len2 = ab.length_squared();
            let keep = c.radius_m + BROAD_PHASE_SLACK_M + half_diagonal;
            for cy in cell_of(bmin.y, lo.y, n_cy)..=cell_of(bmax.y, lo.y, n_cy) {
                for cx in cell_of(bmin.x, lo.x, n_cx)..=cell_of(bmax.x, lo.x, n_cx) {
                    let centre = lo + (Vec2::new(cx as f32, cy as f32) + 0.5) * BROAD_PHASE_CELL_M;
                    // Distance from the cell centre to the projected axis segment (docs/SOLVER.md 3.4, in 2-D).
                    let t = if ab_len2 > 0.0 {
                        ((centre - a).dot(ab) / ab_len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let centre_distance = (centre - (a + ab * t)).length();
                    if centre_distance <= keep {
                        // Highest z this capsule's contact region reaches above the cell, for any margin m up to
                        // the slack s: every point q of the cell lies at least d = max(0, centre distance - half
                        // diagonal) from the projected axis, so a contact needs q_z < z_axis + sqrt((r + m)^2 - d^2)
                        // <= z_axis + sqrt((r + s)^2 - d^2) - (s - m) (the root grows at least as fast as r + m).
                        // Stored without the margin (the test adds it), plus the rounding slack.
                        let d = (centre_distance - half_diagonal).max(0.0);
                        let reach = c.radius_m + BROAD_PHASE_SLACK_M;
                        let rise = (reach * reach - d * d).max(0.0).sqrt();
                        let axis_top = c.top_z_m - c.radius_m;
                        let top = axis_top + rise - BROAD_PHASE_SLACK_M + REACH_SLACK_M;
                        per_cell[cy * n_cx + cx].push(CellItem {
                            capsule: k as u32,
                            top_z_m: top,
                        });
                        let cell_top = &mut cell_top_z_m[cy * n_cx + cx];
                        *cell_top = cell_top.max(top);
                    }
                }
            }
        }
        let mut cell_start = Vec::with_capacity(per_cell.len() + 1);
        let mut items = Vec::new();
        cell_start.push(0);
        for cell in &per_cell {
            items.extend_from_slice(cell);
            cell_start.push(items.len() as u32);
        }
        CapsuleGrid {
            origin: lo,
            n_cx,
            n_cy,
            cell_start,
            items,
            cell_top_z_m,
        }
    }

    /// The capsules of cell `cell`, in ascending order.
    #[inline]
    pub(super) fn cell_items(&self, cell: usize) -> &[CellItem] {
        &self.items[self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize]
    }

    /// The cell containing `p` in x-y, if inside the grid.
    #[inline]
    pub(super) fn cell(&self, p: Vec3) -> Option<usize> {
        let fx = (p.x - self.origin.x) / BROAD_PHASE_CELL_M;
        let fy = (p.y - self.origin.y) / BROAD_PHASE_CELL_M;
        // Written so that NaN coordinates also fail the test.
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.n_cx as f32 && fy < self.n_cy as f32) {
            return None;
        }
        Some(fy as usize * self.n_cx + fx as usize)
    }
}
