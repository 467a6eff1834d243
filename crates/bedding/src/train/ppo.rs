//! PPO on fresh random poses (docs/REFERENCE.md §11, docs/NETWORKS.md §3) as a checkpointed, resumable run: a
//! per-iteration CSV log, a checkpoint every K iterations and at a stop, and the actor written as a `bedding-ppo`
//! model at the end.
//!
//! The actor acts in the configuration's action space (`rollout.action_space`, docs/ACTIONS.md): it is as wide as
//! the space's dimension, and the model records the space.
//!
//! The resume rule: a checkpoint beside the model ([`checkpoint_path`]) continues only a run of the same target,
//! preset, PPO settings, seed, action space and simulator configuration ([`read_checkpoint`]); the continued run
//! is bit-identical to an uninterrupted one.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use human::Target;
use policy::ppo::{
    Checkpoint, Episodes, IterationLog, OBS_DIM, Ppo, PpoConfig, Preset, StepOutcome,
};
use serde::{Deserialize, Serialize};
use task::{Action, ActionSpace, Scene, SceneSpec, TaskConfig, rollout};

use crate::canonical::canonical;
use crate::config::Config;
use crate::dataset::pose_seed;
use crate::ppo_model::PpoModel;
use crate::stop::StopToken;

/// XOR-ed into the PPO seed for the training scenes ("ppo pose" in ASCII), so they differ from collection and
/// evaluation poses.
pub const PPO_POSE_SALT: u64 = 0x7070_6f20_706f_7365;

/// The bedding task: episode `index` is a fresh random pose with scene seed
/// `pose_seed(seed ^ PPO_POSE_SALT, index)`; the actions are of the task's `rollout.action_space`.
#[derive(Clone, Debug)]
pub struct BeddingEpisodes {
    /// Simulator configuration.
    pub task: TaskConfig,
    /// Target and randomisation.
    pub spec: SceneSpec,
    /// Master seed of the training poses.
    pub seed: u64,
}

impl BeddingEpisodes {
    /// The scene seed of rollout `index`.
    pub fn scene_seed(&self, index: u64) -> u64 {
        pose_seed(self.seed ^ PPO_POSE_SALT, index)
    }
}

impl Episodes for BeddingEpisodes {
    type Context = Scene;
    fn reset(&self, index: u64) -> Result<(Scene, [f32; OBS_DIM]), String> {
        let scene = Scene::build(&self.task, self.spec, self.scene_seed(index))
            .map_err(|e| e.to_string())?;
        let obs = scene.observation.0;
        Ok((scene, obs))
    }
    fn step(&self, scene: &Scene, action: &[f32]) -> Result<StepOutcome, String> {
        let action =
            Action::in_space(self.task.rollout.action_space, action).map_err(|e| e.to_string())?;
        let r = rollout(scene, &action);
        Ok(StepOutcome {
            reward: r.reward.total,
            f1: Some(r.metrics.f1),
        })
    }
}

/// The checkpoint path beside a model: `model.safetensors` → `model.ckpt.json`.
pub fn checkpoint_path(model: &Path) -> PathBuf {
    model.with_extension("ckpt.json")
}

/// A checkpoint file: the run plus what the run was for.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CheckpointFile {
    target: Target,
    preset: Preset,
    /// The simulator configuration as compact JSON (so a resume cannot silently switch physics).
    task: String,
    run: Checkpoint,
}

/// Why a checkpoint cannot continue the requested run.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    /// The file could not be read or parsed.
    #[error("{0}")]
    Unreadable(String),
    /// The checkpoint belongs to another run; the message says which part differs.
    #[error("{0}")]
    OtherRun(String),
    /// The checkpoint was made with another preset or other PPO hyperparameters.
    #[error("the checkpoint was made with other PPO settings (preset {preset})")]
    OtherSettings {
        /// The checkpoint's preset.
        preset: Preset,
    },
    /// The checkpoint was made with another simulator configuration.
    #[error("the checkpoint was made with another simulator configuration")]
    OtherSimulator,
    /// The checkpoint's actor acts in another action space.
    #[error("the checkpoint is for action space {checkpoint}, not {requested}")]
    OtherActionSpace {
        /// The checkpoint's space.
        checkpoint: ActionSpace,
        /// The configured space.
        requested: ActionSpace,
    },
}

