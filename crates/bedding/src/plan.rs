//! The run-time planner: CMA-ES over the simulator itself, on the scene of the observed person, warm-started at a
//! policy's action (docs/beyond/BEYOND.md, "Run-time planner").
//!
//! A trained policy sees 12 numbers; the simulator sees the whole scene. Given the scene of an observed pose (a pose
//! file, [`crate::pose_file`], or a seed), [`plan`] runs the collection's CMA-ES (docs/CMAES.md: pycma preset,
//! bounds [-1, 1]^4, cost = −reward) started at the warm-start action with a step size suited to a start that is
//! already good ([`WARM_SIGMA0`]), and returns the best rollout it simulated. The warm start itself is candidate 0
//! of the first generation (injected at the mean, as pycma's `inject`; `Cmaes::tell` accepts it), so the planner
//! never returns a worse predicted outcome than the warm start's, and ties go to the warm start.
//!
//! With [`PlanConfig::mirror_start`], on a target that is its own mirror image ([`human::Target::mirror_image`]:
//! lower-legs, upper-body, lower-body, entire-body) the plan first simulates the warm start and its mirror image
//! across the bed's centre line (rollouts 0 and 1) and starts CMA-ES at the better of the two (the warm start on a
//! tie), injected as candidate 0 of the first generation without simulating it again. Entire-body pulls have two
//! mirror-image basins (towards either side of the bed) and a policy's action lies in one of them; the mirror is a
//! second basin for one rollout (docs/beyond/BEYOND.md, "Mirror start"). On a one-sided target the mirrored pull
//! serves the other side's target, and the option changes nothing.
//!
//! With [`PlanConfig::cold_restart`], when half the budget is spent (or CMA-ES stops by itself before) and no rollout
//! so far has a positive reward, the rest of the budget goes to the collection's own search: a fresh CMA-ES at the
//! collection's start mean with its σ0 ([`CollectConfig::start_mean`], [`COLD_SIGMA0`]), the start injected as the
//! first candidate of its first generation, the draws continuing on the same stream. A policy whose pull drags the
//! blanket off the body can leave its search on the plateau of pulls that change nothing (reward 0), where the
//! collection's start is a better guess (docs/beyond/BEYOND.md, "Cold restart"). At most one restart; the best
//! rollout is kept across it, so the plan is still never worse than its warm start.
//!
//! Budget: [`PlanBudget::Rollouts`] simulates exactly N rollouts (the last generation is cut to what is left and is
//! not told, as nothing follows it) and is deterministic: the CMA-ES draws come from ChaCha8 stream
//! [`STREAM_PLAN`] of the seed the caller passes, the rollouts of a generation run in parallel (rayon) and are
//! gathered in candidate order, and the first of equal rewards wins, so the result does not depend on the thread
//! count. [`PlanBudget::Seconds`] runs whole generations while the next one is expected to end within the
//! wall-clock allowance (at least the first generation): its result depends on the machine's speed and load.
//!
//! [`Planner`] is the planner as a [`Policy`] (`bedding eval --policy plan`): each episode plans on the episode's
//! scene, warm-started at a wrapped policy's action for the scene's observation.

use std::time::Instant;

use policy::cmaes::{BoxBounds, Cmaes, CmaesConfig, CmaesError, StopReason};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use task::seeds::STREAM_PLAN;
use task::{Action, ActionSpace, Observation, Scene, rollout};

use crate::collect::{CollectConfig, MAX_POPULATION};
use crate::policy::{EpisodeSeeds, Played, Policy, PolicyError};
use crate::stop::StopToken;

/// Default rollout budget of one plan (`--rollouts`, `--plan-rollouts`).
pub const DEFAULT_PLAN_ROLLOUTS: u32 = 64;

/// Default CMA-ES population λ of the planner: the collection's 8 (docs/REFERENCE.md §9).
pub const DEFAULT_PLAN_POPULATION: u32 = 8;

/// Initial step size σ0 around a policy's action, normalised action units (4.4 cm in x, 10.5 cm in y): half the
/// collection's 0.2, chosen because a warm start is meant to be near a good action. Measured afterwards
/// (docs/beyond/BEYOND.md, "Step size"): at 64 rollouts the collection's 0.2 did as well on upper-body and better
/// on the left arm, whose policy starts far from a good action; every recorded planner result uses this 0.1.
pub const WARM_SIGMA0: f64 = 0.1;

