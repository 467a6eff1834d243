//! `bedding plot` end to end on small real outputs: a collection, a training log, a PPO-style log and an eval
//! report each give a valid PNG of the size their layout defines; a file of no known kind is a one-line error.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{ok, png_size};

const FAST: &str =
    "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n[collect]\nmax_rollouts_per_pose = 16\n";

fn temp_dir(name: &str) -> PathBuf {
    let dir = common::fresh_dir("plot", name);
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    dir
}

fn bedding(dir: &Path, args: &[&str]) -> Output {
    common::bedding_with_config(dir, "fast.toml", args)
}

/// Runs `bedding --json plot FILE --out PNG` and returns the PNG's size, checking the report agrees.
fn plot(dir: &Path, file: &str, png: &str, kind: &str) -> (u32, u32) {
    let out = ok(&bedding(dir, &["--json", "plot", file, "--out", png]));
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["kind"], kind);
    let size = png_size(&dir.join(png));
    assert_eq!(
        (
            v["width_px"].as_u64().unwrap() as u32,
            v["height_px"].as_u64().unwrap() as u32
        ),
        size
    );
    size
}

#[test]
fn collect_train_and_eval_outputs_plot_to_pngs_of_the_expected_size() {
    let dir = temp_dir("all");
    ok(&bedding(
        &dir,
        &[
            "collect",
            "--target",
            "upper-body",
            "--rollouts",
            "32",
            "--out",
            "c.jsonl",
            "--quiet",
        ],
    ));
    ok(&bedding(
        &dir,
        &[
            "train",
            "--data",
            "c.jsonl",
            "--out",
            "m.safetensors",
            "--min-reward",
            "-1000",
            "--epochs",
            "5",
            "--holdout",
            "0",
        ],
    ));
    let eval = ok(&bedding(
        &dir,
        &[
            "--json",
            "eval",
            "--policy",
            "random",
            "--target",
            "upper-body",
            "--episodes",
            "3",
        ],
    ));
    std::fs::write(dir.join("e.json"), eval).unwrap();
    // Three panels in a row; one loss panel; two histograms.
    assert_eq!(plot(&dir, "c.jsonl", "c.png", "collect"), (1920, 464));
    assert_eq!(
        plot(&dir, "m.train.csv", "t.png", "training-log"),
        (640, 464)
    );
    assert_eq!(plot(&dir, "e.json", "e.png", "eval"), (1280, 464));
    // The default output is the input with extension .png.
    ok(&bedding(&dir, &["plot", "e.json"]));
    assert_eq!(png_size(&dir.join("e.png")), (1280, 464));
    // A collection still being written (torn last line) plots; a bad line inside it does not.
    let text = std::fs::read_to_string(dir.join("c.jsonl")).unwrap();
    std::fs::write(
        dir.join("torn.jsonl"),
        format!("{text}{{\"pose\": 3, \"pose_se"),
    )
    .unwrap();
    assert_eq!(plot(&dir, "torn.jsonl", "torn.png", "collect"), (1920, 464));
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(2, "{\"pose\": oops}");
    std::fs::write(dir.join("bad.jsonl"), lines.join("\n") + "\n").unwrap();
    let out = bedding(&dir, &["plot", "bad.jsonl"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 3"));
}

#[test]
fn a_ppo_log_gets_one_panel_per_column_found_in_its_header() {
    let dir = temp_dir("ppo");
    std::fs::write(
        dir.join("ppo.csv"),
        "rollouts,mean_reward,mean_f1,policy_std,value_loss\n32,-40.5,0.12,0.50,310\n64,-12.0,0.30,0.46,120\n96,20.25,0.55,0.41,\n",
    )
    .unwrap();
    // A loss panel and three others, in two columns: 2 x 640 by 44 + 2 x 420.
    assert_eq!(
        plot(&dir, "ppo.csv", "ppo.png", "training-log"),
        (1280, 884)
    );
}

#[test]
fn an_unknown_file_is_a_one_line_error() {
    let dir = temp_dir("bad");
    std::fs::write(dir.join("x.json"), "{\"hello\": 1}\n").unwrap();
    let out = bedding(&dir, &["plot", "x.json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err:?}");
    assert!(err.contains("x.json"), "{err}");
    assert!(!dir.join("x.png").exists());
    let out = bedding(&dir, &["plot", "missing.csv"]);
    assert_eq!(out.status.code(), Some(2));
}