/// Reads the checkpoint `ckpt_file` and checks that it belongs to a run of this target, preset, PPO settings,
/// seed and simulator configuration (`task`, whose `rollout.action_space` the checkpoint's actor width must fit),
/// so that resuming it continues that run; the run state on success, else why it cannot be resumed.
pub fn read_checkpoint(
    ckpt_file: &Path,
    target: Target,
    preset: Preset,
    ppo_config: &PpoConfig,
    seed: u64,
    task: &TaskConfig,
) -> Result<Checkpoint, ResumeError> {
    let task_json = serde_json::to_string(task)
        .map_err(|e| ResumeError::Unreadable(format!("serialising the task: {e}")))?;
    let text = std::fs::read_to_string(ckpt_file).map_err(|e| {
        ResumeError::Unreadable(format!(
            "cannot read checkpoint {}: {e}",
            ckpt_file.display()
        ))
    })?;
    let c: CheckpointFile = serde_json::from_str(&text).map_err(|e| {
        ResumeError::Unreadable(format!(
            "{} is not a PPO checkpoint: {e}",
            ckpt_file.display()
        ))
    })?;
    let other = |m: String| Err(ResumeError::OtherRun(m));
    if c.target != target {
        return other(format!(
            "the checkpoint is for target {}, not {target}",
            c.target
        ));
    }
    if c.preset != preset || c.run.config != *ppo_config {
        return Err(ResumeError::OtherSettings { preset: c.preset });
    }
    if c.run.seed != seed {
        return other(format!(
            "the checkpoint has seed {}, not {seed}",
            c.run.seed
        ));
    }
    let space = task.rollout.action_space;
    let stored_space = stored_action_space(&c.task).ok_or_else(|| {
        ResumeError::Unreadable(format!(
            "{}: the simulator configuration names no known action space",
            ckpt_file.display()
        ))
    })?;
    if stored_space != space {
        return Err(ResumeError::OtherActionSpace {
            checkpoint: stored_space,
            requested: space,
        });
    }
    if c.run.action_dim != space.dim() {
        return Err(ResumeError::Unreadable(format!(
            "{}: the actor has {} outputs; action space {space} needs {}",
            ckpt_file.display(),
            c.run.action_dim,
            space.dim()
        )));
    }
    if !same_simulator(&c.task, &task_json) {
        return Err(ResumeError::OtherSimulator);
    }
    Ok(c.run)
}

/// The `rollout.action_space` of a stored task configuration (compact JSON), `pull` when it has none (written
/// before action spaces existed); `None` when the JSON or the name is unreadable.
fn stored_action_space(stored_json: &str) -> Option<ActionSpace> {
    let v: serde_json::Value = serde_json::from_str(stored_json).ok()?;
    match v.get("rollout").and_then(|r| r.get("action_space")) {
        None => Some(ActionSpace::Pull),
        Some(name) => serde_json::from_value(name.clone()).ok(),
    }
}

/// Whether two task configurations (compact JSON) are the same simulator: equal canonical forms
/// ([`crate::canonical`]), so a checkpoint made before a later key existed resumes under that key's default.
fn same_simulator(stored_json: &str, task_json: &str) -> bool {
    // The defaults through the same text form as the two sides (f32 values printed shortest, then read as f64).
    let defaults: serde_json::Value = serde_json::to_string(&TaskConfig::default())
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok())
        .unwrap_or_default();
    match (
        serde_json::from_str::<serde_json::Value>(stored_json),
        serde_json::from_str::<serde_json::Value>(task_json),
    ) {
        (Ok(a), Ok(b)) => canonical(&a, &defaults) == canonical(&b, &defaults),
        _ => false,
    }
}

