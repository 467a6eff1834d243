//! The `[collect]` section of the configuration ([`CollectConfig`]) and the collection's errors.

use policy::cmaes::{BoxBounds, CmaesConfig, CmaesError};
use serde::{Deserialize, Serialize};
use task::ActionSpace;

/// Parameters of the data collection, the `[collect]` section of the configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CollectConfig {
    /// Reward at or above which a pose counts as solved and the next pose begins, reward points (default: 95).
    pub reward_threshold: f32,
    /// Rollouts after which a pose is abandoned, counted in whole generations, so 300 means 304 at λ = 8
    /// (default: 300).
    pub max_rollouts_per_pose: u32,
    /// CMA-ES population λ, candidates per generation (default: 8).
    pub population: u32,
    /// CMA-ES initial step size σ0, normalised action units (default: 0.2).
    pub sigma0: f64,
    /// CMA-ES start mean x0 of a `pull`, normalised action units (default: 0.5 in every coordinate). The other
    /// action spaces start from the same pull ([`CollectConfig::start_mean`]).
    pub x0: [f64; 4],
}

impl Default for CollectConfig {
    fn default() -> Self {
        CollectConfig {
            // The paper's "reward value of at least 95" (docs/REFERENCE.md §9).
            reward_threshold: 95.0,
            // "no such action was found after 300 simulation rollouts"; the counter is checked after whole
            // generations (docs/CMAES.md §1.1, stop 2).
            max_rollouts_per_pose: 300,
            // cpu_count()//4 on the authors' 32-core machine, also pycma's default 4 + ⌊3 ln 4⌋ for n = 4.
            population: 8,
            // σ0 = 0.2 with CMA_stds = 1: 8.8 cm in x, 21 cm in y.
            sigma0: 0.2,
            // Grasp and release both at (0.22, 0.525) m.
            x0: [0.5; 4],
        }
    }
}

/// Errors of the data collection.
#[derive(Debug, thiserror::Error)]
pub enum CollectError {
    /// A `[collect]` value or a plan value is out of range; the message names the field.
    #[error("invalid collect config: {0}")]
    InvalidConfig(String),
    /// CMA-ES refused its configuration or a `tell`.
    #[error("cma-es: {0}")]
    Cmaes(#[from] CmaesError),
    /// The scene of a pose could not be built.
    #[error("scene of pose {pose}: {message}")]
    Scene {
        /// Global pose index.
        pose: u64,
        /// The scene error.
        message: String,
    },
    /// A CMA-ES candidate was not a valid action.
    #[error("pose {pose}: candidate is not a valid action: {message}")]
    Action {
        /// Global pose index.
        pose: u64,
        /// The action error.
        message: String,
    },
    /// Stored records do not continue this plan (resume or merge of a file of another plan or a damaged file).
    #[error("stored records do not match the plan: {0}")]
    Mismatch(String),
}

/// Why a pose ended.
/// Largest CMA-ES population [`CollectConfig::validate`] accepts (the 4-D default is 8).
pub const MAX_POPULATION: u32 = 10_000;

impl CollectConfig {
    /// Rejects a non-finite threshold, a zero rollout allowance, a population below 3 or above
    /// [`MAX_POPULATION`], a non-positive σ0 and a start mean outside [-1, 1]^4.
    pub fn validate(&self) -> Result<(), CollectError> {
        let bad = |m: String| Err(CollectError::InvalidConfig(m));
        if !self.reward_threshold.is_finite() {
            return bad(format!(
                "collect.reward_threshold must be finite, got {}",
                self.reward_threshold
            ));
        }
        if self.max_rollouts_per_pose == 0 {
            return bad("collect.max_rollouts_per_pose must be at least 1".into());
        }
        if self.population < 3 {
            return bad(format!(
                "collect.population must be at least 3, got {}",
                self.population
            ));
        }
        // A larger generation would allocate gigabytes in CMA-ES before the first rollout (λ = 4e9 asks for 32 GB).
        if self.population > MAX_POPULATION {
            return bad(format!(
                "collect.population must be at most {MAX_POPULATION}, got {}",
                self.population
            ));
        }
        if !(self.sigma0.is_finite() && self.sigma0 > 0.0) {
            return bad(format!(
                "collect.sigma0 must be finite and positive, got {}",
                self.sigma0
            ));
        }
        if let Some((i, v)) = self
            .x0
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && (-1.0..=1.0).contains(*v)))
        {
            return bad(format!("collect.x0[{i}] must lie in [-1, 1], got {v}"));
        }
        Ok(())
    }

    /// The CMA-ES start mean for actions of `space`, built from the pull `x0 = (g, r)`: `pull` is `x0`;
    /// `via-point` is `(g, (g + r) / 2, r)`, the same straight pull with its via point halfway; `two-pulls` is
    /// `x0` twice (docs/ACTIONS.md, "Collection").
    pub fn start_mean(&self, space: ActionSpace) -> Vec<f64> {
        let [gx, gy, rx, ry] = self.x0;
        match space {
            ActionSpace::Pull => self.x0.to_vec(),
            ActionSpace::ViaPoint => vec![gx, gy, (gx + rx) / 2.0, (gy + ry) / 2.0, rx, ry],
            ActionSpace::TwoPulls => [self.x0, self.x0].concat(),
        }
    }

    /// The CMA-ES configuration of one pose: pycma preset and criteria, population λ, bounds [-1, 1]^4.
    pub fn cmaes_config(&self) -> CmaesConfig {
        CmaesConfig {
            population: Some(self.population as usize),
            bounds: Some(BoxBounds::uniform(-1.0, 1.0)),
            ..CmaesConfig::default()
        }
    }
}
