//! Replays generations recorded from pycma 4.6.0 (tests/fixtures/pycma_one_generation.py)
//! with the same normal draws and checks m, σ, p_σ, p_c, C and the coordinate scaling to
//! 1e-10, with no Python at test time.
//!
//! After the first generation C is no longer diagonal, and an eigensolver may return any
//! sign for each eigenvector, while y = B D z depends on it. The test checks that our axes
//! D match pycma's and that each of our eigenvectors equals pycma's up to sign, then flips
//! the recorded draws of the flipped axes, which gives the same sampled steps.

use policy::cmaes::{BoxBounds, Cmaes, CmaesConfig};
use serde_json::Value;

const TOL: f64 = 1e-10;

fn load(name: &str) -> Value {
    let path = format!(
        "{}/tests/fixtures/{name}",
        std::env::var("CARGO_MANIFEST_DIR").expect("cargo test sets CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn vector(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::INFINITY))
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(vector).collect()
}

fn assert_close(what: &str, ours: &[f64], theirs: &[f64], tol: f64) {
    assert_eq!(ours.len(), theirs.len(), "{what}: length");
    for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
        if a == b {
            continue;
        }
        let err = (a - b).abs() / b.abs().max(1.0);
        assert!(
            err <= tol,
            "{what}[{i}]: ours {a:e}, pycma {b:e}, error {err:e}"
        );
    }
}

fn covariance_rows(es: &Cmaes) -> Vec<f64> {
    let c = es.covariance();
    let n = es.dimension();
    (0..n)
        .flat_map(|i| (0..n).map(move |j| c[(i, j)]))
        .collect()
}

fn replay(name: &str) {
    let data = load(name);
    let x0 = vector(&data["x0"]);
    let sigma0 = data["sigma0"].as_f64().unwrap();
    let bounded = data["options"].get("bounds").is_some();
    let config = CmaesConfig {
        bounds: bounded.then(|| BoxBounds::uniform(-1.0, 1.0)),
        ..CmaesConfig::default()
    };
    let mut es = Cmaes::new(&x0, sigma0, &config).unwrap();
    let n = es.dimension();

    // Strategy parameters.
    let p = &data["parameters"];
    let ours = es.parameters().clone();
    assert_eq!(ours.lambda as u64, p["popsize"].as_u64().unwrap());
    assert_eq!(ours.mu as u64, p["mu"].as_u64().unwrap());
    assert_close("weights", &ours.weights, &vector(&p["weights"]), 1e-14);
    for (key, value) in [
        ("mueff", ours.mueff),
        ("cc", ours.cc),
        ("c1", ours.c1),
        ("cmu", ours.cmu),
        ("cs", ours.cs),
        ("damps", ours.damps),
        ("chi_n", ours.chi_n),
        ("lazy_update_gap", ours.lazy_update_gap),
    ] {
        assert_close(key, &[value], &[p[key].as_f64().unwrap()], 1e-14);
    }

    // Initial state, including pycma's jittered C_0 and the std cap on s.
    let init = &data["initial"];
    assert_close(
        "initial mean",
        es.mean_genotype(),
        &vector(&init["mean"]),
        1e-15,
    );
    let c0: Vec<f64> = matrix(&init["C"]).concat();
    assert_close("initial C", &covariance_rows(&es), &c0, 1e-15);
    assert_close("initial D", es.axis_lengths(), &vector(&init["D"]), 1e-15);
    assert_close(
        "initial scaling",
        es.coordinate_scaling(),
        &vector(&init["scaling"]),
        1e-15,
    );

    for (g, record) in data["generations"].as_array().unwrap().iter().enumerate() {
        let what = |s: &str| format!("{name} generation {}: {s}", g + 1);
        es.ensure_decomposed();
        assert_close(
            &what("D"),
            es.axis_lengths(),
            &vector(&record["D_sampling"]),
            TOL,
        );
        let b_py = matrix(&record["B_sampling"]);
        let mut signs = vec![1.0; n];
        for i in 0..n {
            let column: Vec<f64> = (0..n).map(|j| es.eigenvectors()[(j, i)]).collect();
            let dot: f64 = (0..n).map(|j| column[j] * b_py[j][i]).sum();
            signs[i] = dot.signum();
            let flipped: Vec<f64> = column.iter().map(|v| v * signs[i]).collect();
            let theirs: Vec<f64> = (0..n).map(|j| b_py[j][i]).collect();
            assert_close(&what(&format!("eigenvector {i}")), &flipped, &theirs, TOL);
        }
        let draws: Vec<Vec<f64>> = matrix(&record["arz"])
            .into_iter()
            .map(|z| z.iter().zip(&signs).map(|(v, s)| v * s).collect())
            .collect();
        assert_close(
            &what("mean before"),
            es.mean_genotype(),
            &vector(&record["mean_before"]),
            TOL,
        );
        let candidates = es.ask_from_draws(&draws).unwrap();
        let theirs = matrix(&record["candidates"]);
        for (k, (a, b)) in candidates.iter().zip(&theirs).enumerate() {
            assert_close(&what(&format!("candidate {k}")), a, b, TOL);
        }
        let costs = vector(&record["costs"]);
        let report = es.tell(&candidates, &costs).unwrap();
        assert_eq!(
            report.iteration as u64,
            record["iteration"].as_u64().unwrap()
        );
        assert_eq!(
            es.evaluations() as u64,
            record["evaluations"].as_u64().unwrap()
        );
        assert_eq!(report.hsig, !record["hsig_stalled"].as_bool().unwrap());
        assert_close(
            &what("mean"),
            es.mean_genotype(),
            &vector(&record["mean"]),
            TOL,
        );
        assert_close(
            &what("sigma"),
            &[es.sigma()],
            &[record["sigma"].as_f64().unwrap()],
            TOL,
        );
        assert_close(
            &what("p_sigma"),
            es.path_sigma(),
            &vector(&record["ps"]),
            TOL,
        );
        assert_close(&what("p_c"), es.path_c(), &vector(&record["pc"]), TOL);
        let c: Vec<f64> = matrix(&record["C"]).concat();
        assert_close(&what("C"), &covariance_rows(&es), &c, TOL);
        assert_close(
            &what("scaling"),
            es.coordinate_scaling(),
            &vector(&record["scaling"]),
            TOL,
        );
        assert_close(
            &what("best f"),
            &[es.best().unwrap().1],
            &[record["best_f"].as_f64().unwrap()],
            TOL,
        );
    }
}

#[test]
fn unbounded_generations_match_pycma_to_1e_10() {
    replay("pycma_generations_unbounded.json");
}

#[test]
fn bounded_generations_with_bound_transform_and_std_cap_match_pycma_to_1e_10() {
    replay("pycma_generations_bounded.json");
}
