//! One rollout, exactly the reference sequence (docs/REFERENCE.md section 6):
//!
//! 1. scale the action: grasp g = (0.44 gx, 1.05 gy), release r = (0.44 rx, 1.05 ry);
//! 2. take the 4 blanket vertices nearest to g in x-y (ties by index); "clipped" when none is within 2.8 cm
//!    (recorded only, the grasp still happens); with `rollout.grasp = "pinch"` instead the up to 4 vertices
//!    nearest in 3-D to the top-layer contact under g, within the pinch radius ([`crate::grasp`]; a pinch that
//!    takes nothing leaves the blanket as it lies, and the rollout scores it unchanged);
//! 3. put the gripper sphere on the nearest of them (on the contact, for a pinch), attach the vertices at their
//!    offsets;
//! 4. lift: while z <= mattress top + 0.40 m, raise by 5 mm and step once (10 ms);
//! 5. move: n = max over x, y of |floor(d_i / 5 mm)| steps (Python floor division), each moving d / n, where
//!    d = r - (x-y of the grasped vertex);
//! 6. hold 20 steps; release (the gripper sphere stops colliding; a held vertex left inside a static collider is set
//!    on its surface at rest); settle 50 steps;
//! 7. score the final blanket (coverage, reward with the scene's pruning, metrics).
//!
//! The opt-in action spaces (docs/ACTIONS.md) run steps 2 to 6 once per pull of the action: a `via-point` action
//! moves through its via point along two straight segments, each at the pull's speed; a `two-pulls` action runs
//! the whole schedule twice, the second grasp on the blanket the first left. Step 7 scores the final blanket once.
//!
//! A diverged simulation (non-finite or exploding velocities) is an [`Outcome`], not an error: the rollout stops
//! and scores the scene's worst possible reward, so optimisers carry on.

use cloth::{ClothState, Gripper, Solver, Vec3};
use serde::{Deserialize, Serialize};

use crate::action_space::PullPath;
use crate::grasp::{self, Grasp};
use crate::{Action, Counts, Metrics, Reward, Scene, coverage, reward};

/// A phase of the rollout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Raising the grasped vertices.
    Lift,
    /// Moving toward the release point.
    Move,
    /// Holding above the release point.
    Hold,
    /// After the release.
    Settle,
}

/// How the rollout ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Outcome {
    /// The whole schedule ran.
    Completed,
    /// The simulation blew up; the rollout stopped at `step`.
    Diverged {
        /// Control step (counted from the start of the lift) at which the solver reported divergence.
        step: u32,
        /// The phase it happened in.
        phase: Phase,
        /// What the solver saw.
        reason: String,
    },
}

impl Outcome {
    /// Which way it ended, without the details.
    pub fn kind(&self) -> OutcomeKind {
        match self {
            Outcome::Completed => OutcomeKind::Completed,
            Outcome::Diverged { .. } => OutcomeKind::Diverged,
        }
    }
}

/// Which way a rollout ended: what a collection record keeps of an [`Outcome`] (serialised `completed` /
/// `diverged`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutcomeKind {
    /// The whole schedule ran.
    Completed,
    /// The simulation blew up.
    Diverged,
}

impl OutcomeKind {
    /// `completed` or `diverged`, as in the files and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            OutcomeKind::Completed => "completed",
            OutcomeKind::Diverged => "diverged",
        }
    }
}

/// Control steps spent in each phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PhaseSteps {
    /// Lift steps.
    pub lift: u32,
    /// Move steps.
    pub r#move: u32,
    /// Hold steps.
    pub hold: u32,
    /// Settle steps after the release.
    pub settle: u32,
}

impl PhaseSteps {
    /// All control steps.
    pub fn total(&self) -> u32 {
        self.lift + self.r#move + self.hold + self.settle
    }
}

/// What one control step looked like, for observers (recorders, penetration checks).
pub struct StepView<'a> {
    /// Current phase.
    pub phase: Phase,
    /// Which pull of the action (0-based; always 0 outside `two-pulls`).
    pub pull: u32,
    /// Control step counted from the start of the lift.
    pub step: u32,
    /// Blanket state after the step.
    pub cloth: &'a ClothState,
    /// The gripper after the step (nothing attached once released).
    pub gripper: &'a Gripper,
}