/// Initial step size σ0 without a policy (a start at the bed centre): the collection's 0.2 (docs/REFERENCE.md §9).
pub const COLD_SIGMA0: f64 = 0.2;

/// How long a plan may search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanBudget {
    /// Exactly this many rollouts, the warm start included (deterministic).
    Rollouts(u32),
    /// Whole generations while the next is expected to end within this many wall-clock seconds (at least one
    /// generation; not deterministic).
    Seconds(f64),
}

/// The planner's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanConfig {
    /// The budget.
    pub budget: PlanBudget,
    /// CMA-ES population λ, candidates per generation (rollouts of a generation run in parallel).
    pub population: u32,
    /// CMA-ES initial step size σ0, normalised action units.
    pub sigma0: f64,
    /// On a two-sided target, also try the warm start's mirror image across the bed's centre line
    /// ([`Action::mirrored`]) and start CMA-ES at the better of the two (`--mirror-start`; default off, as every
    /// planner result recorded before it). Costs one rollout of the budget; no effect on a one-sided target.
    #[serde(default)]
    pub mirror_start: bool,
    /// When half the budget is spent, or CMA-ES stops by itself before, and no rollout so far has a positive
    /// reward, spend the rest on the collection's own search: CMA-ES restarted at its start mean with its σ0
    /// ([`CollectConfig::start_mean`], [`COLD_SIGMA0`]; `--cold-restart`, default off). A warm start whose search found nothing better than a pull
    /// that changes nothing carries no information about where a good pull is.
    #[serde(default)]
    pub cold_restart: bool,
}

impl PlanConfig {
    /// The defaults for a warm start from a policy (`warm = true`, [`WARM_SIGMA0`]) or from the bed centre
    /// ([`COLD_SIGMA0`]).
    pub fn new(budget: PlanBudget, warm: bool) -> PlanConfig {
        PlanConfig {
            budget,
            population: DEFAULT_PLAN_POPULATION,
            sigma0: if warm { WARM_SIGMA0 } else { COLD_SIGMA0 },
            mirror_start: false,
            cold_restart: false,
        }
    }

    /// Rejects a zero rollout budget, a non-finite or non-positive time, a population outside 3..=
    /// [`MAX_POPULATION`] and a non-finite or non-positive σ0; messages name the command line's flags.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |m: String| Err(PlanError::InvalidConfig(m));
        match self.budget {
            PlanBudget::Rollouts(0) => return bad("--rollouts must be at least 1".into()),
            PlanBudget::Seconds(s) if !(s.is_finite() && s > 0.0) => {
                return bad(format!(
                    "--seconds must be a positive finite number, got {s}"
                ));
            }
            _ => {}
        }
        if !(3..=MAX_POPULATION).contains(&self.population) {
            return bad(format!(
                "--population must be between 3 and {MAX_POPULATION}, got {}",
                self.population
            ));
        }
        if !(self.sigma0.is_finite() && self.sigma0 > 0.0) {
            return bad(format!(
                "--sigma0 must be a positive finite number, got {}",
                self.sigma0
            ));
        }
        Ok(())
    }
}

/// Why planning failed.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A planner setting is out of range (the message names the flag).
    #[error("{0}")]
    InvalidConfig(String),
    /// CMA-ES refused its start or a generation.
    #[error("cma-es: {0}")]
    Cmaes(#[from] CmaesError),
    /// A candidate was not a valid action.
    #[error("candidate is not a valid action: {0}")]
    Action(String),
}

/// Why a plan ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanStop {
    /// The rollout or time budget was used.
    Budget,
    /// CMA-ES stopped by itself.
    Cmaes(StopReason),
    /// The caller's stop token was set.
    Stopped,
}

/// What a plan found.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanResult {
    /// The best rollout simulated (its action, predicted reward, counts and metrics; `rollouts` is 1).
    pub best: Played,
    /// The warm start's own rollout.
    pub warm_start: Played,
    /// 0-based index of the best rollout among those simulated (0 is the warm start).
    pub best_rollout: u32,
    /// Rollouts simulated, the warm start included.
    pub rollouts: u32,
    /// Generations begun (the last may be cut by the budget).
    pub generations: u32,
    /// Why it ended.
    pub stop: PlanStop,
}

