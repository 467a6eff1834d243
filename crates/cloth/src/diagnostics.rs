//! Diagnostics of a blanket: measures of a state against its mesh (structural strain, elastic, kinetic and
//! gravitational energy, the largest speed, finiteness) and the report of a diverged step ([`Divergence`]).

use glam::Vec3;
use thiserror::Error;

use crate::mesh::{ClothMesh, ConstraintFamily};
use crate::params::ClothParams;
use crate::state::ClothState;

impl ClothMesh {
    /// Engineering strain (l - l0) / l0 of every structural edge in `state`, parallel to
    /// [`ClothMesh::structural_edges`].
    pub fn edge_strain(&self, state: &ClothState) -> Vec<f32> {
        assert_eq!(
            state.positions.len(),
            self.n_vertices(),
            "state does not belong to this mesh"
        );
        self.structural_edges()
            .iter()
            .zip(self.structural_rest_lengths_m())
            .map(|(&[a, b], &l0)| {
                let l = (state.positions[a as usize] - state.positions[b as usize]).length();
                (l - l0) / l0
            })
            .collect()
    }

    /// Largest structural edge strain in `state` (0 for a mesh without structural edges).
    pub fn max_edge_strain(&self, state: &ClothState) -> f32 {
        self.edge_strain(state).into_iter().fold(0.0, f32::max)
    }

    /// Elastic energy in J stored in all distance constraints: sum of C^2 / (2 alpha) over the families with
    /// alpha > 0 (XPBD's compliant potential, Macklin et al. 2016 eq. 2 with K^-1 = alpha). Families with alpha = 0
    /// are rigid and contribute nothing.
    pub fn elastic_energy_j(&self, state: &ClothState, params: &ClothParams) -> f64 {
        let mut energy = 0.0f64;
        for (family, range) in ConstraintFamily::ALL.iter().zip(self.family_ranges()) {
            let alpha = family.compliance_m_per_n(params) as f64;
            if alpha <= 0.0 {
                continue;
            }
            for c in &self.constraints()[range.clone()] {
                let l =
                    (state.positions[c.i as usize] - state.positions[c.j as usize]).length() as f64;
                let stretch = l - c.rest_m as f64;
                energy += stretch * stretch / (2.0 * alpha);
            }
        }
        energy
    }
}

impl ClothState {
    /// Kinetic energy in J, sum of m |v|^2 / 2 with the mesh's lumped vertex mass (kinematic vertices included).
    pub fn kinetic_energy_j(&self, mesh: &ClothMesh) -> f64 {
        let m = mesh.vertex_mass_kg() as f64;
        self.velocities
            .iter()
            .map(|v| 0.5 * m * v.length_squared() as f64)
            .sum()
    }

    /// Gravitational potential energy in J, -sum of m g . x (zero at the origin), for gravity `gravity_m_s2`.
    pub fn gravitational_energy_j(&self, mesh: &ClothMesh, gravity_m_s2: Vec3) -> f64 {
        let m = mesh.vertex_mass_kg() as f64;
        let g = gravity_m_s2.as_dvec3();
        self.positions
            .iter()
            .map(|p| -m * g.dot(p.as_dvec3()))
            .sum()
    }

    /// Largest vertex speed in m/s (NaN if any velocity is NaN).
    pub fn max_speed_m_s(&self) -> f32 {
        let mut max2 = 0.0f32;
        for v in &self.velocities {
            let s2 = v.length_squared();
            if s2.is_nan() {
                return f32::NAN;
            }
            max2 = max2.max(s2);
        }
        max2.sqrt()
    }

    /// Whether every position and velocity component is finite.
    pub fn is_finite(&self) -> bool {
        self.positions.iter().all(|p| p.is_finite())
            && self.velocities.iter().all(|v| v.is_finite())
    }
}

/// Why a step was abandoned.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
pub enum DivergenceReason {
    /// A position or velocity became NaN or infinite.
    #[error("vertex {vertex} has a non-finite position or velocity")]
    NonFinite {
        /// The first offending vertex.
        vertex: u32,
    },
    /// A vertex moved faster than `ClothParams::max_speed_m_s`.
    #[error("vertex {vertex} moves at {speed_m_s} m/s, above the limit {limit_m_s} m/s")]
    TooFast {
        /// The fastest vertex.
        vertex: u32,
        /// Its speed in m/s.
        speed_m_s: f32,
        /// The limit in m/s.
        limit_m_s: f32,
    },
}

/// The simulation diverged in substep `substep` (1-based, within the failing call). The state is left as it was at
/// the end of that substep; restore a snapshot before continuing.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
#[error("cloth diverged in substep {substep}: {reason}")]
pub struct Divergence {
    /// 1-based index of the substep in which the divergence was detected.
    pub substep: u32,
    /// What went wrong.
    pub reason: DivergenceReason,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GridSpec;

    fn small_mesh() -> ClothMesh {
        let spec = GridSpec {
            n_x: 3,
            n_y: 2,
            width_m: 0.2,
            length_m: 0.1,
        };
        ClothMesh::grid(&spec, &ClothParams::default()).unwrap()
    }

    #[test]
    fn flat_mesh_has_zero_strain_and_zero_elastic_energy() {
        let m = ClothMesh::grid(&GridSpec::default(), &ClothParams::default()).unwrap();
        let s = ClothState::placed(&m, Vec3::new(0.1, 0.2, 1.5), 0.7);
        assert!(m.edge_strain(&s).iter().all(|e| e.abs() < 1e-5));
        assert!(m.elastic_energy_j(&s, &ClothParams::default()) < 1e-8);
    }

    #[test]
    fn energies_match_hand_computation() {
        let m = small_mesh();
        let mut s = ClothState::placed(&m, Vec3::new(0.0, 0.0, 2.0), 0.0);
        s.velocities[1] = Vec3::new(3.0, 0.0, 4.0);
        let mass = m.vertex_mass_kg() as f64;
        assert!((s.kinetic_energy_j(&m) - 0.5 * mass * 25.0).abs() < 1e-9);
        let pe = s.gravitational_energy_j(&m, Vec3::new(0.0, 0.0, -9.81));
        assert!((pe - 6.0 * mass * 9.81f32 as f64 * 2.0).abs() < 1e-6);
        assert!((s.max_speed_m_s() - 5.0).abs() < 1e-6);
        s.velocities[2].x = f32::NAN;
        assert!(s.max_speed_m_s().is_nan());
        assert!(!s.is_finite());
    }
}
