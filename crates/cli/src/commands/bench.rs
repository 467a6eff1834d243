//! `bedding bench`: one process times the pieces of the simulator on this machine and prints medians.
//!
//! Every row is the median of several repetitions measured with a monotonic wall clock on the calling thread
//! (one thread, so wall time is CPU time up to preemption). Rows that have a natural baseline measured in the same
//! run carry a speed-up column `baseline median / median`:
//!
//! - one 10 ms control step and one substep of the fast [`cloth::Solver`] against the original scalar
//!   [`cloth::reference::ReferenceSolver`] on the same settled blanket;
//! - coverage scoring with the grid hash against the brute-force scan;
//! - rollouts per second on a 2-thread rayon pool against a 1-thread pool over the same fixed actions;
//! - cost at other blanket resolutions against the default resolution.
//!
//! The resolution sweep keeps the blanket's size and scales the grid; the 2.8 cm coverage rule and the compliance
//! tuning are calibrated for the default 40 x 53 grid, so only the time is reported there, not the rewards.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use cloth::reference::ReferenceSolver;
use cloth::{ClothState, GridSpec, Solver};
use rayon::prelude::*;
use serde_json::{Value, json};
use task::{Action, PoseMode, Rollout, Scene, SceneSpec, TaskConfig, coverage, rollout};

use bedding::config::Config;

/// The fixed actions (gx, gy, rx, ry in normalised bed units) of the throughput rows, `bedding export` and the
/// peer harnesses. The first is the paper's both-lower-legs PPO action at the nominal pose (docs/REFERENCE.md 11).
pub(crate) const BENCH_ACTIONS: [[f32; 4]; 8] = [
    [0.0, 0.476, 0.0, -0.514],
    [0.3, 0.6, 0.5, -0.2],
    [-0.3, 0.4, -0.6, -0.6],
    [0.5, -0.2, 0.9, 0.3],
    [-0.2, 0.8, 0.1, 0.2],
    [0.1, -0.5, 0.6, -0.9],
    [-0.6, 0.1, -0.1, 0.9],
    [0.2, 0.2, -0.4, -0.3],
];

/// Blanket grids of the resolution sweep, about 1k, 2k (the default 40 x 53), 8k and 32k vertices.
const RESOLUTIONS: [(usize, usize); 4] = [(28, 37), (40, 53), (80, 106), (160, 212)];

/// Flags of `bedding bench` (`--json` is the global flag).
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Few repetitions and only the two smallest resolutions: a smoke run of a few seconds, not a measurement.
    #[arg(long)]
    pub quick: bool,
}

/// Repetition counts of one run.
#[derive(Clone, Copy, Debug)]
struct Reps {
    /// Whether this is the `--quick` smoke run.
    quick: bool,
    /// Scene builds.
    scene: usize,
    /// Single rollouts.
    rollout: usize,
    /// 10 ms steps and substeps.
    step: usize,
    /// Coverage evaluations.
    coverage: usize,
    /// Passes over the fixed actions per thread count.
    throughput: usize,
    /// Actions per throughput pass.
    actions: usize,
    /// Grids of the resolution sweep.
    resolutions: usize,
    /// Scene builds and rollouts per resolution.
    resolution_runs: usize,
}

impl Reps {
    fn new(quick: bool) -> Reps {
        if quick {
            Reps {
                quick: true,
                scene: 1,
                rollout: 1,
                step: 5,
                coverage: 5,
                throughput: 1,
                actions: 2,
                resolutions: 2,
                resolution_runs: 1,
            }
        } else {
            Reps {
                quick: false,
                scene: 5,
                rollout: 7,
                step: 41,
                coverage: 101,
                throughput: 3,
                actions: BENCH_ACTIONS.len(),
                resolutions: RESOLUTIONS.len(),
                resolution_runs: 3,
            }
        }
    }
}

/// Median of `samples` (the mean of the two middle values for an even count); NaN for none.
fn median(samples: &mut [f64]) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    samples.sort_by(f64::total_cmp);
    let n = samples.len();
    if n % 2 == 1 {
        samples[n / 2]
    } else {
        0.5 * (samples[n / 2 - 1] + samples[n / 2])
    }
}

/// Median wall milliseconds of `reps` calls of `f`; `f` returns a value that is kept alive past the clock.
fn time_ms<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut samples: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t = Instant::now();
            let out = f();
            let ms = t.elapsed().as_secs_f64() * 1e3;
            std::hint::black_box(out);
            ms
        })
        .collect();
    median(&mut samples)
}

