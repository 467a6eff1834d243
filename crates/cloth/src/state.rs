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
}
