//! The policies bedding evaluates and acts with, behind one trait, and the one loader of model files.
//!
//! - [`Model`] (a supervised MLP file, `bedding-mlp`): its deterministic action;
//! - [`ConditionedPolicy`] (a target-conditioned MLP file): its deterministic action for the target asked for at
//!   load time, or in an episode for the scene's target;
//! - [`PpoPolicy`] (a PPO actor file, `bedding-ppo`): its squashed mean action, or with `sample` a draw from
//!   ChaCha8 stream [`STREAM_PPO_SAMPLE`] of the episode's seed, as the reference's RLlib `compute_action`
//!   (docs/REFERENCE.md §12);
//! - [`RandomPolicy`]: a uniform action in [-1, 1]^4 from stream [`STREAM_RANDOM_POLICY`] of the episode's seed,
//!   the floor;
//! - [`Oracle`]: a fresh CMA-ES on the pose at the collection's budget ([`PoseRun`], docs/REFERENCE.md §9), reporting
//!   the best rollout it found, the ceiling for a policy that sees only the observation.
//!
//! [`load_policy`] reads a model file of either format ([`ModelFile::read`], the one model-file codec
//! dispatch) and checks the target the caller asked for (a conditioned model needs one it was trained on).

use std::path::Path;

use human::Target;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use task::{
    Action, ActionSpace, Counts, Metrics, Observation, Outcome, OutcomeKind, Reward, Rollout,
    Scene, rollout,
};

use crate::collect::{CollectConfig, PoseRun};
use crate::dataset::RolloutRecord;
use crate::model::Model;
use crate::ppo_model::PpoModel;

pub use task::seeds::{STREAM_PPO_SAMPLE, STREAM_RANDOM_POLICY};

/// Why a policy could not act (one line).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct PolicyError(pub String);

/// Which episode a policy plays: the seeds it may draw from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EpisodeSeeds {
    /// Master seed of the family of poses (pose `index` has scene seed `pose_seed(plan_seed, index)`).
    pub plan_seed: u64,
    /// Episode (pose) index.
    pub index: u64,
    /// The scene seed of this episode.
    pub pose_seed: u64,
}

/// What one episode of a policy gave (for the oracle, its best rollout).
#[derive(Clone, Debug, PartialEq)]
pub struct Played {
    /// The action taken (normalised units, as many as its space has).
    pub action: Vec<f32>,
    /// Reward terms.
    pub reward: Reward,
    /// Point counts.
    pub counts: Counts,
    /// TP, FP, FN, F1.
    pub metrics: Metrics,
    /// No vertex within the clip radius of the grasp point.
    pub clipped: bool,
    /// The rollout diverged.
    pub diverged: bool,
    /// Rollouts simulated (1, or the oracle's count).
    pub rollouts: u32,
}

/// A policy: an action for an observation, and an episode on a scene.
pub trait Policy: Send + Sync {
    /// The name reports use: `model`, `ppo`, `ppo-sampled`, `random` or `oracle`.
    fn name(&self) -> &'static str;

    /// The target the policy was trained for; `None` for one that serves any target.
    fn target(&self) -> Option<Target> {
        None
    }

    /// The action for `observation`; a policy that draws takes its noise from a ChaCha8 stream of `seed`.
    fn act(&self, observation: &Observation, seed: u64) -> Result<Action, PolicyError>;

    /// Plays one episode on `scene`: by default one rollout of [`Policy::act`] on the scene's observation, seeded
    /// with the episode's pose seed.
    fn play(&self, scene: &Scene, episode: &EpisodeSeeds) -> Result<Played, PolicyError> {
        let action = self.act(&scene.observation, episode.pose_seed)?;
        Ok(Played::of_rollout(&rollout(scene, &action)))
    }
}

impl Played {
    /// The episode result of one rollout.
    pub fn of_rollout(r: &Rollout) -> Played {
        Played {
            action: r.action.unit().to_vec(),
            reward: r.reward,
            counts: r.counts,
            metrics: r.metrics,
            clipped: r.clipped,
            diverged: matches!(r.outcome, Outcome::Diverged { .. }),
            rollouts: 1,
        }
    }
}

