//! Task-level convergence for one material and substep count (docs/PHYSICS.md, physics.md section 6 item 9).
//!
//! ```text
//! cargo run --release -p task --example convergence_sweep -- STRETCH_SHEAR_M_PER_N BEND_M_PER_N SUBSTEPS
//! ```
//!
//! For scene seeds 21, 22, 23 and 40 fixed random actions (target lower-legs) it prints the mean absolute difference
//! of covered-point counts between rollouts at N and 2N substeps from the same dropped blanket, and the chaos
//! floor: the same difference at N between the exact start and a start moved 1 mm per vertex before the drop.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use task::{Action, Scene, SceneSpec, TaskConfig, rollout};

fn arg<T: std::str::FromStr>(args: &[String], i: usize, name: &str) -> T {
    args.get(i).and_then(|s| s.parse().ok()).unwrap_or_else(|| {
        eprintln!("usage: convergence_sweep STRETCH_SHEAR_M_PER_N BEND_M_PER_N SUBSTEPS ({name} missing or bad)");
        std::process::exit(2)
    })
}

fn mean_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let stretch: f32 = arg(&args, 1, "stretch");
    let bend: f32 = arg(&args, 2, "bend");
    let n: u32 = arg(&args, 3, "substeps");
    let mut config = TaskConfig::default();
    config.cloth.stretch_compliance_m_per_n = stretch;
    config.cloth.shear_compliance_m_per_n = stretch;
    config.cloth.bend_compliance_m_per_n = bend;
    config.physics.substeps = n;
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let actions: Vec<Action> = (0..40)
        .map(|_| {
            Action::new([0; 4].map(|_: i32| rng.random_range(-1.0f32..=1.0))).expect("in range")
        })
        .collect();
    let counts = |s: &Scene| -> Vec<f32> {
        actions
            .par_iter()
            .map(|a| rollout(s, a).covered.iter().filter(|&&c| c).count() as f32)
            .collect()
    };
    let (mut sum_diff, mut sum_floor) = (0.0, 0.0);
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
        let diff = mean_abs_diff(&at_n, &counts(&fine));
        let floor = mean_abs_diff(&at_n, &counts(&build(0.001)));
        println!("seed {seed}: |covered(N) - covered(2N)| {diff:.1}, chaos floor {floor:.1}");
        sum_diff += diff;
        sum_floor += floor;
    }
    println!(
        "stretch/shear {stretch} bend {bend} N {n}: mean diff {:.1} points, mean chaos floor {:.1} points",
        sum_diff / 3.0,
        sum_floor / 3.0
    );
}
