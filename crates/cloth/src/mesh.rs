//! Static topology of the blanket: a regular grid of vertices, its triangles and its distance constraints
//! (docs/SOLVER.md 3.1).
//!
//! Vertex `(i, j)` has index `j * n_x + i`; `i` runs along x (width), `j` along y (length). Constraints are stored
//! contiguously in the fixed Gauss-Seidel order of docs/SOLVER.md 3.1: structural x-edges with even `i`, with odd `i`,
//! structural y-edges with even `j`, with odd `j` (each of these four lists is internally independent), then both
//! shear diagonals of every cell, then skip-one bending distance constraints along x and along y.

use std::ops::Range;

use glam::Vec3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::params::{ClothParams, ParamsError};

/// Grid resolution and size of the flat blanket.
///
/// `n_x = 1` or `n_y = 1` gives a chain; the missing dimension then only enters the vertex mass
/// (area density x `width_m` x `length_m` / vertex count).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridSpec {
    /// Number of vertices along x (default 40).
    pub n_x: usize,
    /// Number of vertices along y (default 53).
    pub n_y: usize,
    /// Extent along x in m (default 1.257).
    pub width_m: f32,
    /// Extent along y in m (default 1.7145).
    pub length_m: f32,
}

impl Default for GridSpec {
    fn default() -> Self {
        // 40 x 53 over the reference blanket's true size (docs/REFERENCE.md 5.1): 3.22 x 3.30 cm cells, whose centres
        // are 2.31 cm from the nearest vertex, so a flat sheet has no hole at the 2.8 cm coverage radius.
        GridSpec {
            n_x: 40,
            n_y: 53,
            width_m: 1.257,
            length_m: 1.7145,
        }
    }
}

impl GridSpec {
    /// Checks that the grid has at least two vertices, fits `u32` indices and has a finite, positive size.
    pub fn validate(&self) -> Result<(), MeshError> {
        let spec_err =
            |field: &'static str, problem: String| Err(MeshError::Spec { field, problem });
        if self.n_x == 0 {
            return spec_err("n_x", "must be >= 1, got 0".into());
        }
        if self.n_y == 0 {
            return spec_err("n_y", "must be >= 1, got 0".into());
        }
        match self.n_x.checked_mul(self.n_y) {
            Some(n) if n >= 2 && n <= u32::MAX as usize => {}
            _ => {
                return spec_err(
                    "n_x * n_y",
                    format!("must be in 2..=u32::MAX, got {} x {}", self.n_x, self.n_y),
                );
            }
        }
        if !(self.width_m.is_finite() && self.width_m > 0.0) {
            return spec_err(
                "width_m",
                format!("must be finite and > 0, got {}", self.width_m),
            );
        }
        if !(self.length_m.is_finite() && self.length_m > 0.0) {
            return spec_err(
                "length_m",
                format!("must be finite and > 0, got {}", self.length_m),
            );
        }
        Ok(())
    }

    /// Vertex spacing along x in m (0 for a single column).
    pub fn spacing_x_m(&self) -> f32 {
        if self.n_x > 1 {
            self.width_m / (self.n_x - 1) as f32
        } else {
            0.0
        }
    }

    /// Vertex spacing along y in m (0 for a single row).
    pub fn spacing_y_m(&self) -> f32 {
        if self.n_y > 1 {
            self.length_m / (self.n_y - 1) as f32
        } else {
            0.0
        }
    }

    /// Number of vertices, `n_x * n_y`.
    pub fn n_vertices(&self) -> usize {
        self.n_x * self.n_y
    }

    /// Index of vertex `(i, j)`: `j * n_x + i`.
    pub fn vertex_index(&self, i: usize, j: usize) -> u32 {
        debug_assert!(i < self.n_x && j < self.n_y);
        (j * self.n_x + i) as u32
    }
}

