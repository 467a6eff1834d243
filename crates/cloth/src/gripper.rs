//! The kinematic gripper: a sphere that collides with the cloth and carries grasped vertices rigidly
//! (physics.md 3.5).

use glam::Vec3;

use crate::state::ClothState;

/// A kinematic sphere; `attached` vertices follow it rigidly at `offsets` (vertex - centre at grasp time) and have
/// inverse mass 0 while attached. Free vertices collide with the sphere.
#[derive(Clone, Debug, PartialEq)]
pub struct Gripper {
    /// Sphere centre in m.
    pub centre: Vec3,
    /// Sphere radius in m.
    pub radius_m: f32,
    /// Indices of the grasped vertices.
    pub attached: Vec<u32>,
    /// Offset in m of each grasped vertex from `centre`, parallel to `attached`.
    pub offsets: Vec<Vec3>,
}

impl Gripper {
    /// A gripper at `centre` with nothing attached.
    pub fn new(centre: Vec3, radius_m: f32) -> Gripper {
        Gripper {
            centre,
            radius_m,
            attached: Vec::new(),
            offsets: Vec::new(),
        }
    }

    /// Grasps `vertices` (replacing any previous grasp), recording their current offsets from the centre.
    ///
    /// # Panics
    /// If a vertex index is out of range for `state`.
    pub fn attach(&mut self, state: &ClothState, vertices: &[u32]) {
        self.attached.clear();
        self.offsets.clear();
        for &v in vertices {
            let p = state.positions.get(v as usize).unwrap_or_else(|| {
                panic!(
                    "vertex {v} out of range ({} vertices)",
                    state.positions.len()
                )
            });
            self.attached.push(v);
            self.offsets.push(*p - self.centre);
        }
    }

    /// Lets go of every vertex; the sphere stays a collider.
    pub fn release(&mut self) {
        self.attached.clear();
        self.offsets.clear();
    }

    /// The `k` vertices of `state` nearest to `point` in x-y (ties broken by the lower index, so the choice is
    /// deterministic), in order of increasing distance (physics.md 3.5: the reference grasps the 4 nearest).
    pub fn nearest_vertices_xy(state: &ClothState, point: Vec3, k: usize) -> Vec<u32> {
        let mut order: Vec<(f32, u32)> = state
            .positions
            .iter()
            .enumerate()
            .map(|(i, p)| ((p.truncate() - point.truncate()).length_squared(), i as u32))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        order.into_iter().take(k).map(|(_, i)| i).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ClothMesh, ClothParams, GridSpec};

    #[test]
    fn attach_records_offsets_and_release_clears_them() {
        let mesh = ClothMesh::grid(&GridSpec::default(), &ClothParams::default()).unwrap();
        let state = ClothState::placed(&mesh, Vec3::new(0.0, 0.0, 1.0), 0.0);
        let mut g = Gripper::new(Vec3::new(0.0, 0.0, 1.0), 0.025);
        let near = Gripper::nearest_vertices_xy(&state, g.centre, 4);
        assert_eq!(near.len(), 4);
        g.attach(&state, &near);
        for (v, off) in g.attached.iter().zip(&g.offsets) {
            assert!((g.centre + *off - state.positions[*v as usize]).length() < 1e-6);
            // 40 x 53 grid: a vertex row lies on y = 0, columns at x = +-1.6 cm, so the 4 nearest are within 4 cm.
            assert!(off.length() < 0.04);
        }
        g.release();
        assert!(g.attached.is_empty() && g.offsets.is_empty());
        assert_eq!(g.radius_m, 0.025);
    }

    #[test]
    fn nearest_vertices_break_ties_by_index() {
        let mesh = ClothMesh::grid(
            &GridSpec {
                n_x: 2,
                n_y: 2,
                width_m: 1.0,
                length_m: 1.0,
            },
            &ClothParams::default(),
        )
        .unwrap();
        let state = ClothState::placed(&mesh, Vec3::ZERO, 0.0);
        // The centre is equidistant from all four corners.
        assert_eq!(
            Gripper::nearest_vertices_xy(&state, Vec3::ZERO, 3),
            vec![0, 1, 2]
        );
        assert_eq!(
            Gripper::nearest_vertices_xy(&state, Vec3::new(0.4, 0.4, 9.0), 1),
            vec![3]
        );
    }
}
