//! Behaviour of `policy::cmaes` through its public API.

use policy::cmaes::{BoxBounds, Cmaes, CmaesConfig, CmaesError, FlatFitness, Preset, StopReason};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

/// Runs ask/tell until a stop criterion holds; returns the instance.
fn run(mut es: Cmaes, f: impl Fn(&[f64]) -> f64, seed: u64) -> Cmaes {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    while es.stop().is_none() {
        let candidates = es.ask(&mut rng);
        let costs: Vec<f64> = candidates.iter().map(|x| f(x)).collect();
        es.tell(&candidates, &costs).unwrap();
    }
    es
}

fn with_target(target: f64) -> CmaesConfig {
    CmaesConfig {
        ftarget: Some(target),
        ..CmaesConfig::default()
    }
}

#[test]
fn sphere_10d_reaches_1e_8() {
    let es = Cmaes::new(&[0.7; 10], 0.5, &with_target(1e-8)).unwrap();
    let es = run(es, sphere, 1);
    assert_eq!(es.stop(), Some(StopReason::Ftarget));
    assert!(es.best().unwrap().1 <= 1e-8);
    // pycma needs a median of 1240 evaluations on this problem (docs/CMAES.md §2).
    assert!(es.evaluations() < 2000, "{} evaluations", es.evaluations());
}

#[test]
fn rosenbrock_4d_reaches_1e_8() {
    let es = Cmaes::new(&[-0.5, 0.3, 0.8, -0.2], 0.5, &with_target(1e-8)).unwrap();
    let es = run(es, rosenbrock, 2);
    assert_eq!(es.stop(), Some(StopReason::Ftarget));
    let (x, f) = es.best().unwrap();
    assert!(f <= 1e-8);
    assert!(x.iter().all(|v| (v - 1.0).abs() < 1e-3), "{x:?}");
}

#[test]
fn tutorial_preset_also_converges_on_the_sphere() {
    let config = CmaesConfig {
        preset: Preset::Tutorial,
        ..with_target(1e-8)
    };
    let es = run(Cmaes::new(&[0.7; 4], 0.5, &config).unwrap(), sphere, 3);
    assert_eq!(es.stop(), Some(StopReason::Ftarget));
}

#[test]
fn every_asked_candidate_lies_inside_the_bounds() {
    let bounds = BoxBounds {
        lower: vec![-1.0, 0.0, -0.2],
        upper: vec![1.0, 0.5, 3.0],
    };
    let config = CmaesConfig {
        bounds: Some(bounds.clone()),
        max_iterations: Some(300),
        ..CmaesConfig::default()
    };
    // Optimum outside the box in two coordinates, and a large σ0, to push samples out.
    let c = [1.7, -3.0, 1.0];
    let f = move |x: &[f64]| x.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
    let mut es = Cmaes::new(&[0.0, 0.25, 0.0], 2.0, &config).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut asked = 0;
    while es.stop().is_none() {
        let candidates = es.ask(&mut rng);
        for x in &candidates {
            for (i, &v) in x.iter().enumerate() {
                let (lo, hi) = bounds.coordinate(i);
                assert!(
                    lo <= v && v <= hi,
                    "coordinate {i} = {v} outside [{lo}, {hi}]"
                );
            }
        }
        asked += candidates.len();
        let costs: Vec<f64> = candidates.iter().map(|x| f(x)).collect();
        es.tell(&candidates, &costs).unwrap();
        for (i, &v) in es.mean().iter().enumerate() {
            let (lo, hi) = bounds.coordinate(i);
            assert!(lo <= v && v <= hi);
        }
    }
    assert!(asked > 500);
    // The constrained optimum is (1, 0, 1): two coordinates on the bounds.
    let (x, _) = es.best().unwrap();
    assert!((x[0] - 1.0).abs() < 1e-4 && x[1].abs() < 1e-4 && (x[2] - 1.0).abs() < 1e-4);
    // The coordinate std cap (b − a)/3 holds after every update.
    for (i, s) in es.coordinate_stds().iter().enumerate() {
        let (lo, hi) = bounds.coordinate(i);
        assert!(*s <= (hi - lo) / 3.0 * (1.0 + 1e-12));
    }
}

/// Costs with a plateau: seven equal values and one worse, so both flat tests fire.
fn plateau_costs(count: usize) -> Vec<f64> {
    let mut costs = vec![1.0; count];
    costs[count - 1] = 2.0;
    costs
}

