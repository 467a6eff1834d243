//! `bedding train --algo ppo` end to end on a coarse blanket: log, checkpoint, model; `--resume` continues
//! bit-identically; `bedding eval` and `bedding act` run the PPO model (mean and `--sample`).

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::bedding;

fn ok(args: &[&str]) -> serde_json::Value {
    let out = bedding(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bedding-ppo-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A coarse configuration (a 20 x 27 blanket, 3 substeps) so the test runs in seconds.
fn cheap_config(d: &Path) -> PathBuf {
    let p = d.join("cheap.toml");
    std::fs::write(
        &p,
        "[physics]\nsubsteps = 3\n\n[grid]\nn_x = 20\nn_y = 27\n",
    )
    .unwrap();
    p
}

/// The flags of a small tuned PPO run on `config` writing `out` (seed 3, 4 rollouts per iteration).
fn train_args(config: &Path, out: &Path, rollouts: &str) -> Vec<String> {
    [
        "--seed",
        "3",
        "--config",
        config.to_str().unwrap(),
        "train",
        "--algo",
        "ppo",
        "--target",
        "both-lower-legs",
        "--preset",
        "tuned",
        "--batch-rollouts",
        "4",
        "--ppo-epochs",
        "3",
        "--checkpoint-every",
        "1",
        "--rollouts",
        rollouts,
        "--out",
        out.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn train(config: &Path, out: &Path, rollouts: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["--json".to_string()];
    args.extend(train_args(config, out, rollouts));
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&args)
}

#[test]
fn ppo_trains_logs_checkpoints_resumes_and_its_model_evaluates_and_acts() {
    let d = dir("e2e");
    let config = cheap_config(&d);
    // Straight through: 3 iterations of 4 rollouts.
    let full = d.join("full.safetensors");
    let v = train(&config, &full, "12", &[]);
    assert_eq!(v["iterations"], 3);
    assert_eq!(v["rollouts"], 12);
    let log = std::fs::read_to_string(d.join("full.train.csv")).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    assert!(lines[0].starts_with(
        "iteration,rollouts,mean_reward,mean_f1,policy_std,approx_kl,clip_fraction,value_loss,explained_variance"
    ));
    assert_eq!(lines.len(), 4, "{log}");
    let f1: f64 = lines[3].split(',').nth(3).unwrap().parse().unwrap();
    assert!((0.0..=1.0).contains(&f1), "{log}");
    assert!(d.join("full.ckpt.json").exists());

    // Interrupted after 2 iterations, then resumed to 3: the same model bytes.
    let part = d.join("part.safetensors");
    train(&config, &part, "8", &[]);
    let resumed = train(&config, &part, "12", &["--resume"]);
    assert_eq!(resumed["rollouts"], 12);
    assert_eq!(
        std::fs::read(&full).unwrap(),
        std::fs::read(&part).unwrap(),
        "resume continues bit-identically"
    );
    // A resume with other settings is refused in one line.
    let out = bedding(&[
        "--seed",
        "4",
        "--config",
        config.to_str().unwrap(),
        "train",
        "--algo",
        "ppo",
        "--target",
        "both-lower-legs",
        "--batch-rollouts",
        "4",
        "--ppo-epochs",
        "3",
        "--rollouts",
        "16",
        "--out",
        part.to_str().unwrap(),
        "--resume",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("seed 3, not 4"));

    // eval: deterministic mean, then the sampled policy; both seeded.
    let eval = |extra: &[&str]| {
        let mut a = vec![
            "--json",
            "--config",
            config.to_str().unwrap(),
            "eval",
            "--model",
            full.to_str().unwrap(),
            "--episodes",
            "2",
        ];
        a.extend_from_slice(extra);
        let mut v = ok(&a);
        v.as_object_mut().unwrap().remove("timing");
        v
    };
    let mean = eval(&[]);
    assert_eq!(mean["policy"], "ppo");
    assert_eq!(mean["target"], "lower-legs");
    assert_eq!(mean, eval(&[]), "the same seed gives the same table");
    let sampled = eval(&["--sample"]);
    assert_eq!(sampled["policy"], "ppo-sampled");
    assert_ne!(
        mean["episode_results"][0]["action"],
        sampled["episode_results"][0]["action"]
    );

    // act: the mean action is tanh of the mean, inside the box; --sample differs and is seeded.
    let obs = "0.1,0.4,3.0,-0.1,0.4,3.1,0.2,-0.3,1.5,-0.2,-0.3,-1.5";
    let act = |extra: &[&str]| {
        let mut a = vec![
            "--json",
            "act",
            "--model",
            full.to_str().unwrap(),
            "--obs",
            obs,
        ];
        a.extend_from_slice(extra);
        ok(&a)["action"].clone()
    };
    let m = act(&[]);
    assert!(
        m.as_array()
            .unwrap()
            .iter()
            .all(|x| x.as_f64().unwrap().abs() < 1.0)
    );
    assert_eq!(act(&["--sample"]), act(&["--sample"]));
    assert_ne!(act(&["--sample"]), m);
    // A wrong target is refused.
    let out = bedding(&[
        "act",
        "--model",
        full.to_str().unwrap(),
        "--obs",
        obs,
        "--target",
        "left-arm",
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("not left-arm")
            || String::from_utf8_lossy(&out.stderr).contains("not LeftArm"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn ppo_flags_are_checked_before_any_rollout() {
    let out = bedding(&["train", "--algo", "ppo", "--data", "x.jsonl"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--data is only used with --algo mlp"));
    let out = bedding(&["train", "--algo", "ppo", "--batch-rollouts", "1"]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--batch-rollouts"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = bedding(&["train", "--algo", "ppo", "--entropy-coeff=-0.5"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "invalid ppo config: --entropy-coeff must be finite and non-negative, got -0.5"
        ),
        "{err}"
    );
    let out = bedding(&["train"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--algo mlp needs --data"));
}

#[test]
fn sigterm_during_ppo_training_checkpoints_and_resume_gives_the_uninterrupted_model() {
    let d = dir("sigterm");
    let config = cheap_config(&d);
    // Reference: 5 iterations of 4 rollouts straight through.
    let full = d.join("full.safetensors");
    train(&config, &full, "20", &[]);

    // The same run, stopped by SIGTERM once the first checkpoint exists, then resumed.
    let part = d.join("part.safetensors");
    let args = train_args(&config, &part, "20");
    let child = Command::new(env!("CARGO_BIN_EXE_bedding"))
        .args(&args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let ckpt = d.join("part.ckpt.json");
    let t0 = std::time::Instant::now();
    while !ckpt.exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(ckpt.exists(), "no checkpoint after 60 s");
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    if out.status.code() == Some(143) {
        assert!(
            err.contains("interrupted by SIGTERM") && err.contains("--resume"),
            "{err}"
        );
        assert!(!part.exists(), "an interrupted run writes no model");
    } else {
        // The run may have finished before the signal arrived; then it must have succeeded.
        assert!(out.status.success(), "{err}");
    }
    let mut resume = args.clone();
    resume.push("--resume".into());
    let done = Command::new(env!("CARGO_BIN_EXE_bedding"))
        .args(&resume)
        .output()
        .unwrap();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert_eq!(
        std::fs::read(&full).unwrap(),
        std::fs::read(&part).unwrap(),
        "resumed model differs"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
