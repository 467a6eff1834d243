//! How much the settle after the blanket drop matters (docs/PERFORMANCE.md section 4: the drop and its settle are
//! about three quarters of an episode's substeps).
//!
//! ```text
//! cargo run --release -p task --example settle_sweep [-- SEEDS]
//! ```
//!
//! The drop runs the reference's 1 s, then settles until the blanket's RMS speed is below
//! `blanket.settled_rms_speed_m_s` or `blanket.settle_max_s` has passed. For scene seeds 1..=SEEDS (default 6;
//! random poses, target lower-legs) and a shorter `settle_max_s` each, this prints against the default: the scene's
//! control steps and RMS speed at its end, the drop-coverage statistics (non-head points covered, head points bare),
//! the deepest vertex inside a body or bed shape, the mean distance of each vertex from where the default settle
//! leaves it, the body points whose covered state differs after the drop, and the mean absolute difference of covered
//! points after 20 fixed random actions, beside the chaos floor of the default (the same difference between the exact
//! start and a start moved 1 mm per vertex before the drop; docs/PHYSICS.md "Task-level convergence").

mod common;

use common::{covered_counts, mean_abs_diff, random_actions};
use task::{Scene, SceneSpec, TaskConfig, rms_speed_m_s};

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("SEEDS is a count"))
        .unwrap_or(6);
    let config = TaskConfig::default();
    let actions = random_actions(20, 2024);
    let counts = |s: &Scene| covered_counts(s, &actions);
    let build = |settle_max_s: f32, jitter_m: f32, seed: u64| {
        let mut c = config.clone();
        c.blanket.settle_max_s = settle_max_s;
        c.blanket.drop_jitter_m = jitter_m;
        let t = std::time::Instant::now();
        let s =
            Scene::build(&c, SceneSpec::new(human::Target::LowerLegs), seed).expect("scene builds");
        (s, t.elapsed().as_secs_f64() * 1e3)
    };
    println!(
        "| seed | settle_max_s | control steps | scene ms | RMS speed at the end (cm/s) | non-head covered | head uncovered | deepest inside a shape (mm) | mean vertex distance from the default (mm) | body points covered differently | mean abs diff of covered points after 20 actions | chaos floor |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for seed in 1..=seeds {
        let (base, base_ms) = build(config.blanket.settle_max_s, 0.0, seed);
        let base_counts = counts(&base);
        let floor = mean_abs_diff(
            &base_counts,
            &counts(&build(config.blanket.settle_max_s, 0.001, seed).0),
        );
        for settle in [config.blanket.settle_max_s, 1.0, 0.5, 0.25, 0.0] {
            let (s, ms) = if settle == config.blanket.settle_max_s {
                (base.clone(), base_ms)
            } else {
                build(settle, 0.0, seed)
            };
            let distance_mm = 1e3
                * s.cloth
                    .positions
                    .iter()
                    .zip(&base.cloth.positions)
                    .map(|(a, b)| a.distance(*b))
                    .sum::<f32>()
                / s.cloth.positions.len() as f32;
            let deepest_mm = 1e3
                * s.cloth
                    .positions
                    .iter()
                    .map(|v| s.world.penetration_depth_m(*v))
                    .fold(0.0f32, f32::max);
            let differ = s
                .covered
                .iter()
                .zip(&base.covered)
                .filter(|(a, b)| a != b)
                .count();
            let diff = mean_abs_diff(&counts(&s), &base_counts);
            println!(
                "| {seed} | {settle} | {} | {ms:.0} | {:.2} | {:.2} % | {:.2} % | {deepest_mm:.2} | {distance_mm:.2} | {differ} | {diff:.1} | {floor:.1} |",
                s.drop_steps,
                100.0 * rms_speed_m_s(&s.cloth),
                100.0 * s.nonhead_covered_fraction(),
                100.0 * s.head_uncovered_fraction(),
            );
        }
    }
}
