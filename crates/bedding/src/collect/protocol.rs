//! The collection protocol itself: one CMA-ES per pose, generation by generation, with the replay of stored
//! records on resume (the module doc of [`super`] states the protocol, the budget rule and the resume rule).

use policy::cmaes::{Cmaes, StopReason};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use task::{Action, ActionSpace, Observation, Scene, SceneSpec, TaskConfig, rollout};

use super::config::{CollectConfig, CollectError};
use super::plan::Plan;
use crate::dataset::records::{RolloutRecord, pose_seed};
use task::seeds::STREAM_CMAES;

/// A warm start: the CMA-ES start mean of a pose from its observation and its scene seed (normalised action units,
/// as many as the action space has, inside [-1, 1]), for example a trained policy's action
/// (`bedding collect --warm-start`, [`super::job::CollectJob::warm_start`]). It must be deterministic: a resume
/// replays the stored poses from their stored observations.
pub type WarmStart<'a> = &'a (dyn Fn(&Observation, u64) -> Result<Vec<f64>, String> + Sync);

/// Why a pose ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PoseStop {
    /// A candidate reached the reward threshold.
    Solved,
    /// The pose used its rollout allowance.
    MaxRollouts,
    /// CMA-ES stopped by itself.
    Cmaes(StopReason),
}

/// What is known about one pose: its seed, its use of rollouts, its best reward and how it ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseSummary {
    /// Global pose index.
    pub pose: u64,
    /// Scene seed of the pose.
    pub pose_seed: u64,
    /// Generations run.
    pub generations: u32,
    /// Rollouts run.
    pub rollouts: u32,
    /// Best reward of any candidate, reward points (−inf before the first generation).
    pub best_reward: f32,
    /// How it ended; `None` when the plan's rollout budget cut it.
    pub stop: Option<PoseStop>,
}

/// The CMA-ES run of one pose, advanced one generation at a time.
#[derive(Clone, Debug)]
pub struct PoseRun {
    es: Cmaes,
    /// The space of the candidates (their dimension is the search's).
    space: ActionSpace,
    rng: ChaCha8Rng,
    threshold: f32,
    max_rollouts: u32,
    summary: PoseSummary,
}

impl PoseRun {
    /// A fresh CMA-ES over actions of `space` for global pose `pose` of the plan with master seed `seed`, started
    /// at [`CollectConfig::start_mean`].
    pub fn new(
        config: &CollectConfig,
        space: ActionSpace,
        seed: u64,
        pose: u64,
    ) -> Result<PoseRun, CollectError> {
        PoseRun::starting_at(config, space, seed, pose, &config.start_mean(space))
    }

    /// As [`PoseRun::new`], started at `x0` instead (a warm start): normalised units, `space.dim()` of them,
    /// each finite and inside [-1, 1], else [`CollectError::InvalidConfig`].
    pub fn starting_at(
        config: &CollectConfig,
        space: ActionSpace,
        seed: u64,
        pose: u64,
        x0: &[f64],
    ) -> Result<PoseRun, CollectError> {
        config.validate()?;
        if x0.len() != space.dim() {
            return Err(CollectError::InvalidConfig(format!(
                "pose {pose}: start of {} numbers, the action space {space} has {}",
                x0.len(),
                space.dim()
            )));
        }
        if let Some(v) = x0.iter().find(|v| !(-1.0..=1.0).contains(*v)) {
            return Err(CollectError::InvalidConfig(format!(
                "pose {pose}: start {v} lies outside [-1, 1]"
            )));
        }
        let ps = pose_seed(seed, pose);
        let es = Cmaes::new(x0, config.sigma0, &config.cmaes_config())?;
        let mut rng = ChaCha8Rng::seed_from_u64(ps);
        rng.set_stream(STREAM_CMAES);
        Ok(PoseRun {
            es,
            space,
            rng,
            threshold: config.reward_threshold,
            max_rollouts: config.max_rollouts_per_pose,
            summary: PoseSummary {
                pose,
                pose_seed: ps,
                generations: 0,
                rollouts: 0,
                best_reward: f32::NEG_INFINITY,
                stop: None,
            },
        })
    }