/// What a front end asks PPO to train, as the flags of `bedding train --algo ppo` give it (the Python `train_ppo`
/// takes the same arguments); [`PpoRequest::into_job`] applies the command line's defaults.
#[derive(Clone, Debug)]
pub struct PpoRequest {
    /// `--target`: a name, alias or code (default: the configuration's).
    pub target: Option<String>,
    /// `--preset`.
    pub preset: Preset,
    /// `--batch-rollouts`: rollouts per iteration instead of the preset's.
    pub batch_rollouts: Option<u32>,
    /// `--ppo-epochs`: epochs per iteration instead of the preset's.
    pub ppo_epochs: Option<u32>,
    /// `--entropy-coeff`: the entropy bonus's weight instead of the preset's 0.
    pub entropy_coeff: Option<f64>,
    /// `--rollouts`.
    pub rollouts: u64,
    /// `--checkpoint-every`.
    pub checkpoint_every: u32,
    /// `--out` (default: `ppo-<target>.safetensors`).
    pub out: Option<PathBuf>,
    /// `--resume`.
    pub resume: bool,
}

impl PpoRequest {
    /// The job of this request over `config` (validated first); the PPO settings are validated by [`train_ppo`].
    pub fn into_job(self, mut config: Config) -> Result<PpoJob> {
        config.validate()?;
        if let Some(t) = &self.target {
            config.target = crate::messages::parse_target(t)?;
        }
        let mut ppo_config = PpoConfig::preset(self.preset);
        if let Some(b) = self.batch_rollouts {
            ppo_config.rollouts_per_iteration = b;
        }
        if let Some(e) = self.ppo_epochs {
            ppo_config.epochs = e;
        }
        if let Some(c) = self.entropy_coeff {
            ppo_config.entropy_coeff = c;
        }
        let out = self
            .out
            .unwrap_or_else(|| PathBuf::from(format!("ppo-{}.safetensors", config.target)));
        Ok(PpoJob {
            target: config.target,
            preset: self.preset,
            config: ppo_config,
            seed: config.seed,
            task: config.task(),
            rollouts: self.rollouts,
            checkpoint_every: self.checkpoint_every,
            out,
            resume: self.resume,
        })
    }
}

/// What a PPO run trains and where it writes.
#[derive(Clone, Debug)]
pub struct PpoJob {
    /// The body part.
    pub target: Target,
    /// The preset the settings came from.
    pub preset: Preset,
    /// The PPO settings (the preset, possibly overridden).
    pub config: PpoConfig,
    /// The PPO seed (initialisation, noise, shuffles, training poses).
    pub seed: u64,
    /// The simulator configuration; its `rollout.action_space` is the space the actor acts in.
    pub task: TaskConfig,
    /// Rollouts to train on, rounded up to whole iterations.
    pub rollouts: u64,
    /// Write a checkpoint every this many iterations (0: only at the end or at a stop).
    pub checkpoint_every: u32,
    /// The model file; the log and checkpoint go beside it ([`super::log_path`], [`checkpoint_path`]).
    pub out: PathBuf,
    /// Continue from the checkpoint beside `out`.
    pub resume: bool,
}

impl PpoJob {
    /// Iterations the job runs in total.
    pub fn iterations(&self) -> u32 {
        self.rollouts
            .div_ceil(self.config.rollouts_per_iteration as u64) as u32
    }
}

/// How a PPO run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PpoEnd {
    /// All iterations ran; the model is written.
    Finished,
    /// The stop token was set; a checkpoint of the whole iterations so far is written, no model.
    Stopped,
}

