//! Static colliders (capsules, boxes, planes), their broad phase, and the vertex projections with position-level
//! Coulomb friction used inside every substep (physics.md 3.4).
//!
//! Every projection keeps the vertex `margin` outside the true surface. After a vertex `p` is pushed out along the
//! contact normal `n` by `depth`, friction acts on its displacement since the substep start `x_prev` (relative to
//! the surface's own motion): `dx_t = dx - (dx . n) n`; if `|dx_t| <= mu depth` the tangential motion is removed
//! (static friction), else it is shortened by `mu depth` (kinetic friction) (Mueller et al. 2020, "Detailed rigid
//! body simulation with extended position based dynamics", sec. 3.5/3.6).

use glam::{Vec2, Vec3};
use parry3d::shape::Capsule;
use serde::{Deserialize, Serialize};

use crate::soa::Coords;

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

/// Side of the broad-phase grid cells over the capsules, in m. physics.md 3.4 proposed 10 cm; 1.5 cm cells (smaller
/// than the blanket's 3.2 cm spacing) list fewer capsules per cell and give tighter per-cell z bounds (measured
/// against 1, 1.25, 2 and 2.5 cm in docs/PERFORMANCE.md section 4). Results do not depend on it: the capsule pass
/// equals testing every capsule.
pub const BROAD_PHASE_CELL_M: f32 = 0.015;

/// Extra inflation in m of a capsule's bounding box in [`CapsuleData::may_reach`], far above the rounding error of
/// the narrow phase's distance (about 1e-7 m at bed scale), so the reject never drops a contact.
const REACH_SLACK_M: f32 = 1e-4;

/// Extra inflation in m of every capsule's x-y bounds in the broad phase. Collision margins up to this value use the
/// broad phase; larger margins fall back to testing every capsule (correct, slower). 1.5 cm: 2.5 times the default
/// margin of 6 mm, so that a push chain rarely leaves a cell's reach, and short cell lists (3 cm listed about 2.4
/// capsules per candidate vertex, 1.5 cm about 1.9; 4 % off a rollout, docs/PERFORMANCE.md section 4).
pub const BROAD_PHASE_SLACK_M: f32 = 0.015;

/// Closest point to `p` on the segment `a + t ab`, `t` in [0, 1]; `inv_len2` = 1 / |ab|^2 (0 if degenerate).
#[inline]
fn closest_on_segment(p: Vec3, a: Vec3, ab: Vec3, inv_len2: f32) -> Vec3 {
    // t = clamp(dot(p - a, b - a) / |b - a|^2, 0, 1), c = a + t (b - a) (physics.md 3.4).
    let t = ((p - a).dot(ab) * inv_len2).clamp(0.0, 1.0);
    a + ab * t
}

/// A capsule with the quantities its hot-loop test needs precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
struct CapsuleData {
    a: Vec3,
    ab: Vec3,
    inv_len2: f32,
    radius_m: f32,
    /// Highest z of the capsule surface, m.
    top_z_m: f32,
    /// Lower corner of the capsule's bounding box, inflated by [`REACH_SLACK_M`], m.
    bounds_lo_m: Vec3,
    /// Upper corner of the capsule's bounding box, inflated by [`REACH_SLACK_M`], m.
    bounds_hi_m: Vec3,
    /// Contact normal for a vertex exactly under the axis: sideways, perpendicular to the axis (+x for a vertical
    /// axis).
    under_axis_normal: Vec3,
}

