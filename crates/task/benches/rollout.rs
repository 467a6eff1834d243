//! Scene construction (body settle + blanket drop) and one full rollout at the default configuration, one thread.
//!
//! `cargo bench -p task --bench rollout`. Timings are measured here, never asserted in tests.

use criterion::{Criterion, criterion_group, criterion_main};
use human::Target;
use std::hint::black_box;
use task::{Action, Scene, SceneSpec, TaskConfig, coverage, rollout};

fn benches(c: &mut Criterion) {
    let config = TaskConfig::default();
    let spec = SceneSpec::new(Target::LowerLegs);
    let mut group = c.benchmark_group("task");
    group.sample_size(10);
    group.bench_function("scene_build", |b| {
        b.iter(|| Scene::build(black_box(&config), spec, 7).unwrap())
    });
    let scene = Scene::build(&config, spec, 7).unwrap();
    // The paper's both-lower-legs PPO action at the nominal pose (docs/REFERENCE.md 11): a 1.04 m pull.
    let action = Action::new([0.0, 0.476, 0.0, -0.514]).unwrap();
    group.bench_function("rollout", |b| {
        b.iter(|| rollout(black_box(&scene), &action))
    });
    group.bench_function("coverage_grid", |b| {
        b.iter(|| {
            coverage::covered_points(
                black_box(&scene.points.positions),
                &scene.cloth.positions,
                0.028,
            )
        })
    });
    group.bench_function("coverage_brute_force", |b| {
        b.iter(|| {
            coverage::covered_points_brute_force(
                black_box(&scene.points.positions),
                &scene.cloth.positions,
                0.028,
            )
        })
    });
    group.finish();
}

criterion_group!(task_benches, benches);
criterion_main!(task_benches);