/// What one pull of a rollout did (a `two-pulls` action has two, the other spaces one).
#[derive(Clone, Debug)]
pub struct PullRecord {
    /// Commanded grasp point, metres.
    pub grasp_m: [f32; 2],
    /// x-y where the pull really starts, metres: the grasped (nearest) vertex, or the contact of a pinch (which is
    /// the commanded grasp point).
    pub grasped_vertex_m: [f32; 2],
    /// The via point the move passed through (`via-point` only), metres.
    pub via_m: Option<[f32; 2]>,
    /// Release point, metres.
    pub release_m: [f32; 2],
    /// Distance from the grasp point to the nearest vertex in x-y, metres.
    pub nearest_vertex_m: f32,
    /// True when no vertex was within the clip radius of the grasp point (docs/REFERENCE.md 6, step 5), or when a
    /// pinch took nothing.
    pub clipped: bool,
    /// Grasped vertex indices, nearest first (empty when a pinch took nothing).
    pub anchors: Vec<u32>,
    /// Control steps per phase of this pull.
    pub steps: PhaseSteps,
}

impl PullRecord {
    /// Length of the gripper's path while holding, in the bed plane, metres: from `from` (the grasped vertex or
    /// the commanded grasp, `reward.distance_from`) through the via point (if any) to the release point. For a
    /// straight pull this is the reference's pull distance (docs/REFERENCE.md section 7); for the other spaces
    /// the sum of the segments' lengths (docs/ACTIONS.md, "Reward").
    pub fn path_length_m(&self, from: [f32; 2]) -> f32 {
        let mut length_m = 0.0f32;
        let mut at = from;
        for w in self.via_m.into_iter().chain([self.release_m]) {
            length_m += ((w[0] - at[0]).powi(2) + (w[1] - at[1]).powi(2)).sqrt();
            at = w;
        }
        length_m
    }
}

/// Everything a rollout produced.
#[derive(Clone, Debug)]
pub struct Rollout {
    /// The action.
    pub action: Action,
    /// Commanded grasp point of the first pull, metres.
    pub grasp_m: [f32; 2],
    /// x-y where the first pull really starts, metres: the grasped (nearest) vertex, or the contact of a pinch
    /// (which is the commanded grasp point).
    pub grasped_vertex_m: [f32; 2],
    /// Release point of the first pull, metres.
    pub release_m: [f32; 2],
    /// Distance from the first grasp point to the nearest vertex in x-y, metres.
    pub nearest_vertex_m: f32,
    /// True when a pull found no vertex within the clip radius of its grasp point (docs/REFERENCE.md 6, step 5),
    /// or when a pinch took nothing.
    pub clipped: bool,
    /// Grasped vertex indices of the first pull, nearest first (empty when a pinch took nothing).
    pub anchors: Vec<u32>,
    /// Every pull that ran, in order (fewer than the action's when the simulation diverged early).
    pub pulls: Vec<PullRecord>,
    /// Control steps per phase, summed over the pulls.
    pub steps: PhaseSteps,
    /// How it ended.
    pub outcome: Outcome,
    /// Final blanket state.
    pub cloth: ClothState,
    /// Which points the final blanket covers.
    pub covered: Vec<bool>,
    /// Scored counts.
    pub counts: Counts,
    /// Reward terms.
    pub reward: Reward,
    /// TP, FP, FN, F1.
    pub metrics: Metrics,
}

/// Runs one rollout on `scene` (using the scene's configuration).
pub fn rollout(scene: &Scene, action: &Action) -> Rollout {
    rollout_observed(scene, action, |_| {})
}

/// Number of move steps and the per-step displacement (docs/REFERENCE.md 6, step 8: Python floor division).
pub fn move_schedule(delta: [f32; 2], step_length_m: f32) -> (u32, [f32; 2]) {
    let n = delta
        .iter()
        .map(|d| (d / step_length_m).floor().abs())
        .fold(0.0f32, f32::max) as u32;
    if n == 0 {
        (0, [0.0, 0.0])
    } else {
        (n, [delta[0] / n as f32, delta[1] / n as f32])
    }
}