#[test]
fn flat_fitness_widens_sigma_by_default_and_stops_only_when_configured() {
    let widen = CmaesConfig {
        flat_fitness: FlatFitness::WidenSigma {
            tolerated_iterations: 3,
        },
        ..CmaesConfig::default()
    };
    let stop = CmaesConfig {
        flat_fitness: FlatFitness::Stop {
            tolerated_iterations: 1,
        },
        ..CmaesConfig::default()
    };
    assert!(matches!(
        CmaesConfig::default().flat_fitness,
        FlatFitness::WidenSigma { .. }
    ));
    let mut a = Cmaes::new(&[0.0; 4], 0.3, &widen).unwrap();
    let mut b = Cmaes::new(&[0.0; 4], 0.3, &stop).unwrap();
    let (mut ra, mut rb) = (ChaCha8Rng::seed_from_u64(5), ChaCha8Rng::seed_from_u64(5));
    let ca = a.ask(&mut ra);
    let cb = b.ask(&mut rb);
    let ga = a.tell(&ca, &plateau_costs(ca.len())).unwrap();
    let gb = b.tell(&cb, &plateau_costs(cb.len())).unwrap();
    assert!(ga.flat_fitness && gb.flat_fitness);
    // Same draws and costs: the only difference is the widening factor exp(0.2 + c_σ/d_σ).
    let p = a.parameters();
    let factor = (0.2 + p.cs / p.damps).exp();
    assert!((a.sigma() / b.sigma() / factor - 1.0).abs() < 1e-12);
    // Second flat generation: pycma's rule (more than 1 tolerated) stops, widening does not.
    let ca = a.ask(&mut ra);
    let cb = b.ask(&mut rb);
    a.tell(&ca, &plateau_costs(ca.len())).unwrap();
    b.tell(&cb, &plateau_costs(cb.len())).unwrap();
    assert_eq!(b.stop(), Some(StopReason::TolFlatFitness));
    assert_eq!(a.stop(), None);
    assert!(
        a.sigma() > 0.3 * factor,
        "sigma {} did not widen",
        a.sigma()
    );
    // Widening stops too, after more than `tolerated_iterations` flat generations in a row.
    for _ in 0..2 {
        let ca = a.ask(&mut ra);
        a.tell(&ca, &plateau_costs(ca.len())).unwrap();
    }
    assert_eq!(a.stop(), Some(StopReason::TolFlatFitness));
}

#[test]
fn same_seed_gives_bit_identical_candidates() {
    let config = CmaesConfig {
        bounds: Some(BoxBounds::uniform(-1.0, 1.0)),
        ..CmaesConfig::default()
    };
    let trace = |seed: u64| -> Vec<u64> {
        let mut es = Cmaes::new(&[0.5, -0.5, 0.2, 0.9], 0.4, &config).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut bits = Vec::new();
        for _ in 0..40 {
            let candidates = es.ask(&mut rng);
            bits.extend(candidates.iter().flatten().map(|v| v.to_bits()));
            let costs: Vec<f64> = candidates.iter().map(|x| rosenbrock(x)).collect();
            es.tell(&candidates, &costs).unwrap();
        }
        bits.push(es.sigma().to_bits());
        bits
    };
    assert_eq!(trace(9), trace(9));
    assert_ne!(trace(9), trace(10));
}

#[test]
fn ask_from_draws_equals_ask_with_the_same_normal_draws() {
    let mut a = Cmaes::new(&[0.1, 0.2, 0.3], 0.5, &CmaesConfig::default()).unwrap();
    let mut b = a.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut twin = rng.clone();
    for _ in 0..5 {
        let ca = a.ask(&mut rng);
        let draws: Vec<Vec<f64>> = (0..b.population())
            .map(|_| (0..3).map(|_| twin.sample(StandardNormal)).collect())
            .collect();
        let cb = b.ask_from_draws(&draws).unwrap();
        assert_eq!(ca, cb);
        let costs: Vec<f64> = ca.iter().map(|x| sphere(x)).collect();
        a.tell(&ca, &costs).unwrap();
        b.tell(&cb, &costs).unwrap();
    }
    assert_eq!(a.mean(), b.mean());
    assert!(b.ask_from_draws(&[vec![0.0; 2]]).is_err());
}

#[test]
fn paper_budget_of_300_evaluations_ends_after_38_generations() {
    let config = CmaesConfig {
        max_evaluations: Some(300),
        bounds: Some(BoxBounds::uniform(-1.0, 1.0)),
        ..CmaesConfig::default()
    };
    let es = run(
        Cmaes::new(&[0.5; 4], 0.2, &config).unwrap(),
        |x| rosenbrock(x) + 1.0,
        6,
    );
    assert_eq!(es.stop(), Some(StopReason::MaxEvaluations));
    assert_eq!(es.iteration(), 38);
    assert_eq!(es.evaluations(), 304);
}