/// One row of the report: a median, optionally with a baseline measured in the same run.
fn row(median_ms: f64, reps: usize, baseline: Option<(&str, f64)>) -> Value {
    let mut v = json!({ "median_ms": median_ms, "reps": reps });
    if let Some((name, base_ms)) = baseline {
        v["baseline"] = json!(name);
        v["baseline_median_ms"] = json!(base_ms);
        v["speedup"] = json!(base_ms / median_ms);
    }
    v
}

/// Median ms of one control step (`substeps` substeps over `dt_s`) of the fast and the reference solver, each
/// started from a fresh copy of the settled blanket.
fn step_pair(scene: &Scene, dt_s: f32, substeps: u32, reps: usize) -> Result<(f64, f64)> {
    let cfg = &scene.config;
    let mut fast = Solver::new(&scene.mesh);
    let mut reference = ReferenceSolver::new(&scene.mesh);
    let mut fast_ms = Vec::with_capacity(reps);
    let mut reference_ms = Vec::with_capacity(reps);
    for _ in 0..reps.max(1) {
        let mut s: ClothState = scene.cloth.clone();
        let t = Instant::now();
        fast.step(
            &scene.mesh,
            &mut s,
            &scene.world,
            &cfg.cloth,
            None,
            dt_s,
            substeps,
        )
        .map_err(|d| anyhow::anyhow!("the fast solver diverged: {d}"))?;
        fast_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let mut s: ClothState = scene.cloth.clone();
        let t = Instant::now();
        reference
            .step(
                &scene.mesh,
                &mut s,
                &scene.world,
                &cfg.cloth,
                None,
                dt_s,
                substeps,
            )
            .map_err(|d| anyhow::anyhow!("the reference solver diverged: {d}"))?;
        reference_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok((median(&mut fast_ms), median(&mut reference_ms)))
}

/// Rollouts per second over `actions` on a private rayon pool of `threads` (median over `passes` passes); returns
/// the rate and the rollouts of the last pass.
fn throughput(
    scene: &Scene,
    actions: &[Action],
    threads: usize,
    passes: usize,
) -> Result<(f64, Vec<Rollout>)> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("building the rayon pool")?;
    let mut seconds = Vec::with_capacity(passes);
    let mut last = Vec::new();
    for _ in 0..passes.max(1) {
        let t = Instant::now();
        last = pool.install(|| actions.par_iter().map(|a| rollout(scene, a)).collect());
        seconds.push(t.elapsed().as_secs_f64());
    }
    Ok((actions.len() as f64 / median(&mut seconds), last))
}

/// Machine description: logical CPUs, the CPU model named by /proc/cpuinfo (when readable) and the SIMD width the
/// solver dispatched to.
fn machine() -> Value {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".to_string());
    json!({ "cpus": cpus, "cpu_model": model, "simd": cloth::simd_target() })
}

