//! Criterion benchmarks of the learning side: one CMA-ES generation (ask, tell, ask + tell) in the 4-D action space
//! with the collect's [-1, 1] box, and the 12-32-32-4 MLP forward pass for one observation and for a batch.
//!
//! `cargo bench -p policy --bench policy`. Timings are measured here, never asserted in tests. Both run on the
//! calling thread (candle's CPU backend is used without its thread pool for one small matrix product).

use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use policy::cmaes::{BoxBounds, Cmaes, CmaesConfig};
use policy::mlp::{INPUT_DIM, InputNormalisation, Mlp};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The sphere cost around a point inside the box, standing in for a rollout's negative reward.
fn sphere(x: &[f64]) -> f64 {
    x.iter()
        .enumerate()
        .map(|(i, v)| (v - 0.1 * i as f64).powi(2))
        .sum()
}

fn bench_cmaes(c: &mut Criterion) {
    let config = CmaesConfig {
        bounds: Some(BoxBounds::uniform(-1.0, 1.0)),
        ..CmaesConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // A warm strategy: a few generations in, so the covariance is no longer the identity.
    let mut warm = Cmaes::new(&[0.0; 4], 0.5, &config).expect("valid CMA-ES config");
    for _ in 0..5 {
        let xs = warm.ask(&mut rng);
        let costs: Vec<f64> = xs.iter().map(|x| sphere(x.as_slice())).collect();
        warm.tell(&xs, &costs).expect("tell");
    }
    let xs = warm.clone().ask(&mut rng);
    let costs: Vec<f64> = xs.iter().map(|x| sphere(x.as_slice())).collect();
    let lambda = xs.len();

    let mut group = c.benchmark_group("cmaes (n = 4, lambda default)");
    group.bench_function(format!("ask (lambda = {lambda})"), |b| {
        b.iter_batched(
            || warm.clone(),
            |mut es| es.ask(&mut rng),
            BatchSize::SmallInput,
        )
    });
    group.bench_function("tell", |b| {
        b.iter_batched(
            || warm.clone(),
            |mut es| es.tell(black_box(&xs), black_box(&costs)).expect("tell"),
            BatchSize::SmallInput,
        )
    });
    group.bench_function("ask + tell (one generation)", |b| {
        b.iter_batched(
            || warm.clone(),
            |mut es| {
                let xs = es.ask(&mut rng);
                let costs: Vec<f64> = xs.iter().map(|x| sphere(x.as_slice())).collect();
                es.tell(&xs, &costs).expect("tell")
            },
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

fn bench_mlp(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mlp = Mlp::glorot(&mut rng, InputNormalisation::None, policy::mlp::OUTPUT_DIM)
        .expect("glorot init");
    let observations: Vec<[f32; INPUT_DIM]> = (0..256)
        .map(|_| std::array::from_fn(|_| rng.random_range(-1.0f32..1.0)))
        .collect();
    let mut group = c.benchmark_group("mlp 12-32-32-4");
    group.bench_function("forward, 1 observation", |b| {
        b.iter(|| mlp.predict(black_box(&observations[0])).expect("forward"))
    });
    group.bench_function("forward, batch of 256", |b| {
        b.iter(|| {
            mlp.predict_batch(black_box(&observations))
                .expect("forward")
        })
    });
    group.finish();
}

criterion_group!(benches, bench_cmaes, bench_mlp);
criterion_main!(benches);
