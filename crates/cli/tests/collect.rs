//! `bedding collect` and `bedding merge` end to end: file shape, kill -9 and resume, thread independence,
//! sharding, plan checks and locking. A coarse blanket (20 x 27, 3 substeps) and 16 rollouts per pose keep it fast.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use bedding::dataset::{Header, RolloutRecord};

mod common;
use common::ok;

const FAST: &str =
    "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n[collect]\nmax_rollouts_per_pose = 16\n";

/// A fresh temporary directory holding the fast config.
fn temp_dir(name: &str) -> PathBuf {
    let dir = common::fresh_dir("collect", name);
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    dir
}

fn command(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bedding"));
    c.current_dir(dir)
        .arg("--config")
        .arg("fast.toml")
        .args(args);
    c
}

fn bedding(dir: &Path, args: &[&str]) -> Output {
    command(dir, args).output().expect("the binary runs")
}

/// Asserts a one-line error with exit code 2 containing `needle`.
fn assert_error(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "one line expected: {err:?}");
    assert!(
        err.starts_with("error: ") && err.contains(needle),
        "{err:?} lacks {needle:?}"
    );
}

fn read(path: &Path) -> (Header, Vec<RolloutRecord>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = serde_json::from_str(lines.next().unwrap()).unwrap();
    (
        header,
        lines.map(|l| serde_json::from_str(l).unwrap()).collect(),
    )
}

