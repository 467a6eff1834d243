//! Small-step XPBD (Macklin et al. 2016, 2019): one Gauss-Seidel pass over the distance constraints per substep,
//! then collisions with friction, then velocities from positions (physics.md 3.8).
//!
//! One substep of length h, for every vertex with inverse mass w > 0:
//! 1. v <- (v + g h) max(0, 1 - c h); x_prev <- x; x <- x + v h  (symplectic Euler prediction with linear damping);
//! 2. grasped vertices are placed at the gripper's position for this substep plus their offsets (w = 0);
//! 3. each constraint C = |x_i - x_j| - l0, in the fixed mesh order, with lambda starting at 0 (one iteration, so no
//!    lambda storage): dlambda = -C / (w_i + w_j + alpha / h^2) (XPBD eq. 18 with lambda = 0),
//!    x_i += w_i dlambda n, x_j -= w_j dlambda n, n = (x_i - x_j) / |x_i - x_j|;
//! 4. collisions (boxes, planes, capsules, gripper sphere) with position-level friction, see [`crate::collide`];
//! 5. v <- (x - x_prev) / h; non-finite values or a speed above `max_speed_m_s` end the step with [`Divergence`].

use glam::Vec3;
use thiserror::Error;

use crate::collide::{CollisionWorld, resolve_sphere};
use crate::gripper::Gripper;
use crate::mesh::{ClothMesh, ConstraintFamily};
use crate::params::ClothParams;
use crate::state::ClothState;

/// What one call to [`step`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Substeps taken.
    pub substeps: u32,
    /// Largest vertex speed in m/s at the end of the step.
    pub max_speed_m_s: f32,
    /// Vertex-collider contacts resolved in the last substep (a vertex touching two colliders counts twice).
    pub contacts_last_substep: u32,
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

/// Scratch buffers of the solver, reused across calls so that stepping does not allocate.
#[derive(Clone, Debug, Default)]
pub struct Solver {
    inv_mass: Vec<f32>,
    x_prev: Vec<Vec3>,
}

impl Solver {
    /// A solver with buffers sized for `mesh` (they are resized on demand if used with another mesh).
    pub fn new(mesh: &ClothMesh) -> Solver {
        Solver {
            inv_mass: vec![0.0; mesh.n_vertices()],
            x_prev: vec![Vec3::ZERO; mesh.n_vertices()],
        }
    }

    /// Same as [`step`], reusing this solver's buffers (no allocation once sized).
    ///
    /// # Panics
    /// If `dt_s` is not finite and positive, `substeps` is 0, `state` does not match `mesh`, or an attached vertex
    /// index is out of range.
    pub fn step(
        &mut self,
        mesh: &ClothMesh,
        state: &mut ClothState,
        world: &CollisionWorld,
        params: &ClothParams,
        mut gripper: Option<(&mut Gripper, Vec3)>,
        dt_s: f32,
        substeps: u32,
    ) -> Result<StepStats, Divergence> {
        let n = mesh.n_vertices();
        assert!(
            dt_s.is_finite() && dt_s > 0.0,
            "dt_s must be finite and > 0, got {dt_s}"
        );
        assert!(substeps > 0, "substeps must be >= 1");
        assert!(
            state.positions.len() == n && state.velocities.len() == n,
            "state has {} positions and {} velocities, mesh has {n} vertices",
            state.positions.len(),
            state.velocities.len()
        );
        debug_assert!(
            params.validate().is_ok(),
            "invalid cloth params: {params:?}"
        );

        self.inv_mass.clear();
        self.inv_mass.resize(n, 1.0 / mesh.vertex_mass_kg());
        self.x_prev.resize(n, Vec3::ZERO);
        if let Some((g, _)) = &gripper {
            assert_eq!(
                g.attached.len(),
                g.offsets.len(),
                "gripper attached/offsets length mismatch"
            );
            for &a in &g.attached {
                assert!(
                    (a as usize) < n,
                    "attached vertex {a} out of range ({n} vertices)"
                );
                self.inv_mass[a as usize] = 0.0;
            }
        }

        let h = dt_s / substeps as f32;
        let start_centre = gripper.as_ref().map(|(g, _)| g.centre);
        let mut stats = StepStats {
            substeps,
            max_speed_m_s: 0.0,
            contacts_last_substep: 0,
        };
        for k in 1..=substeps {
            // Gripper path: linear from the start centre to the target; exactly the target after the last substep.
            let sphere = match (&mut gripper, start_centre) {
                (Some((g, target)), Some(c0)) => {
                    let prev = g.centre;
                    g.centre = if k == substeps {
                        *target
                    } else {
                        c0 + (*target - c0) * (k as f32 / substeps as f32)
                    };
                    Some((prev, &**g))
                }
                _ => None,
            };
            let (contacts, max_speed) = self.substep(mesh, state, world, params, sphere, h, k)?;
            stats.contacts_last_substep = contacts;
            stats.max_speed_m_s = max_speed;
        }
        Ok(stats)
    }

