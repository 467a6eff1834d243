//! The stepped state of a blanket: positions and velocities of its vertices.

use glam::{Mat3, Vec3};

use crate::mesh::ClothMesh;

/// Positions (m) and velocities (m/s) of every vertex, indexed like [`ClothMesh::rest_positions`].
/// Clone it to snapshot or reset a simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct ClothState {
    /// Vertex positions in m, world frame.
    pub positions: Vec<Vec3>,
    /// Vertex velocities in m/s, world frame.
    pub velocities: Vec<Vec3>,
}

impl ClothState {
    /// The mesh placed flat at height `centre.z`, its rest centre at `centre`, rotated by `yaw_rad` about +z;
    /// zero velocity.
    pub fn placed(mesh: &ClothMesh, centre: Vec3, yaw_rad: f32) -> ClothState {
        let rotation = Mat3::from_rotation_z(yaw_rad);
        ClothState {
            positions: mesh
                .rest_positions()
                .iter()
                .map(|&p| centre + rotation * p)
                .collect(),
            velocities: vec![Vec3::ZERO; mesh.n_vertices()],
        }
    }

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ClothParams, GridSpec};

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
    fn placed_rotates_about_z_and_translates() {
        let m = small_mesh();
        let s = ClothState::placed(&m, Vec3::new(1.0, 2.0, 3.0), std::f32::consts::FRAC_PI_2);
        // Rest vertex 0 is at (-0.1, -0.05, 0); rotated by +90 deg it is at (0.05, -0.1, 0).
        assert!((s.positions[0] - Vec3::new(1.05, 1.9, 3.0)).length() < 1e-6);
        assert!(s.velocities.iter().all(|v| *v == Vec3::ZERO));
        assert_eq!(s.max_speed_m_s(), 0.0);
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