impl Policy for Model {
    fn name(&self) -> &'static str {
        "model"
    }
    fn target(&self) -> Option<Target> {
        (!self.is_conditioned()).then_some(self.metadata().target)
    }
    fn act(&self, observation: &Observation, _seed: u64) -> Result<Action, PolicyError> {
        Model::act(self, observation).map_err(|e| PolicyError(e.to_string()))
    }
}

/// A target-conditioned model as a policy: [`Policy::act`] acts for the target chosen at load time, an episode
/// ([`Policy::play`]) for its scene's target; either must be one of the model's trained targets. It serves
/// several targets, so [`Policy::target`] is `None`.
#[derive(Clone, Debug)]
pub struct ConditionedPolicy {
    model: Model,
    target: Target,
}

impl ConditionedPolicy {
    /// The policy of a conditioned `model` acting for `target`; refuses a per-target model or a target it was not
    /// trained on.
    pub fn new(
        model: Model,
        target: Target,
    ) -> Result<ConditionedPolicy, crate::model::ModelError> {
        if !model.is_conditioned() {
            return Err(crate::model::ModelError::File(
                crate::model_codec::CodecError::Metadata(
                    "a conditioned policy needs a conditioned model".into(),
                ),
            ));
        }
        model.check_target(target)?;
        Ok(ConditionedPolicy { model, target })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The target [`Policy::act`] acts for.
    pub fn acting_for(&self) -> Target {
        self.target
    }
}

impl Policy for ConditionedPolicy {
    fn name(&self) -> &'static str {
        "model"
    }
    fn act(&self, observation: &Observation, _seed: u64) -> Result<Action, PolicyError> {
        self.model
            .act_for(self.target, observation)
            .map_err(|e| PolicyError(e.to_string()))
    }
    fn play(&self, scene: &Scene, _episode: &EpisodeSeeds) -> Result<Played, PolicyError> {
        let action = self
            .model
            .act_for(scene.spec.target, &scene.observation)
            .map_err(|e| PolicyError(e.to_string()))?;
        Ok(Played::of_rollout(&rollout(scene, &action)))
    }
}

/// A PPO actor as a policy: its mean action, or with `sample` a seeded draw.
#[derive(Clone, Debug)]
pub struct PpoPolicy {
    /// The model.
    pub model: PpoModel,
    /// Sample the action instead of taking the mean.
    pub sample: bool,
}

impl Policy for PpoPolicy {
    fn name(&self) -> &'static str {
        if self.sample { "ppo-sampled" } else { "ppo" }
    }
    fn target(&self) -> Option<Target> {
        Some(self.model.metadata().target)
    }
    fn act(&self, observation: &Observation, seed: u64) -> Result<Action, PolicyError> {
        if self.sample {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(STREAM_PPO_SAMPLE);
            self.model.act_sampled(observation, &mut rng)
        } else {
            self.model.act(observation)
        }
        .map_err(|e| PolicyError(e.to_string()))
    }
}

/// Uniform random actions of one space (the floor).
#[derive(Clone, Copy, Debug, Default)]
pub struct RandomPolicy {
    /// The space the actions are drawn in (the configuration's `rollout.action_space`).
    pub space: ActionSpace,
}

impl Policy for RandomPolicy {
    fn name(&self) -> &'static str {
        "random"
    }
    fn act(&self, _observation: &Observation, seed: u64) -> Result<Action, PolicyError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(STREAM_RANDOM_POLICY);
        let unit: Vec<f32> = (0..self.space.dim())
            .map(|_| rng.random_range(-1.0f32..=1.0))
            .collect();
        Action::in_space(self.space, &unit).map_err(|e| PolicyError(e.to_string()))
    }
}

/// Per-pose CMA-ES with the collection's settings (the ceiling).
#[derive(Clone, Debug)]
pub struct Oracle {
    /// The collection settings (budget, population, start) of every pose's search.
    pub collect: CollectConfig,
}