/// Like [`rollout`], calling `observe` after every control step.
pub fn rollout_observed(
    scene: &Scene,
    action: &Action,
    mut observe: impl FnMut(&StepView),
) -> Rollout {
    let cfg = &scene.config;
    let mut cloth = scene.cloth.clone();
    let mut outcome = Outcome::Completed;
    let mut step_index = 0u32;
    let mut pulls: Vec<PullRecord> = Vec::new();
    // Each pull grasps the blanket as the previous one (with its release and settle) left it (docs/ACTIONS.md).
    for (pull, path) in action.pulls(&cfg.bed).iter().enumerate() {
        let mut run = PullRun {
            scene,
            pull: pull as u32,
            step_index: &mut step_index,
            outcome: &mut outcome,
            observe: &mut observe,
        };
        pulls.push(run.pull(path, &mut cloth));
        if outcome != Outcome::Completed {
            break;
        }
    }

    let mut steps = PhaseSteps::default();
    let mut pull_length_m = 0.0f32;
    for p in &pulls {
        steps.lift += p.steps.lift;
        steps.r#move += p.steps.r#move;
        steps.hold += p.steps.hold;
        steps.settle += p.steps.settle;
        let pull_from = match cfg.reward.distance_from {
            reward::DistanceFrom::GraspedVertex => p.grasped_vertex_m,
            reward::DistanceFrom::CommandedGrasp => p.grasp_m,
        };
        pull_length_m += p.path_length_m(pull_from);
    }
    let (covered, counts, reward) = match outcome {
        Outcome::Completed => {
            let covered = coverage::covered_points(
                &scene.points.positions,
                &cloth.positions,
                cfg.reward.cover_radius_m,
            );
            let counts = reward::count(&scene.classes, &scene.covered, &covered, cfg.reward.prune);
            let r = reward::reward(&counts, pull_length_m, &cfg.reward);
            (covered, counts, r)
        }
        Outcome::Diverged { .. } => {
            // The worst possible outcome: nothing useful uncovered, everything penalised.
            let worst = Counts {
                target_uncovered: 0,
                nontarget_uncovered: scene.counts.nontarget_total,
                head_covered: scene.counts.head_total,
                ..scene.counts
            };
            let r = reward::reward(&worst, f32::INFINITY, &cfg.reward);
            (scene.covered.clone(), worst, r)
        }
    };
    let metrics = Metrics::from_counts(&counts);
    let first = &pulls[0];
    Rollout {
        action: *action,
        grasp_m: first.grasp_m,
        grasped_vertex_m: first.grasped_vertex_m,
        release_m: first.release_m,
        nearest_vertex_m: first.nearest_vertex_m,
        clipped: pulls.iter().any(|p| p.clipped),
        anchors: first.anchors.clone(),
        pulls,
        steps,
        outcome,
        cloth,
        covered,
        counts,
        reward,
        metrics,
    }
}

/// One pull's schedule on a blanket, with the rollout's running step count, outcome and observer.
struct PullRun<'a, 'o, F: FnMut(&StepView)> {
    scene: &'a Scene,
    /// Index of this pull in the action (0-based).
    pull: u32,
    step_index: &'a mut u32,
    outcome: &'a mut Outcome,
    observe: &'o mut F,
}