    /// The pose so far.
    pub fn summary(&self) -> &PoseSummary {
        &self.summary
    }

    /// Why the pose ended, `None` while it goes on.
    pub fn stop(&self) -> Option<PoseStop> {
        self.summary.stop
    }

    /// The next generation's candidates (normalised actions inside [-1, 1]^4).
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        self.es.ask(&mut self.rng)
    }

    /// Tells the rewards of the candidates of the last [`ask`](PoseRun::ask) (cost = −reward) and applies the
    /// three pose stops in the order of the module docs.
    pub fn tell(
        &mut self,
        candidates: &[Vec<f64>],
        rewards: &[f32],
    ) -> Result<Option<PoseStop>, CollectError> {
        // docs/CMAES.md §1.1: "cost = −reward"; the f32 reward widens to f64 exactly, so a replay from the stored
        // f32 rewards tells bit-identical costs.
        let costs: Vec<f64> = rewards.iter().map(|&r| -(r as f64)).collect();
        self.es.tell(candidates, &costs)?;
        let s = &mut self.summary;
        s.generations += 1;
        s.rollouts += rewards.len() as u32;
        let best = rewards.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        s.best_reward = s.best_reward.max(best);
        // docs/REFERENCE.md §9 per-pose stop: any candidate >= threshold, else >= max rollouts, else a pycma stop.
        s.stop = if rewards.iter().any(|&r| r >= self.threshold) {
            Some(PoseStop::Solved)
        } else if s.rollouts >= self.max_rollouts {
            Some(PoseStop::MaxRollouts)
        } else {
            self.es.stop().map(PoseStop::Cmaes)
        };
        Ok(s.stop)
    }

    /// Simulates `candidates` on `scene` in parallel and returns their records in candidate order.
    pub fn evaluate(
        &self,
        scene: &Scene,
        candidates: &[Vec<f64>],
    ) -> Result<Vec<RolloutRecord>, CollectError> {
        let s = &self.summary;
        let observation = scene.observation.0;
        candidates
            .par_iter()
            .enumerate()
            .map(|(j, c)| {
                let action = Action::from_f64(self.space, c).map_err(|e| CollectError::Action {
                    pose: s.pose,
                    message: e.to_string(),
                })?;
                let r = rollout(scene, &action);
                Ok(RolloutRecord::new(
                    s.pose,
                    s.pose_seed,
                    s.generations,
                    j as u32,
                    s.rollouts + j as u32,
                    observation,
                    &r,
                ))
            })
            .collect()
    }

    /// Replays one stored generation without simulating: asks again, checks the stored records are exactly this
    /// generation's (indices, evaluation counts, actions bit for bit as f32) and tells the stored rewards.
    pub fn replay(&mut self, records: &[RolloutRecord]) -> Result<Option<PoseStop>, CollectError> {
        let mismatch = |m: String| Err(CollectError::Mismatch(m));
        let s = self.summary.clone();
        if s.stop.is_some() {
            return mismatch(format!("pose {} has records after it stopped", s.pose));
        }
        let candidates = self.ask();
        if records.len() != candidates.len() {
            return mismatch(format!(
                "pose {} generation {} has {} records, expected {}",
                s.pose,
                s.generations,
                records.len(),
                candidates.len()
            ));
        }
        for (j, (rec, c)) in records.iter().zip(&candidates).enumerate() {
            let expect = (
                s.pose,
                s.pose_seed,
                s.generations,
                j as u32,
                s.rollouts + j as u32,
            );
            let got = (
                rec.pose,
                rec.pose_seed,
                rec.generation,
                rec.candidate,
                rec.evaluation,
            );
            if got != expect {
                return mismatch(format!(
                    "expected (pose, pose_seed, generation, candidate, evaluation) = {expect:?}, found {got:?}"
                ));
            }
            let asked: Vec<u32> = c.iter().map(|&v| (v as f32).to_bits()).collect();
            let stored: Vec<u32> = rec.action.iter().map(|v| v.to_bits()).collect();
            if asked != stored {
                return mismatch(format!(
                    "pose {} generation {} candidate {j}: stored action {:?} differs from the re-asked {:?}",
                    s.pose, s.generations, rec.action, c
                ));
            }
        }
        let rewards: Vec<f32> = records.iter().map(|r| r.reward.total).collect();
        self.tell(&candidates, &rewards)
    }
}

