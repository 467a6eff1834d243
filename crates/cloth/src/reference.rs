//! The original scalar implementation of the XPBD substep, kept as the reference the fast [`crate::Solver`] is
//! tested and benchmarked against.
//!
//! It runs the same physics (see [`crate::Solver`]): prediction, grasp, one Gauss-Seidel pass over the
//! distance constraints, collisions with friction, velocities and the divergence check. It differs from the fast
//! solver only in how the work is organised: the constraints are projected one at a time in the sequential order
//! of the mesh's constraint list (shear and bending are not coloured), each with its own rest length, on
//! array-of-structs positions. Its numbers therefore differ from the fast solver's by the usual reordering effect
//! of Gauss-Seidel (a fraction of the per-substep residual), not by a different model.

use glam::Vec3;

use crate::collide::{CollisionWorld, resolve_sphere};
use crate::diagnostics::{Divergence, DivergenceReason};
use crate::gripper::Gripper;
use crate::mesh::{ClothMesh, ConstraintFamily};
use crate::params::ClothParams;
use crate::solver::StepStats;
use crate::state::ClothState;

/// The original scalar solver: array-of-structs positions, the explicit constraint list of [`ClothMesh`] in its
/// sequential Gauss-Seidel order (docs/SOLVER.md 3.1), one vertex at a time through the colliders.
#[derive(Clone, Debug, Default)]
pub struct ReferenceSolver {
    inv_mass: Vec<f32>,
    x_prev: Vec<Vec3>,
}

impl ReferenceSolver {
    /// A solver with buffers sized for `mesh` (they are resized on demand if used with another mesh).
    pub fn new(mesh: &ClothMesh) -> ReferenceSolver {
        ReferenceSolver {
            inv_mass: vec![0.0; mesh.n_vertices()],
            x_prev: vec![Vec3::ZERO; mesh.n_vertices()],
        }
    }

    /// Same contract as [`crate::Solver::step`], computed by the original scalar code.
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

        // 1. Prediction: v += g h, v *= max(0, 1 - c h), x_prev = x, x += v h (docs/SOLVER.md 3.8).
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
