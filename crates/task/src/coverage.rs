//! Which body points the blanket covers.
//!
//! A body point is covered when some blanket vertex lies strictly closer than the cover radius (lambda = 0.028 m)
//! in the bed plane; height is ignored (docs/REFERENCE.md section 7.1, paper eq. for C(p)):
//!
//! ```text
//! covered(p) = exists v in V : (p.x - v.x)^2 + (p.y - v.y)^2 < lambda^2
//! ```
//!
//! [`covered_points`] answers this with a uniform grid hash over the bed plane (cell size = lambda, counting-sort
//! build, 3 x 3 cell query), which is O(|P| + |V|) instead of the O(|P| |V|) scan of [`covered_points_brute_force`].
//! Both evaluate the same f32 expression in the same order, so they agree exactly; a test holds them equal.

use glam::Vec3;

/// Largest number of grid cells the hash will allocate; vertices outside the points' neighbourhood are skipped, so
/// this bounds memory even for a blanket that has been flung far away.
const MAX_CELLS: usize = 1 << 22;

/// Planar squared distance, written once so the grid and the brute-force scan compute identical bits.
#[inline]
fn planar_distance_sq(p: Vec3, v: Vec3) -> f32 {
    let dx = p.x - v.x;
    let dy = p.y - v.y;
    dx * dx + dy * dy
}

/// For every point, whether any vertex lies within `radius_m` of it in x-y (strict).
///
/// Uses a uniform grid hash; see the module docs. `radius_m` must be positive and finite.
pub fn covered_points(points: &[Vec3], vertices: &[Vec3], radius_m: f32) -> Vec<bool> {
    let mut covered = vec![false; points.len()];
    if points.is_empty() || vertices.is_empty() {
        return covered;
    }
    let r2 = radius_m * radius_m;
    // The grid spans the points' bounding box grown by one cell: a vertex farther out cannot cover any point.
    let (mut min_x, mut min_y, mut max_x, mut max_y) = (
        f32::INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NEG_INFINITY,
    );
    for p in points {
        min_x = min_x.min(p.x);
        min_y = min_y.min(p.y);
        max_x = max_x.max(p.x);
        max_y = max_y.max(p.y);
    }
    let cell = radius_m;
    min_x -= cell;
    min_y -= cell;
    let nx = (((max_x + cell - min_x) / cell).floor() as usize).saturating_add(1);
    let ny = (((max_y + cell - min_y) / cell).floor() as usize).saturating_add(1);
    if !min_x.is_finite() || !min_y.is_finite() || nx.saturating_mul(ny) > MAX_CELLS {
        return covered_points_brute_force(points, vertices, radius_m);
    }
    let cell_of = |x: f32, y: f32| -> Option<usize> {
        let cx = ((x - min_x) / cell).floor();
        let cy = ((y - min_y) / cell).floor();
        // Non-finite coordinates fail these comparisons and are skipped: they cover nothing.
        if cx >= 0.0 && cy >= 0.0 && (cx as usize) < nx && (cy as usize) < ny {
            Some(cy as usize * nx + cx as usize)
        } else {
            None
        }
    };
    // Counting sort of vertex indices by cell.
    let mut start = vec![0u32; nx * ny + 1];
    let vertex_cells: Vec<Option<usize>> = vertices.iter().map(|v| cell_of(v.x, v.y)).collect();
    for c in vertex_cells.iter().flatten() {
        start[c + 1] += 1;
    }
    for i in 0..nx * ny {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut sorted = vec![0u32; start[nx * ny] as usize];
    for (vi, c) in vertex_cells.iter().enumerate() {
        if let Some(c) = *c {
            sorted[fill[c] as usize] = vi as u32;
            fill[c] += 1;
        }
    }
    for (pi, p) in points.iter().enumerate() {
        let cx = ((p.x - min_x) / cell).floor() as isize;
        let cy = ((p.y - min_y) / cell).floor() as isize;
        'search: for gy in (cy - 1).max(0)..=(cy + 1).min(ny as isize - 1) {
            for gx in (cx - 1).max(0)..=(cx + 1).min(nx as isize - 1) {
                let c = gy as usize * nx + gx as usize;
                for &vi in &sorted[start[c] as usize..start[c + 1] as usize] {
                    if planar_distance_sq(*p, vertices[vi as usize]) < r2 {
                        covered[pi] = true;
                        break 'search;
                    }
                }
            }
        }
    }
    covered
}

/// The O(|P| |V|) reference answer to [`covered_points`]; used in tests and as the fallback for degenerate input.
pub fn covered_points_brute_force(points: &[Vec3], vertices: &[Vec3], radius_m: f32) -> Vec<bool> {
    let r2 = radius_m * radius_m;
    points
        .iter()
        .map(|p| vertices.iter().any(|v| planar_distance_sq(*p, *v) < r2))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_cloud(rng: &mut ChaCha8Rng, n: usize, half: f32) -> Vec<Vec3> {
        (0..n)
            .map(|_| {
                Vec3::new(
                    rng.random_range(-half..half),
                    rng.random_range(-half..half),
                    rng.random_range(0.0..1.0),
                )
            })
            .collect()
    }

    #[test]
    fn grid_hash_equals_brute_force_on_random_configurations() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for trial in 0..60 {
            let n_points = rng.random_range(1..800);
            let n_vertices = rng.random_range(1..1500);
            let half = rng.random_range(0.05..1.5);
            let radius = rng.random_range(0.005..0.06);
            let points = random_cloud(&mut rng, n_points, half);
            let mut vertices = random_cloud(&mut rng, n_vertices, half * 1.2);
            // Put some vertices exactly on the radius and on cell boundaries to exercise the strict test.
            for k in 0..points.len().min(20) {
                vertices.push(points[k] + Vec3::new(radius, 0.0, 0.0));
            }
            let grid = covered_points(&points, &vertices, radius);
            let brute = covered_points_brute_force(&points, &vertices, radius);
            assert_eq!(grid, brute, "trial {trial}");
        }
    }

    #[test]
    fn distance_equal_to_radius_is_not_covered() {
        let p = [Vec3::new(0.0, 0.0, 0.0)];
        assert_eq!(
            covered_points(&p, &[Vec3::new(0.5, 0.0, 9.0)], 0.5),
            vec![false]
        );
        assert_eq!(
            covered_points(&p, &[Vec3::new(0.49, 0.0, -9.0)], 0.5),
            vec![true]
        );
    }

    #[test]
    fn height_is_ignored() {
        let p = [Vec3::new(0.1, 0.2, 0.6)];
        assert_eq!(
            covered_points(&p, &[Vec3::new(0.1, 0.21, 5.0)], 0.028),
            vec![true]
        );
    }

    #[test]
    fn non_finite_and_far_vertices_cover_nothing() {
        let p = [Vec3::new(0.0, 0.0, 0.0)];
        let v = [Vec3::new(f32::NAN, 0.0, 0.0), Vec3::new(1e30, 1e30, 0.0)];
        assert_eq!(covered_points(&p, &v, 0.028), vec![false]);
    }
}