impl Policy for Oracle {
    fn name(&self) -> &'static str {
        "oracle"
    }
    fn act(&self, _observation: &Observation, _seed: u64) -> Result<Action, PolicyError> {
        Err(PolicyError(
            "the oracle searches a simulated scene; it has no action for an observation alone"
                .into(),
        ))
    }
    fn play(&self, scene: &Scene, episode: &EpisodeSeeds) -> Result<Played, PolicyError> {
        let error = |e: &dyn std::fmt::Display| PolicyError(e.to_string());
        // PoseRun derives its pose seed as pose_seed(plan_seed, index): the scene's.
        let mut run = PoseRun::new(
            &self.collect,
            scene.config.rollout.action_space,
            episode.plan_seed,
            episode.index,
        )
        .map_err(|e| error(&e))?;
        debug_assert_eq!(run.summary().pose_seed, episode.pose_seed);
        let mut best: Option<RolloutRecord> = None;
        loop {
            let candidates = run.ask();
            let records = run.evaluate(scene, &candidates).map_err(|e| error(&e))?;
            for r in &records {
                // The first of equal rewards wins, so the choice is independent of scheduling.
                if best
                    .as_ref()
                    .is_none_or(|b| r.reward.total > b.reward.total)
                {
                    best = Some(r.clone());
                }
            }
            let rewards: Vec<f32> = records.iter().map(|r| r.reward.total).collect();
            if run
                .tell(&candidates, &rewards)
                .map_err(|e| error(&e))?
                .is_some()
            {
                break;
            }
        }
        let b = best.ok_or_else(|| PolicyError("the oracle ran no rollout".into()))?;
        Ok(Played {
            action: b.action,
            reward: b.reward,
            metrics: Metrics::from_counts(&b.counts),
            counts: b.counts,
            clipped: b.clipped,
            diverged: b.outcome == OutcomeKind::Diverged,
            rollouts: run.summary().rollouts,
        })
    }
}

/// A model file of either learner.
#[derive(Clone, Debug)]
// One value per loaded file, moved once into its policy: boxing the larger variant would buy nothing.
#[allow(clippy::large_enum_variant)]
pub enum ModelFile {
    /// A supervised MLP (`bedding-mlp`).
    Mlp(Model),
    /// A PPO actor (`bedding-ppo`).
    Ppo(PpoModel),
}

/// Why a model file could not be loaded as the policy asked for (one line).
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read (the I/O error is the `source`, which error chains print after this line).
    #[error("cannot read model {path}")]
    Read {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The bytes are not a valid model file.
    #[error("{path}: {message}")]
    Invalid {
        /// The path.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The model was trained for another target than the one asked for ([`LoadOptions::target`]).
    #[error("{path}: the model is for target {model}, not {requested}")]
    WrongTarget {
        /// The path.
        path: String,
        /// The model's target.
        model: Target,
        /// The requested target.
        requested: Target,
    },
    /// The model acts in another action space than the one asked for ([`LoadOptions::action_space`]).
    #[error("{path}: the model acts in action space {model}, not {requested}")]
    WrongActionSpace {
        /// The path.
        path: String,
        /// The model's space.
        model: ActionSpace,
        /// The requested space.
        requested: ActionSpace,
    },
    /// A conditioned model was loaded without a target ([`LoadOptions::target`]).
    #[error("{path}: a conditioned model needs a target (one of {})", crate::model::target_list(.trained))]
    NeedsTarget {
        /// The path.
        path: String,
        /// Its trained targets.
        trained: Vec<Target>,
    },
    /// A conditioned model was asked for a target it was not trained on.
    #[error("{path}: the conditioned model was trained for {}, not {requested}", crate::model::target_list(.trained))]
    NotTrainedFor {
        /// The path.
        path: String,
        /// Its trained targets.
        trained: Vec<Target>,
        /// The requested target.
        requested: Target,
    },
    /// Sampling was asked for a deterministic (MLP) model ([`LoadOptions::sample`]).
    #[error("an MLP policy is deterministic: sampling needs a PPO model")]
    SampleNeedsPpo,
}

impl ModelFile {
    /// Parses a model file of either format.
    pub fn from_bytes(bytes: &[u8]) -> Result<ModelFile, String> {
        if PpoModel::is_ppo_file(bytes) {
            PpoModel::from_bytes(bytes)
                .map(ModelFile::Ppo)
                .map_err(|e| e.to_string())
        } else {
            Model::from_bytes(bytes)
                .map(ModelFile::Mlp)
                .map_err(|e| e.to_string())
        }
    }

    /// Reads and parses a model file of either format.
    pub fn read(path: &Path) -> Result<ModelFile, LoadError> {
        let shown = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| LoadError::Read {
            path: shown.clone(),
            source,
        })?;
        ModelFile::from_bytes(&bytes).map_err(|message| LoadError::Invalid {
            path: shown,
            message,
        })
    }

    /// The action space the model acts in.
    pub fn action_space(&self) -> ActionSpace {
        match self {
            ModelFile::Mlp(m) => m.metadata().action_space,
            ModelFile::Ppo(m) => m.metadata().action_space,
        }
    }

    /// The target the model was trained for (a conditioned model: the first of its trained targets).
    pub fn target(&self) -> Target {
        match self {
            ModelFile::Mlp(m) => m.metadata().target,
            ModelFile::Ppo(m) => m.metadata().target,
        }
    }

    /// A conditioned model's trained targets; `None` for a per-target model.
    pub fn conditioned_targets(&self) -> Option<&[Target]> {
        match self {
            ModelFile::Mlp(m) => m
                .metadata()
                .conditioned
                .as_ref()
                .map(|c| c.targets.as_slice()),
            ModelFile::Ppo(_) => None,
        }
    }
}