impl CapsuleData {
    fn new(c: &Capsule) -> CapsuleData {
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
    /// [`resolve_capsule`] is certain to find no contact (its region, under-bulge included, lies inside the box
    /// inflated by `margin`; the slack covers rounding). A cheap exact reject in front of the narrow phase.
    #[inline]
    fn may_reach(&self, p: Vec3, margin: f32) -> bool {
        let lo = self.bounds_lo_m - Vec3::splat(margin);
        let hi = self.bounds_hi_m + Vec3::splat(margin);
        (p.x > lo.x) & (p.y > lo.y) & (p.z > lo.z) & (p.x < hi.x) & (p.y < hi.y) & (p.z < hi.z)
    }

    #[inline]
    fn closest_axis_point(&self, p: Vec3) -> Vec3 {
        closest_on_segment(p, self.a, self.ab, self.inv_len2)
    }
}

/// Signed distance in m from `p` to the surface of `capsule` (negative inside), closed form (physics.md 3.4).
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

/// One capsule of a broad-phase cell.
#[derive(Clone, Copy, Debug, PartialEq)]
struct CellItem {
    /// Index into the world's capsules.
    capsule: u32,
    /// Bound in m on the z of any point of the cell this capsule (with margin m) can touch, minus m (see
    /// `CapsuleGrid::build`).
    top_z_m: f32,
}

/// 2-D uniform grid over the capsules' inflated x-y bounds: per cell the ids of capsules that may touch it.
#[derive(Clone, Debug, PartialEq)]
struct CapsuleGrid {
    origin: Vec2,
    n_cx: usize,
    n_cy: usize,
    /// CSR offsets: the capsules of cell `k` are `items[cell_start[k]..cell_start[k + 1]]`.
    cell_start: Vec<u32>,
    items: Vec<CellItem>,
    /// Per cell, a bound in m on the z of any point of the cell that a capsule (with margin m) can touch, minus m:
    /// below the capsules' tops beside their axes (see `build`); `-inf` for an empty cell.
    cell_top_z_m: Vec<f32>,
}

impl CapsuleGrid {
    fn build(caps: &[CapsuleData]) -> CapsuleGrid {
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
                    // Distance from the cell centre to the projected axis segment (physics.md 3.4, in 2-D).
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
    fn cell_items(&self, cell: usize) -> &[CellItem] {
        &self.items[self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize]
    }

    /// The cell containing `p` in x-y, if inside the grid.
    #[inline]
    fn cell(&self, p: Vec3) -> Option<usize> {
        let fx = (p.x - self.origin.x) / BROAD_PHASE_CELL_M;
        let fy = (p.y - self.origin.y) / BROAD_PHASE_CELL_M;
        // Written so that NaN coordinates also fail the test.
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.n_cx as f32 && fy < self.n_cy as f32) {
            return None;
        }
        Some(fy as usize * self.n_cx + fx as usize)
    }
}

/// All static colliders plus a capsule broad phase built once (the body is frozen during a rollout).
#[derive(Clone, Debug)]
pub struct CollisionWorld {
    capsules: Vec<Capsule>,
    capsule_data: Vec<CapsuleData>,
    grid: CapsuleGrid,
    boxes: Vec<BoxCollider>,
    planes: Vec<Plane>,
}

impl CollisionWorld {
    /// Builds the world: static `capsules` (body parts), axis-aligned `boxes` (the mattress) and an optional floor
    /// plane at `floor_z` (solid below).
    ///
    /// Capsules are treated as resting on something: below its axis a capsule's cross-section is extruded straight
    /// down by its radius, so a vertex never gets wedged under a body part (contact normals with n_z >= 0,
    /// physics.md 3.4). [`CollisionWorld::penetration_depth_m`] still measures against the true capsule.
    pub fn new(
        capsules: Vec<Capsule>,
        boxes: Vec<BoxCollider>,
        floor_z: Option<f32>,
    ) -> CollisionWorld {
        let capsule_data: Vec<CapsuleData> = capsules.iter().map(CapsuleData::new).collect();
        let grid = CapsuleGrid::build(&capsule_data);
        CollisionWorld {
            capsules,
            capsule_data,
            grid,
            boxes,
            planes: floor_z.map(Plane::floor).into_iter().collect(),
        }
    }

    /// Adds further half-space colliders (after the floor, in the given order).
    pub fn with_planes(mut self, planes: Vec<Plane>) -> CollisionWorld {
        self.planes.extend(planes);
        self
    }

    /// The static capsules.
    pub fn capsules(&self) -> &[Capsule] {
        &self.capsules
    }

    /// The boxes.
    pub fn boxes(&self) -> &[BoxCollider] {
        &self.boxes
    }

    /// The half-spaces (the floor first, if any).
    pub fn planes(&self) -> &[Plane] {
        &self.planes
    }

    /// Depth in m of `p` inside the deepest static shape (capsule, box, half-space), 0 if outside. Measured to the
    /// true surface, not the margin shell.
    pub fn penetration_depth_m(&self, p: Vec3) -> f32 {
        let mut depth = 0.0f32;
        for c in &self.capsule_data {
            depth = depth.max(c.radius_m - (p - c.closest_axis_point(p)).length());
        }
        for b in &self.boxes {
            let inside = (p - b.min).min(b.max - p);
            if inside.cmpgt(Vec3::ZERO).all() {
                depth = depth.max(inside.min_element());
            }
        }
        for pl in &self.planes {
            depth = depth.max(pl.offset_m - pl.normal.dot(p));
        }
        depth
    }

    /// `p` moved out of every static collider to `margin` m outside its surface, without friction: for a vertex
    /// that something other than the solver left inside a collider (a gripper letting go of a vertex it carried
    /// through the body). Up to four sweeps over the colliders, since leaving one may enter another.
    pub fn pushed_out(&self, p: Vec3, margin: f32) -> Vec3 {
        let mut q = p;
        for _ in 0..4 {
            // x_prev = q: a vertex already inside leaves a box through its nearest face.
            let x_prev = q;
            if self.resolve_static(&mut q, x_prev, margin, 0.0) == 0 {
                break;
            }
        }
        q
    }

