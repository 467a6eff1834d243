//! The `bedding` binary end to end: output shape, pictures, and one-line errors with exit code 2.

use std::process::Output;

mod common;
use common::bedding;

fn stderr_of(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Asserts exit code 2, exactly one stderr line starting with "error:", containing `needle`.
fn assert_usage_error(args: &[&str], needle: &str) {
    let out = bedding(args);
    let err = stderr_of(&out);
    assert_eq!(out.status.code(), Some(2), "args {args:?}: stderr {err}");
    assert_eq!(
        err.lines().count(),
        1,
        "args {args:?}: one line expected, got {err:?}"
    );
    assert!(err.starts_with("error: "), "{err}");
    assert!(
        err.contains(needle),
        "args {args:?}: {err:?} lacks {needle:?}"
    );
    assert!(out.stdout.is_empty(), "nothing on stdout for an error");
}

#[test]
fn sim_json_has_the_documented_fields() {
    let out = bedding(&[
        "sim",
        "--action",
        "0,0.5,0,-0.5",
        "--target",
        "legs",
        "--seed",
        "2",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr_of(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    for key in [
        "target",
        "seed",
        "action",
        "grasp_m",
        "release_m",
        "reward",
        "counts",
        "f1",
        "outcome",
        "clipped",
        "observation",
        "timing_ms",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in [
        "total",
        "uncover_target",
        "uncover_nontarget",
        "cover_head",
        "distance",
    ] {
        assert!(v["reward"][key].is_number(), "reward.{key}");
    }
    for key in [
        "target_total",
        "target_uncovered",
        "nontarget_total",
        "nontarget_uncovered",
        "head_total",
        "head_covered",
        "nontarget_pruned",
        "head_pruned",
    ] {
        assert!(v["counts"][key].is_u64(), "counts.{key}");
    }
    assert_eq!(v["target"], "lower-legs");
    assert_eq!(v["counts"]["target_total"], 428);
    assert_eq!(v["observation"].as_array().unwrap().len(), 12);
    assert_eq!(v["outcome"], "completed");
    assert!((v["release_m"][1].as_f64().unwrap() - -0.525).abs() < 1e-6);
    assert!(v["timing_ms"]["scene"].is_number() && v["timing_ms"]["rollout"].is_number());
}

#[test]
fn sim_points_gives_the_per_point_states_behind_the_counts() {
    let out = bedding(&[
        "sim",
        "--pose",
        "nominal",
        "--action",
        "0,0.476,0,-0.514",
        "--points",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr_of(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let p = &v["points"];
    let list = |k: &str| p[k].as_array().unwrap().clone();
    let (classes, before, after) = (
        list("classes"),
        list("covered_after_drop"),
        list("covered_final"),
    );
    assert_eq!(classes.len(), 1775);
    assert_eq!(before.len(), 1775);
    assert_eq!(after.len(), 1775);
    let target_uncovered = classes
        .iter()
        .zip(&after)
        .filter(|(c, a)| *c == "target" && a.as_bool() == Some(false))
        .count();
    assert_eq!(v["counts"]["target_uncovered"], target_uncovered);
    let nontarget_scored_uncovered = classes
        .iter()
        .zip(before.iter().zip(&after))
        .filter(|(c, (b, a))| {
            *c == "non-target" && b.as_bool() == Some(true) && a.as_bool() == Some(false)
        })
        .count();
    assert_eq!(
        v["counts"]["nontarget_uncovered"],
        nontarget_scored_uncovered
    );
    let plain = bedding(&[
        "sim",
        "--pose",
        "nominal",
        "--action",
        "0,0.476,0,-0.514",
        "--json",
    ]);
    let plain: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    assert!(
        plain.get("points").is_none(),
        "per-point data only with --points"
    );
}

#[test]
fn sim_writes_a_png_and_a_readable_summary() {
    let dir = std::env::temp_dir().join(format!("bedding-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("rollout.png");
    let out = bedding(&[
        "sim",
        "--action",
        "0.3,0.5,0,0",
        "--pose",
        "nominal",
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr_of(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("reward") && text.contains("F1"), "{text}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_actions_are_one_line_errors_with_exit_code_2() {
    assert_usage_error(&["sim", "--action", "1.5,0,0,0"], "outside [-1, 1]");
    assert_usage_error(&["sim", "--action", "0,-1.01,0,0"], "outside [-1, 1]");
    assert_usage_error(&["sim", "--action", "0,0,NaN,0"], "not a finite number");
    assert_usage_error(&["sim", "--action", "0,0,0,inf"], "not a finite number");
    assert_usage_error(&["sim", "--action", "a,b,c,d"], "not a number");
    assert_usage_error(&["sim", "--action", "0,0,0"], "expected 4");
    assert_usage_error(&["sim", "--action", "0,0,0,0,0"], "expected 4");
    assert_usage_error(&["sim"], "--action");
}

#[test]
fn bad_targets_flags_and_files_are_one_line_errors_with_exit_code_2() {
    assert_usage_error(
        &["sim", "--action", "0,0,0,0", "--target", "elbow"],
        "--target",
    );
    assert_usage_error(
        &["sim", "--action", "0,0,0,0", "--target", "16"],
        "--target",
    );
    assert_usage_error(
        &["sim", "--action", "0,0,0,0", "--substeps", "0"],
        "physics.substeps",
    );
    assert_usage_error(
        &[
            "sim",
            "--action",
            "0,0,0,0",
            "--config",
            "/nonexistent/bedding.toml",
        ],
        "cannot read config",
    );
    assert_usage_error(
        &[
            "sim",
            "--action",
            "0,0,0,0",
            "--png",
            "/nonexistent/dir/x.png",
        ],
        "does not exist",
    );
    assert_usage_error(&["frobnicate"], "frobnicate");
}

#[test]
fn config_prints_the_default_toml() {
    let out = bedding(&["config"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("[physics]") && text.contains("substeps"),
        "{text}"
    );
}

#[test]
fn config_prints_the_configuration_in_effect() {
    let dir = std::env::temp_dir().join(format!("bedding-cli-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("selfcol.toml");
    std::fs::write(&file, "[cloth]\nself_collision = true\n").unwrap();
    let out = bedding(&["--seed", "7", "--config", file.to_str().unwrap(), "config"]);
    assert!(out.status.success(), "{}", stderr_of(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("self_collision = true"), "{text}");
    assert!(text.lines().any(|l| l == "seed = 7"), "{text}");
    // Written back as a file, the printed configuration is the one in effect.
    std::fs::write(&file, &text).unwrap();
    let again = bedding(&["--config", file.to_str().unwrap(), "config"]);
    assert_eq!(String::from_utf8(again.stdout).unwrap(), text);
    std::fs::remove_dir_all(&dir).unwrap();
}
