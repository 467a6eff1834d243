//! IPOP restarts (Auger & Hansen 2005, docs/CMAES.md §1.7) around [`Cmaes`].

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use super::config::{BoxBounds, CmaesConfig};
use super::error::CmaesError;
use super::strategy::Cmaes;
use super::termination::StopReason;

/// Restart policy of [`minimize_with_restarts`]: each restart multiplies the population.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Restarts {
    /// Restarts after the first run; 0 runs CMA-ES once (default: 9, pycma `restarts=9`).
    pub max_restarts: usize,
    /// Population multiplier per restart, pycma `incpopsize` (default: 2).
    pub population_factor: f64,
    /// Evaluation budget over all runs; each run's `max_evaluations` is capped at what is
    /// left, so the total overshoots by less than one generation. `None` is unlimited
    /// (default: None).
    pub max_total_evaluations: Option<usize>,
    /// Box from which every restart draws a fresh x0 uniformly (the first run uses the given
    /// x0); `None` restarts from the given x0 (default: None).
    pub restart_x0_box: Option<BoxBounds>,
    /// Evaluate the final mean of each run once, counted as one evaluation, pycma
    /// `eval_final_mean` (default: true).
    pub eval_final_mean: bool,
}

impl Default for Restarts {
    fn default() -> Restarts {
        Restarts {
            max_restarts: 9,
            // IPOP doubles λ (Auger & Hansen 2005).
            population_factor: 2.0,
            max_total_evaluations: None,
            restart_x0_box: None,
            eval_final_mean: true,
        }
    }
}

impl Restarts {
    /// A single run: no restarts, no final-mean evaluation.
    pub fn none() -> Restarts {
        Restarts {
            max_restarts: 0,
            eval_final_mean: false,
            ..Restarts::default()
        }
    }

    /// Rejects a population factor below 1 or non-finite, a zero budget, and an x0 box
    /// that is not finite or does not fit dimension `n` (when given).
    pub fn validate(&self, n: Option<usize>) -> Result<(), CmaesError> {
        let bad = |msg: String| Err(CmaesError::InvalidConfig(msg));
        if !(self.population_factor.is_finite() && self.population_factor >= 1.0) {
            return bad(format!(
                "restarts.population_factor must be finite and at least 1, got {}",
                self.population_factor
            ));
        }
        if self.max_total_evaluations == Some(0) {
            return bad("restarts.max_total_evaluations must be at least 1".into());
        }
        if let Some(b) = &self.restart_x0_box {
            b.validate(n)?;
            if b.lower.iter().chain(&b.upper).any(|v| !v.is_finite()) {
                return bad("restarts.restart_x0_box must be finite".into());
            }
        }
        Ok(())
    }
}

/// One CMA-ES run inside [`minimize_with_restarts`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Population size λ of the run.
    pub population: usize,
    /// Start point of the run.
    pub x0: Vec<f64>,
    /// Evaluations of the run, including the final-mean evaluation.
    pub evaluations: usize,
    /// Generations of the run.
    pub iterations: usize,
    /// Best cost of the run.
    pub best_cost: f64,
    /// Termination criteria that ended the run.
    pub stop_reasons: Vec<StopReason>,
}

/// Outcome of [`minimize_with_restarts`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RestartResult {
    /// Best point found (feasible).
    pub best_x: Vec<f64>,
    /// Its cost.
    pub best_cost: f64,
    /// 1-based number of the evaluation, over all runs, that found `best_x`.
    pub best_evaluation: usize,
    /// Evaluations over all runs.
    pub evaluations: usize,
    /// The runs in order.
    pub runs: Vec<RunSummary>,
}