    /// Projects one free vertex `p` out of every static collider (boxes, planes, candidate capsules, in that order)
    /// with friction against `x_prev`. Returns the number of contacts.
    #[inline]
    pub(crate) fn resolve_static(&self, p: &mut Vec3, x_prev: Vec3, margin: f32, mu: f32) -> u32 {
        let mut contacts = 0;
        for b in &self.boxes {
            contacts += resolve_box(b, p, x_prev, margin, mu) as u32;
        }
        for pl in &self.planes {
            contacts += resolve_plane(pl, p, x_prev, margin, mu) as u32;
        }
        contacts + self.resolve_capsules(p, x_prev, margin, mu)
    }

    /// Projects one free vertex out of the candidate capsules of its broad-phase cell (all capsules if `margin`
    /// exceeds [`BROAD_PHASE_SLACK_M`]). Returns the number of contacts.
    #[inline]
    fn resolve_capsules(&self, p: &mut Vec3, x_prev: Vec3, margin: f32, mu: f32) -> u32 {
        let mut contacts = 0;
        if self.capsule_data.is_empty() {
            return contacts;
        }
        if margin > BROAD_PHASE_SLACK_M {
            return self.resolve_capsules_from(0, p, x_prev, margin, mu);
        }
        if let Some(cell) = self.grid.cell(*p) {
            // z test: nothing in this cell reaches up to the vertex.
            if p.z > self.grid.cell_top_z_m[cell] + margin {
                return contacts;
            }
            contacts += self.resolve_cell_capsules(cell, p, x_prev, margin, mu);
        }
        contacts
    }

    /// Projects `p`, a point of broad-phase cell `cell`, out of every capsule it is within reach of, in capsule
    /// order: exactly what testing all capsules would do (the tests check this), using the cell's list.
    ///
    /// The cell's list and its per-capsule z bounds are complete for the point where it starts. After a push the
    /// point has moved: the z bounds no longer apply, and the list stays complete only within
    /// `BROAD_PHASE_SLACK_M - margin` of the cell in x-y (a capsule is listed if it reaches within the slack of the
    /// cell). A push by depth d moves the point by at most (1 + mu) d (the normal push plus the friction
    /// correction, which is at most mu d), so once the pushes add up to that distance (a vertex that started
    /// centimetres deep inside a body part) the point finishes over all the remaining capsules.
    #[inline(always)]
    fn resolve_cell_capsules(
        &self,
        cell: usize,
        p: &mut Vec3,
        x_prev: Vec3,
        margin: f32,
        mu: f32,
    ) -> u32 {
        let mut contacts = 0;
        let mut pushed_m = 0.0f32;
        for item in self.grid.cell_items(cell) {
            // An exact reject while the point has not moved: the capsule's bound over this cell.
            if contacts == 0 && p.z > item.top_z_m + margin {
                continue;
            }
            let k = item.capsule as usize;
            let c = &self.capsule_data[k];
            // The capsule's own z test, then another exact reject, its bounding box.
            if (p.z <= c.top_z_m + margin) & c.may_reach(*p, margin)
                && let Some(depth_m) = push_out_of_capsule(c, p, x_prev, margin, mu)
            {
                contacts += 1;
                pushed_m += depth_m;
                if (1.0 + mu) * pushed_m >= BROAD_PHASE_SLACK_M - margin - REACH_SLACK_M {
                    return contacts + self.resolve_capsules_from(k + 1, p, x_prev, margin, mu);
                }
            }
        }
        contacts
    }

    /// Projects `p` out of every capsule from index `first` on that it is within reach of, in order, without the
    /// broad phase: for margins the broad phase does not cover, and to finish a push chain that left a cell's reach
    /// ([`CollisionWorld::resolve_cell_capsules`]). The z test and the bounding box only skip capsules the
    /// projection would leave alone. Not inlined, so that it does not weigh on the registers of the hot loop.
    #[inline(never)]
    fn resolve_capsules_from(
        &self,
        first: usize,
        p: &mut Vec3,
        x_prev: Vec3,
        margin: f32,
        mu: f32,
    ) -> u32 {
        let mut contacts = 0;
        for c in &self.capsule_data[first..] {
            if (p.z <= c.top_z_m + margin) & c.may_reach(*p, margin) {
                contacts += resolve_capsule(c, p, x_prev, margin, mu) as u32;
            }
        }
        contacts
    }

