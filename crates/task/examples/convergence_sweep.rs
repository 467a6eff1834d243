//! Task-level convergence for one material and substep count (docs/PHYSICS.md, docs/SOLVER.md section 6 item 9).
//!
//! ```text
//! cargo run --release -p task --example convergence_sweep -- STRETCH_SHEAR_M_PER_N BEND_M_PER_N SUBSTEPS [DROP_SUBSTEPS] [--pinch] [--self-collision] [--settle-max-s=S]
//! ```
//!
//! `--settle-max-s=S` sets `blanket.settle_max_s` (how long the blanket may settle after the reference's 1 s drop;
//! 0 is the reference's drop alone) for every scene.
//! With `--pinch`, the rollouts grasp by the local pinch (`rollout.grasp = "pinch"`) instead of the reference rule.
//! `--self-collision` turns on `cloth.self_collision` (default thickness and friction) for the drop and every rollout.
//!
//! With DROP_SUBSTEPS, the drop (and its settling) runs at that many substeps per control step instead of the
//! configuration's, and each seed also prints the drop's own convergence: the same statistic (rollouts at N)
//! between blankets dropped at DROP_SUBSTEPS and at 2 DROP_SUBSTEPS.
//!
//! For scene seeds 21, 22, 23 and 40 fixed random actions (target lower-legs) it prints the mean absolute difference
//! of covered-point counts between rollouts at N and 2N substeps from the same dropped blanket, and the chaos
//! floor: the same difference at N between the exact start and a start moved 1 mm per vertex before the drop.

mod common;

use common::{covered_counts, mean_abs_diff, random_actions};
use task::{Scene, SceneSpec, TaskConfig};

fn arg<T: std::str::FromStr>(args: &[String], i: usize, name: &str) -> T {
    args.get(i).and_then(|s| s.parse().ok()).unwrap_or_else(|| {
        eprintln!("usage: convergence_sweep STRETCH_SHEAR_M_PER_N BEND_M_PER_N SUBSTEPS ({name} missing or bad)");
        std::process::exit(2)
    })
}

fn main() {
    let all: Vec<String> = std::env::args().collect();
    let pinch = all.iter().any(|a| a == "--pinch");
    let self_collision = all.iter().any(|a| a == "--self-collision");
    let settle_max_s: Option<f32> = all
        .iter()
        .find_map(|a| a.strip_prefix("--settle-max-s="))
        .map(|s| s.parse().expect("--settle-max-s=S takes seconds"));
    let args: Vec<String> = all
        .into_iter()
        .filter(|a| a != "--pinch" && a != "--self-collision" && !a.starts_with("--settle-max-s="))
        .collect();
    let stretch: f32 = arg(&args, 1, "stretch");
    let bend: f32 = arg(&args, 2, "bend");
    let n: u32 = arg(&args, 3, "substeps");
    let mut config = TaskConfig::default();
    config.cloth.stretch_compliance_m_per_n = stretch;
    config.cloth.shear_compliance_m_per_n = stretch;
    config.cloth.bend_compliance_m_per_n = bend;
    config.physics.substeps = n;
    if pinch {
        config.rollout.grasp = task::GraspRule::Pinch;
    }
    config.cloth.self_collision = self_collision;
    if let Some(s) = settle_max_s {
        config.blanket.settle_max_s = s;
    }
    let drop_n: Option<u32> = (args.len() > 4).then(|| arg(&args, 4, "drop substeps"));
    if let Some(d) = drop_n {
        config.physics.drop_substeps = d;
    }
    let actions = random_actions(40, 2024);
    let counts = |s: &Scene| covered_counts(s, &actions);
    let (mut sum_diff, mut sum_floor, mut sum_drop_diff, mut sum_bias) = (0.0, 0.0, 0.0, 0.0);
    for seed in [21u64, 22, 23] {
        let build = |jitter_m: f32| {
            let mut c = config.clone();
            c.blanket.drop_jitter_m = jitter_m;
            Scene::build(&c, SceneSpec::new(human::Target::LowerLegs), seed).expect("scene builds")
        };
        let base = build(0.0);
        let mut fine = base.clone();
        fine.config.physics.substeps = 2 * n;
        let at_n = counts(&base);
        let at_2n = counts(&fine);
        let diff = mean_abs_diff(&at_n, &at_2n);
        // A systematic shift would hide inside the absolute difference: report the signed mean too.
        let bias = at_n.iter().zip(&at_2n).map(|(a, b)| a - b).sum::<f32>() / at_n.len() as f32;
        sum_bias += bias;
        let floor = mean_abs_diff(&at_n, &counts(&build(0.001)));
        println!(
            "seed {seed}: |covered(N) - covered(2N)| {diff:.1}, chaos floor {floor:.1}, mean covered(N) - covered(2N) {bias:+.1}"
        );
        sum_diff += diff;
        sum_floor += floor;
        if let Some(d) = drop_n {
            let mut c = config.clone();
            c.physics.drop_substeps = 2 * d;
            let finer_drop = Scene::build(&c, SceneSpec::new(human::Target::LowerLegs), seed)
                .expect("scene builds");
            let drop_diff = mean_abs_diff(&at_n, &counts(&finer_drop));
            println!(
                "seed {seed}: |covered(drop {d}) - covered(drop {})| {drop_diff:.1}",
                2 * d
            );
            sum_drop_diff += drop_diff;
        }
    }
    if let Some(d) = drop_n {
        println!(
            "drop substeps {d}: mean diff against a drop at {} {:.1} points",
            2 * d,
            sum_drop_diff / 3.0
        );
    }
    println!(
        "stretch/shear {stretch} bend {bend} N {n} self-collision {self_collision} settle_max_s {}: mean diff {:.1} points, mean chaos floor {:.1} points, mean signed diff {:+.1} points",
        config.blanket.settle_max_s,
        sum_diff / 3.0,
        sum_floor / 3.0,
        sum_bias / 3.0
    );
}
