//! Task-level configuration: physics stepping, blanket drop, rollout schedule, and their validation.

use cloth::{ClothParams, GridSpec};
use human::PoseConfig;
use serde::{Deserialize, Serialize};

use crate::action_space::ActionSpace;
use crate::error::{ConfigError, non_negative, positive, range};
use crate::grasp::{GraspRule, GraspSpec};
use crate::{Bed, RewardConfig};

/// Time stepping shared by the blanket drop and the rollout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Control step, seconds (default: 0.01, the reference's `stepSimulation` time step). The gripper moves once
    /// per control step.
    pub control_step_s: f32,
    /// XPBD substeps per control step (default: 4, i.e. 2.5 ms substeps): the smallest N whose rollouts agree with
    /// 2N within the chaos floor on every seed of the sweep in docs/PHYSICS.md (N = 3 does not). The convergence
    /// test compares N with 2N and holds the difference within the chaos floor (docs/SOLVER.md 6 item 9).
    pub substeps: u32,
    /// XPBD substeps per control step during the blanket drop (default: 12). The drop is simulated once per pose
    /// and shared by every rollout of that pose, so it can afford finer steps: at 6 substeps the settled blanket
    /// differs from the 24-substep one by 4.5 mm on average, at 12 by about half that, and rollouts from a drop at
    /// 6 differ from those from a drop at 12 by more than the chaos floor on two of three seeds (docs/PHYSICS.md).
    pub drop_substeps: u32,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            control_step_s: 0.01,
            // The task-level convergence sweep (docs/PHYSICS.md): 2 and 3 exceed the chaos floor, 4 does not.
            substeps: 4,
            drop_substeps: 12,
        }
    }
}

/// The blanket drop and its optional pose noise (docs/REFERENCE.md 5.3, 5.4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BlanketConfig {
    /// Height of the flat blanket before the drop, metres (default: 1.5).
    pub drop_height_m: f32,
    /// Blanket centre in the bed plane before the drop, metres (default: (0, 0.2)).
    pub centre_xy_m: [f32; 2],
    /// Simulated time of the drop, seconds (default: 1.0, the reference's 100 steps of 10 ms).
    pub drop_duration_s: f32,
    /// After the drop, keep simulating until the blanket's RMS vertex speed falls below this, m/s (default: 0.01).
    pub settled_rms_speed_m_s: f32,
    /// At most this much extra simulated time for that settling, seconds (default: 2.0; 0 = the reference's fixed
    /// 1 s drop).
    pub settle_max_s: f32,
    /// Sensitivity analysis: move every vertex of the flat blanket by this distance in a random direction before
    /// the drop (seeded), metres (default: 0). The convergence test uses 1 mm to measure the chaos floor.
    pub drop_jitter_m: f32,
    /// Range of the x offset drawn with `--vary-blanket`, metres (default: [-0.02, 0.02]).
    pub noise_x_m: [f32; 2],
    /// Range of the y offset drawn with `--vary-blanket`, metres (default: [-0.25, 0.05]).
    pub noise_y_m: [f32; 2],
    /// Range of the yaw drawn with `--vary-blanket`, degrees (default: [-45, 45]).
    pub noise_yaw_deg: [f32; 2],
}

impl Default for BlanketConfig {
    fn default() -> Self {
        BlanketConfig {
            drop_height_m: 1.5,
            centre_xy_m: [0.0, 0.2],
            drop_duration_s: 1.0,
            // After the reference's 1 s the flaps over the mattress sides still swing (max speed ~0.8 m/s); every
            // rollout of a pose starts from this state, so let it come to rest first (docs/SOLVER.md 3.3, damping).
            settled_rms_speed_m_s: 0.01,
            settle_max_s: 2.0,
            drop_jitter_m: 0.0,
            noise_x_m: [-0.02, 0.02],
            noise_y_m: [-0.25, 0.05],
            noise_yaw_deg: [-45.0, 45.0],
        }
    }
}