fn line_count(path: &Path) -> usize {
    std::fs::read(path)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

/// Waits until `path` has at least `lines` lines or the child exits.
fn wait_for_lines(child: &mut Child, path: &Path, lines: usize) {
    let start = Instant::now();
    while line_count(path) < lines
        && child.try_wait().unwrap().is_none()
        && start.elapsed() < Duration::from_secs(60)
    {
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_small_budget_writes_a_header_and_whole_generations() {
    let dir = temp_dir("small");
    let out = ok(&bedding(
        &dir,
        &[
            "--json",
            "--seed",
            "5",
            "collect",
            "--target",
            "legs",
            "--rollouts",
            "30",
            "--quiet",
        ],
    ));
    let summary: serde_json::Value = serde_json::from_str(&out).unwrap();
    let path = dir.join("collect-lower-legs-seed5.jsonl");
    let (header, records) = read(&path);
    assert_eq!(
        (header.format.as_str(), header.seed, header.shard),
        ("bedding-collect", 5, [0, 1])
    );
    // floor(30 / 8) = 3 generations: 24 rollouts, the first pose's 2 generations and one of the second pose.
    assert_eq!(records.len(), 24);
    assert_eq!(summary["rollouts"], 24);
    assert_eq!(summary["poses"], 2);
    let keys: Vec<(u64, u32, u32, u32)> = records
        .iter()
        .map(|r| (r.pose, r.generation, r.candidate, r.evaluation))
        .collect();
    assert_eq!(keys[0], (0, 0, 0, 0));
    assert_eq!(keys[15], (0, 1, 7, 15));
    assert_eq!(keys[16], (1, 0, 0, 0));
    assert!(
        records.iter().all(
            |r| r.action.iter().all(|a| (-1.0..=1.0).contains(a)) && r.reward.total.is_finite()
        )
    );
    assert_ne!(
        records[0].observation, records[16].observation,
        "a new pose has a new observation"
    );
    assert!(summary["rollouts_per_s"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn kill_9_and_resume_give_the_bytes_of_an_uninterrupted_run() {
    let dir = temp_dir("kill");
    let args = [
        "collect",
        "--rollouts",
        "64",
        "--quiet",
        "--resume",
        "--out",
    ];
    ok(&bedding(&dir, &[&args[..], &["whole.jsonl"]].concat()));
    let whole = std::fs::read(dir.join("whole.jsonl")).unwrap();
    let part = dir.join("part.jsonl");
    // Kill at a few moments: after the header, after some generations, after more.
    for grow in [1, 9, 17] {
        let mut child = command(&dir, &[&args[..], &["part.jsonl"]].concat())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let target = line_count(&part) + grow;
        wait_for_lines(&mut child, &part, target);
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
    }
    // A torn last line, as if the crash hit the write.
    let mut bytes = std::fs::read(&part).unwrap();
    bytes.extend_from_slice(b"{\"pose\":3,\"pose_se");
    std::fs::write(&part, &bytes).unwrap();
    let out = bedding(&dir, &[&args[..], &["part.jsonl"]].concat());
    ok(&out);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("torn"),
        "a warning names the torn line"
    );
    assert!(
        std::fs::read(&part).unwrap() == whole,
        "resumed file differs from the uninterrupted one"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn one_and_two_threads_write_the_same_file() {
    let dir = temp_dir("threads");
    for t in ["1", "2"] {
        ok(&bedding(
            &dir,
            &[
                "--threads",
                t,
                "collect",
                "--rollouts",
                "16",
                "--quiet",
                "--out",
                &format!("t{t}.jsonl"),
            ],
        ));
    }
    let same = std::fs::read(dir.join("t1.jsonl")).unwrap()
        == std::fs::read(dir.join("t2.jsonl")).unwrap();
    assert!(same, "the thread count changed the file");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn merged_shards_equal_the_unsharded_plan_and_mismatches_are_refused() {
    let dir = temp_dir("shards");
    ok(&bedding(
        &dir,
        &[
            "--seed",
            "3",
            "collect",
            "--poses",
            "3",
            "--quiet",
            "--out",
            "whole.jsonl",
        ],
    ));
    for k in ["0/2", "1/2"] {
        ok(&bedding(
            &dir,
            &[
                "--seed", "3", "collect", "--poses", "3", "--quiet", "--shard", k,
            ],
        ));
    }
    let s0 = "collect-lower-legs-seed3-shard0of2.jsonl";
    let s1 = "collect-lower-legs-seed3-shard1of2.jsonl";
    assert_eq!(read(&dir.join(s0)).1.iter().map(|r| r.pose).max(), Some(2));
    ok(&bedding(&dir, &["merge", "merged.jsonl", s1, s0]));
    let same = std::fs::read(dir.join("merged.jsonl")).unwrap()
        == std::fs::read(dir.join("whole.jsonl")).unwrap();
    assert!(same, "merged shards differ from the unsharded file");

    assert_error(
        &bedding(&dir, &["merge", "m2.jsonl", s0]),
        "shard 1/2 is missing",
    );
    assert_error(
        &bedding(&dir, &["merge", "m2.jsonl", s0, s0]),
        "both shard 0/2",
    );
    ok(&bedding(
        &dir,
        &[
            "--seed",
            "4",
            "collect",
            "--poses",
            "3",
            "--quiet",
            "--shard",
            "1/2",
            "--out",
            "other.jsonl",
        ],
    ));
    assert_error(
        &bedding(&dir, &["merge", "m2.jsonl", s0, "other.jsonl"]),
        "seed differs",
    );
    // An unfinished shard (its last generation cut off) is refused.
    let text = std::fs::read_to_string(dir.join(s1)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(
        dir.join("cut.jsonl"),
        lines[..lines.len() - 8]
            .iter()
            .map(|l| format!("{l}\n"))
            .collect::<String>(),
    )
    .unwrap();
    assert_error(
        &bedding(&dir, &["merge", "m2.jsonl", s0, "cut.jsonl"]),
        "unfinished",
    );
    assert_error(
        &bedding(&dir, &["merge", "merged.jsonl", s0, s1]),
        "never overwrites",
    );
    assert_error(
        &bedding(&dir, &["collect", "--rollouts", "64", "--shard", "0/2"]),
        "cannot be split exactly",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resume_refuses_another_plan_and_existing_files_are_never_overwritten() {
    let dir = temp_dir("plan");
    ok(&bedding(
        &dir,
        &["collect", "--rollouts", "8", "--quiet", "--out", "a.jsonl"],
    ));
    let before = std::fs::read(dir.join("a.jsonl")).unwrap();
    assert_error(
        &bedding(
            &dir,
            &["collect", "--rollouts", "8", "--quiet", "--out", "a.jsonl"],
        ),
        "pass --resume",
    );
    assert_error(
        &bedding(
            &dir,
            &[
                "--seed",
                "2",
                "collect",
                "--rollouts",
                "8",
                "--resume",
                "--out",
                "a.jsonl",
            ],
        ),
        "seed differs",
    );
    assert_error(
        &bedding(
            &dir,
            &[
                "collect",
                "--rollouts",
                "16",
                "--resume",
                "--out",
                "a.jsonl",
            ],
        ),
        "limit differs",
    );
    assert_error(
        &bedding(
            &dir,
            &[
                "collect",
                "--rollouts",
                "8",
                "--target",
                "left-arm",
                "--resume",
                "--out",
                "a.jsonl",
            ],
        ),
        "target differs",
    );
    assert!(
        std::fs::read(dir.join("a.jsonl")).unwrap() == before,
        "a refused command changed the file"
    );
    // Resuming a finished file simulates nothing and leaves it as it was.
    let out = ok(&bedding(
        &dir,
        &[
            "--json",
            "collect",
            "--rollouts",
            "8",
            "--resume",
            "--out",
            "a.jsonl",
        ],
    ));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (v["rollouts"].as_u64(), v["rollouts_simulated"].as_u64()),
        (Some(8), Some(0))
    );
    assert!(
        std::fs::read(dir.join("a.jsonl")).unwrap() == before,
        "a refused command changed the file"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_second_collect_on_the_same_file_is_refused_while_the_first_runs() {
    let dir = temp_dir("lock");
    let path = dir.join("busy.jsonl");
    let mut first = command(
        &dir,
        &[
            "collect",
            "--rollouts",
            "4000",
            "--quiet",
            "--out",
            "busy.jsonl",
        ],
    )
    .spawn()
    .unwrap();
    wait_for_lines(&mut first, &path, 1);
    let second = bedding(
        &dir,
        &[
            "collect",
            "--rollouts",
            "4000",
            "--quiet",
            "--resume",
            "--out",
            "busy.jsonl",
        ],
    );
    first.kill().unwrap();
    first.wait().unwrap();
    assert_error(&second, "locked by another running bedding collect");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn warm_start_records_the_model_and_refuses_another_target_or_shards() {
    let dir = temp_dir("warm-start");
    let model = common::random_model(human::Target::LowerLegs, 7);
    std::fs::write(dir.join("m.safetensors"), model.to_bytes().unwrap()).unwrap();
    let args = |extra: &[&'static str]| {
        let mut a = vec![
            "collect",
            "--poses",
            "1",
            "--quiet",
            "--target",
            "lower-legs",
        ];
        a.extend_from_slice(extra);
        a
    };
    ok(&bedding(
        &dir,
        &args(&["--out", "warm.jsonl", "--warm-start", "m.safetensors"]),
    ));
    ok(&bedding(&dir, &args(&["--out", "cold.jsonl"])));
    let (warm_header, warm) = read(&dir.join("warm.jsonl"));
    let (cold_header, cold) = read(&dir.join("cold.jsonl"));
    let w = warm_header.warm_start.expect("the header names the model");
    assert_eq!(w.model, "m.safetensors");
    assert!(cold_header.warm_start.is_none());
    assert_eq!(warm[0].observation, cold[0].observation);
    assert_ne!(warm[0].action, cold[0].action, "the search began elsewhere");

    let wrong_target = bedding(
        &dir,
        &[
            "collect",
            "--poses",
            "1",
            "--target",
            "left-arm",
            "--out",
            "x.jsonl",
            "--warm-start",
            "m.safetensors",
        ],
    );
    assert_error(&wrong_target, "left-arm");
    let sharded = bedding(
        &dir,
        &args(&[
            "--shard",
            "0/2",
            "--out",
            "x.jsonl",
            "--warm-start",
            "m.safetensors",
        ]),
    );
    assert_error(&sharded, "--warm-start cannot be combined with --shard");
    assert!(!dir.join("x.jsonl").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