/// Runs every measurement and returns the JSON report.
fn measure(config: &Config, reps: Reps) -> Result<Value> {
    let task_config: TaskConfig = config.task();
    let spec = SceneSpec {
        target: config.target,
        pose: PoseMode::Nominal,
        vary_blanket: false,
        vary_body: false,
    };
    let seed = config.seed;
    let build = |tc: &TaskConfig| Scene::build(tc, spec, seed).context("building the bench scene");

    // Scene construction (body settle + blanket drop and settle).
    let scene = build(&task_config)?;
    let mut scene_ms: Vec<f64> = Vec::with_capacity(reps.scene);
    for _ in 0..reps.scene {
        let t = Instant::now();
        std::hint::black_box(build(&task_config)?);
        scene_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let scene_ms = median(&mut scene_ms);

    // One rollout of the paper's lower-legs action.
    let action = Action::new(BENCH_ACTIONS[0]).expect("the bench actions are in range");
    let first = rollout(&scene, &action);
    let rollout_ms = time_ms(reps.rollout, || rollout(&scene, &action));
    let control_steps = first.steps.total();

    // One 10 ms step and one substep, fast against reference.
    let dt = task_config.physics.control_step_s;
    let substeps = task_config.physics.substeps;
    let (step_ms, step_ref_ms) = step_pair(&scene, dt, substeps, reps.step)?;
    let (sub_ms, sub_ref_ms) = step_pair(&scene, dt / substeps as f32, 1, reps.step)?;

    // Coverage of the settled blanket: grid hash against brute force.
    let radius = task_config.reward.cover_radius_m;
    let points = &scene.points.positions;
    let vertices = &first.cloth.positions;
    let grid_ms = time_ms(reps.coverage, || {
        coverage::covered_points(points, vertices, radius)
    });
    let brute_ms = time_ms(reps.coverage.div_ceil(4), || {
        coverage::covered_points_brute_force(points, vertices, radius)
    });

    // Throughput over the same fixed actions with 1 and 2 threads; the results must not depend on the pool.
    let actions: Vec<Action> = BENCH_ACTIONS[..reps.actions]
        .iter()
        .map(|a| Action::new(*a).expect("the bench actions are in range"))
        .collect();
    let (rate_1, out_1) = throughput(&scene, &actions, 1, reps.throughput)?;
    let (rate_2, out_2) = throughput(&scene, &actions, 2, reps.throughput)?;
    let identical = out_1
        .iter()
        .zip(&out_2)
        .all(|(a, b)| a.reward.total.to_bits() == b.reward.total.to_bits() && a.cloth == b.cloth);

    // Cost against blanket resolution, same blanket size.
    let mut resolution = Vec::new();
    let mut default_step_ms = f64::NAN;
    for &(n_x, n_y) in &RESOLUTIONS[..reps.resolutions] {
        let mut tc = task_config.clone();
        tc.grid = GridSpec {
            n_x,
            n_y,
            ..task_config.grid.clone()
        };
        let t = Instant::now();
        let s = build(&tc)?;
        let mut builds = vec![t.elapsed().as_secs_f64() * 1e3];
        for _ in 1..reps.resolution_runs {
            let t = Instant::now();
            std::hint::black_box(build(&tc)?);
            builds.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let r_ms = time_ms(reps.resolution_runs, || rollout(&s, &action));
        let (s_ms, _) = step_pair(&s, dt, substeps, reps.step.min(21))?;
        if (n_x, n_y) == (task_config.grid.n_x, task_config.grid.n_y) {
            default_step_ms = s_ms;
        }
        resolution.push(json!({
            "n_x": n_x,
            "n_y": n_y,
            "vertices": n_x * n_y,
            "scene_ms": median(&mut builds),
            "rollout_ms": r_ms,
            "step_ms": s_ms,
            "drop_steps": s.drop_steps,
        }));
    }
    if default_step_ms.is_nan() {
        default_step_ms = step_ms;
    }
    for r in &mut resolution {
        let s_ms = r["step_ms"].as_f64().unwrap_or(f64::NAN);
        r["step_cost_vs_default"] = json!(s_ms / default_step_ms);
    }

    Ok(json!({
        "machine": machine(),
        "quick": reps.quick,
        "config": {
            "n_x": task_config.grid.n_x,
            "n_y": task_config.grid.n_y,
            "vertices": scene.mesh.n_vertices(),
            "substeps": substeps,
            "control_step_s": dt,
            "body_points": points.len(),
            "drop_steps": scene.drop_steps,
        },
        "scene": row(scene_ms, reps.scene, None),
        "rollout": {
            "median_ms": rollout_ms,
            "reps": reps.rollout,
            "control_steps": control_steps,
            "per_control_step_us": rollout_ms * 1e3 / control_steps.max(1) as f64,
        },
        "step_10ms": row(step_ms, reps.step, Some(("cloth::reference::ReferenceSolver", step_ref_ms))),
        "substep": row(sub_ms, reps.step, Some(("cloth::reference::ReferenceSolver", sub_ref_ms))),
        "coverage": {
            "grid_median_us": grid_ms * 1e3,
            "brute_force_median_us": brute_ms * 1e3,
            "reps": reps.coverage,
            "speedup": brute_ms / grid_ms,
        },
        "throughput": {
            "actions": actions.len(),
            "passes": reps.throughput,
            "threads_1_rollouts_per_s": rate_1,
            "threads_2_rollouts_per_s": rate_2,
            "scaling": rate_2 / rate_1,
            "identical_results": identical,
        },
        "resolution": resolution,
    }))
}

/// Formats a number with three significant digits in a fixed-width column.
fn num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v:>10}");
    }
    let digits = if v.abs() >= 100.0 {
        0
    } else if v.abs() >= 10.0 {
        1
    } else if v.abs() >= 1.0 {
        2
    } else {
        3
    };
    format!("{v:>10.digits$}")
}