/// The grasp-lift-move-hold-release-settle schedule (docs/REFERENCE.md section 6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RolloutConfig {
    /// Radius of the kinematic gripper sphere, metres (default: 0.025).
    pub gripper_radius_m: f32,
    /// Number of blanket vertices nearest to the grasp point that are grasped (default: 4).
    pub grasp_vertices: u32,
    /// A grasp is "clipped" when no vertex lies within this distance of the grasp point, metres (default: 0.028).
    pub clip_radius_m: f32,
    /// Lift height above the mattress top, metres (default: 0.40, i.e. absolute z 0.98).
    pub lift_height_m: f32,
    /// Gripper travel per control step while lifting and along the dominant axis while moving, metres
    /// (default: 0.005, i.e. 0.5 m/s at 10 ms steps).
    pub step_length_m: f32,
    /// Control steps held after the move with the blanket still grasped (default: 20).
    pub hold_steps: u32,
    /// Control steps simulated after the release (default: 50).
    pub settle_steps: u32,
    /// Which vertices the gripper takes: `reference` (the `grasp_vertices` nearest in x-y, the paper's rule) or
    /// `pinch` (the `grasp_vertices` nearest in 3-D to the top-layer contact under the gripper, within
    /// `pinch_radius_m`; docs/PHYSICS.md, "The grasp") (default: reference).
    pub grasp: GraspRule,
    /// Pinch radius of the `pinch` rule, metres: no vertex farther than this from the contact is taken
    /// (default: 0.05, which holds the 4 corners of the 3.2 x 3.3 cm grid cell under the gripper on a flat sheet).
    pub pinch_radius_m: f32,
    /// Which actions the rollout takes: `pull` (4 numbers: grasp, release; the paper's), `via-point` (6: grasp,
    /// via point, release) or `two-pulls` (8: the pull twice) (docs/ACTIONS.md) (default: pull). Files written
    /// before this key existed hold `pull` actions.
    pub action_space: ActionSpace,
}

impl RolloutConfig {
    /// The grasp settings, as [`crate::grasp`] takes them.
    pub fn grasp_spec(&self) -> GraspSpec {
        GraspSpec {
            rule: self.grasp,
            vertices: self.grasp_vertices as usize,
            clip_radius_m: self.clip_radius_m,
            pinch_radius_m: self.pinch_radius_m,
        }
    }
}

impl Default for RolloutConfig {
    fn default() -> Self {
        RolloutConfig {
            gripper_radius_m: 0.025,
            grasp_vertices: 4,
            clip_radius_m: 0.028,
            lift_height_m: 0.40,
            step_length_m: 0.005,
            hold_steps: 20,
            settle_steps: 50,
            grasp: GraspRule::Reference,
            pinch_radius_m: 0.05,
            action_space: ActionSpace::Pull,
        }
    }
}

/// Everything that defines the simulated task, apart from the target and the seed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskConfig {
    /// The mattress.
    pub bed: Bed,
    /// Time stepping.
    pub physics: PhysicsConfig,
    /// Blanket resolution and size.
    pub grid: GridSpec,
    /// Blanket material and solver parameters.
    pub cloth: ClothParams,
    /// The drop.
    pub blanket: BlanketConfig,
    /// Human pose sampling.
    pub pose: PoseConfig,
    /// The manipulation schedule.
    pub rollout: RolloutConfig,
    /// Reward weights and conventions.
    pub reward: RewardConfig,
}

/// Upper bound on blanket vertices: beyond it a rollout would take minutes and gigabytes.
pub const MAX_BLANKET_VERTICES: usize = 250_000;
/// Upper bound on substeps per control step.
pub const MAX_SUBSTEPS: u32 = 1000;
/// Upper bound on control steps in any one phase.
pub const MAX_PHASE_STEPS: u32 = 100_000;

