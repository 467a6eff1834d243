//! Collection plans: master seed, limit (rollout budget or pose count) and shard; the budget and shard rules
//! are documented in [`super`].

use serde::{Deserialize, Serialize};

use super::config::{CollectConfig, CollectError};

/// Which poses a file holds: shard `index` of `count` takes poses index, index + count, index + 2 count, ...
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Shard index K, 0-based.
    pub index: u32,
    /// Shard count N, at least 1.
    pub count: u32,
}

impl Shard {
    /// The whole plan in one file.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };
}

/// What ends a collection plan (see the module docs for the exact rule).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Limit {
    /// A rollout budget B: the first ⌊B/λ⌋ generations in global pose order.
    Rollouts(u64),
    /// A pose count P: poses 0..P, each run to its own stop.
    Poses(u64),
}

/// A collection plan: master seed, limit and shard.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Plan {
    /// Master seed; pose k uses scene seed `pose_seed(seed, k)`.
    pub seed: u64,
    /// Rollout budget or pose count.
    pub limit: Limit,
    /// The part of the plan this run collects.
    pub shard: Shard,
}

impl Plan {
    /// Rejects an empty limit, a shard index outside the shard count, and a sharded rollout budget.
    pub fn validate(&self, config: &CollectConfig) -> Result<(), CollectError> {
        let bad = |m: String| Err(CollectError::InvalidConfig(m));
        if self.shard.count == 0 {
            return bad("shard count must be at least 1".into());
        }
        if self.shard.index >= self.shard.count {
            return bad(format!(
                "shard index {} must be below the shard count {}",
                self.shard.index, self.shard.count
            ));
        }
        match self.limit {
            Limit::Rollouts(b) => {
                if b < config.population as u64 {
                    return bad(format!(
                        "rollouts must be at least the population {}, got {b}",
                        config.population
                    ));
                }
                if self.shard.count > 1 {
                    return bad("a rollout budget cannot be split exactly across shards; shard a pose count (--poses)".into());
                }
            }
            Limit::Poses(0) => return bad("poses must be at least 1".into()),
            Limit::Poses(_) => {}
        }
        Ok(())
    }

    /// Generations this shard may run: ⌊B/λ⌋ for a rollout budget, unlimited (`None`) for a pose count.
    pub fn generation_budget(&self, config: &CollectConfig) -> Option<u64> {
        match self.limit {
            Limit::Rollouts(b) => Some(b / config.population as u64),
            Limit::Poses(_) => None,
        }
    }

    /// The global pose indices of this shard, in order (unbounded for a rollout budget).
    pub fn shard_poses(&self) -> impl Iterator<Item = u64> {
        let end = match self.limit {
            Limit::Poses(p) => p,
            Limit::Rollouts(_) => u64::MAX,
        };
        (self.shard.index as u64..end).step_by(self.shard.count.max(1) as usize)
    }

    /// Number of poses of this shard for a pose-count plan, `None` for a rollout budget.
    pub fn shard_pose_count(&self) -> Option<u64> {
        match self.limit {
            Limit::Poses(p) => {
                let (k, n) = (self.shard.index as u64, self.shard.count as u64);
                Some(if p > k { (p - k).div_ceil(n) } else { 0 })
            }
            Limit::Rollouts(_) => None,
        }
    }
}
