//! Task-level convergence (physics.md section 6 item 9): over 40 fixed random actions, the covered-point counts at
//! N and 2N substeps differ by no more than the chaos floor, measured by jittering the dropped blanket by 1 mm at N.

use bedding_tests::{random_actions, scene};
use human::Target;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use task::{Scene, rollout};

fn covered_count(scene: &Scene, action: &task::Action) -> f32 {
    rollout(scene, action)
        .covered
        .iter()
        .filter(|&&c| c)
        .count() as f32
}

fn mean_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32
}

#[test]
fn covered_counts_converge_with_substeps_within_the_chaos_floor() {
    let base = scene(Target::LowerLegs, 21);
    let n = base.config.physics.substeps;
    let mut fine = base.clone();
    fine.config.physics.substeps = 2 * n;
    let mut jittered = base.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for p in &mut jittered.cloth.positions {
        // 1 mm in a random direction in the bed plane; the rollout re-projects contacts on its first substep.
        let angle: f32 = rng.random_range(0.0..std::f32::consts::TAU);
        p.x += 0.001 * angle.cos();
        p.y += 0.001 * angle.sin();
    }
    let actions = random_actions(40, 2024);
    let counts =
        |s: &Scene| -> Vec<f32> { actions.par_iter().map(|a| covered_count(s, a)).collect() };
    let at_n = counts(&base);
    let at_2n = counts(&fine);
    let at_n_jitter = counts(&jittered);
    let total = base.points.len() as f32;
    let substep_diff = mean_abs_diff(&at_n, &at_2n);
    let chaos_floor = mean_abs_diff(&at_n, &at_n_jitter);
    println!(
        "N = {n}: mean |covered(N) - covered(2N)| = {substep_diff:.1} points ({:.2} %), chaos floor (1 mm jitter) = {chaos_floor:.1} points ({:.2} %)",
        100.0 * substep_diff / total,
        100.0 * chaos_floor / total
    );
    assert!(
        substep_diff <= chaos_floor,
        "substep difference {substep_diff} exceeds the chaos floor {chaos_floor}"
    );
}