/// What [`load_policy`] checks and how the policy acts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Refuse a model trained for another target; for a conditioned model, the target it acts for (required, and
    /// one of its trained targets).
    pub target: Option<Target>,
    /// Sample PPO actions instead of taking the mean (an error for an MLP).
    pub sample: bool,
    /// Refuse a model of another action space (the configuration's `rollout.action_space`).
    pub action_space: Option<ActionSpace>,
}

/// Loads a model file of either format as a policy (the one loader of `eval`, `act` and the pipeline).
pub fn load_policy(path: &Path, options: LoadOptions) -> Result<Box<dyn Policy>, LoadError> {
    match read_checked(path, options)? {
        ModelFile::Mlp(_) if options.sample => Err(LoadError::SampleNeedsPpo),
        ModelFile::Mlp(m) if m.is_conditioned() => {
            // `read_checked` refused a conditioned model without a trained target.
            let target = options.target.expect("checked by read_checked");
            let policy = ConditionedPolicy::new(m, target).map_err(|e| LoadError::Invalid {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
            Ok(Box::new(policy))
        }
        ModelFile::Mlp(m) => Ok(Box::new(m)),
        ModelFile::Ppo(model) => Ok(Box::new(PpoPolicy {
            model,
            sample: options.sample,
        })),
    }
}

/// Reads a model file of either format and checks it against `options`' target and action space (the checks of
/// [`load_policy`], which every loader shares).
pub fn read_checked(path: &Path, options: LoadOptions) -> Result<ModelFile, LoadError> {
    let file = ModelFile::read(path)?;
    if let Some(trained) = file.conditioned_targets() {
        match options.target {
            None => {
                return Err(LoadError::NeedsTarget {
                    path: path.display().to_string(),
                    trained: trained.to_vec(),
                });
            }
            Some(requested) if !trained.contains(&requested) => {
                return Err(LoadError::NotTrainedFor {
                    path: path.display().to_string(),
                    trained: trained.to_vec(),
                    requested,
                });
            }
            Some(_) => {}
        }
    } else if let Some(requested) = options.target
        && file.target() != requested
    {
        return Err(LoadError::WrongTarget {
            path: path.display().to_string(),
            model: file.target(),
            requested,
        });
    }
    if let Some(requested) = options.action_space
        && file.action_space() != requested
    {
        return Err(LoadError::WrongActionSpace {
            path: path.display().to_string(),
            model: file.action_space(),
            requested,
        });
    }
    Ok(file)
}
