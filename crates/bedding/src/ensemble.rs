//! An ensemble of supervised models of one target, trained on the same data with different seeds: its action is
//! the mean of the members' actions (docs/NETWORKS.md 4.1). A single network's F1 moves by several hundredths with
//! its training seed at the collections' few dozen poses; the mean of several cancels part of that variance.

use std::path::Path;

use human::Target;
use task::{Action, ActionSpace, Observation};

use crate::model::{Model, ModelError};
use crate::policy::{
    LoadError, LoadOptions, ModelFile, Policy, PolicyError, load_policy, read_checked,
};

/// Why members cannot form an ensemble.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum EnsembleError {
    /// No member.
    #[error("an ensemble needs at least one model")]
    Empty,
    /// Members trained for different targets.
    #[error("ensemble members are for {first} and {other}: all must be for one target")]
    MixedTargets {
        /// The first member's target.
        first: Target,
        /// The first member trained for another target.
        other: Target,
    },
    /// A conditioned model (several targets) among the members.
    #[error("a conditioned model cannot be an ensemble member (only per-target models)")]
    Conditioned,
    /// Members acting in different action spaces (docs/ACTIONS.md).
    #[error("ensemble members act in action spaces {first} and {other}: all must act in one")]
    MixedSpaces {
        /// The first member's space.
        first: ActionSpace,
        /// The first member's space that differs.
        other: ActionSpace,
    },
}

/// Several supervised models of one target, acting as their mean.
#[derive(Clone, Debug)]
pub struct Ensemble {
    members: Vec<Model>,
}

impl Ensemble {
    /// The ensemble of `members`, all of one target.
    pub fn new(members: Vec<Model>) -> Result<Ensemble, EnsembleError> {
        let first = members
            .first()
            .ok_or(EnsembleError::Empty)?
            .metadata()
            .target;
        if members.iter().any(Model::is_conditioned) {
            return Err(EnsembleError::Conditioned);
        }
        if let Some(m) = members.iter().find(|m| m.metadata().target != first) {
            return Err(EnsembleError::MixedTargets {
                first,
                other: m.metadata().target,
            });
        }
        let space = members[0].metadata().action_space;
        if let Some(m) = members.iter().find(|m| m.metadata().action_space != space) {
            return Err(EnsembleError::MixedSpaces {
                first: space,
                other: m.metadata().action_space,
            });
        }
        Ok(Ensemble { members })
    }

    /// The members, in order.
    pub fn members(&self) -> &[Model] {
        &self.members
    }

    /// The mean of the members' actions, component by component, summed in member order (so the same members in
    /// the same order give the same bits). Each member's action is in [-1, 1], so the mean is too.
    pub fn act(&self, observation: &Observation) -> Result<Action, ModelError> {
        // Every member acts in the first's space (checked by `new`).
        let space = self.members[0].metadata().action_space;
        let mut sum = vec![0.0f32; space.dim()];
        for m in &self.members {
            for (s, a) in sum.iter_mut().zip(m.act(observation)?.unit()) {
                *s += a;
            }
        }
        let k = self.members.len() as f32;
        let mean: Vec<f32> = sum.iter().map(|s| s / k).collect();
        Action::in_space(space, &mean).map_err(|e| {
            ModelError::Mlp(policy::mlp::MlpError::Invalid(format!(
                "ensemble mean: {e}"
            )))
        })
    }
}

impl Policy for Ensemble {
    fn name(&self) -> &'static str {
        "ensemble"
    }
    fn target(&self) -> Option<Target> {
        self.members.first().map(|m| m.metadata().target)
    }
    fn act(&self, observation: &Observation, _seed: u64) -> Result<Action, PolicyError> {
        Ensemble::act(self, observation).map_err(|e| PolicyError(e.to_string()))
    }
}

/// Loads the model files `paths` as one policy, with the checks of [`load_policy`] on each: one file is that
/// file's policy; several are the [`Ensemble`] of their supervised models (PPO files cannot be members, and sampling
/// needs a single PPO file). The loader of a repeated `--model`.
pub fn load_members(paths: &[&Path], options: LoadOptions) -> Result<Box<dyn Policy>, LoadError> {
    match paths {
        [] => Err(LoadError::Invalid {
            path: String::new(),
            message: "no model file given".into(),
        }),
        [one] => load_policy(one, options),
        many => {
            if options.sample {
                return Err(LoadError::SampleNeedsPpo);
            }
            let mut members = Vec::with_capacity(many.len());
            for path in many {
                // The per-file checks (target, action space) of the one loader.
                match read_checked(path, options)? {
                    ModelFile::Mlp(m) if m.is_conditioned() => {
                        return Err(LoadError::Invalid {
                            path: path.display().to_string(),
                            message:
                                "a conditioned model cannot be an ensemble member (only per-target models)"
                                    .into(),
                        });
                    }
                    ModelFile::Mlp(m) => members.push(m),
                    ModelFile::Ppo(_) => {
                        return Err(LoadError::Invalid {
                            path: path.display().to_string(),
                            message:
                                "a PPO model cannot be an ensemble member (only supervised models)"
                                    .into(),
                        });
                    }
                }
            }
            Ensemble::new(members)
                .map(|e| Box::new(e) as Box<dyn Policy>)
                .map_err(|e| LoadError::Invalid {
                    path: many[0].display().to_string(),
                    message: e.to_string(),
                })
        }
    }
}