impl<F: FnMut(&StepView)> PullRun<'_, '_, F> {
    /// Steps 2 to 6 of docs/REFERENCE.md section 6 on `cloth`, moving through the path's waypoints in turn; stops
    /// early (setting the outcome) when the solver diverges.
    fn pull(&mut self, path: &PullPath, cloth: &mut ClothState) -> PullRecord {
        let scene = self.scene;
        let cfg = &scene.config;
        let bed = &cfg.bed;
        let rc = &cfg.rollout;
        let (dt, substeps) = (cfg.physics.control_step_s, cfg.physics.substeps);
        let grasp_m = path.grasp_m;

        let Grasp {
            anchors,
            gripper_start: first,
            nearest_vertex_m,
            clipped,
        } = grasp::grasp(&scene.mesh, &cloth.positions, grasp_m, &rc.grasp_spec());
        let grasped_vertex_m = [first.x, first.y];
        let mut gripper = Gripper::new(first, rc.gripper_radius_m);
        gripper.attach(cloth, &anchors);

        let mut steps = PhaseSteps::default();
        let mut solver = Solver::new(&scene.mesh);
        let pull = self.pull;
        // One control step; returns false when the solver diverged.
        let mut advance = |phase: Phase,
                           target: Option<Vec3>,
                           cloth: &mut ClothState,
                           gripper: &mut Gripper|
         -> bool {
            // After the release the gripper opens and no longer touches the blanket. (Keeping the sphere as a
            // collider would eject the vertices it held, which sit inside it, at radius / substep: tens of m/s.)
            let target = target.unwrap_or(gripper.centre);
            let held = if phase == Phase::Settle {
                None
            } else {
                Some((&mut *gripper, target))
            };
            let result = solver.step(
                &scene.mesh,
                cloth,
                &scene.world,
                &cfg.cloth,
                held,
                dt,
                substeps,
            );
            let ok = match result {
                Ok(_) => true,
                Err(d) => {
                    *self.outcome = Outcome::Diverged {
                        step: *self.step_index,
                        phase,
                        reason: d.to_string(),
                    };
                    false
                }
            };
            (self.observe)(&StepView {
                phase,
                pull,
                step: *self.step_index,
                cloth: &*cloth,
                gripper: &*gripper,
            });
            *self.step_index += 1;
            ok
        };

        'schedule: {
            if anchors.is_empty() {
                // A pinch with no cloth under the gripper takes nothing: the blanket is left as it lies.
                break 'schedule;
            }
            // Lift to an absolute height (docs/REFERENCE.md 6 step 7): z_k = z_0 + k * 5 mm while z <= top + lift.
            let lift_z = bed.top_z_m + rc.lift_height_m;
            let mut k = 0u32;
            while first.z + k as f32 * rc.step_length_m <= lift_z {
                k += 1;
                let target = Vec3::new(first.x, first.y, first.z + k as f32 * rc.step_length_m);
                steps.lift += 1;
                if !advance(Phase::Lift, Some(target), cloth, &mut gripper) {
                    break 'schedule;
                }
            }
            // Move in straight lines at constant height through each waypoint in turn: the pull's one segment to
            // the release point, or a via point's two (docs/ACTIONS.md, "via-point"). Each segment keeps the
            // pull's speed: 5 mm per step along its dominant axis (docs/REFERENCE.md 6 step 8).
            let mut start = gripper.centre;
            let mut from_m = grasped_vertex_m;
            for to_m in path.waypoints_m() {
                let delta = [to_m[0] - from_m[0], to_m[1] - from_m[1]];
                let (n_move, _) = move_schedule(delta, rc.step_length_m);
                for m in 1..=n_move {
                    // Position from the segment's start rather than accumulated increments, so no drift.
                    let f = m as f32 / n_move as f32;
                    let target = Vec3::new(start.x + delta[0] * f, start.y + delta[1] * f, start.z);
                    steps.r#move += 1;
                    if !advance(Phase::Move, Some(target), cloth, &mut gripper) {
                        break 'schedule;
                    }
                }
                start = Vec3::new(start.x + delta[0], start.y + delta[1], start.z);
                from_m = to_m;
            }
            for _ in 0..rc.hold_steps {
                steps.hold += 1;
                if !advance(Phase::Hold, None, cloth, &mut gripper) {
                    break 'schedule;
                }
            }
            // Held vertices do not collide; any the carry left inside the body or the mattress are set on its
            // surface (at rest) rather than shot out by the first substep (docs/PHYSICS.md, "Release").
            gripper.release_clear_of(cloth, &scene.world, cfg.cloth.collision_margin_m);
            for _ in 0..rc.settle_steps {
                steps.settle += 1;
                if !advance(Phase::Settle, None, cloth, &mut gripper) {
                    break 'schedule;
                }
            }
        }
        PullRecord {
            grasp_m,
            grasped_vertex_m,
            via_m: path.via_m,
            release_m: path.release_m,
            nearest_vertex_m,
            clipped,
            anchors,
            steps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn move_schedule_uses_python_floor_division() {
        // d = (-0.0123, 0.02): floor(-2.46) = -3 -> 3 steps; floor(4.0) = 4 -> 4 steps; n = 4.
        let (n, inc) = move_schedule([-0.0123, 0.02], 0.005);
        assert_eq!(n, 4);
        assert!((inc[0] * 4.0 - -0.0123).abs() < 1e-7);
        assert_eq!(move_schedule([0.001, 0.004], 0.005).0, 0);
        assert_eq!(move_schedule([-0.001, 0.0], 0.005).0, 1);
    }
}
