//! The pose file and the run-time planner through the real binary: `sim --write-pose` then `sim --pose-file` is the
//! seed's rollout, `act --pose-file` is `act --obs` of the same person, `plan` never returns worse than its warm
//! start and is the same with 1 and 2 threads, and `eval --policy plan` records the planner.

use std::path::Path;
use std::process::Output;

mod common;
use common::{bedding_with_config, fresh_dir, ok, random_model};
use human::Target;

/// A coarse, fast blanket (3 substeps, 20 x 27 vertices).
const FAST: &str = "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n";

fn setup(name: &str) -> std::path::PathBuf {
    let dir = fresh_dir("plan", name);
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    dir
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_str(&ok(out)).expect("one JSON object")
}

fn run(dir: &Path, args: &[&str]) -> serde_json::Value {
    json(&bedding_with_config(dir, "fast.toml", args))
}

#[test]
fn a_written_pose_file_reproduces_the_seeds_rollout() {
    let dir = setup("roundtrip");
    let sim = [
        "sim",
        "--action",
        "0.2,0.1,0.5,0.6",
        "--target",
        "left-arm",
        "--seed",
        "5",
        "--json",
    ];
    let seeded = run(&dir, &[&sim[..], &["--write-pose", "p.json"]].concat());
    let from_file = run(&dir, &[&sim[..], &["--pose-file", "p.json"]].concat());
    for key in ["reward", "counts", "f1", "observation", "grasped_vertex_m"] {
        assert_eq!(seeded[key], from_file[key], "{key}");
    }
    assert_eq!(from_file["pose_file"], "p.json");
    // Never over an existing file, and nothing simulated or written when refused.
    let again = bedding_with_config(
        &dir,
        "fast.toml",
        &[&sim[..], &["--write-pose", "p.json"]].concat(),
    );
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("p.json exists"));

    // act on the file's person is act on the observation the scene reports.
    std::fs::write(
        dir.join("m.safetensors"),
        random_model(Target::LeftArm, 3).to_bytes().unwrap(),
    )
    .unwrap();
    let obs: Vec<String> = seeded["observation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.to_string())
        .collect();
    let by_obs = run(
        &dir,
        &[
            "act",
            "--model",
            "m.safetensors",
            "--obs",
            &obs.join(","),
            "--json",
        ],
    );
    let by_file = run(
        &dir,
        &[
            "act",
            "--model",
            "m.safetensors",
            "--pose-file",
            "p.json",
            "--json",
        ],
    );
    assert_eq!(by_obs["action"], by_file["action"]);
    assert_eq!(by_obs["observation"], by_file["observation"]);
}

#[test]
fn plan_is_never_worse_than_its_warm_start_and_independent_of_threads() {
    let dir = setup("plan");
    std::fs::write(
        dir.join("m.safetensors"),
        random_model(Target::LowerLegs, 4).to_bytes().unwrap(),
    )
    .unwrap();
    let args = |threads: &'static str| {
        vec![
            "--threads",
            threads,
            "plan",
            "--model",
            "m.safetensors",
            "--rollouts",
            "12",
            "--seed",
            "3",
            "--json",
        ]
    };
    let one = run(&dir, &args("1"));
    let two = run(&dir, &args("2"));
    assert_eq!(one["best"], two["best"]);
    assert_eq!(one["rollouts"], 12);
    assert_eq!(one["deterministic"], true);
    let reward = |v: &serde_json::Value| v["reward"]["total"].as_f64().unwrap();
    assert!(reward(&one["best"]) >= reward(&one["warm_start"]));
    // The mirror start and the cold restart keep the budget, the thread independence and the warm start floor.
    let options = |threads: &'static str| {
        [&args(threads)[..], &["--mirror-start", "--cold-restart"]].concat()
    };
    let (one, two) = (run(&dir, &options("1")), run(&dir, &options("2")));
    assert_eq!(one["best"], two["best"]);
    assert_eq!(
        (&one["rollouts"], &one["mirror_start"], &one["cold_restart"]),
        (
            &serde_json::json!(12),
            &serde_json::json!(true),
            &serde_json::json!(true)
        )
    );
    assert!(reward(&one["best"]) >= reward(&one["warm_start"]));

    // The planner as an evaluation policy: each episode's rollouts are the budget.
    let eval = run(
        &dir,
        &[
            "eval",
            "--policy",
            "plan",
            "--model",
            "m.safetensors",
            "--episodes",
            "2",
            "--plan-rollouts",
            "8",
            "--plan-population",
            "4",
            "--json",
        ],
    );
    assert_eq!(eval["policy"], "plan");
    assert_eq!(eval["rollouts"], 16);
    assert_eq!(eval["plan"]["budget"]["rollouts"], 8);
    assert_eq!(eval["plan"]["population"], 4);
    assert_eq!(eval["plan"]["mirror_start"], false);
    assert_eq!(eval["plan"]["cold_restart"], false);
    assert_eq!(eval["model"], "m.safetensors");
}