/// One finished generation, handed to the callback of [`collect`].
#[derive(Clone, Debug)]
pub struct GenerationReport<'a> {
    /// The generation's records, candidate order.
    pub records: &'a [RolloutRecord],
    /// The pose after this generation.
    pub pose: &'a PoseSummary,
    /// Rollouts of this shard so far, stored ones included.
    pub rollouts_done: u64,
    /// Poses of this shard begun so far, stored ones included.
    pub poses_begun: u64,
}

/// State of a plan after replaying stored records.
#[derive(Clone, Debug)]
pub struct Replay {
    /// Poses fully replayed (stopped, or the last one cut by the budget), in order.
    pub poses: Vec<PoseSummary>,
    /// The unfinished last pose, to be continued.
    pub current: Option<PoseRun>,
    /// Generations replayed.
    pub generations: u64,
    /// Stored observation of the current pose, checked against the rebuilt scene.
    pub current_observation: Option<[f32; 12]>,
    /// True when the stored records are the whole shard plan.
    pub complete: bool,
}

/// Replays the stored records of a shard (see [`PoseRun::replay`]); an error when they are not a prefix of the
/// plan at a generation boundary.
pub fn replay(
    config: &CollectConfig,
    space: ActionSpace,
    plan: &Plan,
    records: &[RolloutRecord],
    warm_start: Option<WarmStart>,
) -> Result<Replay, CollectError> {
    config.validate()?;
    plan.validate(config)?;
    let lambda = config.population as usize;
    let budget = plan.generation_budget(config);
    let mut out = Replay {
        poses: Vec::new(),
        current: None,
        generations: 0,
        current_observation: None,
        complete: false,
    };
    let mut i = 0;
    let mut poses = plan.shard_poses();
    while i < records.len() {
        let Some(pose) = poses.next() else {
            return Err(CollectError::Mismatch(format!(
                "record of pose {} lies beyond the plan's poses",
                records[i].pose
            )));
        };
        if records[i].pose != pose {
            return Err(CollectError::Mismatch(format!(
                "expected pose {pose}, found pose {}",
                records[i].pose
            )));
        }
        let observation = records[i].observation;
        let mut run = start_pose(config, space, plan.seed, pose, &observation, warm_start)?;
        while i < records.len() && records[i].pose == pose {
            if budget.is_some_and(|b| out.generations >= b) {
                return Err(CollectError::Mismatch(format!(
                    "more generations than the budget of {}",
                    budget.unwrap_or(0)
                )));
            }
            if records[i].observation != observation {
                return Err(CollectError::Mismatch(format!(
                    "pose {pose}: observation changes between records"
                )));
            }
            let end = (i + lambda).min(records.len());
            run.replay(&records[i..end])?;
            out.generations += 1;
            i = end;
        }
        let cut = budget.is_some_and(|b| out.generations >= b);
        if run.stop().is_some() || cut {
            out.poses.push(run.summary().clone());
        } else {
            if i < records.len() {
                return Err(CollectError::Mismatch(format!(
                    "pose {pose} is unfinished but pose {} follows",
                    records[i].pose
                )));
            }
            out.current_observation = Some(observation);
            out.current = Some(run);
        }
    }
    out.complete = out.current.is_none()
        && match budget {
            Some(b) => out.generations == b,
            None => out.poses.len() as u64 == plan.shard_pose_count().unwrap_or(u64::MAX),
        };
    Ok(out)
}

