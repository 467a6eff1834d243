//! PPO model files: the actor of a [`Ppo`] run as one `.safetensors` file (tensors `actor.{0,2,4}.{weight,bias}`
//! `[out, in]`, plus `actor.log_std` for a free log-std) with [`PpoModelMetadata`] JSON in the header's
//! `__metadata__` map under [`METADATA_KEY`](crate::model_codec::METADATA_KEY), through the one codec
//! ([`crate::model_codec`]). The actor is as wide as the recorded action space's dimension d (the output layer
//! `[2d, 50]` with a state-dependent log-std, `[d, 50]` and `actor.log_std` `[d]` with a free one); a file whose
//! tensors have another width is refused. No I/O: the caller reads and writes the bytes.

use human::Target;
use policy::ppo::{Actor, Ppo, PpoConfig, PpoError, Preset};
use rand::Rng;
use serde::{Deserialize, Serialize};
use task::{Action, ActionSpace, Observation};

use crate::model_codec::{CodecError, Container, TensorRef};

/// The `format` field of a PPO model file's metadata.
pub const PPO_MODEL_FORMAT: &str = "bedding-ppo";
/// Version of the PPO model file layout.
pub const PPO_MODEL_FORMAT_VERSION: u32 = 1;

/// What a PPO model file says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoModelMetadata {
    /// Always [`PPO_MODEL_FORMAT`].
    pub format: String,
    /// Always [`PPO_MODEL_FORMAT_VERSION`].
    pub format_version: u32,
    /// Version of bedding that trained it.
    pub bedding_version: String,
    /// The body part the policy uncovers.
    pub target: Target,
    /// The space of the actor's actions. Left out of the file for `pull`, so files written before action spaces
    /// existed read as `pull` and pull models keep their bytes.
    #[serde(default, skip_serializing_if = "ActionSpace::is_pull")]
    pub action_space: ActionSpace,
    /// The preset the run started from, if any.
    pub preset: Option<Preset>,
    /// The hyperparameters.
    pub config: PpoConfig,
    /// The PPO seed.
    pub seed: u64,
    /// Iterations trained.
    pub iterations: u32,
    /// Rollouts trained on.
    pub rollouts: u64,
    /// Mean batch reward of the last iteration.
    pub final_mean_reward: Option<f64>,
    /// Mean batch F1 of the last iteration.
    pub final_mean_f1: Option<f64>,
}

/// A trained PPO actor with its metadata: a `.safetensors` file (tensors `actor.{0,2,4}.{weight,bias}` `[out, in]`
/// plus `actor.log_std` for a free log-std) whose `__metadata__["bedding"]` is [`PpoModelMetadata`] JSON.
#[derive(Clone, Debug)]
pub struct PpoModel {
    actor: Actor,
    metadata: PpoModelMetadata,
}

impl PpoModel {
    /// The model of a run's current actor, whose actions are of `space`; an error when the actor is not as wide
    /// as the space's dimension.
    pub fn from_run(
        run: &Ppo,
        target: Target,
        space: ActionSpace,
        preset: Option<Preset>,
    ) -> Result<PpoModel, PpoError> {
        check_width(run.action_dim(), space)?;
        let last = run.log().last();
        Ok(PpoModel {
            actor: run.actor().clone(),
            metadata: PpoModelMetadata {
                format: PPO_MODEL_FORMAT.into(),
                format_version: PPO_MODEL_FORMAT_VERSION,
                bedding_version: env!("CARGO_PKG_VERSION").into(),
                target,
                action_space: space,
                preset,
                config: run.config().clone(),
                seed: run.seed(),
                iterations: run.iteration(),
                rollouts: run.rollouts(),
                final_mean_reward: last.map(|l| l.mean_reward),
                final_mean_f1: last.and_then(|l| l.mean_f1),
            },
        })
    }

    /// The actor.
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// The metadata.
    pub fn metadata(&self) -> &PpoModelMetadata {
        &self.metadata
    }

    /// The deterministic action (squashed mean).
    pub fn act(&self, observation: &Observation) -> Result<Action, PpoError> {
        let a = self.actor.mean_action(&observation.0)?;
        Action::in_space(self.metadata.action_space, &a)
            .map_err(|e| PpoError::Format(format!("actor output: {e}")))
    }

    /// A sampled action (the reference's RLlib `compute_action` with exploration).
    pub fn act_sampled(
        &self,
        observation: &Observation,
        rng: &mut impl Rng,
    ) -> Result<Action, PpoError> {
        let a = self.actor.sample_action(&observation.0, rng)?;
        Action::in_space(self.metadata.action_space, &a)
            .map_err(|e| PpoError::Format(format!("actor output: {e}")))
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, PpoError> {
        let named = self.actor.named()?;
        let tensors: Vec<TensorRef<'_>> = named
            .iter()
            .map(|(name, shape, values)| TensorRef {
                name,
                shape,
                values,
            })
            .collect();
        let json =
            serde_json::to_string(&self.metadata).map_err(|e| PpoError::Format(e.to_string()))?;
        crate::model_codec::encode(&tensors, json).map_err(format_error)
    }

    /// Parses and checks a PPO model file.
    pub fn from_bytes(bytes: &[u8]) -> Result<PpoModel, PpoError> {
        let container = Container::parse(bytes).map_err(format_error)?;
        let metadata: PpoModelMetadata = serde_json::from_str(container.metadata_json())
            .map_err(|e| PpoError::Format(format!("ppo model metadata: {e}")))?;
        if metadata.format != PPO_MODEL_FORMAT
            || metadata.format_version != PPO_MODEL_FORMAT_VERSION
        {
            return Err(PpoError::Format(format!(
                "model format {:?} version {}, expected {PPO_MODEL_FORMAT:?} version {PPO_MODEL_FORMAT_VERSION}",
                metadata.format, metadata.format_version
            )));
        }
        metadata.config.validate()?;
        let map = container.all_tensors().map_err(format_error)?;
        let space = metadata.action_space;
        let actor = Actor::from_named(
            metadata.config.log_std,
            metadata.config.squash,
            space.dim(),
            &map,
        )
        .map_err(|e| PpoError::Format(format!("action space {space}: {e}")))?;
        Ok(PpoModel { actor, metadata })
    }

    /// Whether `bytes` carry a PPO model's metadata (so a loader can pick the format).
    pub fn is_ppo_file(bytes: &[u8]) -> bool {
        crate::model_codec::metadata_format(bytes).as_deref() == Some(PPO_MODEL_FORMAT)
    }
}

/// Refuses an actor of `action_dim` outputs for actions of `space`.
fn check_width(action_dim: usize, space: ActionSpace) -> Result<(), PpoError> {
    if action_dim != space.dim() {
        return Err(PpoError::Format(format!(
            "the actor has {action_dim} outputs; action space {space} needs {}",
            space.dim()
        )));
    }
    Ok(())
}

fn format_error(e: CodecError) -> PpoError {
    PpoError::Format(e.to_string())
}
