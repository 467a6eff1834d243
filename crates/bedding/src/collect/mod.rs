//! The paper's self-supervised data collection: one fresh CMA-ES per random pose (docs/CMAES.md §1.1,
//! docs/REFERENCE.md §9). No I/O: the caller receives every finished generation through a callback and stores it.
//!
//! # Protocol
//!
//! For pose k of a plan with master seed S, the scene is `Scene::build(task, spec, pose_seed(S, k))` and a fresh
//! CMA-ES starts from x0 = [`CollectConfig::x0`] with σ0 = [`CollectConfig::sigma0`], population
//! [`CollectConfig::population`] and bounds [-1, 1]^4 (pycma BoundTransform). One generation asks λ candidates,
//! simulates them in parallel (rayon, results collected by candidate index) and tells cost = −reward. After each
//! generation the pose stops ([`PoseStop`]) when, in this order,
//! 1. any candidate of the generation reached reward ≥ [`CollectConfig::reward_threshold`];
//! 2. the pose has used ≥ [`CollectConfig::max_rollouts_per_pose`] rollouts (whole generations: 300 → 304 at λ = 8);
//! 3. CMA-ES stops by itself (pycma criteria, [`policy::cmaes::Cmaes::stop`]).
//!
//! The CMA-ES random stream of pose k is ChaCha8 seeded with the pose seed on stream [`STREAM_CMAES`] (the scene
//! uses its own streams of the same seed, [`task::seeds`]), so a pose's records depend only on (S, k, configuration), never on the
//! shard, the thread count or earlier poses.
//!
//! # Plans and the budget rule ([`Plan`], [`Limit`])
//!
//! * [`Limit::Rollouts`]`(B)`: poses 0, 1, 2, ... in order; a generation runs only if the generations already run
//!   number fewer than ⌊B/λ⌋. The plan is therefore exactly the first ⌊B/λ⌋ generations of the global
//!   (pose, generation) sequence: ⌊B/λ⌋·λ ≤ B rollouts, the last pose possibly cut at a generation boundary
//!   (B = 5000, λ = 8: 625 generations, exactly 5000 rollouts).
//! * [`Limit::Poses`]`(P)`: poses 0..P, each run to its own stop; no rollout cut.
//!
//! Sharding (`K/N`: shard K takes poses K, K+N, K+2N, ...) is only defined for [`Limit::Poses`]: where a rollout
//! budget cuts the global sequence depends on how many rollouts every earlier pose used, which a shard cannot know
//! without simulating the other shards' poses, so no split of a rollout budget makes the union of the shards equal
//! the single-machine plan. With a pose count the union of the N shards is exactly the unsharded plan.
//!
//! # Resume
//!
//! [`collect`] takes the records already stored and replays them: for each stored generation it asks the pose's
//! CMA-ES again, checks that the stored actions equal the re-asked candidates (as f32, bit for bit) and tells the
//! stored rewards, without simulating. Because everything is deterministic the continued run produces exactly the
//! records an uninterrupted run would have produced.
//!
//! # Warm start
//!
//! [`CollectJob::warm_start`] (`bedding collect --warm-start MODEL`) starts pose k's CMA-ES at the model's action
//! for the pose's observation instead of x0, with the same σ0, stops and streams; the header records the model's
//! hash, so a resume continues only from the same model. A resume replays the stored poses from their stored
//! observations. Sharding is refused with a warm start ([`merge_shards`] replays shards without a model).
//!
//! # Merge
//!
//! [`merge_shards`] checks that files are the N finished shards of one pose-count plan and joins them into the
//! bytes of the unsharded file; [`merge_to_file`] writes them to a new path ([`mod@merge`]).

pub mod config;
pub mod job;
pub mod merge;
pub mod plan;
mod protocol;

pub use config::{CollectConfig, CollectError, MAX_POPULATION};
pub use job::{
    CollectEnd, CollectJob, CollectProgress, CollectRequest, DEFAULT_ROLLOUTS, WarmStartModel,
    collect_to_file,
};
pub use merge::{MergeError, MergeSummary, Merged, merge_shards, merge_to_file};
pub use plan::{Limit, Plan, Shard};
pub use protocol::{
    CollectFailure, CollectSummary, GenerationReport, PoseRun, PoseStop, PoseSummary, Replay,
    WarmStart, collect, replay,
};

pub use task::seeds::STREAM_CMAES;