/// The human-readable tables of a report.
fn report_text(r: &Value) -> String {
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let mut out = String::new();
    let m = &r["machine"];
    let c = &r["config"];
    out.push_str(&format!(
        "machine: {} logical CPUs, {}, solver SIMD {}\nblanket {} x {} = {} vertices, {} substeps per {:.1} ms step, {} body points{}\n\n",
        m["cpus"],
        m["cpu_model"].as_str().unwrap_or("unknown"),
        m["simd"].as_str().unwrap_or("unknown"),
        c["n_x"],
        c["n_y"],
        c["vertices"],
        c["substeps"],
        f(&c["control_step_s"]) * 1e3,
        c["body_points"],
        if r["quick"].as_bool() == Some(true) {
            " (--quick: smoke run, not a measurement)"
        } else {
            ""
        }
    ));
    out.push_str(&format!(
        "{:<34}{:>10} {:>5}  {:<34}{:>10}{:>10}\n",
        "what", "median", "reps", "baseline (same run)", "baseline", "speed-up"
    ));
    let line = |name: &str, unit: &str, v: &Value, scale: f64| {
        let base = if v.get("baseline").is_some() {
            format!(
                "{:<34}{}{}",
                v["baseline"].as_str().unwrap_or(""),
                num(f(&v["baseline_median_ms"]) * scale),
                num(f(&v["speedup"]))
            )
        } else {
            String::new()
        };
        format!(
            "{:<34}{} {:>5}  {}\n",
            format!("{name} ({unit})"),
            num(f(&v["median_ms"]) * scale),
            v["reps"].as_u64().unwrap_or(0),
            base
        )
    };
    out.push_str(&line("scene build", "ms", &r["scene"], 1.0));
    out.push_str(&line("rollout", "ms", &r["rollout"], 1.0));
    out.push_str(&line("10 ms step", "us", &r["step_10ms"], 1e3));
    out.push_str(&line("substep", "us", &r["substep"], 1e3));
    let cov = &r["coverage"];
    out.push_str(&format!(
        "{:<34}{} {:>5}  {:<34}{}{}\n",
        "coverage, grid hash (us)",
        num(f(&cov["grid_median_us"])),
        cov["reps"].as_u64().unwrap_or(0),
        "brute force",
        num(f(&cov["brute_force_median_us"])),
        num(f(&cov["speedup"]))
    ));
    let t = &r["throughput"];
    out.push_str(&format!(
        "{:<34}{} {:>5}  {:<34}{}{}\n",
        "rollouts/s, 2 threads",
        num(f(&t["threads_2_rollouts_per_s"])),
        t["passes"].as_u64().unwrap_or(0),
        "1 thread",
        num(f(&t["threads_1_rollouts_per_s"])),
        num(f(&t["scaling"]))
    ));
    out.push_str(&format!(
        "({} rollouts/s row: {} fixed actions per pass; results identical across pools: {}; rollout = {} control steps, {} us each)\n\n",
        "throughput",
        t["actions"],
        t["identical_results"],
        r["rollout"]["control_steps"],
        num(f(&r["rollout"]["per_control_step_us"])).trim()
    ));
    out.push_str(&format!(
        "{:<12}{:>10}{:>10}{:>12}{:>12}{:>14}\n",
        "grid", "vertices", "scene ms", "rollout ms", "step us", "step vs 40x53"
    ));
    for res in r["resolution"].as_array().into_iter().flatten() {
        out.push_str(&format!(
            "{:<12}{:>10}{}  {}  {}    {}\n",
            format!("{} x {}", res["n_x"], res["n_y"]),
            res["vertices"],
            num(f(&res["scene_ms"])),
            num(f(&res["rollout_ms"])),
            num(f(&res["step_ms"]) * 1e3),
            num(f(&res["step_cost_vs_default"]))
        ));
    }
    out.push_str(
        "(resolution rows keep the blanket size; coverage radius and compliance are tuned for 40 x 53: time only)\n",
    );
    out
}

/// Runs `bedding bench`.
pub fn run(config: Config, args: &BenchArgs, json_output: bool) -> Result<ExitCode> {
    config.validate()?;
    let report = measure(&config, Reps::new(args.quick))?;
    if json_output {
        println!("{report}");
    } else {
        print!("{}", report_text(&report));
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn bench_actions_are_valid_and_distinct() {
        for (i, a) in BENCH_ACTIONS.iter().enumerate() {
            assert!(Action::new(*a).is_ok(), "action {i} {a:?}");
            for b in &BENCH_ACTIONS[..i] {
                assert_ne!(a, b);
            }
        }
    }

    #[test]
    fn resolutions_span_1k_to_32k_vertices_and_include_the_default() {
        let default = GridSpec::default();
        assert!(RESOLUTIONS.contains(&(default.n_x, default.n_y)));
        let v: Vec<usize> = RESOLUTIONS.iter().map(|(x, y)| x * y).collect();
        assert!(v.windows(2).all(|w| w[0] < w[1]));
        assert!((900..1200).contains(&v[0]), "{v:?}");
        assert!((30_000..36_000).contains(&v[3]), "{v:?}");
    }
}