    /// One substep of length `h`; `sphere` is the gripper's centre at the substep start and the gripper (already
    /// moved to its end-of-substep centre).
    fn substep(
        &mut self,
        mesh: &ClothMesh,
        state: &mut ClothState,
        world: &CollisionWorld,
        params: &ClothParams,
        sphere: Option<(Vec3, &Gripper)>,
        h: f32,
        k: u32,
    ) -> Result<(u32, f32), Divergence> {
        let x = &mut state.positions[..];
        let v = &mut state.velocities[..];
        let x_prev = &mut self.x_prev[..];
        let inv_mass = &self.inv_mass[..];

        // 1. Prediction: v += g h, v *= max(0, 1 - c h), x_prev = x, x += v h (physics.md 3.8).
        let damp = (1.0 - params.damping_per_s * h).max(0.0);
        let g_h = params.gravity_m_s2 * h;
        for i in 0..x.len() {
            x_prev[i] = x[i];
            if inv_mass[i] > 0.0 {
                let vi = (v[i] + g_h) * damp;
                v[i] = vi;
                x[i] += vi * h;
            }
        }
        // 2. Grasped vertices follow the gripper rigidly.
        if let Some((_, g)) = sphere {
            for (&a, &off) in g.attached.iter().zip(&g.offsets) {
                x[a as usize] = g.centre + off;
            }
        }

        // 3. One Gauss-Seidel pass over the distance constraints, family by family, lambda = 0 at the start:
        // dlambda = -C / (w_i + w_j + alpha / h^2) (Macklin et al. 2016 eq. 18).
        let inv_h2 = 1.0 / (h * h);
        let cons = mesh.constraints();
        for (family, range) in ConstraintFamily::ALL.iter().zip(mesh.family_ranges()) {
            let alpha_tilde = family.compliance_m_per_n(params) * inv_h2;
            for c in &cons[range.clone()] {
                let (i, j) = (c.i as usize, c.j as usize);
                let (wi, wj) = (inv_mass[i], inv_mass[j]);
                let denom_w = wi + wj;
                if denom_w == 0.0 {
                    continue;
                }
                let d = x[i] - x[j];
                let len = d.length();
                if len <= 1e-9 {
                    continue;
                }
                // s = dlambda / |d|, so that the correction along n = d / |d| is d * s.
                let s = -(len - c.rest_m) / ((denom_w + alpha_tilde) * len);
                x[i] += d * (s * wi);
                x[j] -= d * (s * wj);
            }
        }

        // 4. Collisions of the free vertices, friction against x_prev.
        let margin = params.collision_margin_m;
        let mu = params.friction;
        let mut contacts = 0u32;
        for i in 0..x.len() {
            if inv_mass[i] == 0.0 {
                continue;
            }
            let mut p = x[i];
            contacts += world.resolve_static(&mut p, x_prev[i], margin, mu);
            if let Some((c_prev, g)) = sphere {
                contacts +=
                    resolve_sphere(c_prev, g.centre, g.radius_m, &mut p, x_prev[i], margin, mu)
                        as u32;
            }
            x[i] = p;
        }

        // 5. Velocities from positions, divergence check.
        let inv_h = 1.0 / h;
        let mut max2 = 0.0f32;
        let mut fastest = 0u32;
        for i in 0..x.len() {
            let vi = (x[i] - x_prev[i]) * inv_h;
            v[i] = vi;
            if !(x[i].is_finite() && vi.is_finite()) {
                return Err(Divergence {
                    substep: k,
                    reason: DivergenceReason::NonFinite { vertex: i as u32 },
                });
            }
            let s2 = vi.length_squared();
            if s2 > max2 {
                max2 = s2;
                fastest = i as u32;
            }
        }
        let max_speed = max2.sqrt();
        if max_speed > params.max_speed_m_s {
            return Err(Divergence {
                substep: k,
                reason: DivergenceReason::TooFast {
                    vertex: fastest,
                    speed_m_s: max_speed,
                    limit_m_s: params.max_speed_m_s,
                },
            });
        }
        Ok((contacts, max_speed))
    }
}

