//! A collection into a file: the header of the plan, the locked file (created, or resumed with its repairs), the
//! collection loop appending each generation, and a stop between generations.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Result, bail};
use task::{Observation, PoseMode, SceneSpec};

use super::plan::{Limit, Plan, Shard};
use super::protocol::{CollectFailure, CollectSummary, GenerationReport, collect};
use crate::config::Config;
use crate::dataset::{
    COLLECT_FORMAT, COLLECT_FORMAT_VERSION, CollectFile, Header, WarmStartRecord, fnv1a_hex,
};
use crate::policy::{LoadOptions, Policy, load_policy};
use crate::stop::StopToken;

/// A trained model whose action for each pose's observation starts that pose's CMA-ES, instead of `collect.x0`
/// (expert iteration: the search refines what the policy already does; docs/BEYOND.md "Warm-started collection").
#[derive(Clone)]
pub struct WarmStartModel {
    /// The model file as given.
    pub path: PathBuf,
    /// FNV-1a 64 (hex) of its bytes, recorded in the header.
    pub fnv1a: String,
    /// The model as a policy (deterministic: a PPO model acts with its mean).
    pub policy: Arc<dyn Policy>,
}

impl std::fmt::Debug for WarmStartModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WarmStartModel")
            .field("path", &self.path)
            .field("fnv1a", &self.fnv1a)
            .finish_non_exhaustive()
    }
}

impl WarmStartModel {
    /// Loads `path` (a supervised or PPO model file) for a collection of `config`'s target and action space; a
    /// model of another target or space is refused.
    pub fn load(path: &Path, config: &Config) -> Result<WarmStartModel> {
        let bytes = std::fs::read(path)
            .map_err(|e| anyhow::anyhow!("--warm-start {}: {e}", path.display()))?;
        let options = LoadOptions {
            target: Some(config.target),
            sample: false,
            action_space: Some(config.rollout.action_space),
        };
        let policy = load_policy(path, options).map_err(|e| anyhow::anyhow!("--warm-start {e}"))?;
        Ok(WarmStartModel {
            path: path.to_path_buf(),
            fnv1a: fnv1a_hex(&bytes),
            policy: Arc::from(policy),
        })
    }

    /// The start mean of a pose: the policy's action for its observation (normalised units).
    pub fn start(&self, observation: &Observation, pose_seed: u64) -> Result<Vec<f64>, String> {
        let action = self
            .policy
            .act(observation, pose_seed)
            .map_err(|e| e.to_string())?;
        Ok(action.unit().iter().map(|&v| v as f64).collect())
    }
}

/// What to collect and where.
#[derive(Clone, Debug)]
pub struct CollectJob {
    /// The configuration (target, seed, simulator, `[collect]`).
    pub config: Config,
    /// Rollout budget or pose count.
    pub limit: Limit,
    /// The part of the plan this file holds.
    pub shard: Shard,
    /// Randomise the blanket's drop pose.
    pub vary_blanket: bool,
    /// Randomise the body shape.
    pub vary_body: bool,
    /// The collection file.
    pub out: PathBuf,
    /// Continue the file if it exists (a missing file starts afresh); without it the file must not exist.
    pub resume: bool,
    /// Start each pose's CMA-ES at this model's action instead of `collect.x0` (not with shards).
    pub warm_start: Option<WarmStartModel>,
}

/// What a front end asks to collect, as the flags of `bedding collect` give it (the Python `collect` takes the same
/// arguments); [`CollectRequest::into_job`] applies the command line's defaults and rules.
#[derive(Clone, Debug, Default)]
pub struct CollectRequest {
    /// `--target`: a name, alias or code (default: the configuration's).
    pub target: Option<String>,
    /// `--rollouts`: the rollout budget (default 5000 when neither it nor `poses` is given).
    pub rollouts: Option<u64>,
    /// `--poses`: the pose count instead of a budget.
    pub poses: Option<u64>,
    /// `--out` (default: [`CollectJob::default_out`]).
    pub out: Option<PathBuf>,
    /// `--resume`.
    pub resume: bool,
    /// `--vary-blanket`.
    pub vary_blanket: bool,
    /// `--vary-body`.
    pub vary_body: bool,
    /// `--shard K/N`.
    pub shard: Option<String>,
    /// `--warm-start MODEL`.
    pub warm_start: Option<PathBuf>,
}

/// The rollout budget of a collection given neither a budget nor a pose count (the paper's 5000).
pub const DEFAULT_ROLLOUTS: u64 = 5000;

impl CollectRequest {
    /// The job of this request over `config`, with the command line's one-line errors.
    pub fn into_job(self, mut config: Config) -> Result<CollectJob> {
        if let Some(t) = &self.target {
            config.target = crate::messages::parse_target(t)?;
        }
        let shard = match &self.shard {
            Some(s) => crate::messages::parse_shard(s)?,
            None => Shard::WHOLE,
        };
        let limit = match (self.poses, self.rollouts) {
            (Some(_), Some(_)) => {
                bail!("the argument '--rollouts <ROLLOUTS>' cannot be used with '--poses <POSES>'")
            }
            (Some(p), None) => Limit::Poses(p),
            (None, Some(b)) => Limit::Rollouts(b),
            (None, None) if shard.count > 1 => {
                bail!("--shard needs --poses P: a rollout budget cannot be split exactly")
            }
            (None, None) => Limit::Rollouts(DEFAULT_ROLLOUTS),
        };
        let warm_start = match &self.warm_start {
            Some(p) => Some(WarmStartModel::load(p, &config)?),
            None => None,
        };
        let out = self
            .out
            .unwrap_or_else(|| CollectJob::default_out(&config, shard));
        Ok(CollectJob {
            config,
            limit,
            shard,
            vary_blanket: self.vary_blanket,
            vary_body: self.vary_body,
            out,
            resume: self.resume,
            warm_start,
        })
    }
}

