//! The opt-in action spaces end to end through the binary (docs/ACTIONS.md): a via-point collection records its
//! space and refuses to be resumed as another, trains a six-number model, and that model acts in its own space
//! only; a two-pulls PPO model acts in its own space only and its checkpoint resumes only there; `sim` reports
//! every pull of a two-pulls action and draws them.

use std::path::Path;

use bedding::dataset::read_complete;
use task::ActionSpace;

mod common;
use common::{bedding_with_config, fresh_dir, ok, png_size};

/// A coarse blanket and a small search, so the whole chain runs in seconds.
const FAST: &str = "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n\
                    [collect]\nmax_rollouts_per_pose = 8\npopulation = 4\n";

const OBS: &str = "0.08,0.25,3.09,-0.12,0.24,-2.99,0.28,-0.34,2.69,-0.3,-0.3,-2.7";

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn collect(dir: &Path, space: &str, resume: bool) -> std::process::Output {
    let mut args = vec![
        "--action-space",
        space,
        "collect",
        "--poses",
        "2",
        "--out",
        "c.jsonl",
        "--quiet",
    ];
    if resume {
        args.push("--resume");
    }
    bedding_with_config(dir, "fast.toml", &args)
}

#[test]
fn a_via_point_collection_trains_a_model_that_acts_only_in_its_space() {
    let dir = fresh_dir("spaces", "chain");
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    ok(&collect(&dir, "via-point", false));
    let c = read_complete(&dir.join("c.jsonl")).unwrap();
    assert_eq!(c.header.action_space, ActionSpace::ViaPoint);
    assert_eq!(c.records.len(), 16);
    assert!(c.records.iter().all(|r| r.action.len() == 6));

    let other = collect(&dir, "pull", true);
    assert_eq!(other.status.code(), Some(2));
    assert!(
        stderr(&other).contains("belongs to another collection plan (action_space differs)"),
        "{}",
        stderr(&other)
    );

    ok(&bedding_with_config(
        &dir,
        "fast.toml",
        &[
            "train",
            "--data",
            "c.jsonl",
            "--out",
            "m.safetensors",
            "--min-reward",
            "-100000",
            "--holdout",
            "0",
            "--epochs",
            "2",
        ],
    ));
    let act = |space: &str| {
        bedding_with_config(
            &dir,
            "fast.toml",
            &[
                "--json",
                "--action-space",
                space,
                "act",
                "--model",
                "m.safetensors",
                "--obs",
                OBS,
            ],
        )
    };
    let json: serde_json::Value = serde_json::from_str(&ok(&act("via-point"))).unwrap();
    assert_eq!(json["action"].as_array().unwrap().len(), 6);
    let refused = act("pull");
    assert_eq!(refused.status.code(), Some(2));
    assert_eq!(
        stderr(&refused).trim(),
        "error: m.safetensors: the model acts in action space via-point, not pull (--action-space)"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sim_reports_and_draws_both_pulls_of_a_two_pulls_action() {
    let dir = fresh_dir("spaces", "sim");
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    let out = ok(&bedding_with_config(
        &dir,
        "fast.toml",
        &[
            "--json",
            "--action-space",
            "two-pulls",
            "sim",
            "--action",
            "0,0.5,0,-0.5,0.3,-0.2,-0.6,0.7",
            "--png",
            "two.png",
        ],
    ));
    let json: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(json["action_space"], "two-pulls");
    let pulls = json["pulls"].as_array().unwrap();
    assert_eq!(pulls.len(), 2);
    assert_eq!(
        pulls[1]["release_m"][1].as_f64().unwrap() as f32,
        0.7 * 1.05
    );
    let (w, h) = png_size(&dir.join("two.png"));
    assert!(w > 0 && h > 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_two_pulls_ppo_model_acts_in_its_space_only_and_its_checkpoint_resumes_only_there() {
    let dir = fresh_dir("spaces", "ppo");
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    let train = |space: &str, rollouts: &str, resume: bool| {
        let mut args = vec![
            "--action-space",
            space,
            "train",
            "--algo",
            "ppo",
            "--target",
            "lower-legs",
            "--rollouts",
            rollouts,
            "--batch-rollouts",
            "2",
            "--ppo-epochs",
            "1",
            "--out",
            "p.safetensors",
        ];
        if resume {
            args.push("--resume");
        }
        bedding_with_config(&dir, "fast.toml", &args)
    };
    ok(&train("two-pulls", "2", false));
    let act = |space: &str| {
        bedding_with_config(
            &dir,
            "fast.toml",
            &[
                "--json",
                "--action-space",
                space,
                "act",
                "--model",
                "p.safetensors",
                "--obs",
                OBS,
            ],
        )
    };
    let json: serde_json::Value = serde_json::from_str(&ok(&act("two-pulls"))).unwrap();
    assert_eq!(json["action"].as_array().unwrap().len(), 8);
    assert_eq!(json["action_space"], "two-pulls");
    let refused = act("pull");
    assert_eq!(refused.status.code(), Some(2));
    assert_eq!(
        stderr(&refused).trim(),
        "error: p.safetensors: the model acts in action space two-pulls, not pull (--action-space)"
    );
    let resumed = train("via-point", "4", true);
    assert_eq!(resumed.status.code(), Some(2));
    assert_eq!(
        stderr(&resumed).trim(),
        "error: --resume: the checkpoint is for action space two-pulls, not via-point (--action-space)"
    );
    ok(&train("two-pulls", "4", true));
    std::fs::remove_dir_all(&dir).unwrap();
}
