//! The records of a data-collection file (JSON Lines), shared by `collect`, `merge`, `train` and `eval`.
//!
//! A collection file is one [`Header`] line followed by one [`RolloutRecord`] line per rollout, in pose order and,
//! within a pose, in generation and candidate order. Records are appended a whole generation at a time, so a file
//! never holds a torn record except, after a crash, a partial last line, which `--resume` drops with a warning.
//! The file side (locking, resume, the reader) is [`super::file`]; this module only defines and checks the data.

use human::Target;
use serde::{Deserialize, Serialize};
use task::{ActionSpace, Counts, OutcomeKind, Reward, Rollout};

use crate::collect::plan::{Limit, Plan, Shard};

/// The `format` field of every collection header.
pub const COLLECT_FORMAT: &str = "bedding-collect";
/// Version of the record layout; bump it when a field changes meaning.
pub const COLLECT_FORMAT_VERSION: u32 = 1;

/// First line of a collection file: what produced it, so files of different plans are never mixed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// Always [`COLLECT_FORMAT`].
    pub format: String,
    /// Always [`COLLECT_FORMAT_VERSION`] for files this version writes.
    pub format_version: u32,
    /// Version of bedding that wrote the file.
    pub bedding_version: String,
    /// The target body part.
    pub target: Target,
    /// Master seed of the collection plan (pose k uses `pose_seed(seed, k)`).
    pub seed: u64,
    /// What ends the plan: `{"rollouts": B}` (the first ⌊B/λ⌋ generations in pose order) or `{"poses": P}`
    /// (poses 0..P, each to its own stop); see [`crate::collect`].
    pub limit: Limit,
    /// This file's shard index K (0-based) and shard count N: it holds poses K, K+N, K+2N, ...
    pub shard: [u32; 2],
    /// The blanket drop pose is randomised.
    pub vary_blanket: bool,
    /// The body shape is randomised.
    pub vary_body: bool,
    /// The space of the records' actions. Left out of the file for `pull`, so files written before action spaces
    /// existed read as `pull` and pull collections keep their bytes.
    #[serde(default, skip_serializing_if = "ActionSpace::is_pull")]
    pub action_space: ActionSpace,
    /// The model whose action started every pose's CMA-ES (`bedding collect --warm-start`); left out of the file
    /// for the paper's protocol (start at `collect.x0`), so those files keep their bytes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<WarmStartRecord>,
    /// Hash (FNV-1a 64, hex) of the canonical JSON of the full configuration; equal plans have equal hashes.
    pub config_hash: String,
    /// The full configuration (the [`crate::config::Config`] TOML tree as JSON).
    pub config: serde_json::Value,
}

/// The warm-start model of a collection, as its header records it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarmStartRecord {
    /// The model file as it was given (informative: a resume may name it by another path).
    pub model: String,
    /// FNV-1a 64 (hex) of the model file's bytes: a resume must start from the same model.
    pub model_fnv1a: String,
}

impl Header {
    /// The plan this file belongs to.
    pub fn plan(&self) -> Plan {
        Plan {
            seed: self.seed,
            limit: self.limit,
            shard: Shard {
                index: self.shard[0],
                count: self.shard[1],
            },
        }
    }

    /// The first field in which two headers differ (`None` when they describe the same file of the same plan).
    /// `config` itself is compared through `config_hash`.
    pub fn first_difference(&self, other: &Header) -> Option<&'static str> {
        let fields: [(&'static str, bool); 12] = [
            ("format", self.format == other.format),
            (
                "format_version",
                self.format_version == other.format_version,
            ),
            (
                "bedding_version",
                self.bedding_version == other.bedding_version,
            ),
            ("target", self.target == other.target),
            ("seed", self.seed == other.seed),
            ("limit", self.limit == other.limit),
            ("shard", self.shard == other.shard),
            ("vary_blanket", self.vary_blanket == other.vary_blanket),
            ("vary_body", self.vary_body == other.vary_body),
            ("action_space", self.action_space == other.action_space),
            (
                "warm_start",
                self.warm_start.as_ref().map(|w| &w.model_fnv1a)
                    == other.warm_start.as_ref().map(|w| &w.model_fnv1a),
            ),
            ("config_hash", self.config_hash == other.config_hash),
        ];
        fields
            .into_iter()
            .find(|(_, same)| !same)
            .map(|(name, _)| name)
    }
}

/// One rollout of the collection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RolloutRecord {
    /// Global pose index in the plan (0-based).
    pub pose: u64,
    /// Seed of the scene of this pose.
    pub pose_seed: u64,
    /// CMA-ES generation within the pose (0-based).
    pub generation: u32,
    /// Candidate index within the generation (0-based).
    pub candidate: u32,
    /// Evaluations used on this pose before this one.
    pub evaluation: u32,
    /// The 12-number observation of the pose.
    pub observation: [f32; 12],
    /// The action (normalised units, [`Header::action_space`]'s dimension of them).
    pub action: Vec<f32>,
    /// Reward terms.
    pub reward: Reward,
    /// Point counts.
    pub counts: Counts,
    /// F1 of the rollout.
    pub f1: f32,
    /// How the rollout ended (`completed` or `diverged` in the file).
    pub outcome: OutcomeKind,
    /// Control step of the divergence, when diverged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diverged_step: Option<u32>,
    /// No vertex within 2.8 cm of the grasp point.
    pub clipped: bool,
}

impl RolloutRecord {
    /// The record of a finished rollout.
    pub fn new(
        pose: u64,
        pose_seed: u64,
        generation: u32,
        candidate: u32,
        evaluation: u32,
        observation: [f32; 12],
        r: &Rollout,
    ) -> RolloutRecord {
        let diverged_step = match &r.outcome {
            task::Outcome::Completed => None,
            task::Outcome::Diverged { step, .. } => Some(*step),
        };
        RolloutRecord {
            pose,
            pose_seed,
            generation,
            candidate,
            evaluation,
            observation,
            action: r.action.unit().to_vec(),
            reward: r.reward,
            counts: r.counts,
            f1: r.metrics.f1,
            outcome: r.outcome.kind(),
            diverged_step,
            clipped: r.clipped,
        }
    }
}

/// The scene seed of pose `k` of a plan with master seed `seed` (SplitMix64 of both, so neighbouring poses and
/// neighbouring master seeds give unrelated scenes).
pub fn pose_seed(seed: u64, k: u64) -> u64 {
    policy::random::derive_seed(seed, k)
}

/// FNV-1a 64 of bytes, as 16 hex digits (config and data-file fingerprints).
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    fnv1a_hex_of_parts(&[bytes])
}

/// FNV-1a 64 (hex) of `parts`' bytes one after the other (as of their concatenation, without building it).
pub fn fnv1a_hex_of_parts(parts: &[&[u8]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in parts.iter().flat_map(|p| p.iter()) {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_seeds_differ_between_poses_and_master_seeds() {
        let a: Vec<u64> = (0..100).map(|k| pose_seed(1, k)).collect();
        let mut sorted = a.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 100);
        assert_ne!(pose_seed(1, 0), pose_seed(2, 0));
        assert_eq!(pose_seed(7, 3), pose_seed(7, 3));
    }

    #[test]
    fn fnv_matches_the_published_test_vector() {
        // FNV-1a 64 of "a" is 0xaf63dc4c8601ec8c (Fowler/Noll/Vo reference vectors).
        assert_eq!(fnv1a_hex(b"a"), "af63dc4c8601ec8c");
    }
}