/// A rejected mesh construction.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum MeshError {
    /// A [`GridSpec`] field is invalid.
    #[error("grid spec {field} {problem}")]
    Spec {
        /// The offending field.
        field: &'static str,
        /// What is wrong, in words.
        problem: String,
    },
    /// The material parameters are invalid.
    #[error("cloth params: {0}")]
    Params(#[from] ParamsError),
}

/// One XPBD distance constraint C = |x_i - x_j| - rest (docs/SOLVER.md 3.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct DistanceConstraint {
    pub(crate) i: u32,
    pub(crate) j: u32,
    pub(crate) rest_m: f32,
}

/// The three constraint families, each with its own compliance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ConstraintFamily {
    /// Structural x and y edges (`stretch_compliance_m_per_n`).
    Stretch,
    /// Both diagonals of every cell (`shear_compliance_m_per_n`).
    Shear,
    /// Skip-one distance constraints along x and y (`bend_compliance_m_per_n`).
    Bend,
}

impl ConstraintFamily {
    /// All families in solver order.
    pub const ALL: [ConstraintFamily; 3] = [
        ConstraintFamily::Stretch,
        ConstraintFamily::Shear,
        ConstraintFamily::Bend,
    ];

    /// This family's XPBD compliance alpha in m/N from `params`.
    pub fn compliance_m_per_n(self, params: &ClothParams) -> f32 {
        match self {
            ConstraintFamily::Stretch => params.stretch_compliance_m_per_n,
            ConstraintFamily::Shear => params.shear_compliance_m_per_n,
            ConstraintFamily::Bend => params.bend_compliance_m_per_n,
        }
    }
}

/// Static topology: flat rest positions (z = 0, centred on the origin), triangles, distance constraints and the
/// lumped vertex mass. Built once; shared by every state of the same blanket.
#[derive(Clone, Debug, PartialEq)]
pub struct ClothMesh {
    spec: GridSpec,
    rest_positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    structural_edges: Vec<[u32; 2]>,
    structural_rest_m: Vec<f32>,
    constraints: Vec<DistanceConstraint>,
    /// Index ranges into `constraints`, in the order of [`ConstraintFamily::ALL`].
    family_ranges: [Range<usize>; 3],
    vertex_mass_kg: f32,
}

