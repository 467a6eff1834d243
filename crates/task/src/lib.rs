//! The bedding task: the bed, a settled [`Scene`] (body + dropped blanket), the [`Action`] (of an [`ActionSpace`]),
//! one [`rollout`], the [`Observation`], [`coverage`] of body points, the [`Reward`] and the paper's [`Metrics`].
//!
//! This is the only crate that knows both the blanket ([`cloth`]) and the body ([`human`]). It does no file I/O
//! and never prints; `rollout` is a deterministic function of the scene and the action.
//!
//! ```no_run
//! use task::{Action, Scene, SceneSpec, TaskConfig, rollout};
//! let scene = Scene::build(&TaskConfig::default(), SceneSpec::new(human::Target::LowerLegs), 1).unwrap();
//! let result = rollout(&scene, &Action::new([0.0, 0.5, 0.0, -0.5]).unwrap());
//! println!("reward {:.1}, F1 {:.2}", result.reward.total, result.metrics.f1);
//! ```
//!
//! Invariants: no I/O, no global state, no thread-local randomness; same scene + same action = same bits.

#![forbid(unsafe_code)]

mod action;
mod action_space;
mod bed;
mod config;
pub mod coverage;
mod error;
pub mod grasp;
mod observation;
pub mod reward;
mod rollout;
mod scene;
pub mod seeds;

pub use action::{ACTION_COMPONENTS, Action, ActionError};
pub use action_space::{ActionSpace, MAX_ACTION_DIM, PullPath, UnknownActionSpace};
pub use bed::Bed;
pub use config::{
    BlanketConfig, MAX_BLANKET_VERTICES, MAX_SUBSTEPS, PhysicsConfig, RolloutConfig, TaskConfig,
};
pub use error::ConfigError;
pub use grasp::{GraspRule, nearest_vertices};
pub use observation::{OBSERVATION_LEN, OBSERVATION_NAMES, Observation};
pub use reward::{Counts, Metrics, Normalisation, Reward, RewardConfig};
pub use rollout::{
    Outcome, OutcomeKind, Phase, PhaseSteps, PullRecord, Rollout, StepView, move_schedule, rollout,
    rollout_observed,
};
pub use scene::{BlanketPose, PoseMode, Scene, SceneError, SceneSpec, rms_speed_m_s};
pub use seeds::{STREAM_BLANKET, STREAM_BODY, STREAM_DROP_JITTER, STREAM_POSE};