/// One rollout of `action` on `scene`, as an episode result.
fn simulate(scene: &Scene, action: &Action) -> Played {
    Played::of_rollout(&rollout(scene, action))
}

/// Keeps rollout `index` as the best when its reward is higher than the best's. The first of equal rewards wins
/// (candidate order), so the choice does not depend on scheduling.
fn keep_best(best: &mut Option<(Played, u32)>, played: &Played, index: u32) {
    if best
        .as_ref()
        .is_none_or(|(b, _)| played.reward.total > b.reward.total)
    {
        *best = Some((played.clone(), index));
    }
}

/// Plans on `scene` from `warm_start` (see the module docs); CMA-ES draws from stream [`STREAM_PLAN`] of `seed`.
/// The stop token is polled between generations (the first, which holds the warm start, always runs).
pub fn plan(
    scene: &Scene,
    warm_start: &Action,
    config: &PlanConfig,
    seed: u64,
    stop: &StopToken,
) -> Result<PlanResult, PlanError> {
    config.validate()?;
    let started = Instant::now();
    let mut best: Option<(Played, u32)> = None;
    let mut warm: Option<Played> = None;
    let mut rollouts = 0u32;
    // The start of CMA-ES and, when it was simulated already (the mirror start), its rollout.
    // A one-sided target's mirrored pull serves the other side's target: only a two-sided one tries it.
    let target = scene.spec.target;
    let (start, mut known_start) = if config.mirror_start && target.mirror_image() == target {
        let room = match config.budget {
            PlanBudget::Rollouts(n) => n.min(2) as usize,
            PlanBudget::Seconds(_) => 2,
        };
        let starts = [*warm_start, warm_start.mirrored()];
        let played: Vec<Played> = starts[..room]
            .par_iter()
            .map(|a| simulate(scene, a))
            .collect();
        for (j, p) in played.iter().enumerate() {
            keep_best(&mut best, p, j as u32);
        }
        warm = Some(played[0].clone());
        rollouts = room as u32;
        let (chosen, index) = best.clone().expect("the warm start was simulated");
        (starts[index as usize], Some(chosen))
    } else {
        (*warm_start, None)
    };
    let x0: Vec<f64> = start.unit().iter().map(|&v| v as f64).collect();
    // The collection's CMA-ES (CollectConfig::cmaes_config): pycma preset and criteria, bounds [-1, 1]^4.
    let cmaes_config = CmaesConfig {
        population: Some(config.population as usize),
        bounds: Some(BoxBounds::uniform(-1.0, 1.0)),
        ..CmaesConfig::default()
    };
    let mut es = Cmaes::new(&x0, config.sigma0, &cmaes_config)?;
    // The start injected as candidate 0 of the next generation (the first, and the first after a cold restart).
    let mut inject = Some(x0);
    let mut restarted = false;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(STREAM_PLAN);
    let mut generations = 0u32;
    let lambda = config.population;
    let stop_reason = loop {
        let room = match config.budget {
            PlanBudget::Rollouts(n) => n - rollouts,
            PlanBudget::Seconds(s) => {
                // Expected end of the next generation: the mean generation time so far.
                let elapsed = started.elapsed().as_secs_f64();
                if generations > 0 && elapsed + elapsed / generations as f64 > s {
                    0
                } else {
                    lambda
                }
            }
        };
        if room == 0 {
            break PlanStop::Budget;
        }
        // The first generation always runs: it holds the warm start.
        if generations > 0 && stop.is_requested() {
            break PlanStop::Stopped;
        }
        let mut candidates = es.ask(&mut rng);
        if let Some(start) = inject.take() {
            // pycma-style injection: the start is candidate 0 of its search's first generation.
            candidates[0] = start;
        }
        // The mirror start's first candidate was simulated before the loop: only the others are new.
        let known: Vec<Played> = known_start.take().into_iter().collect();
        let n = (room as usize).min(lambda as usize - known.len());
        let actions = candidates[known.len()..known.len() + n]
            .iter()
            .map(|c| {
                Action::from_f64(warm_start.space(), c)
                    .map_err(|e| PlanError::Action(e.to_string()))
            })
            .collect::<Result<Vec<Action>, PlanError>>()?;
        let new: Vec<Played> = actions.par_iter().map(|a| simulate(scene, a)).collect();
        for (j, p) in new.iter().enumerate() {
            if rollouts == 0 && j == 0 {
                warm = Some(p.clone());
            }
            keep_best(&mut best, p, rollouts + j as u32);
        }
        rollouts += n as u32;
        generations += 1;
        let played: Vec<Played> = known.into_iter().chain(new).collect();
        if played.len() < lambda as usize {
            // A cut generation is the last: nothing would use its update.
            break PlanStop::Budget;
        }
        // docs/CMAES.md §1.1: cost = −reward (f32 widened exactly).
        let costs: Vec<f64> = played.iter().map(|p| -(p.reward.total as f64)).collect();
        es.tell(&candidates, &costs)?;
        let stopped = es.stop();
        let half_spent = || match config.budget {
            PlanBudget::Rollouts(n) => 2 * rollouts >= n,
            PlanBudget::Seconds(s) => 2.0 * started.elapsed().as_secs_f64() >= s,
        };
        let nothing_found = best.as_ref().is_some_and(|(b, _)| b.reward.total <= 0.0);
        if config.cold_restart && !restarted && nothing_found && (stopped.is_some() || half_spent())
        {
            restarted = true;
            let start = CollectConfig::default().start_mean(warm_start.space());
            es = Cmaes::new(&start, COLD_SIGMA0, &cmaes_config)?;
            inject = Some(start);
            continue;
        }
        if let Some(reason) = stopped {
            break PlanStop::Cmaes(reason);
        }
    };
    let (best, best_rollout) = best.expect("the first generation simulates the warm start");
    Ok(PlanResult {
        best,
        warm_start: warm.expect("the warm start is the first rollout"),
        best_rollout,
        rollouts,
        generations,
        stop: stop_reason,
    })
}

