//! `bedding eval`: same seed, same table (for a model, the random floor and the oracle); refused models.

use std::path::{Path, PathBuf};

use human::Target;

mod common;
use common::bedding;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bedding-eval-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A coarse, cheap configuration (a 16 x 21 blanket, 3 substeps) so the tests run in seconds.
fn cheap_config(d: &Path) -> PathBuf {
    let p = d.join("cheap.toml");
    std::fs::write(
        &p,
        "[physics]\nsubsteps = 3\n\n[grid]\nn_x = 16\nn_y = 21\n",
    )
    .unwrap();
    p
}

fn model_file(d: &Path, target: Target) -> PathBuf {
    let path = d.join("m.safetensors");
    std::fs::write(&path, common::random_model(target, 5).to_bytes().unwrap()).unwrap();
    path
}

/// The JSON report without its wall time.
fn report(args: &[&str]) -> serde_json::Value {
    let out = bedding(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    v.as_object_mut().unwrap().remove("timing");
    v
}

#[test]
fn eval_with_the_same_seed_gives_the_same_table() {
    let d = dir("same");
    let c = cheap_config(&d);
    let m = model_file(&d, Target::LowerLegs);
    let (c, m) = (c.to_str().unwrap(), m.to_str().unwrap());
    let base = [
        "eval",
        "--config",
        c,
        "--model",
        m,
        "--episodes",
        "3",
        "--json",
    ];
    let a = report(&[&base[..], &["--seed", "4", "--threads", "1"]].concat());
    let b = report(&[&base[..], &["--seed", "4", "--threads", "2"]].concat());
    assert_eq!(a, b, "same seed, same table, whatever the thread count");
    let other = report(&[&base[..], &["--seed", "5"]].concat());
    assert_ne!(
        a["episode_results"], other["episode_results"],
        "another seed, other poses"
    );
    for key in [
        "mean_f1",
        "mean_reward",
        "std_reward",
        "mean_tp",
        "mean_fp",
        "mean_fn",
        "clipped",
        "diverged",
    ] {
        assert!(a[key].is_number(), "{key}");
    }
    assert_eq!(a["episodes"], 3);
    assert_eq!(a["rollouts"], 3);
    assert_eq!(a["policy"], "model");
    // The human table is identical too, apart from the wall-time line.
    let text = |seed: &str| {
        let out = bedding(&[
            "eval",
            "--config",
            c,
            "--model",
            m,
            "--episodes",
            "2",
            "--seed",
            seed,
        ]);
        assert!(out.status.success());
        String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .filter(|l| !l.contains("wall time"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let t = text("4");
    assert_eq!(t, text("4"));
    assert!(
        t.contains("mean F1") && t.contains("+-") && t.contains("TP / FP / FN"),
        "{t}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_random_floor_and_the_oracle_are_seeded_and_the_oracle_beats_the_floor() {
    let d = dir("bounds");
    let c = cheap_config(&d);
    let c = c.to_str().unwrap();
    let random = [
        "eval",
        "--config",
        c,
        "--policy",
        "random",
        "--episodes",
        "2",
        "--seed",
        "2",
        "--json",
    ];
    let r = report(&random);
    assert_eq!(r, report(&random));
    assert_eq!(r["policy"], "random");
    let oracle = [
        "eval",
        "--config",
        c,
        "--policy",
        "oracle",
        "--oracle-rollouts",
        "16",
        "--episodes",
        "2",
        "--seed",
        "2",
        "--json",
    ];
    let o = report(&oracle);
    assert_eq!(o, report(&oracle));
    assert_eq!(o["policy"], "oracle");
    let used = o["rollouts"].as_u64().unwrap();
    assert!((2..=2 * 16).contains(&used), "oracle rollouts {used}");
    // The oracle's best of up to 16 rollouts per pose is no worse than one random rollout on average... by a
    // margin a broken oracle would not show.
    assert!(
        o["mean_reward"].as_f64().unwrap() > r["mean_reward"].as_f64().unwrap(),
        "{o} vs {r}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// A repeated `--model` is the ensemble of those models: the same model twice acts as that model (the mean of
/// two equal actions is that action), and the report names both files and the `ensemble` policy.
#[test]
fn a_repeated_model_is_the_ensemble_of_the_models() {
    let d = dir("ensemble");
    let c = cheap_config(&d);
    let m = model_file(&d, Target::LowerLegs);
    let (c, m) = (c.to_str().unwrap(), m.to_str().unwrap());
    let args = |models: &[&str]| {
        let mut v = vec!["eval", "--config", c, "--episodes", "2", "--json"];
        for m in models {
            v.extend(["--model", m]);
        }
        report(&v)
    };
    let one = args(&[m]);
    let two = args(&[m, m]);
    assert_eq!(two["policy"], "ensemble");
    assert_eq!(two["model"], serde_json::json!([m, m]));
    assert_eq!(one["episode_results"], two["episode_results"]);
    // A second, different member changes the actions.
    let other = d.join("other.safetensors");
    std::fs::write(
        &other,
        common::random_model(Target::LowerLegs, 6)
            .to_bytes()
            .unwrap(),
    )
    .unwrap();
    let mixed = args(&[m, other.to_str().unwrap()]);
    assert_ne!(
        mixed["episode_results"][0]["action"],
        one["episode_results"][0]["action"]
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn eval_refuses_bad_models_and_flags_in_one_line() {
    let d = dir("errors");
    let m = model_file(&d, Target::LeftArm);
    let m = m.to_str().unwrap();
    let check = |args: &[&str], needle: &str| {
        let out = bedding(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
    };
    check(
        &["eval", "--model", m, "--target", "legs"],
        "the model is for target left-arm, not lower-legs",
    );
    check(&["eval"], "--policy model needs --model");
    check(
        &["eval", "--model", m, "--episodes", "0"],
        "episodes must be at least 1",
    );
    check(
        &["eval", "--policy", "random", "--model", m],
        "--model is only used with --policy model",
    );
    let legs = d.join("legs.safetensors");
    std::fs::write(
        &legs,
        common::random_model(Target::LowerLegs, 6)
            .to_bytes()
            .unwrap(),
    )
    .unwrap();
    check(
        &["eval", "--model", m, "--model", legs.to_str().unwrap()],
        "ensemble members are for left-arm and lower-legs: all must be for one target",
    );
    let junk = d.join("junk.safetensors");
    std::fs::write(&junk, b"\x10\x00\x00\x00\x00\x00\x00\x00{\"a\":1}").unwrap();
    check(
        &["eval", "--model", junk.to_str().unwrap()],
        "junk.safetensors:",
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_live_view_streams_episodes_without_changing_the_report() {
    let d = dir("live");
    let c = cheap_config(&d);
    let c = c.to_str().unwrap();
    let plain = [
        "eval",
        "--config",
        c,
        "--policy",
        "random",
        "--episodes",
        "3",
        "--seed",
        "4",
        "--json",
    ];
    let mut live = plain.to_vec();
    // Port 0: a free port; no client connects, so --live-wait 0 starts at once.
    live.extend(["--live", "127.0.0.1:0", "--live-wait", "0"]);
    let out = bedding(&live);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("live view on ws://127.0.0.1:"), "{stderr}");
    let streamed: u32 = stderr
        .split("live view: streamed ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no streamed count in {stderr}"));
    assert!((1..=3).contains(&streamed), "{stderr}");
    let mut with_live: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    with_live.as_object_mut().unwrap().remove("timing");
    assert_eq!(with_live, report(&plain));
    let bad = bedding(&[
        "eval",
        "--config",
        c,
        "--policy",
        "random",
        "--episodes",
        "1",
        "--live",
        "nowhere",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr)
            .contains("--live: expected HOST:PORT, got \"nowhere\""),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    std::fs::remove_dir_all(&d).unwrap();
}