#[test]
fn nan_costs_are_replaced_and_bad_tells_are_rejected() {
    let mut es = Cmaes::new(&[0.0; 2], 1.0, &CmaesConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let c = es.ask(&mut rng);
    assert!(matches!(
        es.tell(&c, &[1.0]),
        Err(CmaesError::DimensionMismatch { what: "costs", .. })
    ));
    assert_eq!(
        es.tell(&c, &vec![f64::NAN; c.len()]),
        Err(CmaesError::AllCostsNan)
    );
    assert!(matches!(
        es.tell(&c[..2], &[1.0, 2.0]),
        Err(CmaesError::TooFewCandidates { .. })
    ));
    assert_eq!(es.iteration(), 0, "failed tells leave the state alone");
    let mut costs: Vec<f64> = c.iter().map(|x| sphere(x)).collect();
    costs[0] = f64::NAN;
    let g = es.tell(&c, &costs).unwrap();
    assert!(g.best_cost.is_finite());
    assert_eq!(es.evaluations(), c.len());
}

#[test]
fn invalid_configs_and_starts_are_rejected_with_the_field_named() {
    let message = |r: Result<Cmaes, CmaesError>| r.unwrap_err().to_string();
    let cfg = |f: fn(&mut CmaesConfig)| {
        let mut c = CmaesConfig::default();
        f(&mut c);
        c
    };
    assert!(CmaesConfig::default().validate().is_ok());
    let cases: Vec<(CmaesConfig, &str)> = vec![
        (cfg(|c| c.population = Some(2)), "population"),
        (cfg(|c| c.tolfun = -1.0), "tolfun"),
        (cfg(|c| c.tolx = f64::NAN), "tolx"),
        (cfg(|c| c.tolconditioncov = 1.0), "tolconditioncov"),
        (cfg(|c| c.max_evaluations = Some(0)), "max_evaluations"),
        (cfg(|c| c.max_iterations = Some(0)), "max_iterations"),
        (
            cfg(|c| c.max_std_bound_fraction = 0.0),
            "max_std_bound_fraction",
        ),
        (cfg(|c| c.ftarget = Some(f64::NAN)), "ftarget"),
        (
            cfg(|c| c.bounds = Some(BoxBounds::uniform(1.0, -1.0))),
            "bounds.lower",
        ),
        (
            cfg(|c| {
                c.bounds = Some(BoxBounds {
                    lower: vec![-1.0; 3],
                    upper: vec![1.0; 3],
                })
            }),
            "bounds.lower must have 1 or 2 entries",
        ),
    ];
    for (config, field) in cases {
        let m = message(Cmaes::new(&[0.0, 0.0], 0.5, &config));
        assert!(m.contains(field), "{m:?} should name {field}");
    }
    let boxed = cfg(|c| c.bounds = Some(BoxBounds::uniform(-1.0, 1.0)));
    assert!(matches!(
        Cmaes::new(&[0.0, 1.5], 0.5, &boxed),
        Err(CmaesError::StartOutOfBounds { index: 1, .. })
    ));
    assert_eq!(
        Cmaes::new(&[0.0], -0.1, &CmaesConfig::default()).unwrap_err(),
        CmaesError::InvalidSigma0(-0.1)
    );
    assert_eq!(
        Cmaes::new(&[], 0.1, &CmaesConfig::default()).unwrap_err(),
        CmaesError::EmptyStart
    );
    assert!(Cmaes::new(&[f64::NAN], 0.1, &CmaesConfig::default()).is_err());
}

#[test]
fn config_round_trips_through_serde_and_rejects_unknown_fields() {
    let config = CmaesConfig {
        population: Some(12),
        bounds: Some(BoxBounds::uniform(-1.0, 1.0)),
        flat_fitness: FlatFitness::Stop {
            tolerated_iterations: 1,
        },
        ..CmaesConfig::default()
    };
    let json = serde_json::to_string(&config).unwrap();
    assert!(json.contains(r#""mode":"stop""#), "{json}");
    let back: CmaesConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, config);
    let partial: CmaesConfig = serde_json::from_str(r#"{"population": 8}"#).unwrap();
    assert_eq!(partial.population, Some(8));
    assert_eq!(partial.tolfun, 1e-11);
    assert!(serde_json::from_str::<CmaesConfig>(r#"{"popsize": 8}"#).is_err());
}