/// The warm start without a policy: grasp and release at the bed centre (a pull's components).
pub const CENTRE: [f32; 4] = [0.0; 4];

/// The warm start without a policy in `space`: every point at the bed centre.
pub fn centre(space: ActionSpace) -> Action {
    Action::in_space(space, &vec![0.0; space.dim()]).expect("the bed centre is in range")
}

/// The planner as a policy: each episode plans on its scene from the wrapped policy's action (or [`CENTRE`]),
/// with CMA-ES seeded by the episode's pose seed.
pub struct Planner {
    /// The policy whose action is the warm start; `None` starts at the bed centre.
    pub warm_start: Option<Box<dyn Policy>>,
    /// Budget, population, σ0 (a [`PlanBudget::Seconds`] budget makes the evaluation non-deterministic).
    pub config: PlanConfig,
}

impl Planner {
    /// The warm-start action for `observation` (the wrapped policy's, seeded with `seed`, or [`centre`] of
    /// `space`).
    pub fn warm_start_action(
        &self,
        observation: &Observation,
        seed: u64,
        space: ActionSpace,
    ) -> Result<Action, PolicyError> {
        match &self.warm_start {
            Some(p) => p.act(observation, seed),
            None => Ok(centre(space)),
        }
    }
}

impl Policy for Planner {
    fn name(&self) -> &'static str {
        "plan"
    }
    fn target(&self) -> Option<human::Target> {
        self.warm_start.as_ref().and_then(|p| p.target())
    }
    fn act(&self, _observation: &Observation, _seed: u64) -> Result<Action, PolicyError> {
        Err(PolicyError(
            "the planner searches a simulated scene; it has no action for an observation alone"
                .into(),
        ))
    }
    fn play(&self, scene: &Scene, episode: &EpisodeSeeds) -> Result<Played, PolicyError> {
        let warm = self.warm_start_action(
            &scene.observation,
            episode.pose_seed,
            scene.config.rollout.action_space,
        )?;
        let r = plan(
            scene,
            &warm,
            &self.config,
            episode.pose_seed,
            &StopToken::new(),
        )
        .map_err(|e| PolicyError(e.to_string()))?;
        Ok(Played {
            rollouts: r.rollouts,
            ..r.best
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use human::Target;
    use task::{SceneSpec, TaskConfig};

    /// A coarse, fast scene (3 substeps, a 20 x 27 blanket).
    fn scene(seed: u64) -> Scene {
        scene_of(Target::LowerLegs, seed)
    }

    fn scene_of(target: Target, seed: u64) -> Scene {
        let mut task = TaskConfig::default();
        task.physics.substeps = 3;
        task.grid.n_x = 20;
        task.grid.n_y = 27;
        Scene::build(&task, SceneSpec::new(target), seed).unwrap()
    }

    fn config(rollouts: u32) -> PlanConfig {
        PlanConfig::new(PlanBudget::Rollouts(rollouts), true)
    }

    fn warm() -> Action {
        Action::new([0.3, 0.9, 0.3, -0.9]).unwrap()
    }

    #[test]
    fn the_plan_is_never_worse_than_its_warm_start_and_reports_it() {
        let s = scene(2);
        let r = plan(&s, &warm(), &config(16), 7, &StopToken::new()).unwrap();
        assert_eq!(r.warm_start, simulate(&s, &warm()));
        assert!(r.best.reward.total >= r.warm_start.reward.total);
        assert_eq!(
            (r.rollouts, r.generations, r.stop),
            (16, 2, PlanStop::Budget)
        );
        if r.best_rollout == 0 {
            assert_eq!(r.best, r.warm_start);
        }
    }

    #[test]
    fn the_rollout_budget_is_exact_and_one_rollout_is_the_warm_start() {
        let s = scene(3);
        let r = plan(&s, &warm(), &config(11), 1, &StopToken::new()).unwrap();
        assert_eq!((r.rollouts, r.generations), (11, 2));
        let one = plan(&s, &warm(), &config(1), 1, &StopToken::new()).unwrap();
        assert_eq!((one.rollouts, one.best_rollout), (1, 0));
        assert_eq!(one.best, one.warm_start);
        assert_eq!(one.best.action, warm().unit());
    }

    /// The plan of `scene` from `start` with seed 9, on a pool of `threads` threads.
    fn plan_on_threads(
        threads: usize,
        scene: &Scene,
        start: &Action,
        config: &PlanConfig,
    ) -> PlanResult {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| plan(scene, start, config, 9, &StopToken::new()).unwrap())
    }

    #[test]
    fn the_plan_does_not_depend_on_the_thread_count() {
        let s = scene(4);
        assert_eq!(
            plan_on_threads(1, &s, &warm(), &config(16)),
            plan_on_threads(3, &s, &warm(), &config(16))
        );
    }

    fn mirrored_config(rollouts: u32) -> PlanConfig {
        PlanConfig {
            mirror_start: true,
            ..config(rollouts)
        }
    }

    #[test]
    fn a_mirror_start_tries_the_mirror_second_and_is_never_worse_than_either_start() {
        let s = scene(2);
        let r = plan(&s, &warm(), &mirrored_config(16), 7, &StopToken::new()).unwrap();
        let (w, m) = (simulate(&s, &warm()), simulate(&s, &warm().mirrored()));
        assert_eq!(r.warm_start, w);
        assert!(r.best.reward.total >= w.reward.total.max(m.reward.total));
        if r.best_rollout == 1 {
            assert_eq!(r.best, m);
        }
        // 2 starts, 7 new candidates beside the injected start, then the cut second generation's 7.
        assert_eq!(
            (r.rollouts, r.generations, r.stop),
            (16, 2, PlanStop::Budget)
        );
    }

    #[test]
    fn a_mirror_start_keeps_the_budget_exact_and_the_thread_count_irrelevant() {
        let s = scene(3);
        let one = plan(&s, &warm(), &mirrored_config(1), 1, &StopToken::new()).unwrap();
        assert_eq!(
            (one.rollouts, one.generations, one.best),
            (1, 0, one.warm_start.clone())
        );
        let two = plan(&s, &warm(), &mirrored_config(2), 1, &StopToken::new()).unwrap();
        assert_eq!((two.rollouts, two.generations), (2, 0));
        let r = plan_on_threads(1, &s, &warm(), &mirrored_config(11));
        assert_eq!((r.rollouts, r.generations), (11, 2));
        assert_eq!(r, plan_on_threads(3, &s, &warm(), &mirrored_config(11)));
    }

    #[test]
    fn a_mirror_start_changes_nothing_on_a_one_sided_target() {
        let s = scene_of(Target::LeftArm, 4);
        let plain = plan(&s, &warm(), &config(12), 5, &StopToken::new()).unwrap();
        let mirrored = plan(&s, &warm(), &mirrored_config(12), 5, &StopToken::new()).unwrap();
        assert_eq!(plain, mirrored);
    }

    fn restarting_config(rollouts: u32) -> PlanConfig {
        PlanConfig {
            cold_restart: true,
            ..config(rollouts)
        }
    }

    #[test]
    fn a_cold_restart_changes_nothing_when_the_warm_start_already_scores() {
        let s = scene(2);
        let scoring = Action::new([-0.3, 0.8, -0.3, -0.2]).unwrap();
        assert!(simulate(&s, &scoring).reward.total > 0.0);
        let plain = plan(&s, &scoring, &config(24), 5, &StopToken::new()).unwrap();
        let restarting = plan(&s, &scoring, &restarting_config(24), 5, &StopToken::new()).unwrap();
        assert_eq!(plain, restarting);
    }

    #[test]
    fn a_cold_restart_spends_the_second_half_on_the_collection_search() {
        let s = scene(2);
        // A grasp at the bed's corner released where it was made, searched with a tiny step: every rollout of the
        // first generation scores the same (below 0) and CMA-ES stops on TolFun after it.
        let still = Action::new([-1.0, -1.0, -1.0, -1.0]).unwrap();
        let tiny = |c: PlanConfig| PlanConfig { sigma0: 1e-3, ..c };
        let plain = plan(&s, &still, &tiny(config(32)), 5, &StopToken::new()).unwrap();
        assert!(plain.best.reward.total <= 0.0);
        assert_eq!(
            (plain.rollouts, plain.stop),
            (8, PlanStop::Cmaes(StopReason::TolFun))
        );
        let r = plan(
            &s,
            &still,
            &tiny(restarting_config(32)),
            5,
            &StopToken::new(),
        )
        .unwrap();
        // The restart's first candidate (rollout 8) is the collection's start; its search finds a pull that scores
        // and uses the whole budget.
        assert_eq!(
            (r.rollouts, r.generations, r.stop),
            (32, 4, PlanStop::Budget)
        );
        let start = CollectConfig::default().start_mean(ActionSpace::Pull);
        let at_start = simulate(&s, &Action::from_f64(ActionSpace::Pull, &start).unwrap());
        assert!(r.best.reward.total >= at_start.reward.total.max(0.0) && r.best.reward.total > 0.0);
        assert!(r.best_rollout >= 8);
        let one = plan_on_threads(1, &s, &still, &tiny(restarting_config(32)));
        assert_eq!(
            one,
            plan_on_threads(3, &s, &still, &tiny(restarting_config(32)))
        );
    }

    #[test]
    fn a_warm_start_on_the_bounds_is_accepted() {
        let s = scene(5);
        let corner = Action::new([1.0, -1.0, -1.0, 1.0]).unwrap();
        let r = plan(&s, &corner, &config(8), 2, &StopToken::new()).unwrap();
        assert_eq!(r.warm_start.action, corner.unit());
    }

    #[test]
    fn a_set_stop_token_ends_after_the_first_generation() {
        let s = scene(6);
        let stop = StopToken::new();
        stop.request();
        let r = plan(&s, &warm(), &config(16), 2, &stop).unwrap();
        assert_eq!(
            (r.rollouts, r.generations, r.stop),
            (8, 1, PlanStop::Stopped)
        );
    }

    #[test]
    fn bad_settings_are_refused_naming_the_flag() {
        let msg = |c: PlanConfig| c.validate().unwrap_err().to_string();
        assert!(msg(config(0)).starts_with("--rollouts"));
        assert!(msg(PlanConfig::new(PlanBudget::Seconds(f64::NAN), true)).starts_with("--seconds"));
        assert!(
            msg(PlanConfig {
                sigma0: 0.0,
                ..config(8)
            })
            .starts_with("--sigma0")
        );
        assert!(
            msg(PlanConfig {
                population: 2,
                ..config(8)
            })
            .starts_with("--population")
        );
    }

    #[test]
    fn the_planner_policy_plays_the_plan_of_its_warm_start() {
        let s = scene(7);
        let planner = Planner {
            warm_start: None,
            config: config(9),
        };
        let episode = EpisodeSeeds {
            plan_seed: 0,
            index: 0,
            pose_seed: 7,
        };
        let played = planner.play(&s, &episode).unwrap();
        let direct = plan(
            &s,
            &Action::new(CENTRE).unwrap(),
            &config(9),
            7,
            &StopToken::new(),
        )
        .unwrap();
        assert_eq!(
            played,
            Played {
                rollouts: 9,
                ..direct.best
            }
        );
        assert!(planner.act(&s.observation, 0).is_err());
    }
}