/// The result of [`collect`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CollectSummary {
    /// Every pose of the shard, in order (stored and new).
    pub poses: Vec<PoseSummary>,
    /// Rollouts in the file (stored and new).
    pub rollouts: u64,
    /// Rollouts simulated by this call (excludes replayed ones).
    pub rollouts_simulated: u64,
}

impl CollectSummary {
    /// Fraction of poses with a candidate at or above the threshold (0 without poses).
    pub fn solved_fraction(&self) -> f64 {
        if self.poses.is_empty() {
            return 0.0;
        }
        self.poses
            .iter()
            .filter(|p| p.stop == Some(PoseStop::Solved))
            .count() as f64
            / self.poses.len() as f64
    }

    /// Median over poses of the best reward per pose (mean of the two middle values for an even count), `None`
    /// without poses.
    pub fn median_best_reward(&self) -> Option<f64> {
        let mut v: Vec<f64> = self.poses.iter().map(|p| p.best_reward as f64).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let m = v.len() / 2;
        Some(if v.len() % 2 == 1 {
            v[m]
        } else {
            0.5 * (v[m - 1] + v[m])
        })
    }
}

/// Error of [`collect`]: the collection itself, or the caller's callback (for example a failed write).
#[derive(Debug)]
pub enum CollectFailure<E> {
    /// The collection failed.
    Collect(CollectError),
    /// The callback returned an error; collection stopped after the generation it was given.
    Callback(E),
}

impl<E: std::fmt::Display> std::fmt::Display for CollectFailure<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CollectFailure::Collect(e) => e.fmt(f),
            CollectFailure::Callback(e) => e.fmt(f),
        }
    }
}

impl<E> From<CollectError> for CollectFailure<E> {
    fn from(e: CollectError) -> Self {
        CollectFailure::Collect(e)
    }
}

/// The scene of global pose `pose` of the plan with master seed `seed`.
fn build_scene(
    task: &TaskConfig,
    spec: SceneSpec,
    pose: u64,
    seed: u64,
) -> Result<Scene, CollectError> {
    Scene::build(task, spec, pose_seed(seed, pose)).map_err(|e| CollectError::Scene {
        pose,
        message: e.to_string(),
    })
}

/// The CMA-ES of global pose `pose`, started at `collect.x0` or at the warm start's action for the pose's
/// observation.
fn start_pose(
    config: &CollectConfig,
    space: ActionSpace,
    seed: u64,
    pose: u64,
    observation: &[f32; 12],
    warm_start: Option<WarmStart>,
) -> Result<PoseRun, CollectError> {
    let Some(start) = warm_start else {
        return PoseRun::new(config, space, seed, pose);
    };
    let x0 = start(&Observation(*observation), pose_seed(seed, pose))
        .map_err(|m| CollectError::InvalidConfig(format!("warm start of pose {pose}: {m}")))?;
    PoseRun::starting_at(config, space, seed, pose, &x0)
}

