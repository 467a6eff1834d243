//! The kinematic gripper: a sphere that collides with the cloth and carries grasped vertices rigidly
//! (docs/SOLVER.md 3.5).

use glam::Vec3;

use crate::collide::CollisionWorld;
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

    /// Lets go of every vertex like [`Gripper::release`], first moving each held vertex that lies inside a static
    /// collider of `world` out to `margin_m` from its surface, at rest; returns how many were moved.
    ///
    /// Held vertices are kinematic and do not collide while attached, so a vertex grasped far below the gripper (on
    /// a fold) can be carried through the body. Left there, the first substep after the release would push it out
    /// through up to its full depth in one substep: 13 cm in 2.5 ms, above the solver's divergence limit
    /// (docs/PHYSICS.md). A release that leaves no held vertex inside a collider changes nothing.
    pub fn release_clear_of(
        &mut self,
        state: &mut ClothState,
        world: &CollisionWorld,
        margin_m: f32,
    ) -> usize {
        let mut moved = 0;
        for &v in &self.attached {
            let i = v as usize;
            if world.penetration_depth_m(state.positions[i]) > 0.0 {
                state.positions[i] = world.pushed_out(state.positions[i], margin_m);
                state.velocities[i] = Vec3::ZERO;
                moved += 1;
            }
        }
        self.release();
        moved
    }

    /// The `k` vertices of `state` nearest to `point` in x-y (ties broken by the lower index, so the choice is
    /// deterministic), in order of increasing distance (docs/SOLVER.md 3.5: the reference grasps the 4 nearest).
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
    fn release_moves_held_vertices_out_of_the_body_at_rest_and_leaves_the_others() {
        use crate::collide::BoxCollider;
        use parry3d::shape::Capsule;
        // A torso-like capsule lying along y on a mattress box whose top is z = 0.
        let radius = 0.15;
        let world = CollisionWorld::new(
            vec![Capsule::new(
                Vec3::new(0.0, -0.3, 0.15),
                Vec3::new(0.0, 0.3, 0.15),
                radius,
            )],
            vec![BoxCollider {
                min: Vec3::new(-0.5, -1.0, -0.6),
                max: Vec3::new(0.5, 1.0, 0.0),
            }],
            None,
        );
        let mesh = ClothMesh::grid(&GridSpec::default(), &ClothParams::default()).unwrap();
        let mut state = ClothState::placed(&mesh, Vec3::new(0.0, 0.0, 1.0), 0.0);
        let margin = 0.005;
        // Vertex 0: 13 cm deep in the capsule (above its axis); vertex 1: inside the mattress, 2 cm below its top;
        // vertex 2: in the air. All held, all moving with the gripper at 0.3 m/s.
        state.positions[0] = Vec3::new(0.02, 0.1, 0.15 + 0.02);
        state.positions[1] = Vec3::new(0.4, 0.8, -0.02);
        state.positions[2] = Vec3::new(0.0, 0.0, 0.8);
        for v in &mut state.velocities[..3] {
            *v = Vec3::new(0.3, 0.0, 0.0);
        }
        let mut g = Gripper::new(Vec3::new(0.0, 0.0, 0.9), 0.025);
        g.attach(&state, &[0, 1, 2]);
        let moved = g.release_clear_of(&mut state, &world, margin);
        assert_eq!(moved, 2);
        assert!(g.attached.is_empty() && g.offsets.is_empty());
        // Out along the radial direction, to the margin shell, at rest.
        let axis_point = Vec3::new(0.0, 0.1, 0.15);
        let d = state.positions[0] - axis_point;
        assert!((d.length() - (radius + margin)).abs() < 1e-5, "{d}");
        assert!(d.normalize().dot(Vec3::new(0.02, 0.0, 0.02).normalize()) > 0.9999);
        assert_eq!(state.velocities[0], Vec3::ZERO);
        // Out through the mattress's nearest face (its top), at rest.
        assert!((state.positions[1] - Vec3::new(0.4, 0.8, margin)).length() < 1e-6);
        assert_eq!(state.velocities[1], Vec3::ZERO);
        // Untouched.
        assert_eq!(state.positions[2], Vec3::new(0.0, 0.0, 0.8));
        assert_eq!(state.velocities[2], Vec3::new(0.3, 0.0, 0.0));
        for i in 0..3 {
            assert_eq!(world.penetration_depth_m(state.positions[i]), 0.0);
        }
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
