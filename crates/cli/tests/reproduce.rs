//! `bedding reproduce` end to end on ONE target with a tiny budget and a coarse blanket: RESULTS.md with the
//! paper's column, the bounds, the budget, the wall times and the exact command; the rollout picture and the
//! plots as valid PNGs; a rerun resumes the collection and reproduces the evaluation exactly.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const FAST: &str =
    "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n[collect]\nmax_rollouts_per_pose = 16\n";

const ARGS: [&str; 15] = [
    "reproduce",
    "--targets",
    "upper-body",
    "--collect-rollouts",
    "48",
    "--episodes",
    "3",
    "--oracle-episodes",
    "2",
    // The coarse blanket rarely scores above the paper's 90: train on every rollout so a model exists.
    "--min-reward",
    "-1000",
    "--out",
    "out",
    "--threads",
    "2",
];

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bedding-reproduce-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    dir
}

fn bedding(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bedding"))
        .current_dir(dir)
        .arg("--config")
        .arg("fast.toml")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn one_target_writes_results_md_pictures_and_plots_and_a_rerun_resumes() {
    let dir = temp_dir("one");
    let stdout = ok(&bedding(&dir, &ARGS));
    assert!(stdout.contains("wrote out/RESULTS.md"), "{stdout}");
    let out = dir.join("out");
    let md = std::fs::read_to_string(out.join("RESULTS.md")).unwrap();
    for needle in [
        "bedding --config fast.toml reproduce --targets upper-body --collect-rollouts 48 --episodes 3 --oracle-episodes 2 --min-reward -1000 --out out",
        "| upper-body | 0.96 |",
        "91.5 (+-4.6)",
        "oracle episodes (original conditions) | 2 |",
        "CMA-ES collection rollouts per target | 48 | 5000 |",
        "## Wall time per stage",
        "custom (--config)",
        "![upper-body: typical rollout](upper-body/rollout.png)",
    ] {
        assert!(md.contains(needle), "RESULTS.md lacks {needle:?}:\n{md}");
    }
    let t = out.join("upper-body");
    assert_eq!(
        png_size(&t.join("rollout.png")),
        (cli::render::IMAGE_WIDTH_PX, cli::render::IMAGE_HEIGHT_PX)
    );
    assert_eq!(png_size(&t.join("collect.png")), (1920, 464));
    assert_eq!(png_size(&t.join("train.png")), (640, 464));
    for name in ["original", "vary-blanket", "vary-body", "random", "oracle"] {
        assert_eq!(
            png_size(&t.join(format!("eval-{name}.png"))),
            (1280, 464),
            "{name}"
        );
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(t.join(format!("eval-{name}.json"))).unwrap())
                .unwrap();
        let expected = if name == "oracle" { 2 } else { 3 };
        assert_eq!(
            v["episode_results"].as_array().unwrap().len(),
            expected,
            "{name}"
        );
    }
    // Two panels (F1, reward) stacked.
    assert_eq!(png_size(&out.join("summary.png")), (1280, 44 + 2 * 420));
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["complete"], true);
    assert_eq!(results["targets"][0]["collect"]["rollouts"], 48);
    assert!(results["targets"][0]["model"].is_object());

    // The rerun resumes the finished collection (nothing to simulate) and gives the same evaluation.
    let collect_before = std::fs::read(t.join("collect.jsonl")).unwrap();
    let eval_before: serde_json::Value =
        serde_json::from_slice(&std::fs::read(t.join("eval-original.json")).unwrap()).unwrap();
    let model_before = std::fs::read(t.join("model.safetensors")).unwrap();
    ok(&bedding(&dir, &ARGS));
    assert_eq!(
        std::fs::read(t.join("collect.jsonl")).unwrap(),
        collect_before
    );
    assert_eq!(
        std::fs::read(t.join("model.safetensors")).unwrap(),
        model_before
    );
    let eval_after: serde_json::Value =
        serde_json::from_slice(&std::fs::read(t.join("eval-original.json")).unwrap()).unwrap();
    assert_eq!(
        eval_after["episode_results"],
        eval_before["episode_results"]
    );
    assert_eq!(eval_after["mean_f1"], eval_before["mean_f1"]);
}

#[test]
fn bad_targets_and_budgets_are_one_line_errors() {
    let dir = temp_dir("bad");
    for (args, needle) in [
        (
            vec!["reproduce", "--targets", "upper-body,tail", "--out", "o"],
            "--targets",
        ),
        (
            vec!["reproduce", "--episodes", "0", "--out", "o"],
            "--episodes",
        ),
        (
            vec!["reproduce", "--collect-rollouts", "3", "--out", "o"],
            "--collect-rollouts",
        ),
    ] {
        let out = bedding(&dir, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err:?}");
        assert!(err.contains(needle), "{err:?} lacks {needle:?}");
    }
    assert!(
        !dir.join("o").exists(),
        "nothing is written before the flags are checked"
    );
}