/// Minimises `f` with CMA-ES and IPOP restarts.
///
/// `f` evaluates a whole population (so the caller can parallelise) and returns one cost
/// per candidate. Run k uses λ_k = ⌊λ_0 · factor^k⌋ computed from the *unrounded* default
/// λ_0 = 4 + 3 ln n (or the configured population), as pycma does: n = 4 gives 8, 16, 32,
/// 65, 130, 261, 522, … Runs stop on any criterion of [`Cmaes::stop`]; the restarts end
/// once `config.ftarget` is reached, the restarts or the total budget are used up.
pub fn minimize_with_restarts<R, F>(
    mut f: F,
    x0: &[f64],
    sigma0: f64,
    config: &CmaesConfig,
    restarts: &Restarts,
    rng: &mut R,
) -> Result<RestartResult, CmaesError>
where
    R: Rng + ?Sized,
    F: FnMut(&[Vec<f64>]) -> Vec<f64>,
{
    config.validate()?;
    restarts.validate(Some(x0.len()))?;
    let n = x0.len();
    let lambda0 = match config.population {
        Some(lambda) => lambda as f64,
        None => 4.0 + 3.0 * (n.max(1) as f64).ln(),
    };
    let mut result = RestartResult {
        best_x: x0.to_vec(),
        best_cost: f64::INFINITY,
        best_evaluation: 0,
        evaluations: 0,
        runs: Vec::new(),
    };
    for run in 0..=restarts.max_restarts {
        let start = match (&restarts.restart_x0_box, run) {
            (Some(b), r) if r > 0 => (0..n)
                .map(|i| {
                    let (lo, hi) = b.coordinate(i);
                    lo + (hi - lo) * rng.random::<f64>()
                })
                .collect(),
            _ => x0.to_vec(),
        };
        // pycma: popsize = popsize0 · incpopsize^k, truncated by int().
        let lambda_real = lambda0 * restarts.population_factor.powi(run as i32);
        let mut cfg = config.clone();
        cfg.population = Some(lambda_real.floor() as usize);
        if let Some(total) = restarts.max_total_evaluations {
            let left = total - result.evaluations;
            cfg.max_evaluations = Some(cfg.max_evaluations.map_or(left, |m| m.min(left)));
        }
        let mut es = Cmaes::with_real_population(&start, sigma0, &cfg, lambda_real)?;
        while es.stop().is_none() {
            let candidates = es.ask(rng);
            let costs = f(&candidates);
            es.tell(&candidates, &costs)?;
        }
        let mut run_evaluations = es.evaluations();
        let (mut run_best_x, mut run_best_cost) = match es.best() {
            Some((x, c)) => (x.to_vec(), c),
            None => (start.clone(), f64::INFINITY),
        };
        let mut run_best_evaluation = es.best_evaluation().unwrap_or(0);
        if restarts.eval_final_mean {
            let mean = es.mean().to_vec();
            let costs = f(std::slice::from_ref(&mean));
            if costs.len() != 1 {
                return Err(CmaesError::DimensionMismatch {
                    what: "costs of the final mean",
                    expected: 1,
                    got: costs.len(),
                });
            }
            run_evaluations += 1;
            if costs[0] < run_best_cost {
                run_best_cost = costs[0];
                run_best_x = mean;
                run_best_evaluation = run_evaluations;
            }
        }
        if run_best_cost < result.best_cost {
            result.best_cost = run_best_cost;
            result.best_x = run_best_x;
            result.best_evaluation = result.evaluations + run_best_evaluation;
        }
        result.evaluations += run_evaluations;
        result.runs.push(RunSummary {
            population: es.population(),
            x0: start,
            evaluations: run_evaluations,
            iterations: es.iteration(),
            best_cost: run_best_cost,
            stop_reasons: es.stop_reasons().to_vec(),
        });
        let budget_used = restarts
            .max_total_evaluations
            .is_some_and(|total| result.evaluations >= total);
        let reached = config
            .ftarget
            .is_some_and(|target| result.best_cost <= target);
        if reached || budget_used {
            break;
        }
    }
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn ipop_population_sizes_follow_pycma_rounding() {
        // A constant objective ends every run at once (tolfun), so only the population
        // schedule matters: 8, 16, 32, 65, 130, 261 for n = 4.
        let config = CmaesConfig::default();
        let restarts = Restarts {
            max_restarts: 5,
            ..Restarts::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let r = minimize_with_restarts(
            |pop| vec![1.0; pop.len()],
            &[0.0; 4],
            0.5,
            &config,
            &restarts,
            &mut rng,
        )
        .unwrap();
        let sizes: Vec<usize> = r.runs.iter().map(|run| run.population).collect();
        assert_eq!(sizes, vec![8, 16, 32, 65, 130, 261]);
        assert!(
            r.runs
                .iter()
                .all(|run| run.stop_reasons.contains(&StopReason::TolFun))
        );
        // Final means are evaluated: one extra evaluation per run.
        for run in &r.runs {
            assert_eq!(run.evaluations, run.iterations * run.population + 1);
        }
        assert_eq!(
            r.evaluations,
            r.runs.iter().map(|run| run.evaluations).sum::<usize>()
        );
    }

    #[test]
    fn total_budget_is_respected_within_one_generation() {
        let restarts = Restarts {
            max_total_evaluations: Some(1000),
            restart_x0_box: Some(BoxBounds::uniform(-5.0, 5.0)),
            ..Restarts::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        // Rastrigin: single runs stop early in local optima, so several runs happen.
        let rastrigin = |pop: &[Vec<f64>]| -> Vec<f64> {
            pop.iter()
                .map(|x| {
                    10.0 * x.len() as f64
                        + x.iter()
                            .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
                            .sum::<f64>()
                })
                .collect()
        };
        let r = minimize_with_restarts(
            rastrigin,
            &[3.0, -2.0],
            0.5,
            &CmaesConfig::default(),
            &restarts,
            &mut rng,
        )
        .unwrap();
        let largest = r.runs.last().unwrap().population;
        assert!(r.evaluations <= 1000 + largest + 1, "{}", r.evaluations);
        assert!(r.evaluations >= 1000);
        assert!(r.runs.len() >= 2);
        assert_eq!(r.runs[0].x0, vec![3.0, -2.0]);
        assert!(r.runs[1].x0.iter().all(|v| (-5.0..=5.0).contains(v)));
    }

    #[test]
    fn restart_validation_names_the_field() {
        let r = Restarts {
            population_factor: 0.5,
            ..Restarts::default()
        };
        let e = r.validate(Some(2)).unwrap_err().to_string();
        assert!(e.contains("population_factor"), "{e}");
    }
}
