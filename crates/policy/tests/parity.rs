//! Statistical parity of `policy::cmaes` (pycma preset) with pycma 4.6.0, under the protocol
//! of docs/CMAES.md §2 and the baseline in shared/spec/pycma-baseline.tsv.
//!
//! Protocol: 21 seeds; x0 ~ U[-1, 1]^n from its own stream (ChaCha8, seed 10000 + s), the
//! CMA-ES stream seeded with s + 1; σ0 = 0.5; target f − f_opt < 1e-8 (pycma `ftarget`);
//! evaluations counted at iteration granularity; a cap of 40 000 (n = 4) or 200 000
//! (n = 10) evaluations per run. Everything else is the pycma default, including
//! `tolflatfitness = 1` (FlatFitness::Stop). IPOP: 9 restarts, λ doubled from the unrounded
//! default, x0 redrawn in [-1, 1]^n, no final-mean evaluation, 2e5 evaluations in total.
//! Our random streams differ from numpy's, so the test compares statistics, not runs.
//!
//! Regenerate the table of docs/cmaes-parity.md with
//! `CARGO_TARGET_DIR=/work/target cargo test -p policy --test parity -- --nocapture`.

use policy::cmaes::{
    BoxBounds, Cmaes, CmaesConfig, FlatFitness, Restarts, StopReason, minimize_with_restarts,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SEEDS: u64 = 21;
const SIGMA0: f64 = 0.5;
const TARGET: f64 = 1e-8;

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// Axis-parallel ellipsoid, condition 1e6: Σ 10^{6 i/(n−1)} x_i².
fn ellipsoid(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(i, v)| 10f64.powf(6.0 * i as f64 / (n - 1.0)) * v * v)
        .sum()
}

/// Rosenbrock, optimum at 1 with f = 0.
fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

/// Rastrigin 10n + Σ (x² − 10 cos 2πx), optimum at 0.
fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64
        + x.iter()
            .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
            .sum::<f64>()
}

/// ‖x − c‖² with c_i = 1.5 for i < n/2 (optimum on the bound x_i = 1) and 0.2 otherwise.
fn bounded_sphere(x: &[f64]) -> f64 {
    let half = x.len() / 2;
    x.iter()
        .enumerate()
        .map(|(i, v)| {
            let c = if i < half { 1.5 } else { 0.2 };
            (v - c) * (v - c)
        })
        .sum()
}

/// An objective function of the suite.
type Objective = fn(&[f64]) -> f64;

#[derive(Clone, Copy)]
struct Problem {
    name: &'static str,
    n: usize,
    f: Objective,
    f_opt: f64,
    bounded: bool,
}

fn problem(name: &'static str, n: usize) -> Problem {
    let (f, f_opt, bounded): (Objective, f64, bool) = match name {
        "sphere" => (sphere, 0.0, false),
        "ellipsoid_1e6" => (ellipsoid, 0.0, false),
        "rosenbrock" => (rosenbrock, 0.0, false),
        "rastrigin" => (rastrigin, 0.0, false),
        "bounded_sphere_transform" => (bounded_sphere, 0.25 * (n / 2) as f64, true),
        _ => unreachable!("unknown problem {name}"),
    };
    Problem {
        name,
        n,
        f,
        f_opt,
        bounded,
    }
}

fn protocol_config(p: &Problem) -> CmaesConfig {
    CmaesConfig {
        ftarget: Some(p.f_opt + TARGET),
        max_evaluations: Some(if p.n <= 4 { 40_000 } else { 200_000 }),
        bounds: p.bounded.then(|| BoxBounds::uniform(-1.0, 1.0)),
        // pycma's default tolflatfitness = 1.
        flat_fitness: FlatFitness::Stop {
            tolerated_iterations: 1,
        },
        ..CmaesConfig::default()
    }
}

fn start(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(10_000 + seed);
    (0..n).map(|_| 2.0 * rng.random::<f64>() - 1.0).collect()
}

fn evaluate(f: Objective, population: &[Vec<f64>]) -> Vec<f64> {
    population.iter().map(|x| f(x)).collect()
}

/// One run's outcome: success, evaluations used, evaluation of the best, stop reason.
struct Outcome {
    success: bool,
    evaluations: usize,
    first_hit: usize,
    reason: Option<StopReason>,
}