/// Runs (or, given stored records, continues) shard `plan.shard` of the plan. `spec` gives the target and the
/// randomisation; every pose uses a random human pose. `on_generation` receives each newly simulated generation
/// in plan order, after CMA-ES was told; it must store it before returning.
pub fn collect<E>(
    task: &TaskConfig,
    spec: SceneSpec,
    config: &CollectConfig,
    plan: &Plan,
    stored: &[RolloutRecord],
    warm_start: Option<WarmStart>,
    mut on_generation: impl FnMut(&GenerationReport) -> Result<(), E>,
) -> Result<CollectSummary, CollectFailure<E>> {
    let spec = SceneSpec {
        pose: task::PoseMode::Random,
        ..spec
    };
    let space = task.rollout.action_space;
    let state = replay(config, space, plan, stored, warm_start)?;
    let budget = plan.generation_budget(config);
    let mut generations = state.generations;
    let mut summary = CollectSummary {
        poses: state.poses,
        rollouts: stored.len() as u64,
        rollouts_simulated: 0,
    };
    let next_pose = summary
        .poses
        .last()
        .map(|p| p.pose + plan.shard.count as u64);
    let mut current = state.current;
    let check_observation = state.current_observation;
    // New poses start after the current (unfinished) pose, or after the last stored pose.
    let first_new = current
        .as_ref()
        .map(|r| r.summary().pose + plan.shard.count as u64)
        .or(next_pose);
    let mut poses = plan
        .shard_poses()
        .skip_while(move |&k| first_new.is_some_and(|f| k < f));
    let mut poses_begun = summary.poses.len() as u64 + current.is_some() as u64;
    loop {
        if budget.is_some_and(|b| generations >= b) {
            break;
        }
        let (mut run, scene) = match current.take() {
            Some(run) => {
                let scene = build_scene(task, spec, run.summary().pose, plan.seed)?;
                (run, scene)
            }
            None => match poses.next() {
                Some(k) => {
                    poses_begun += 1;
                    // A warm start needs the scene's observation, so the pose's CMA-ES starts after its scene.
                    let scene = build_scene(task, spec, k, plan.seed)?;
                    let observation = scene.observation.0;
                    let run = start_pose(config, space, plan.seed, k, &observation, warm_start)?;
                    (run, scene)
                }
                None => break,
            },
        };
        let pose = run.summary().pose;
        if run.summary().generations > 0
            && check_observation.is_some_and(|o| o != scene.observation.0)
        {
            return Err(CollectError::Mismatch(format!(
                "pose {pose}: the stored observation differs from the rebuilt scene's (another configuration?)"
            ))
            .into());
        }
        while run.stop().is_none() && budget.is_none_or(|b| generations < b) {
            let candidates = run.ask();
            let records = run.evaluate(&scene, &candidates)?;
            let rewards: Vec<f32> = records.iter().map(|r| r.reward.total).collect();
            run.tell(&candidates, &rewards)?;
            generations += 1;
            summary.rollouts += records.len() as u64;
            summary.rollouts_simulated += records.len() as u64;
            let report = GenerationReport {
                records: &records,
                pose: run.summary(),
                rollouts_done: summary.rollouts,
                poses_begun,
            };
            on_generation(&report).map_err(CollectFailure::Callback)?;
        }
        summary.poses.push(run.summary().clone());
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collect::plan::{Limit, Shard};

    fn plan(limit: Limit, index: u32, count: u32) -> Plan {
        Plan {
            seed: 3,
            limit,
            shard: Shard { index, count },
        }
    }

    #[test]
    fn default_config_is_the_papers_and_valid() {
        let c = CollectConfig::default();
        assert!(c.validate().is_ok());
        assert_eq!(
            (
                c.reward_threshold,
                c.max_rollouts_per_pose,
                c.population,
                c.sigma0,
                c.x0
            ),
            (95.0, 300, 8, 0.2, [0.5; 4])
        );
    }

    #[test]
    fn validate_names_the_bad_field() {
        let bad = |c: CollectConfig| c.validate().unwrap_err().to_string();
        assert!(
            bad(CollectConfig {
                sigma0: 0.0,
                ..Default::default()
            })
            .contains("collect.sigma0")
        );
        assert!(
            bad(CollectConfig {
                population: 2,
                ..Default::default()
            })
            .contains("collect.population")
        );
        assert!(
            bad(CollectConfig {
                x0: [0.5, 1.5, 0.0, 0.0],
                ..Default::default()
            })
            .contains("collect.x0[1]")
        );
        assert!(
            bad(CollectConfig {
                reward_threshold: f32::NAN,
                ..Default::default()
            })
            .contains("reward_threshold")
        );
        assert!(
            bad(CollectConfig {
                max_rollouts_per_pose: 0,
                ..Default::default()
            })
            .contains("max_rollouts_per_pose")
        );
    }

    #[test]
    fn a_rollout_budget_cannot_be_sharded_but_a_pose_count_can() {
        let c = CollectConfig::default();
        assert!(plan(Limit::Rollouts(5000), 0, 2).validate(&c).is_err());
        assert!(plan(Limit::Poses(10), 1, 2).validate(&c).is_ok());
        assert!(plan(Limit::Poses(10), 2, 2).validate(&c).is_err());
        assert_eq!(
            plan(Limit::Rollouts(5000), 0, 1).generation_budget(&c),
            Some(625)
        );
        assert_eq!(
            plan(Limit::Rollouts(5007), 0, 1).generation_budget(&c),
            Some(625)
        );
    }

    #[test]
    fn shards_partition_the_poses() {
        let mut all: Vec<u64> = (0..3)
            .flat_map(|k| {
                plan(Limit::Poses(10), k, 3)
                    .shard_poses()
                    .collect::<Vec<_>>()
            })
            .collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        for k in 0..3 {
            let p = plan(Limit::Poses(10), k, 3);
            assert_eq!(p.shard_pose_count(), Some(p.shard_poses().count() as u64));
        }
    }

    #[test]
    fn pose_stops_in_the_documented_order() {
        let c = CollectConfig {
            max_rollouts_per_pose: 16,
            ..Default::default()
        };
        let mut run = PoseRun::new(&c, ActionSpace::Pull, 1, 0).unwrap();
        let cands = run.ask();
        let varied = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        assert_eq!(run.tell(&cands, &varied).unwrap(), None);
        let cands = run.ask();
        // Both the threshold and the allowance hold: the threshold wins.
        let mut r = varied;
        r[5] = 95.0;
        assert_eq!(run.tell(&cands, &r).unwrap(), Some(PoseStop::Solved));
        let mut run = PoseRun::new(&c, ActionSpace::Pull, 1, 0).unwrap();
        for _ in 0..2 {
            let cands = run.ask();
            run.tell(&cands, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
                .unwrap();
        }
        assert_eq!(run.stop(), Some(PoseStop::MaxRollouts));
        assert_eq!(run.summary().rollouts, 16);
        assert_eq!(run.summary().best_reward, 8.0);
    }

    #[test]
    fn candidates_depend_only_on_seed_and_pose() {
        let c = CollectConfig::default();
        let a = PoseRun::new(&c, ActionSpace::Pull, 9, 4).unwrap().ask();
        assert_eq!(a, PoseRun::new(&c, ActionSpace::Pull, 9, 4).unwrap().ask());
        assert_ne!(a, PoseRun::new(&c, ActionSpace::Pull, 9, 5).unwrap().ask());
        assert!(a.iter().flatten().all(|v| (-1.0..=1.0).contains(v)));
    }

    #[test]
    fn median_and_solved_fraction() {
        let p = |best: f32, stop| PoseSummary {
            pose: 0,
            pose_seed: 0,
            generations: 1,
            rollouts: 8,
            best_reward: best,
            stop,
        };
        let s = CollectSummary {
            poses: vec![
                p(96.0, Some(PoseStop::Solved)),
                p(10.0, Some(PoseStop::MaxRollouts)),
                p(50.0, None),
                p(97.0, Some(PoseStop::Solved)),
            ],
            rollouts: 32,
            rollouts_simulated: 32,
        };
        assert_eq!(s.solved_fraction(), 0.5);
        assert_eq!(s.median_best_reward(), Some(73.0));
        assert_eq!(
            CollectSummary {
                poses: vec![],
                rollouts: 0,
                rollouts_simulated: 0
            }
            .median_best_reward(),
            None
        );
    }
}