    /// [`CollisionWorld::resolve_capsules`] for every free vertex of `x`, with the same operations per vertex in
    /// the same order (so bit-identical results), in three passes:
    /// 1. SIMD: every free vertex's cell as in [`CapsuleGrid::cell`];
    /// 2. branch-free: the cell's z test, compacting the vertices that pass into a candidate list;
    /// 3. the exact projection of the candidates only.
    ///
    /// Most vertices (over the mattress, or above every capsule of their cell) never reach the third pass, and the
    /// first two have no data-dependent branch.
    fn resolve_capsules_soa(
        &self,
        x: &mut Coords,
        x_prev: &Coords,
        w: &[f32],
        margin: f32,
        mu: f32,
        scratch: &mut CapsuleScratch,
    ) -> u32 {
        let n = w.len();
        let mut contacts = 0;
        if margin > BROAD_PHASE_SLACK_M {
            for i in 0..n {
                if w[i] > 0.0 {
                    let mut p = x.get(i);
                    contacts += self.resolve_capsules(&mut p, x_prev.get(i), margin, mu);
                    x.set(i, p);
                }
            }
            return contacts;
        }
        let g = &self.grid;
        // 1. Each free vertex's cell, `NO_CELL` outside the grid (SIMD).
        let cells = &mut scratch.cells;
        cells.resize(n, NO_CELL);
        vertex_cells(g, &x.x[..n], &x.y[..n], w, cells);
        // 2. The cell's z test, compacting the vertices that pass into the candidates (vertex, cell) without a
        // branch.
        let flags = &mut scratch.flags;
        flags.resize(n, 0);
        candidate_flags(&g.cell_top_z_m, cells, &x.z[..n], margin, flags);
        let candidates = &mut scratch.candidates;
        candidates.clear();
        candidates.resize(n, [0, 0]);
        let mut m = 0;
        for (i, (&cell, &flag)) in cells.iter().zip(flags.iter()).enumerate() {
            candidates[m] = [i as u32, cell];
            m += flag as usize;
        }
        // 3. The projections.
        for &[i, cell] in &candidates[..m] {
            let i = i as usize;
            let mut p = x.get(i);
            contacts +=
                self.resolve_cell_capsules(cell as usize, &mut p, x_prev.get(i), margin, mu);
            x.set(i, p);
        }
        contacts
    }