fn single(p: &Problem, seed: u64) -> Outcome {
    let config = protocol_config(p);
    let mut es = Cmaes::new(&start(p.n, seed), SIGMA0, &config).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
    while es.stop().is_none() {
        let candidates = es.ask(&mut rng);
        let costs = evaluate(p.f, &candidates);
        es.tell(&candidates, &costs).unwrap();
    }
    Outcome {
        success: es.best().unwrap().1 - p.f_opt < TARGET,
        evaluations: es.evaluations(),
        first_hit: es.best_evaluation().unwrap(),
        reason: es.stop(),
    }
}

fn ipop(p: &Problem, seed: u64) -> Outcome {
    // IPOP has only the total budget, no per-run cap (runs with λ ≥ 1044 need > 40 000).
    let config = CmaesConfig {
        max_evaluations: None,
        ..protocol_config(p)
    };
    let restarts = Restarts {
        max_restarts: 9,
        population_factor: 2.0,
        max_total_evaluations: Some(if p.n <= 4 { 200_000 } else { 1_000_000 }),
        restart_x0_box: Some(BoxBounds::uniform(-1.0, 1.0)),
        eval_final_mean: false,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
    let f = p.f;
    let r = minimize_with_restarts(
        |pop| evaluate(f, pop),
        &start(p.n, seed),
        SIGMA0,
        &config,
        &restarts,
        &mut rng,
    )
    .unwrap();
    let last = r.runs.last().unwrap();
    Outcome {
        success: r.best_cost - p.f_opt < TARGET,
        evaluations: r.evaluations,
        first_hit: r.best_evaluation,
        reason: last.stop_reasons.first().copied(),
    }
}

/// numpy-style percentile (linear interpolation) of an ascending slice; NaN when empty.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// A row of the summary table, with the columns of pycma-baseline.tsv.
struct Row {
    function: &'static str,
    n: usize,
    mode: &'static str,
    lambda0: usize,
    successes: usize,
    median: f64,
    q25: f64,
    q75: f64,
    ert: f64,
    median_first_hit: f64,
    failures: String,
}

impl Row {
    fn tsv(&self) -> String {
        let num = |v: f64| {
            if v.is_nan() {
                "nan".to_string()
            } else if v.is_infinite() {
                "inf".to_string()
            } else {
                format!("{}", v.round() as i64)
            }
        };
        format!(
            "{}\t{}\t{}\t{}\t{}/{}\t{}\t{}\t{}\t{}\t{}\t{}",
            self.function,
            self.n,
            self.mode,
            self.lambda0,
            self.successes,
            SEEDS,
            num(self.median),
            num(self.q25),
            num(self.q75),
            num(self.ert),
            num(self.median_first_hit),
            self.failures
        )
    }
}

fn summarise(p: &Problem, mode: &'static str, outcomes: &[Outcome]) -> Row {
    let mut evals: Vec<f64> = outcomes
        .iter()
        .filter(|o| o.success)
        .map(|o| o.evaluations as f64)
        .collect();
    evals.sort_by(f64::total_cmp);
    let mut hits: Vec<f64> = outcomes
        .iter()
        .filter(|o| o.success)
        .map(|o| o.first_hit as f64)
        .collect();
    hits.sort_by(f64::total_cmp);
    let successes = evals.len();
    let total: usize = outcomes.iter().map(|o| o.evaluations).sum();
    // Failure reasons as in the TSV, e.g. "tolfunx19", sorted by name for a stable output.
    let mut reasons: Vec<(&'static str, usize)> = Vec::new();
    for o in outcomes.iter().filter(|o| !o.success) {
        let name = o.reason.map_or("none", StopReason::pycma_name);
        match reasons.iter_mut().find(|(r, _)| *r == name) {
            Some((_, count)) => *count += 1,
            None => reasons.push((name, 1)),
        }
    }
    reasons.sort();
    let failures = if reasons.is_empty() {
        "-".to_string()
    } else {
        reasons
            .iter()
            .map(|(r, c)| format!("{r}x{c}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    Row {
        function: p.name,
        n: p.n,
        mode,
        lambda0: 4 + (3.0 * (p.n as f64).ln()).floor() as usize,
        successes,
        median: percentile(&evals, 50.0),
        q25: percentile(&evals, 25.0),
        q75: percentile(&evals, 75.0),
        ert: if successes > 0 {
            total as f64 / successes as f64
        } else {
            f64::INFINITY
        },
        median_first_hit: percentile(&hits, 50.0),
        failures,
    }
}

/// pycma 4.6.0 baseline rows (shared/spec/pycma-baseline.tsv): function, n, mode,
/// successes out of 21, median evaluations, ERT.
const BASELINE: &[(&str, usize, &str, usize, f64, f64)] = &[
    ("sphere", 4, "single", 21, 488.0, 491.0),
    ("ellipsoid_1e6", 4, "single", 21, 984.0, 994.0),
    ("rosenbrock", 4, "single", 21, 1288.0, 1315.0),
    ("rastrigin", 4, "single", 2, 712.0, 10724.0),
    ("rastrigin", 4, "ipop", 21, 23897.0, 22583.0),
    ("bounded_sphere_transform", 4, "single", 21, 560.0, 578.0),
    ("sphere", 10, "single", 21, 1240.0, 1260.0),
    ("ellipsoid_1e6", 10, "single", 21, 3790.0, 3829.0),
    ("rosenbrock", 10, "single", 20, 5030.0, 5444.0),
    ("bounded_sphere_transform", 10, "single", 21, 1480.0, 1481.0),
];

/// pycma paper-configuration rows: function, reached 1e-2 (of 21), median best f − f_opt
/// after 304 evaluations.
const PAPER_BASELINE: &[(&str, usize, f64)] = &[
    ("sphere", 21, 8.58e-05),
    ("ellipsoid_1e6", 0, 18.3),
    ("rosenbrock", 0, 0.131),
    ("rastrigin", 0, 1.99),
];

/// If the spec's TSV is reachable (../shared next to the repository), check that the
/// constants above are copied from it.
fn check_baseline_against_spec() {
    let path = format!(
        "{}/../../../shared/spec/pycma-baseline.tsv",
        std::env::var("CARGO_MANIFEST_DIR").expect("cargo test sets CARGO_MANIFEST_DIR")
    );
    let Ok(text) = std::fs::read_to_string(&path) else {
        return;
    };
    for &(function, n, mode, successes, median, ert) in BASELINE {
        let line = text
            .lines()
            .find(|l| {
                let c: Vec<&str> = l.split('\t').collect();
                c.len() > 8 && c[0] == function && c[1] == n.to_string() && c[2] == mode
            })
            .unwrap_or_else(|| panic!("{function} {n} {mode} missing from {path}"));
        let c: Vec<&str> = line.split('\t').collect();
        assert_eq!(c[4], format!("{successes}/21"), "{line}");
        assert_eq!(c[5].parse::<f64>().unwrap(), median, "{line}");
        assert_eq!(c[8].parse::<f64>().unwrap(), ert, "{line}");
    }
    for &(function, reached, best) in PAPER_BASELINE {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("{function}\t4\tpaper4d")))
            .unwrap_or_else(|| panic!("paper row {function} missing from {path}"));
        let c: Vec<&str> = line.split('\t').collect();
        assert_eq!(c[4], format!("{reached}/21"), "{line}");
        assert_eq!(c[8].parse::<f64>().unwrap(), best, "{line}");
    }
}

/// Seeds of the paper block: the first 21 follow the TSV's protocol, all 210 are compared
/// with tests/fixtures/pycma_paper_config.json (pycma over the same 210 seeds).
const PAPER_SEEDS: u64 = 210;

/// Paper configuration: n = 4, x0 = 0.5·1, σ0 = 0.2, λ = 8, bounds [-1, 1]^4, 304
/// evaluations, optimum moved to c = [-0.4, 0.7, 0.2, -0.6]. Returns, per seed, the best
/// f − f_opt after the budget and the evaluations at which it first fell below 1e-2 and
/// 1e-8 (iteration granularity).
fn paper_runs(function: &'static str) -> Vec<(f64, Option<f64>, Option<f64>)> {
    const C: [f64; 4] = [-0.4, 0.7, 0.2, -0.6];
    let f = problem(function, 4).f;
    // Rosenbrock's optimum is at 1, so it is shifted by c − 1; the others by c.
    let offset = if function == "rosenbrock" { 1.0 } else { 0.0 };
    let shifted = move |x: &[f64]| -> f64 {
        let y: Vec<f64> = x.iter().zip(C).map(|(v, c)| v - c + offset).collect();
        f(&y)
    };
    let config = CmaesConfig {
        population: Some(8),
        bounds: Some(BoxBounds::uniform(-1.0, 1.0)),
        flat_fitness: FlatFitness::Stop {
            tolerated_iterations: 1,
        },
        ..CmaesConfig::default()
    };
    (0..PAPER_SEEDS)
        .map(|seed| {
            let mut es = Cmaes::new(&[0.5; 4], 0.2, &config).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
            let (mut hit_1e2, mut hit_1e8) = (None, None);
            while es.evaluations() < 300 && es.stop().is_none() {
                let candidates = es.ask(&mut rng);
                let costs: Vec<f64> = candidates.iter().map(|x| shifted(x)).collect();
                es.tell(&candidates, &costs).unwrap();
                let best = es.best().unwrap().1;
                if best < 1e-2 && hit_1e2.is_none() {
                    hit_1e2 = Some(es.evaluations() as f64);
                }
                if best < 1e-8 && hit_1e8.is_none() {
                    hit_1e8 = Some(es.evaluations() as f64);
                }
            }
            assert_eq!(
                es.evaluations(),
                304,
                "{function}: run {seed} stopped early"
            );
            (es.best().unwrap().1, hit_1e2, hit_1e8)
        })
        .collect()
}

/// Statistics of paper runs: reached 1e-2, median evals to 1e-2, reached 1e-8, median
/// evals to 1e-8, median, q25 and q75 of the final best.
fn paper_stats(runs: &[(f64, Option<f64>, Option<f64>)]) -> (usize, f64, usize, f64, [f64; 3]) {
    let mut h2: Vec<f64> = runs.iter().filter_map(|r| r.1).collect();
    let mut h8: Vec<f64> = runs.iter().filter_map(|r| r.2).collect();
    let mut finals: Vec<f64> = runs.iter().map(|r| r.0).collect();
    for v in [&mut h2, &mut h8, &mut finals] {
        v.sort_by(f64::total_cmp);
    }
    (
        h2.len(),
        percentile(&h2, 50.0),
        h8.len(),
        percentile(&h8, 50.0),
        [
            percentile(&finals, 50.0),
            percentile(&finals, 25.0),
            percentile(&finals, 75.0),
        ],
    )
}

/// pycma's 210-seed paper statistics from the fixture: (median best, reached 1e-2).
fn pycma_paper_reference(function: &str) -> (f64, usize) {
    let path = format!(
        "{}/tests/fixtures/pycma_paper_config.json",
        std::env::var("CARGO_MANIFEST_DIR").expect("cargo test sets CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let entry = &json["functions"][function];
    assert_eq!(json["seeds"].as_u64().unwrap(), PAPER_SEEDS);
    (
        entry["median_best"].as_f64().unwrap(),
        entry["reached_1e-2"].as_u64().unwrap() as usize,
    )
}

#[test]
fn cmaes_matches_the_pycma_baseline_statistics() {
    check_baseline_against_spec();
    let mut table = String::from(
        "function\tn\tmode\tlambda0\tsuccess\tmedian_evals\tq25_evals\tq75_evals\tERT\tmedian_first_hit\tfailure_stop_reasons\n",
    );
    let mut comparison = String::from(
        "function\tn\tmode\tpycma_success\tours_success\tpycma_median\tours_median\tratio\tpycma_ERT\tours_ERT\n",
    );
    let mut failures = Vec::new();
    for &(function, n, mode, py_successes, py_median, py_ert) in BASELINE {
        let p = problem(function, n);
        let outcomes: Vec<Outcome> = (0..SEEDS)
            .map(|seed| match mode {
                "single" => single(&p, seed),
                _ => ipop(&p, seed),
            })
            .collect();
        let row = summarise(&p, mode, &outcomes);
        table.push_str(&row.tsv());
        table.push('\n');
        let ratio = row.median / py_median;
        comparison.push_str(&format!(
            "{function}\t{n}\t{mode}\t{py_successes}/21\t{}/21\t{py_median}\t{}\t{ratio:.3}\t{py_ert}\t{:.0}\n",
            row.successes, row.median, row.ert
        ));
        if function == "rastrigin" {
            // Single Rastrigin runs are a noisy binomial (2/21 in pycma): reported only.
            if mode == "ipop" && row.successes != SEEDS as usize {
                failures.push(format!("IPOP Rastrigin n=4 reached {}/21", row.successes));
            }
            continue;
        }
        if !(0.85..=1.15).contains(&ratio) {
            failures.push(format!(
                "{function} n={n}: median {} vs pycma {py_median} (ratio {ratio:.3})",
                row.median
            ));
        }
        if row.successes + 1 < py_successes {
            failures.push(format!(
                "{function} n={n}: {}/21 successes vs pycma {py_successes}/21",
                row.successes
            ));
        }
    }
    table.push_str(
        "# paper4d: n=4 x0=0.5*ones sigma0=0.2 popsize=8 bounds[-1,1], budget 304 evals (38 iters), optimum at c=[-0.4,0.7,0.2,-0.6]\n",
    );
    table.push_str("function\tn\tmode\tlambda0\treached_1e-2\tmedian_evals_to_1e-2\treached_1e-8\tmedian_evals_to_1e-8\tmedian_best_after_budget\tq25_best\tq75_best\n");
    let num = |v: f64| {
        if v.is_nan() {
            "nan".to_string()
        } else {
            format!("{v:.3}")
        }
    };
    let mut paper_210 = String::from(
        "function\tseeds\tours_reached_1e-2\tpycma_reached_1e-2\tours_median_best\tpycma_median_best\tratio\n",
    );
    for &(function, py_reached_21, py_best_21) in PAPER_BASELINE {
        let runs = paper_runs(function);
        let (r2, e2, r8, e8, best) = paper_stats(&runs[..SEEDS as usize]);
        table.push_str(&format!(
            "{function}\t4\tpaper4d\t8\t{r2}/21\t{}\t{r8}/21\t{}\t{:.3e}\t{:.3e}\t{:.3e}\n",
            num(e2),
            num(e8),
            best[0],
            best[1],
            best[2]
        ));
        comparison.push_str(&format!(
            "{function}\t4\tpaper4d\t{py_reached_21}/21 (1e-2)\t{r2}/21 (1e-2)\t{py_best_21:e}\t{:.3e}\t{:.3}\t-\t-\n",
            best[0],
            best[0] / py_best_21
        ));
        // The bar: medians over 210 seeds (pycma from the fixture), within a factor 2 on
        // the log scale, and the fraction reaching 1e-2 within one run in 21 (10 of 210).
        let (r2_all, _, _, _, best_all) = paper_stats(&runs);
        let (py_best, py_reached) = pycma_paper_reference(function);
        let ratio = best_all[0] / py_best;
        paper_210.push_str(&format!(
            "{function}\t{PAPER_SEEDS}\t{r2_all}\t{py_reached}\t{:.3e}\t{py_best:.3e}\t{ratio:.3}\n",
            best_all[0]
        ));
        if !(0.5..=2.0).contains(&ratio) {
            failures.push(format!(
                "paper {function}: median best {:.3e} vs pycma {py_best:.3e} over 210 seeds (ratio {ratio:.3})",
                best_all[0]
            ));
        }
        if r2_all.abs_diff(py_reached) > PAPER_SEEDS as usize / SEEDS as usize {
            failures.push(format!(
                "paper {function}: reached 1e-2 in {r2_all}/210 vs pycma {py_reached}/210"
            ));
        }
    }
    println!("# policy::cmaes (pycma preset), same protocol as pycma-baseline.tsv\n{table}");
    println!("# comparison with pycma 4.6.0 (21 seeds, the TSV)\n{comparison}");
    println!(
        "# paper configuration over 210 seeds (pycma: tests/fixtures/pycma_paper_config.json)\n{paper_210}"
    );
    assert!(
        failures.is_empty(),
        "parity failures:\n{}",
        failures.join("\n")
    );
}
