//! One policy for every target: `bedding train` with `--data` repeated writes a target-conditioned model, `act` and
//! `eval` use it with `--target`, and the bad cases are one-line exit-2 errors.

use std::path::Path;

use bedding::model::Model;
use human::Target;

mod common;
use common::{bedding_with_config, fresh_dir, ok};

/// A coarse blanket and a small search, so the whole chain runs in seconds.
const FAST: &str = "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n\
                    [collect]\nmax_rollouts_per_pose = 8\npopulation = 4\n";

const OBS: &str = "0.08,0.25,3.09,-0.12,0.24,-2.99,0.28,-0.34,2.69,-0.3,-0.3,-2.7";

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The one-line message of a run that must fail with exit code 2.
fn refused(out: &std::process::Output) -> String {
    assert_eq!(out.status.code(), Some(2), "{}", stderr(out));
    let e = stderr(out);
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    e
}

fn collect(dir: &Path, target: &str, space: &str, out: &str) {
    ok(&bedding_with_config(
        dir,
        "fast.toml",
        &[
            "--action-space",
            space,
            "collect",
            "--target",
            target,
            "--poses",
            "3",
            "--out",
            out,
            "--quiet",
        ],
    ));
}

/// Trains on `data` (every rollout kept, so the tiny collections give pairs) into `out`.
fn train(dir: &Path, data: &[&str], out: Option<&str>) -> std::process::Output {
    let mut args = vec!["train", "--epochs", "20", "--min-reward", "-1e9"];
    for d in data {
        args.extend(["--data", d]);
    }
    if let Some(o) = out {
        args.extend(["--out", o]);
    }
    bedding_with_config(dir, "fast.toml", &args)
}

fn json(out: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(ok(out).as_bytes()).unwrap()
}

#[test]
fn training_on_two_small_collections_gives_a_conditioned_model_that_acts_and_evaluates_per_target()
{
    let dir = fresh_dir("cond", "chain");
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    collect(&dir, "left-arm", "pull", "arm.jsonl");
    collect(&dir, "lower-legs", "pull", "legs.jsonl");
    let out = train(&dir, &["arm.jsonl", "legs.jsonl"], Some("c.safetensors"));
    let text = ok(&out);
    assert!(
        text.starts_with(
            "trained conditioned policy for 2 targets (left-arm, lower-legs) on 2 data files"
        ),
        "{text}"
    );
    let model = Model::from_bytes(&std::fs::read(dir.join("c.safetensors")).unwrap()).unwrap();
    let meta = model.metadata();
    assert_eq!(
        meta.conditioned.as_ref().unwrap().targets,
        [Target::LeftArm, Target::LowerLegs]
    );
    assert_eq!(meta.inputs.len(), 28);
    let names: Vec<&str> = meta.data.files.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["arm.jsonl", "legs.jsonl"]);
    assert!(meta.data.files.iter().all(|f| f.records == 24));
    assert!(dir.join("c.train.csv").exists());

    // act: --target chooses the one-hot; two targets, two actions.
    let act = |target: &str| {
        json(&bedding_with_config(
            &dir,
            "fast.toml",
            &[
                "--json",
                "act",
                "--model",
                "c.safetensors",
                "--obs",
                OBS,
                "--target",
                target,
            ],
        ))
    };
    let (arm, legs) = (act("left-arm"), act("lower-legs"));
    assert_eq!(arm["target"], "left-arm");
    assert_eq!(legs["target"], "lower-legs");
    assert_ne!(arm["action"], legs["action"]);

    // eval: the episodes are the target's.
    let eval = json(&bedding_with_config(
        &dir,
        "fast.toml",
        &[
            "--json",
            "eval",
            "--model",
            "c.safetensors",
            "--target",
            "lower-legs",
            "--episodes",
            "2",
        ],
    ));
    assert_eq!(eval["target"], "lower-legs");
    assert_eq!(eval["episodes"], 2);

    // The JSON of train names the targets.
    let v = json(&bedding_with_config(
        &dir,
        "fast.toml",
        &[
            "--json",
            "train",
            "--epochs",
            "2",
            "--min-reward",
            "-1e9",
            "--data",
            "legs.jsonl",
            "--data",
            "arm.jsonl",
            "--out",
            "c2.safetensors",
        ],
    ));
    assert_eq!(v["target"], serde_json::Value::Null);
    assert_eq!(v["targets"], serde_json::json!(["left-arm", "lower-legs"]));
    assert_eq!(v["data"]["files"].as_array().unwrap().len(), 2);

    // Bad inputs: one line, exit code 2, nothing written.
    let e = refused(&bedding_with_config(
        &dir,
        "fast.toml",
        &["act", "--model", "c.safetensors", "--obs", OBS],
    ));
    assert!(
        e.contains("needs a target (one of left-arm, lower-legs) (--target)"),
        "{e}"
    );
    let e = refused(&bedding_with_config(
        &dir,
        "fast.toml",
        &[
            "eval",
            "--model",
            "c.safetensors",
            "--target",
            "upper-body",
            "--episodes",
            "1",
        ],
    ));
    assert!(
        e.contains("trained for left-arm, lower-legs, not upper-body"),
        "{e}"
    );
    let e = refused(&bedding_with_config(
        &dir,
        "fast.toml",
        &["eval", "--model", "c.safetensors", "--episodes", "1"],
    ));
    assert!(e.contains("needs a target"), "{e}");
    let e = refused(&train(&dir, &["arm.jsonl", "legs.jsonl"], None));
    assert!(e.contains("--out"), "{e}");
    let e = refused(&train(
        &dir,
        &["arm.jsonl", "arm.jsonl"],
        Some("x.safetensors"),
    ));
    assert!(e.contains("given twice"), "{e}");
    collect(&dir, "upper-body", "via-point", "via.jsonl");
    let e = refused(&train(
        &dir,
        &["arm.jsonl", "via.jsonl"],
        Some("x.safetensors"),
    ));
    assert!(e.contains("different action spaces"), "{e}");
    std::fs::copy(dir.join("arm.jsonl"), dir.join("arm2.jsonl")).unwrap();
    let e = refused(&train(
        &dir,
        &["arm.jsonl", "arm2.jsonl"],
        Some("x.safetensors"),
    ));
    assert!(e.contains("same collection"), "{e}");
    assert!(!dir.join("x.safetensors").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_single_data_file_still_trains_the_per_target_model_byte_for_byte() {
    let dir = fresh_dir("cond", "single");
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    collect(&dir, "lower-legs", "pull", "legs.jsonl");
    ok(&train(&dir, &["legs.jsonl"], Some("a.safetensors")));
    let bytes = std::fs::read(dir.join("a.safetensors")).unwrap();
    let model = Model::from_bytes(&bytes).unwrap();
    assert!(model.metadata().conditioned.is_none());
    assert!(model.metadata().data.files.is_empty());
    let header = String::from_utf8_lossy(&bytes);
    assert!(!header.contains("conditioned") && !header.contains("files"));
    // A per-target model needs no --target and keeps refusing another one.
    ok(&bedding_with_config(
        &dir,
        "fast.toml",
        &["act", "--model", "a.safetensors", "--obs", OBS],
    ));
    let e = refused(&bedding_with_config(
        &dir,
        "fast.toml",
        &[
            "act",
            "--model",
            "a.safetensors",
            "--obs",
            OBS,
            "--target",
            "left-arm",
        ],
    ));
    assert!(
        e.contains("the model is for target lower-legs, not left-arm"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