impl ClothMesh {
    /// Builds the grid mesh of `spec`; the vertex mass is lumped equally, m = rho * width * length / n
    /// (docs/SOLVER.md 3.1).
    pub fn grid(spec: &GridSpec, params: &ClothParams) -> Result<ClothMesh, MeshError> {
        spec.validate()?;
        params.validate()?;
        let (nx, ny) = (spec.n_x, spec.n_y);
        let (dx, dy) = (spec.spacing_x_m(), spec.spacing_y_m());
        let x0 = if nx > 1 { -0.5 * spec.width_m } else { 0.0 };
        let y0 = if ny > 1 { -0.5 * spec.length_m } else { 0.0 };
        let mut rest_positions = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                rest_positions.push(Vec3::new(x0 + i as f32 * dx, y0 + j as f32 * dy, 0.0));
            }
        }
        let idx = |i: usize, j: usize| (j * nx + i) as u32;

        // Two triangles per cell, counter-clockwise seen from +z, so the normal is +z when flat.
        let mut triangles = Vec::with_capacity(2 * nx.saturating_sub(1) * ny.saturating_sub(1));
        for j in 0..ny.saturating_sub(1) {
            for i in 0..nx.saturating_sub(1) {
                let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            }
        }

        let mut constraints = Vec::new();
        let rest = |p: &[Vec3], a: u32, b: u32| (p[a as usize] - p[b as usize]).length();
        let push = |cons: &mut Vec<DistanceConstraint>, a: u32, b: u32| {
            cons.push(DistanceConstraint {
                i: a,
                j: b,
                rest_m: rest(&rest_positions, a, b),
            })
        };
        // Structural x-edges (i, j)-(i+1, j): even i first, then odd i; each half touches every vertex at most once.
        for parity in 0..2 {
            for j in 0..ny {
                for i in (parity..nx.saturating_sub(1)).step_by(2) {
                    push(&mut constraints, idx(i, j), idx(i + 1, j));
                }
            }
        }
        // Structural y-edges (i, j)-(i, j+1): even j first, then odd j.
        for parity in 0..2 {
            for j in (parity..ny.saturating_sub(1)).step_by(2) {
                for i in 0..nx {
                    push(&mut constraints, idx(i, j), idx(i, j + 1));
                }
            }
        }
        let n_structural = constraints.len();
        // Shear: both diagonals of every cell.
        for j in 0..ny.saturating_sub(1) {
            for i in 0..nx.saturating_sub(1) {
                push(&mut constraints, idx(i, j), idx(i + 1, j + 1));
                push(&mut constraints, idx(i + 1, j), idx(i, j + 1));
            }
        }
        let n_shear_end = constraints.len();
        // Skip-one bending distance constraints along x, then along y.
        for j in 0..ny {
            for i in 0..nx.saturating_sub(2) {
                push(&mut constraints, idx(i, j), idx(i + 2, j));
            }
        }
        for j in 0..ny.saturating_sub(2) {
            for i in 0..nx {
                push(&mut constraints, idx(i, j), idx(i, j + 2));
            }
        }
        let n_total = constraints.len();

        let structural_edges: Vec<[u32; 2]> = constraints[..n_structural]
            .iter()
            .map(|c| [c.i, c.j])
            .collect();
        let structural_rest_m = constraints[..n_structural]
            .iter()
            .map(|c| c.rest_m)
            .collect();
        let vertex_mass_kg =
            params.area_density_kg_m2 * spec.width_m * spec.length_m / (nx * ny) as f32;
        Ok(ClothMesh {
            spec: spec.clone(),
            rest_positions,
            triangles,
            structural_edges,
            structural_rest_m,
            constraints,
            family_ranges: [
                0..n_structural,
                n_structural..n_shear_end,
                n_shear_end..n_total,
            ],
            vertex_mass_kg,
        })
    }

    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.rest_positions.len()
    }

    /// Flat rest positions in m: z = 0, centred on the origin, index `j * n_x + i`.
    pub fn rest_positions(&self) -> &[Vec3] {
        &self.rest_positions
    }

    /// Triangles for rendering, two per cell, counter-clockwise seen from +z (normal +z when flat).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Structural edges (x-edges, then y-edges, in solver order), for strain statistics.
    pub fn structural_edges(&self) -> &[[u32; 2]] {
        &self.structural_edges
    }

    /// Rest length in m of each structural edge, parallel to [`ClothMesh::structural_edges`].
    pub fn structural_rest_lengths_m(&self) -> &[f32] {
        &self.structural_rest_m
    }

    /// Number of distance constraints of `family`.
    pub fn constraint_count(&self, family: ConstraintFamily) -> usize {
        self.family_ranges[family as usize].len()
    }

    /// Lumped mass of every vertex in kg.
    pub fn vertex_mass_kg(&self) -> f32 {
        self.vertex_mass_kg
    }

    /// The grid this mesh was built from.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    pub(crate) fn constraints(&self) -> &[DistanceConstraint] {
        &self.constraints
    }

    pub(crate) fn family_ranges(&self) -> &[Range<usize>; 3] {
        &self.family_ranges
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_mesh() -> ClothMesh {
        ClothMesh::grid(&GridSpec::default(), &ClothParams::default()).unwrap()
    }

    #[test]
    fn default_grid_has_expected_counts_and_mass() {
        let m = default_mesh();
        assert_eq!(m.n_vertices(), 2120);
        assert_eq!(m.triangles().len(), 2 * 39 * 52);
        assert_eq!(
            m.constraint_count(ConstraintFamily::Stretch),
            39 * 53 + 40 * 52
        );
        assert_eq!(m.constraint_count(ConstraintFamily::Shear), 2 * 39 * 52);
        assert_eq!(
            m.constraint_count(ConstraintFamily::Bend),
            38 * 53 + 40 * 51
        );
        let total_mass = m.vertex_mass_kg() * m.n_vertices() as f32;
        assert!((total_mass - 0.3 * 1.257 * 1.7145).abs() < 1e-5);
    }

    #[test]
    fn rest_positions_are_flat_centred_and_row_major() {
        let m = default_mesh();
        let p = m.rest_positions();
        assert!(p.iter().all(|v| v.z == 0.0));
        let centroid = p.iter().copied().sum::<Vec3>() / p.len() as f32;
        assert!(centroid.length() < 1e-5);
        assert!((p[1].x - p[0].x - 1.257 / 39.0).abs() < 1e-6);
        assert!((p[40].y - p[0].y - 1.7145 / 52.0).abs() < 1e-6);
        assert!((p[0] - Vec3::new(-0.6285, -0.85725, 0.0)).length() < 1e-6);
    }

    #[test]
    fn triangles_wind_counter_clockwise_seen_from_above() {
        let m = default_mesh();
        let p = m.rest_positions();
        for t in m.triangles() {
            let [a, b, c] = t.map(|k| p[k as usize]);
            assert!((b - a).cross(c - a).z > 0.0);
        }
    }

    #[test]
    fn structural_sub_lists_touch_each_vertex_at_most_once() {
        let spec = GridSpec {
            n_x: 7,
            n_y: 5,
            ..GridSpec::default()
        };
        let m = ClothMesh::grid(&spec, &ClothParams::default()).unwrap();
        // x-even, x-odd, y-even, y-odd lists are contiguous; within each a vertex appears at most once.
        let sizes = [3 * 5, 3 * 5, 2 * 7, 2 * 7];
        let mut start = 0;
        for size in sizes {
            let mut seen = vec![false; m.n_vertices()];
            for e in &m.structural_edges()[start..start + size] {
                for v in e {
                    assert!(!seen[*v as usize], "vertex {v} twice in one colour");
                    seen[*v as usize] = true;
                }
            }
            start += size;
        }
        assert_eq!(start, m.structural_edges().len());
    }

    #[test]
    fn single_column_grid_is_a_chain() {
        let spec = GridSpec {
            n_x: 1,
            n_y: 5,
            width_m: 1.0,
            length_m: 1.0,
        };
        let m = ClothMesh::grid(&spec, &ClothParams::default()).unwrap();
        assert_eq!(m.constraint_count(ConstraintFamily::Stretch), 4);
        assert_eq!(m.constraint_count(ConstraintFamily::Shear), 0);
        assert_eq!(m.constraint_count(ConstraintFamily::Bend), 3);
        assert!(m.triangles().is_empty());
        assert!(
            m.structural_rest_lengths_m()
                .iter()
                .all(|l| (l - 0.25).abs() < 1e-6)
        );
    }

    #[test]
    fn invalid_specs_are_rejected_with_the_field_name() {
        let p = ClothParams::default();
        let bad = [
            GridSpec {
                n_x: 0,
                ..GridSpec::default()
            },
            GridSpec {
                n_x: 1,
                n_y: 1,
                ..GridSpec::default()
            },
            GridSpec {
                width_m: 0.0,
                ..GridSpec::default()
            },
            GridSpec {
                length_m: f32::NAN,
                ..GridSpec::default()
            },
        ];
        let fields = ["n_x", "n_x * n_y", "width_m", "length_m"];
        for (spec, field) in bad.iter().zip(fields) {
            match ClothMesh::grid(spec, &p) {
                Err(MeshError::Spec { field: f, .. }) => assert_eq!(f, field),
                other => panic!("expected spec error for {spec:?}, got {other:?}"),
            }
        }
        let bad_params = ClothParams {
            area_density_kg_m2: -1.0,
            ..p
        };
        assert!(matches!(
            ClothMesh::grid(&GridSpec::default(), &bad_params),
            Err(MeshError::Params(_))
        ));
    }
}