    /// Resolves every free vertex (`w[i] > 0`) of the structure-of-arrays positions `x` (m) against every static
    /// collider and then the moving `sphere`, with friction against `x_prev`; returns the number of contacts.
    ///
    /// Per vertex this is exactly [`CollisionWorld::resolve_static`] followed by [`resolve_sphere`] (same
    /// operations in the same order, so bit-identical results), organised as one branch-free SIMD pass per box,
    /// plane and sphere over all vertices (each vertex only depends on itself, so the passes may run collider by
    /// collider) and one broad-phase pass for the capsules.
    pub(crate) fn resolve_all(
        &self,
        x: &mut Coords,
        spare: &mut Coords,
        scratch: &mut CapsuleScratch,
        x_prev: &Coords,
        w: &[f32],
        margin: f32,
        mu: f32,
        sphere: Option<SphereMotion>,
    ) -> u32 {
        let (qx, qy, qz) = (&x_prev.x[..], &x_prev.y[..], &x_prev.z[..]);
        let mut contacts = 0;
        // Each branch-free pass reads `x` and writes every vertex into `spare` (an unconditional store keeps the loop
        // SIMD), then the buffers swap, so `x` always holds the latest positions. Blocks of vertices that cannot
        // touch the collider (an exact, cheap SIMD test) are copied instead of projected.
        for b in &self.boxes {
            let lo = (b.min - Vec3::splat(margin)).to_array();
            let hi = (b.max + Vec3::splat(margin)).to_array();
            contacts += blockwise(
                x,
                spare,
                |px, py, pz| any_inside_box(px, py, pz, lo, hi),
                |px, py, pz, r, ox, oy, oz| {
                    resolve_box_soa(
                        b,
                        px,
                        py,
                        pz,
                        &qx[r.clone()],
                        &qy[r.clone()],
                        &qz[r.clone()],
                        &w[r],
                        ox,
                        oy,
                        oz,
                        margin,
                        mu,
                    )
                },
            );
        }
        for pl in &self.planes {
            // Usually nothing is near the floor: then the whole pass is an identity and is skipped.
            if !any_free_below_plane(&x.x, &x.y, &x.z, w, pl, margin) {
                continue;
            }
            contacts += blockwise(
                x,
                spare,
                |px, py, pz| any_below_plane(px, py, pz, pl, margin),
                |px, py, pz, r, ox, oy, oz| {
                    resolve_plane_soa(
                        pl,
                        px,
                        py,
                        pz,
                        &qx[r.clone()],
                        &qy[r.clone()],
                        &qz[r.clone()],
                        &w[r],
                        ox,
                        oy,
                        oz,
                        margin,
                        mu,
                    )
                },
            );
        }
        if !self.capsule_data.is_empty() {
            contacts += self.resolve_capsules_soa(x, x_prev, w, margin, mu, scratch);
        }
        if let Some(s) = sphere
            && any_free_in_sphere(&x.x, &x.y, &x.z, w, s.centre, s.radius_m + margin)
        {
            let reach = s.radius_m + margin;
            contacts += blockwise(
                x,
                spare,
                |px, py, pz| any_in_sphere(px, py, pz, s.centre, reach),
                |px, py, pz, r, ox, oy, oz| {
                    resolve_sphere_soa(
                        &s,
                        px,
                        py,
                        pz,
                        &qx[r.clone()],
                        &qy[r.clone()],
                        &qz[r.clone()],
                        &w[r],
                        ox,
                        oy,
                        oz,
                        margin,
                        mu,
                    )
                },
            );
        }
        contacts
    }
}

/// Reusable buffers of the capsule pass (no allocation once sized).
#[derive(Clone, Debug, Default)]
pub(crate) struct CapsuleScratch {
    /// Per vertex: its broad-phase cell, [`NO_CELL`] if it has none or is grasped.
    cells: Vec<u32>,
    /// (vertex, cell) of the vertices that may touch a capsule.
    candidates: Vec<[u32; 2]>,
    /// Per vertex: 1 if it is a candidate, else 0.
    flags: Vec<u32>,
}

/// Marks a vertex without a broad-phase cell in [`CapsuleScratch::cells`].
const NO_CELL: u32 = u32::MAX;

/// `f as u32` (truncation) for `f` in [0, 2^23), in float arithmetic that vectorises (an `as` cast saturates, which
/// SSE2 to AVX-512 code generation does lane by lane): adding and subtracting 2^23 rounds `f` to the nearest integer
/// r exactly, r - 1 if that rounded up is the floor, and the bits of r + 2^23 hold r in their mantissa. Any value
/// for other inputs (the caller discards those lanes).
#[inline(always)]
fn small_floor(f: f32) -> u32 {
    const TWO_23: f32 = 8_388_608.0;
    let r = (f + TWO_23) - TWO_23;
    let r = if r > f { r - 1.0 } else { r };
    (r + TWO_23).to_bits().wrapping_sub(TWO_23.to_bits())
}

/// For every vertex: its cell of `g` (the expressions of [`CapsuleGrid::cell`], so NaN coordinates fail too) if the
/// vertex is free (`w > 0`) and inside the grid, else [`NO_CELL`]. Branch-free and gather-free, so the loop is SIMD.
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn vertex_cells(g: &CapsuleGrid, px: &[f32], py: &[f32], w: &[f32], out: &mut [u32]) {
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
fn candidate_flags(cell_top_z_m: &[f32], cells: &[u32], pz: &[f32], margin: f32, out: &mut [u32]) {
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

/// The gripper sphere's motion during one substep, for [`CollisionWorld::resolve_all`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SphereMotion {
    /// Centre at the substep start, m.
    pub(crate) centre_prev: Vec3,
    /// Centre at the substep end, m.
    pub(crate) centre: Vec3,
    /// Radius, m.
    pub(crate) radius_m: f32,
}

/// Vertices per block of the collision passes' early-out test.
const BLOCK: usize = 32;

/// Runs one collision pass block by block from `x` into `spare` and swaps them: a block for which `maybe` is false
/// (no vertex can touch the collider) is copied, any other block goes through `resolve` (the block's positions,
/// its index range, the output slices). Returns the contacts.
#[inline]
fn blockwise(
    x: &mut Coords,
    spare: &mut Coords,
    maybe: impl Fn(&[f32], &[f32], &[f32]) -> bool,
    resolve: impl Fn(
        &[f32],
        &[f32],
        &[f32],
        std::ops::Range<usize>,
        &mut [f32],
        &mut [f32],
        &mut [f32],
    ) -> u32,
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
        if maybe(px, py, pz) {
            contacts += resolve(px, py, pz, r, ox, oy, oz);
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
fn any_inside_box(px: &[f32], py: &[f32], pz: &[f32], lo: [f32; 3], hi: [f32; 3]) -> bool {
    let mut any = false;
    for ((&x, &y), &z) in px.iter().zip(py).zip(pz) {
        any |= (x > lo[0]) & (y > lo[1]) & (z > lo[2]) & (x < hi[0]) & (y < hi[1]) & (z < hi[2]);
    }
    any
}

/// Whether any vertex is closer than `margin` to the half-space `pl` (same expression as [`resolve_plane`]).
#[inline(never)]
fn any_below_plane(px: &[f32], py: &[f32], pz: &[f32], pl: &Plane, margin: f32) -> bool {
    let nrm = pl.normal;
    let mut any = false;
    for ((&x, &y), &z) in px.iter().zip(py).zip(pz) {
        any |= nrm.x * x + nrm.y * y + nrm.z * z - pl.offset_m - margin < 0.0;
    }
    any
}

/// Whether any vertex is closer than `reach` to `centre` (same expression as [`resolve_sphere`]).
#[inline(never)]
fn any_in_sphere(px: &[f32], py: &[f32], pz: &[f32], centre: Vec3, reach: f32) -> bool {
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
fn any_free_below_plane(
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
fn any_free_in_sphere(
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

/// [`resolve_box`] for every free vertex of `p`, branch-free, written to `o` (non-contacts copied unchanged).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(crate) fn resolve_box_soa(
    b: &BoxCollider,
    px: &[f32],
    py: &[f32],
    pz: &[f32],
    qx: &[f32],
    qy: &[f32],
    qz: &[f32],
    w: &[f32],
    ox: &mut [f32],
    oy: &mut [f32],
    oz: &mut [f32],
    margin: f32,
    mu: f32,
) -> u32 {
    let lo = (b.min - Vec3::splat(margin)).to_array();
    let hi = (b.max + Vec3::splat(margin)).to_array();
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
    let block = BoxBlock {
        p: [px, py, pz],
        q: [qx, qy, qz],
        w,
        lo,
        hi,
        mu,
    };
    if several {
        box_lanes::<true>(&block, ox, oy, oz)
    } else {
        box_lanes::<false>(&block, ox, oy, oz)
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

/// The inputs of [`box_lanes`]: positions, start-of-substep positions and inverse masses of a block, the inflated
/// box and the friction coefficient.
struct BoxBlock<'a> {
    p: [&'a [f32]; 3],
    q: [&'a [f32]; 3],
    w: &'a [f32],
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
        p: [px, py, pz],
        q: [qx, qy, qz],
        w,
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

/// [`resolve_plane`] for every free vertex of `p`, branch-free, written to `o` (non-contacts copied unchanged).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(crate) fn resolve_plane_soa(
    pl: &Plane,
    px: &[f32],
    py: &[f32],
    pz: &[f32],
    qx: &[f32],
    qy: &[f32],
    qz: &[f32],
    w: &[f32],
    ox: &mut [f32],
    oy: &mut [f32],
    oz: &mut [f32],
    margin: f32,
    mu: f32,
) -> u32 {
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

/// [`resolve_sphere`] for every free vertex of `p`, branch-free, written to `o` (non-contacts copied unchanged).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn resolve_sphere_soa(
    s: &SphereMotion,
    px: &[f32],
    py: &[f32],
    pz: &[f32],
    qx: &[f32],
    qy: &[f32],
    qz: &[f32],
    w: &[f32],
    ox: &mut [f32],
    oy: &mut [f32],
    oz: &mut [f32],
    margin: f32,
    mu: f32,
) -> u32 {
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

/// Position-level Coulomb friction (module doc): `surface_motion` is the collider's displacement over the substep.
#[inline]
fn apply_friction(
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
fn resolve_box(b: &BoxCollider, p: &mut Vec3, x_prev: Vec3, margin: f32, mu: f32) -> bool {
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
fn resolve_plane(pl: &Plane, p: &mut Vec3, x_prev: Vec3, margin: f32, mu: f32) -> bool {
    let gap = pl.normal.dot(*p) - pl.offset_m - margin;
    if gap >= 0.0 {
        return false;
    }
    *p -= pl.normal * gap;
    apply_friction(p, x_prev, Vec3::ZERO, pl.normal, -gap, mu);
    true
}

/// Static capsule with the under-bulge treated as solid: for a vertex below the closest axis point (but above the
/// capsule's bottom) only the horizontal offset counts, so the contact normal has n_z >= 0 (physics.md 3.4).
#[inline(always)]
fn resolve_capsule(c: &CapsuleData, p: &mut Vec3, x_prev: Vec3, margin: f32, mu: f32) -> bool {
    push_out_of_capsule(c, p, x_prev, margin, mu).is_some()
}

/// [`resolve_capsule`], returning the penetration depth in m of a contact.
#[inline(always)]
fn push_out_of_capsule(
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
    use super::*;
    use parry3d::math::Pose;
    use parry3d::query::PointQuery;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_vec(rng: &mut ChaCha8Rng, half: f32) -> Vec3 {
        Vec3::new(
            rng.random_range(-half..half),
            rng.random_range(-half..half),
            rng.random_range(-half..half),
        )
    }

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

    fn mattress() -> BoxCollider {
        BoxCollider {
            min: Vec3::new(-0.44, -1.05, 0.43),
            max: Vec3::new(0.44, 1.05, 0.58),
        }
    }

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

    #[test]
    fn broad_phase_finds_the_same_contacts_as_testing_every_capsule() {
        // Tilted, overlapping capsules of body-like sizes, and points both anywhere and in the 4 cm shell around a
        // random capsule's reach (where the cells' z bounds and the bounding-box reject decide, and where a push
        // into a neighbouring capsule starts a chain), under-bulges included; at the solver's margin and at the
        // largest margin the broad phase takes.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let capsules: Vec<Capsule> = (0..15)
            .map(|_| {
                let a = Vec3::new(
                    rng.random_range(-0.4..0.4),
                    rng.random_range(-0.9..0.9),
                    rng.random_range(0.62..0.72),
                );
                let b = a + Vec3::new(
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.3..0.3),
                    rng.random_range(-0.08..0.08),
                );
                Capsule::new(a, b, rng.random_range(0.03..0.1))
            })
            .collect();
        let world = CollisionWorld::new(capsules.clone(), vec![], None);
        let mut contacts = 0;
        for k in 0..40_000 {
            let p0 = if k % 2 == 0 {
                Vec3::new(
                    rng.random_range(-0.7..0.7),
                    rng.random_range(-1.3..1.3),
                    rng.random_range(0.5..0.9),
                )
            } else {
                let c = &capsules[rng.random_range(0..capsules.len())];
                let axis = c.segment.a + (c.segment.b - c.segment.a) * rng.random_range(0.0..1.0);
                let dir = random_vec(&mut rng, 1.0).try_normalize().unwrap_or(Vec3::Z);
                axis + dir * (c.radius + rng.random_range(-0.02..0.02))
            };
            for margin in [0.006, BROAD_PHASE_SLACK_M] {
                let mut with_grid = p0;
                contacts += world.resolve_static(&mut with_grid, p0, margin, 0.5);
                let mut brute = p0;
                for c in &world.capsule_data {
                    resolve_capsule(c, &mut brute, p0, margin, 0.5);
                }
                assert_eq!(
                    with_grid.to_array().map(f32::to_bits),
                    brute.to_array().map(f32::to_bits),
                    "at {p0}, margin {margin}"
                );
            }
        }
        assert!(contacts > 10_000, "only {contacts} contacts");
    }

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

    #[test]
    fn penetration_depth_measures_the_true_surfaces() {
        let cap = Capsule::new(Vec3::new(0.0, -0.2, 0.7), Vec3::new(0.0, 0.2, 0.7), 0.05);
        let world = CollisionWorld::new(vec![cap], vec![mattress()], Some(0.0));
        assert!((world.penetration_depth_m(Vec3::new(0.0, 0.0, 0.72)) - 0.03).abs() < 1e-6);
        assert!((world.penetration_depth_m(Vec3::new(0.0, 0.5, 0.57)) - 0.01).abs() < 1e-6);
        assert!((world.penetration_depth_m(Vec3::new(2.0, 0.0, -0.004)) - 0.004).abs() < 1e-6);
        assert_eq!(
            world.penetration_depth_m(Vec3::new(0.0, 0.0, 0.5801 + 0.0)),
            0.0
        );
        assert_eq!(world.penetration_depth_m(Vec3::new(0.0, 0.0, 0.76)), 0.0);
    }

    #[test]
    fn simd_collision_passes_are_bit_identical_to_the_per_vertex_projections() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let capsules: Vec<Capsule> = (0..12)
            .map(|_| {
                let a = Vec3::new(
                    rng.random_range(-0.4..0.4),
                    rng.random_range(-0.9..0.9),
                    0.66,
                );
                let b = a + Vec3::new(
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.3..0.3),
                    0.02,
                );
                Capsule::new(a, b, rng.random_range(0.03..0.1))
            })
            .collect();
        let incline = Plane::new(Vec3::new(0.3, 0.0, 1.0), Vec3::new(0.0, 0.0, 0.2));
        let world =
            CollisionWorld::new(capsules, vec![mattress()], Some(0.0)).with_planes(vec![incline]);
        let sphere = SphereMotion {
            centre_prev: Vec3::new(0.1, 0.2, 0.62),
            centre: Vec3::new(0.11, 0.19, 0.64),
            radius_m: 0.05,
        };
        // 1001 vertices (not a multiple of the block size): near the mattress top, its sides, the capsules, the
        // floor, the incline and the sphere; some start inside; every 7th is kinematic.
        let n = 1001;
        let (mut x, mut prev) = (Coords::default(), Coords::default());
        x.resize(n);
        prev.resize(n);
        let mut w = vec![20.0f32; n];
        for i in 0..n {
            let p = match i % 4 {
                0 => Vec3::new(
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-1.1..1.1),
                    rng.random_range(0.55..0.62),
                ),
                1 => Vec3::new(
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(0.6..0.8),
                ),
                2 => Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.2..1.2),
                    rng.random_range(-0.01..0.5),
                ),
                _ => sphere.centre + random_vec(&mut rng, 0.07),
            };
            let q = p + random_vec(&mut rng, 0.02);
            x.set(i, q);
            prev.set(i, p);
            if i % 7 == 0 {
                w[i] = 0.0;
            }
        }
        let (margin, mu) = (0.006, 0.5);
        let contacts = resolve_all_checked(&world, &mut x, &prev, &w, margin, mu, Some(sphere));
        assert!(
            contacts > 300,
            "only {contacts} contacts: the test does not exercise the passes"
        );
    }

    #[test]
    fn box_pass_matches_the_scalar_projection_for_edge_and_corner_entries() {
        // Block 0: every vertex enters through one face (the entry parameters are never compared); block 1: one
        // vertex enters over an edge and one over a corner (they are); block 2: no vertex is inside.
        let world = CollisionWorld::new(vec![], vec![mattress()], None);
        let b = mattress();
        let n = 3 * BLOCK;
        let (mut x, mut prev) = (Coords::default(), Coords::default());
        x.resize(n);
        prev.resize(n);
        let w = vec![20.0f32; n];
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for i in 0..n {
            let inside = Vec3::new(
                rng.random_range(b.min.x + 0.01..b.max.x - 0.01),
                rng.random_range(b.min.y + 0.01..b.max.y - 0.01),
                b.max.z - rng.random_range(0.0..0.004),
            );
            let (p, q) = match (i / BLOCK, i % BLOCK) {
                (1, 3) => {
                    // Over the top-right edge: from above and beside the mattress.
                    let p = Vec3::new(b.max.x - 0.002, inside.y, b.max.z - 0.001);
                    (p, p + Vec3::new(0.02, 0.0, 0.015))
                }
                (1, 7) => {
                    // Over the top corner.
                    let p = Vec3::new(b.max.x - 0.001, b.max.y - 0.002, b.max.z - 0.003);
                    (p, p + Vec3::new(0.01, 0.02, 0.01))
                }
                (2, _) => (inside + Vec3::Z, inside + Vec3::new(0.0, 0.0, 1.01)),
                _ => (
                    inside,
                    inside + Vec3::new(0.0, 0.0, rng.random_range(0.007..0.02)),
                ),
            };
            x.set(i, p);
            prev.set(i, q);
        }
        let (margin, mu) = (0.006, 0.5);
        let contacts = resolve_all_checked(&world, &mut x, &prev, &w, margin, mu, None);
        assert_eq!(contacts as usize, 2 * BLOCK);
        // The corner vertex left through the face it crossed last, y (entry parameters x 0.3, y 0.6, z 0.1); without
        // the parameters the first axis, x, would have been taken.
        assert!(x.get(BLOCK + 7).y > b.max.y);
        assert!(x.get(BLOCK + 7).x < b.max.x + margin);
    }

    /// Runs [`CollisionWorld::resolve_all`] on `x` and asserts that every vertex and the contact count equal the
    /// scalar path ([`CollisionWorld::resolve_static`], then the sphere) bit for bit; returns the contacts.
    fn resolve_all_checked(
        world: &CollisionWorld,
        x: &mut Coords,
        prev: &Coords,
        w: &[f32],
        margin: f32,
        mu: f32,
        sphere: Option<SphereMotion>,
    ) -> u32 {
        let n = w.len();
        let mut expected = x.clone();
        let mut expected_contacts = 0;
        for i in (0..n).filter(|&i| w[i] > 0.0) {
            let mut p = expected.get(i);
            expected_contacts += world.resolve_static(&mut p, prev.get(i), margin, mu);
            if let Some(s) = sphere {
                expected_contacts += resolve_sphere(
                    s.centre_prev,
                    s.centre,
                    s.radius_m,
                    &mut p,
                    prev.get(i),
                    margin,
                    mu,
                ) as u32;
            }
            expected.set(i, p);
        }
        let mut spare = Coords::default();
        spare.resize(n);
        let contacts = world.resolve_all(
            x,
            &mut spare,
            &mut CapsuleScratch::default(),
            prev,
            w,
            margin,
            mu,
            sphere,
        );
        assert_eq!(contacts, expected_contacts);
        for i in 0..n {
            assert_eq!(
                x.get(i).to_array().map(f32::to_bits),
                expected.get(i).to_array().map(f32::to_bits),
                "vertex {i}"
            );
        }
        contacts
    }
}