/// Advances `state` by `dt_s` in `substeps` equal XPBD substeps (module doc). If `gripper` is given it moves
/// linearly from `gripper.centre` to the target over the substeps (`centre == target` at the end), its attached
/// vertices follow it exactly (inverse mass 0) and the sphere collides with the free vertices.
///
/// `params.area_density_kg_m2` is not read here: the mass is the mesh's ([`ClothMesh::vertex_mass_kg`]). This
/// convenience function allocates two scratch vectors per call; hot loops should keep a [`Solver`] and call
/// [`Solver::step`] instead (same arguments, no allocation).
///
/// # Panics
/// As [`Solver::step`].
pub fn step(
    mesh: &ClothMesh,
    state: &mut ClothState,
    world: &CollisionWorld,
    params: &ClothParams,
    gripper: Option<(&mut Gripper, Vec3)>,
    dt_s: f32,
    substeps: u32,
) -> Result<StepStats, Divergence> {
    Solver::new(mesh).step(mesh, state, world, params, gripper, dt_s, substeps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GridSpec;

    #[test]
    fn free_fall_without_contact_follows_symplectic_euler() {
        let spec = GridSpec {
            n_x: 3,
            n_y: 3,
            width_m: 0.1,
            length_m: 0.1,
        };
        let params = ClothParams {
            damping_per_s: 0.0,
            ..ClothParams::default()
        };
        let mesh = ClothMesh::grid(&spec, &params).unwrap();
        let mut state = ClothState::placed(&mesh, Vec3::new(0.0, 0.0, 2.0), 0.0);
        let world = CollisionWorld::new(vec![], vec![], None);
        let stats = step(&mesh, &mut state, &world, &params, None, 0.01, 4).unwrap();
        assert_eq!(stats.substeps, 4);
        assert_eq!(stats.contacts_last_substep, 0);
        // After n substeps of h: v = n g h, dz = g h^2 n (n + 1) / 2. Velocities come from position differences,
        // so their f32 resolution is ulp(2 m) / h ~ 1e-4 m/s.
        let h = 0.0025f32;
        assert!((state.velocities[4].z + 4.0 * 9.81 * h).abs() < 2e-4);
        assert!((state.positions[4].z - (2.0 - 9.81 * h * h * 10.0)).abs() < 1e-6);
        assert!((stats.max_speed_m_s - 4.0 * 9.81 * h).abs() < 1e-4);
    }

    #[test]
    fn a_stretched_constraint_is_projected_by_the_xpbd_formula() {
        // Two vertices, no gravity, rest 1 m, stretched to 1.5 m; one substep of h.
        let spec = GridSpec {
            n_x: 2,
            n_y: 1,
            width_m: 1.0,
            length_m: 1.0,
        };
        let params = ClothParams {
            area_density_kg_m2: 2.0, // 1 kg per vertex
            stretch_compliance_m_per_n: 1e-3,
            damping_per_s: 0.0,
            gravity_m_s2: Vec3::ZERO,
            ..ClothParams::default()
        };
        let mesh = ClothMesh::grid(&spec, &params).unwrap();
        let mut state = ClothState::placed(&mesh, Vec3::ZERO, 0.0);
        state.positions[1].x = 1.0;
        let world = CollisionWorld::new(vec![], vec![], None);
        let h = 0.01f32;
        step(&mesh, &mut state, &world, &params, None, h, 1).unwrap();
        // dlambda = -C / (w1 + w2 + alpha / h^2) = -0.5 / (2 + 10) ; each vertex moves by dlambda.
        let moved = 0.5 / 12.0;
        assert!((state.positions[1].x - (1.0 - moved)).abs() < 1e-6);
        assert!((state.positions[0].x - (-0.5 + moved)).abs() < 1e-6);
    }
}