/// Why a PPO run failed.
#[derive(Debug, thiserror::Error)]
pub enum PpoJobError {
    /// The settings were refused.
    #[error("{0}")]
    Config(policy::ppo::PpoError),
    /// `rollouts` is 0.
    #[error("rollouts must be at least 1")]
    NoRollouts,
    /// The checkpoint to resume is unusable.
    #[error("{0}")]
    Resume(ResumeError),
    /// The run failed.
    #[error(transparent)]
    Other(#[from] anyhow::Error),
}

/// The state of a finished or stopped run.
pub struct PpoOutcome {
    /// The run (iteration, rollouts, log, actor).
    pub run: Ppo,
    /// How it ended.
    pub end: PpoEnd,
    /// The per-iteration log CSV.
    pub log_path: PathBuf,
    /// The checkpoint.
    pub checkpoint_path: PathBuf,
}

/// Runs (or with `job.resume` continues) a PPO job. `progress` sees the run after it is created or resumed and
/// after every iteration; the stop token is polled before every iteration.
pub fn train_ppo(
    job: &PpoJob,
    stop: &StopToken,
    mut progress: impl FnMut(&Ppo),
) -> Result<PpoOutcome, PpoJobError> {
    job.config.validate().map_err(PpoJobError::Config)?;
    if job.rollouts == 0 {
        return Err(PpoJobError::NoRollouts);
    }
    crate::io::check_parent_dir(&job.out)?;
    let log_file = super::log_path(&job.out);
    let ckpt_file = checkpoint_path(&job.out);
    let task_json = serde_json::to_string(&job.task).context("serialising the task")?;
    let space = job.task.rollout.action_space;
    let mut run = if job.resume {
        let c = read_checkpoint(
            &ckpt_file,
            job.target,
            job.preset,
            &job.config,
            job.seed,
            &job.task,
        )
        .map_err(PpoJobError::Resume)?;
        Ppo::from_checkpoint(c).map_err(|e| anyhow::anyhow!("{}: {e}", ckpt_file.display()))?
    } else {
        Ppo::new(job.config.clone(), job.seed, space.dim()).map_err(anyhow::Error::new)?
    };
    let env = BeddingEpisodes {
        task: job.task.clone(),
        spec: SceneSpec::new(job.target),
        seed: job.seed,
    };
    let iterations = job.iterations();
    progress(&run);
    let save = |run: &Ppo| -> Result<()> {
        let c = CheckpointFile {
            target: job.target,
            preset: job.preset,
            task: task_json.clone(),
            run: run.checkpoint()?,
        };
        crate::io::write_file(&ckpt_file, serde_json::to_string(&c)?.as_bytes())?;
        crate::io::write_file(&log_file, log_csv(run.log()).as_bytes())
    };
    while run.iteration() < iterations {
        if stop.is_requested() {
            save(&run)?;
            return Ok(PpoOutcome {
                run,
                end: PpoEnd::Stopped,
                log_path: log_file,
                checkpoint_path: ckpt_file,
            });
        }
        run.iterate(&env).map_err(anyhow::Error::new)?;
        progress(&run);
        if job.checkpoint_every > 0 && run.iteration() % job.checkpoint_every == 0 {
            save(&run)?;
        }
    }
    save(&run)?;
    let model = PpoModel::from_run(&run, job.target, space, Some(job.preset))
        .map_err(anyhow::Error::new)?;
    crate::io::write_file(&job.out, &model.to_bytes().map_err(anyhow::Error::new)?)?;
    Ok(PpoOutcome {
        run,
        end: PpoEnd::Finished,
        log_path: log_file,
        checkpoint_path: ckpt_file,
    })
}

/// The per-iteration log as CSV.
pub fn log_csv(log: &[IterationLog]) -> String {
    let mut s = String::from(
        "iteration,rollouts,mean_reward,mean_f1,policy_std,approx_kl,clip_fraction,value_loss,explained_variance,kl_coeff,loss\n",
    );
    for e in log {
        let f1 = e.mean_f1.map(|f| format!("{f:e}")).unwrap_or_default();
        let _ = writeln!(
            s,
            "{},{},{:e},{f1},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            e.iteration,
            e.rollouts,
            e.mean_reward,
            e.policy_std,
            e.approx_kl,
            e.clip_fraction,
            e.value_loss,
            e.explained_variance,
            e.kl_coeff,
            e.loss
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The simulator configuration stored in a committed checkpoint of docs/results (written before the fidelity
    /// keys existed).
    fn committed_checkpoint_task() -> String {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../docs/results/upper-body/ppo-paper.ckpt.json");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        v["task"].as_str().unwrap().to_string()
    }

    #[test]
    fn a_checkpoint_made_before_later_keys_existed_is_the_default_simulator() {
        let task = serde_json::to_string(&TaskConfig::default()).unwrap();
        assert!(same_simulator(&committed_checkpoint_task(), &task));
    }

    #[test]
    fn a_later_key_off_its_default_is_another_simulator() {
        let mut task = TaskConfig::default();
        task.cloth.self_collision = true;
        let task = serde_json::to_string(&task).unwrap();
        assert!(!same_simulator(&committed_checkpoint_task(), &task));
    }
}
