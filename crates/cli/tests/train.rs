//! `bedding train` end to end on a synthetic collection file: model and log written, determinism across thread
//! counts, and clear errors for unusable data.

use std::path::{Path, PathBuf};
use std::process::Output;

use bedding::collect::Limit;
use bedding::dataset::{COLLECT_FORMAT, COLLECT_FORMAT_VERSION, Header, RolloutRecord};
use task::{Counts, Reward};

mod common;
use common::bedding;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bedding-train-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A collection file of `poses` poses with two records each: one good (reward 95, action = a fixed smooth
/// function of the observation) and one poor (reward 10).
fn write_data(path: &Path, poses: u64) {
    let header = Header {
        format: COLLECT_FORMAT.into(),
        format_version: COLLECT_FORMAT_VERSION,
        bedding_version: env!("CARGO_PKG_VERSION").into(),
        target: human::Target::LowerLegs,
        seed: 1,
        limit: Limit::Poses(poses),
        shard: [0, 1],
        vary_blanket: false,
        vary_body: false,
        action_space: task::ActionSpace::Pull,
        warm_start: None,
        config_hash: "0000000000000000".into(),
        config: serde_json::json!({}),
    };
    let mut text = serde_json::to_string(&header).unwrap() + "\n";
    for p in 0..poses {
        let t = p as f32 / poses as f32;
        let observation: [f32; 12] = std::array::from_fn(|i| {
            if i % 3 == 2 {
                2.9 - 0.2 * t
            } else {
                0.3 * (t + i as f32 * 0.1).sin()
            }
        });
        let action = [0.4 * t, 0.5 - 0.3 * t, -0.2 * t, -0.5 + 0.1 * t];
        for (c, (reward, a)) in [(95.0f32, action), (10.0, [0.0; 4])]
            .into_iter()
            .enumerate()
        {
            let r = RolloutRecord {
                pose: p,
                pose_seed: p * 7,
                generation: 0,
                candidate: c as u32,
                evaluation: c as u32,
                observation,
                action: a.to_vec(),
                reward: Reward {
                    total: reward,
                    ..Reward::default()
                },
                counts: Counts::default(),
                f1: 0.5,
                outcome: task::OutcomeKind::Completed,
                diverged_step: None,
                clipped: false,
            };
            text += &(serde_json::to_string(&r).unwrap() + "\n");
        }
    }
    std::fs::write(path, text).unwrap();
}

fn stderr_of(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn train_writes_a_model_and_a_log_and_reports_json() {
    let d = dir("json");
    let data = d.join("legs.jsonl");
    write_data(&data, 20);
    let out = bedding(&[
        "train",
        "--data",
        data.to_str().unwrap(),
        "--epochs",
        "30",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr_of(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["target"], "lower-legs");
    assert_eq!(v["data"]["records"], 40);
    assert_eq!(v["data"]["pairs_selected"], 20, "only reward > 90 pairs");
    assert_eq!(v["data"]["pairs_holdout"], 2, "10% of 20 poses held out");
    assert_eq!(v["steps"], 30 * 3, "18 pairs, batch 8: 3 steps per epoch");
    let model = d.join("legs.safetensors");
    assert_eq!(v["model"], model.display().to_string());
    let bytes = std::fs::read(&model).unwrap();
    let m = bedding::model::Model::from_bytes(&bytes).unwrap();
    assert_eq!(
        m.metadata().data.file_fnv1a,
        bedding::dataset::fnv1a_hex(&std::fs::read(&data).unwrap())
    );
    let log = std::fs::read_to_string(d.join("legs.train.csv")).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    assert_eq!(lines[0], "epoch,train_mse,holdout_mse");
    assert_eq!(lines.len(), 31);
    let mse = |l: &str, k: usize| l.split(',').nth(k).unwrap().parse::<f64>().unwrap();
    assert!(
        mse(lines[30], 1) < mse(lines[1], 1),
        "training MSE falls: {} -> {}",
        lines[1],
        lines[30]
    );
    assert!(mse(lines[30], 2).is_finite());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn train_gives_identical_model_bytes_with_one_and_two_threads() {
    let d = dir("threads");
    let data = d.join("legs.jsonl");
    write_data(&data, 12);
    let mut files = Vec::new();
    for threads in ["1", "2"] {
        let m = d.join(format!("m{threads}.safetensors"));
        let out = bedding(&[
            "train",
            "--data",
            data.to_str().unwrap(),
            "--out",
            m.to_str().unwrap(),
            "--epochs",
            "5",
            "--seed",
            "3",
            "--threads",
            threads,
            "--standardise",
        ]);
        assert!(out.status.success(), "{}", stderr_of(&out));
        files.push(std::fs::read(&m).unwrap());
    }
    assert_eq!(files[0], files[1]);
    let other = d.join("seed4.safetensors");
    let out = bedding(&[
        "train",
        "--data",
        data.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
        "--epochs",
        "5",
        "--seed",
        "4",
        "--standardise",
    ]);
    assert!(out.status.success(), "{}", stderr_of(&out));
    assert_ne!(
        std::fs::read(&other).unwrap(),
        files[0],
        "another seed, other weights"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn too_few_pairs_and_bad_flags_are_one_line_errors() {
    let d = dir("errors");
    let data = d.join("tiny.jsonl");
    write_data(&data, 1);
    let check = |args: &[&str], needle: &str| {
        let out = bedding(args);
        let err = stderr_of(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
        assert!(out.stdout.is_empty());
    };
    let p = data.to_str().unwrap();
    check(
        &["train", "--data", p],
        "only 1 training pair(s) (of 1 selected, 0 held out) pass the filter reward > 90",
    );
    check(
        &["train", "--data", p, "--min-reward", "99"],
        "only 0 training pair(s)",
    );
    check(
        &["train", "--data", p, "--epochs", "0"],
        "--epochs must be at least 1",
    );
    check(
        &["train", "--data", p, "--holdout", "1.5"],
        "--holdout is 1.5",
    );
    check(
        &["train", "--data", p, "--pairs-per-pose", "3"],
        "--pairs-per-pose is 3 without the best-per-pose filter",
    );
    check(
        &[
            "train",
            "--data",
            p,
            "--best-per-pose",
            "--pairs-per-pose",
            "0",
        ],
        "--pairs-per-pose must be at least 1",
    );
    check(
        &["train", "--data", d.join("missing.jsonl").to_str().unwrap()],
        "cannot read data",
    );
    check(
        &[
            "train",
            "--data",
            p,
            "--out",
            d.join("no/such/dir/m.safetensors").to_str().unwrap(),
        ],
        "does not exist",
    );
    let good = std::fs::read_to_string(&data).unwrap();
    let (head, rest) = good.split_once('\n').unwrap();
    std::fs::write(d.join("garbage.jsonl"), format!("{head}\nnot json\n{rest}")).unwrap();
    check(
        &["train", "--data", d.join("garbage.jsonl").to_str().unwrap()],
        "line 2 is not a rollout record",
    );
    assert!(
        !d.join("tiny.safetensors").exists(),
        "no model is written on an error"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