impl TaskConfig {
    /// Checks every value once, at the boundary; the simulation then trusts its inputs.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.bed.validate()?;
        positive("physics.control_step_s", self.physics.control_step_s)?;
        if self.physics.substeps == 0 || self.physics.substeps > MAX_SUBSTEPS {
            return Err(ConfigError::new(
                "physics.substeps",
                format!(
                    "must be between 1 and {MAX_SUBSTEPS}, got {}",
                    self.physics.substeps
                ),
            ));
        }
        if self.physics.drop_substeps == 0 || self.physics.drop_substeps > MAX_SUBSTEPS {
            return Err(ConfigError::new(
                "physics.drop_substeps",
                format!(
                    "must be between 1 and {MAX_SUBSTEPS}, got {}",
                    self.physics.drop_substeps
                ),
            ));
        }
        if self.grid.n_x < 2 || self.grid.n_y < 2 {
            return Err(ConfigError::new(
                "grid",
                format!(
                    "needs at least 2 x 2 vertices, got {} x {}",
                    self.grid.n_x, self.grid.n_y
                ),
            ));
        }
        if self.grid.n_x.saturating_mul(self.grid.n_y) > MAX_BLANKET_VERTICES {
            return Err(ConfigError::new(
                "grid",
                format!(
                    "{} x {} vertices is more than the limit of {MAX_BLANKET_VERTICES}",
                    self.grid.n_x, self.grid.n_y
                ),
            ));
        }
        positive("grid.width_m", self.grid.width_m)?;
        positive("grid.length_m", self.grid.length_m)?;
        // The self-collision fields by their dotted names (checked again, generically, by ClothParams::validate).
        positive("cloth.self_thickness_m", self.cloth.self_thickness_m)?;
        non_negative("cloth.self_friction", self.cloth.self_friction)?;
        self.cloth
            .validate()
            .map_err(|e| ConfigError::new("cloth", e.to_string()))?;
        let b = &self.blanket;
        positive("blanket.drop_height_m", b.drop_height_m)?;
        positive("blanket.drop_duration_s", b.drop_duration_s)?;
        positive("blanket.settled_rms_speed_m_s", b.settled_rms_speed_m_s)?;
        non_negative("blanket.settle_max_s", b.settle_max_s)?;
        non_negative("blanket.drop_jitter_m", b.drop_jitter_m)?;
        if !b.centre_xy_m.iter().all(|v| v.is_finite()) {
            return Err(ConfigError::new("blanket.centre_xy_m", "must be finite"));
        }
        range("blanket.noise_x_m", b.noise_x_m)?;
        range("blanket.noise_y_m", b.noise_y_m)?;
        range("blanket.noise_yaw_deg", b.noise_yaw_deg)?;
        if (b.drop_duration_s + b.settle_max_s) / self.physics.control_step_s
            > MAX_PHASE_STEPS as f32
        {
            return Err(ConfigError::new(
                "blanket",
                "drop_duration_s + settle_max_s need more than 100000 control steps",
            ));
        }
        self.pose
            .validate()
            .map_err(|e| ConfigError::new("pose", e.to_string()))?;
        let r = &self.rollout;
        positive("rollout.gripper_radius_m", r.gripper_radius_m)?;
        positive("rollout.clip_radius_m", r.clip_radius_m)?;
        positive("rollout.lift_height_m", r.lift_height_m)?;
        positive("rollout.step_length_m", r.step_length_m)?;
        positive("rollout.pinch_radius_m", r.pinch_radius_m)?;
        if r.grasp_vertices == 0 || r.grasp_vertices as usize > self.grid.n_x * self.grid.n_y {
            return Err(ConfigError::new(
                "rollout.grasp_vertices",
                format!(
                    "must be between 1 and the vertex count, got {}",
                    r.grasp_vertices
                ),
            ));
        }
        if r.hold_steps > MAX_PHASE_STEPS || r.settle_steps > MAX_PHASE_STEPS {
            return Err(ConfigError::new(
                "rollout",
                "hold_steps and settle_steps must be at most 100000",
            ));
        }
        if r.lift_height_m / r.step_length_m > MAX_PHASE_STEPS as f32 {
            return Err(ConfigError::new(
                "rollout.step_length_m",
                "is so small that the lift needs more than 100000 steps",
            ));
        }
        self.reward.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_valid() {
        TaskConfig::default().validate().unwrap();
    }

    #[test]
    fn zero_substeps_and_negative_step_are_rejected() {
        let mut c = TaskConfig::default();
        c.physics.substeps = 0;
        assert_eq!(c.validate().unwrap_err().field, "physics.substeps");
        let mut c = TaskConfig::default();
        c.physics.control_step_s = -0.01;
        assert_eq!(c.validate().unwrap_err().field, "physics.control_step_s");
    }

    #[test]
    fn bad_self_collision_values_are_rejected_by_name() {
        let mut c = TaskConfig::default();
        c.cloth.self_thickness_m = 0.0;
        let e = c.validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "cloth.self_thickness_m must be a positive finite number, got 0"
        );
        let mut c = TaskConfig::default();
        c.cloth.self_friction = -0.1;
        assert_eq!(c.validate().unwrap_err().field, "cloth.self_friction");
        let mut c = TaskConfig::default();
        c.cloth.self_collision = true;
        c.validate().unwrap();
    }

    #[test]
    fn absurd_resolution_is_rejected() {
        let mut c = TaskConfig::default();
        c.grid.n_x = 100_000;
        c.grid.n_y = 100_000;
        assert_eq!(c.validate().unwrap_err().field, "grid");
    }
}