impl CollectJob {
    /// The plan of the job.
    pub fn plan(&self) -> Plan {
        Plan {
            seed: self.config.seed,
            limit: self.limit,
            shard: self.shard,
        }
    }

    /// The header of the job's file.
    pub fn header(&self) -> Header {
        let config_json = self.config.to_json();
        Header {
            format: COLLECT_FORMAT.into(),
            format_version: COLLECT_FORMAT_VERSION,
            bedding_version: env!("CARGO_PKG_VERSION").into(),
            target: self.config.target,
            seed: self.config.seed,
            limit: self.limit,
            shard: [self.shard.index, self.shard.count],
            vary_blanket: self.vary_blanket,
            vary_body: self.vary_body,
            action_space: self.config.rollout.action_space,
            warm_start: self.warm_start.as_ref().map(|w| WarmStartRecord {
                model: w.path.display().to_string(),
                model_fnv1a: w.fnv1a.clone(),
            }),
            config_hash: crate::config::config_hash(&config_json),
            config: config_json,
        }
    }

    /// The default file name: `collect-<target>-seed<S>.jsonl`, or `...-shard<K>of<N>.jsonl`.
    pub fn default_out(config: &Config, shard: Shard) -> PathBuf {
        let shard_part = if shard.count > 1 {
            format!("-shard{}of{}", shard.index, shard.count)
        } else {
            String::new()
        };
        PathBuf::from(format!(
            "collect-{}-seed{}{shard_part}.jsonl",
            config.target, config.seed
        ))
    }
}

/// Progress of a collection into a file.
#[derive(Clone, Copy, Debug)]
pub enum CollectProgress<'a> {
    /// The file is open: the rollouts already stored (after a resume), and what the resume repaired.
    Opened {
        /// Rollouts stored before this run.
        stored_rollouts: u64,
        /// One line per repair (a torn line, a partial generation).
        warnings: &'a [String],
    },
    /// A generation was written.
    Generation(&'a GenerationReport<'a>),
}

/// How a collection into a file ended.
#[derive(Clone, Debug, PartialEq)]
pub enum CollectEnd {
    /// The plan is complete.
    Finished(CollectSummary),
    /// The stop token was set; the file holds this many rollouts in whole generations.
    Stopped {
        /// Rollouts in the file.
        stored_rollouts: u64,
    },
}

/// Runs (or continues) a collection job; `progress` sees the opened file and every written generation; the stop
/// token is polled after every written generation.
pub fn collect_to_file(
    job: &CollectJob,
    stop: &StopToken,
    mut progress: impl FnMut(CollectProgress<'_>),
) -> Result<CollectEnd> {
    let config = &job.config;
    config.validate()?;
    config.collect.validate()?;
    let plan = job.plan();
    plan.validate(&config.collect)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    if job.warm_start.is_some() && job.shard.count > 1 {
        // `bedding merge` checks shards by replaying them, which a warm start would need the model for.
        bail!("--warm-start cannot be combined with --shard: collect the plan in one file");
    }
    let header = job.header();
    let population = config.collect.population as usize;
    let opened = CollectFile::open(&job.out, &header, job.resume, population)?;
    let mut file = opened.file;
    let mut stored_rollouts = opened.records.len() as u64;
    progress(CollectProgress::Opened {
        stored_rollouts,
        warnings: &opened.warnings,
    });
    let spec = SceneSpec {
        target: config.target,
        pose: PoseMode::Random,
        vary_blanket: job.vary_blanket,
        vary_body: job.vary_body,
    };
    let start;
    let warm_start: Option<super::protocol::WarmStart> = match &job.warm_start {
        Some(w) => {
            start = move |o: &Observation, seed: u64| w.start(o, seed);
            Some(&start)
        }
        None => None,
    };
    let result = collect(
        &config.task(),
        spec,
        &config.collect,
        &plan,
        &opened.records,
        warm_start,
        |g| {
            file.append(g.records).map_err(Some)?;
            stored_rollouts += g.records.len() as u64;
            progress(CollectProgress::Generation(g));
            // Between generations: the file now ends at a generation boundary.
            if stop.is_requested() {
                return Err(None::<anyhow::Error>);
            }
            Ok(())
        },
    );
    // The callback's error: `Some` a failed write, `None` a stop between generations.
    match result {
        Ok(s) => Ok(CollectEnd::Finished(s)),
        Err(CollectFailure::Collect(e)) => anyhow::bail!("{}: {e}", job.out.display()),
        Err(CollectFailure::Callback(Some(e))) => Err(e),
        Err(CollectFailure::Callback(None)) => Ok(CollectEnd::Stopped { stored_rollouts }),
    }
}
