//! `bedding sim`: one rollout with a reward breakdown, optionally as JSON and as a picture.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::ValueEnum;
use serde_json::json;
use task::{Action, Outcome, PoseMode, Rollout, Scene, SceneSpec, rollout};

use bedding::config::Config;
use bedding::pipeline::figures::rollout_picture_png as picture;
use bedding::pose_file::PoseFile;

/// Pose choice for `sim`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PoseArg {
    /// The nominal pose (no joint noise).
    Nominal,
    /// A random pose drawn from the seed.
    Random,
}

/// Flags of `bedding sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// The action gx,gy,rx,ry: grasp and release points in normalised bed units, each in [-1, 1]
    /// (x scales by 0.44 m, y by 1.05 m; head at y = -1). With --action-space via-point gx,gy,vx,vy,rx,ry, with
    /// two-pulls gx1,gy1,rx1,ry1,gx2,gy2,rx2,ry2.
    #[arg(long, allow_hyphen_values = true, value_name = "GX,GY,RX,RY")]
    pub action: String,
    /// Target body part: a name (lower-legs, right-lower-leg, left-arm, upper-body, lower-body, entire-body, ...),
    /// an alias (legs) or the reference's code 0-15.
    #[arg(long)]
    pub target: Option<String>,
    /// Nominal or seeded random pose.
    #[arg(long, value_enum, default_value_t = PoseArg::Random, conflicts_with = "pose_file")]
    pub pose: PoseArg,
    /// Build the scene of the person in this pose file (joint angles and body shape, docs/POSE.md) instead of a
    /// pose drawn from the seed; the blanket drop is still drawn from the seed.
    #[arg(long, value_name = "FILE")]
    pub pose_file: Option<PathBuf>,
    /// Write the person of the simulated scene (joint angles and body shape) to this new pose file.
    #[arg(long, value_name = "FILE")]
    pub write_pose: Option<PathBuf>,
    /// Randomise the blanket's drop pose (x +-2 cm, y -25..+5 cm, yaw +-45 deg).
    #[arg(long)]
    pub vary_blanket: bool,
    /// Randomise the body shape (height 1.60-1.85 m).
    #[arg(long, conflicts_with = "pose_file")]
    pub vary_body: bool,
    /// XPBD substeps per 10 ms control step (overrides physics.substeps).
    #[arg(long)]
    pub substeps: Option<u32>,
    /// With --json: add `points`, the per-body-point covered states after the drop and after the action (in the
    /// order of `bedding export`'s points), and their classes.
    #[arg(long)]
    pub points: bool,
    /// Write a before/after picture of the rollout to this PNG file.
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// Write a 3-D replay of the rollout (30 frames per simulated second) to this MCAP file for Foxglove.
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// The live view (`--live`, `--live-wait`).
    #[command(flatten)]
    pub live: super::live::LiveFlags,
}

/// Runs `bedding sim`.
pub fn run(mut config: Config, args: &SimArgs, json_output: bool) -> Result<ExitCode> {
    let action = Action::parse(config.rollout.action_space, &args.action)
        .map_err(|e| anyhow::anyhow!("--action: {e}"))?;
    if let Some(t) = &args.target {
        config.target = bedding::messages::parse_target(t)?;
    }
    if let Some(n) = args.substeps {
        config.physics.substeps = n;
    }
    config.validate()?;
    if let Some(path) = &args.png {
        // Fail before simulating, not after.
        bedding::io::check_parent_dir(path)?;
    }
    if let Some(path) = &args.mcap {
        bedding::io::check_parent_dir(path)?;
    }
    if let Some(path) = &args.write_pose {
        bedding::io::check_parent_dir(path)?;
        if path.symlink_metadata().is_ok() {
            anyhow::bail!(
                "--write-pose: {} exists; a pose file is never overwritten",
                path.display()
            );
        }
    }
    let person = args.pose_file.as_deref().map(PoseFile::read).transpose()?;
    let live = args.live.start()?;
    let spec = SceneSpec {
        target: config.target,
        pose: match args.pose {
            PoseArg::Nominal => PoseMode::Nominal,
            PoseArg::Random => PoseMode::Random,
        },
        vary_blanket: args.vary_blanket,
        vary_body: args.vary_body,
    };
    let t0 = Instant::now();
    let scene = match &person {
        Some(p) => p.scene(&config.task(), spec, config.seed)?,
        None => Scene::build(&config.task(), spec, config.seed)?,
    };
    if let Some(path) = &args.write_pose {
        PoseFile::of_scene(&scene).write_new(path)?;
    }
    let scene_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t1 = Instant::now();
    // With --mcap or --live the recorder runs the (identical) rollout and records it; rollout_ms then includes
    // the recording.
    let (result, replay) = match (&args.mcap, &live) {
        (_, Some(live)) => {
            let (r, replay) = viz::replay::record_rollout_live(&scene, &action, live)?;
            (r, args.mcap.is_some().then_some(replay))
        }
        (Some(_), None) => {
            let (r, replay) = viz::replay::record_rollout(&scene, &action)?;
            (r, Some(replay))
        }
        (None, None) => (rollout(&scene, &action), None),
    };
    let rollout_ms = t1.elapsed().as_secs_f64() * 1e3;
    if let (Some(path), Some(replay)) = (&args.mcap, &replay) {
        bedding::io::write_file(path, &replay.mcap)?;
    }

    if let Some(path) = &args.png {
        let png = picture(&scene, Some(&result)).context("rendering the picture")?;
        bedding::io::write_file(path, &png)?;
    }
    if json_output {
        let mut report = report_json(&scene, &result, scene_ms, rollout_ms);
        if args.points {
            report["points"] = points_json(&scene, &result);
        }
        if let Some(path) = &args.pose_file {
            report["pose"] = json!("file");
            report["pose_file"] = json!(path.display().to_string());
        }
        if let Some(replay) = &replay {
            report["replay"] = json!({
                "frames": replay.frames,
                "body_point_updates": replay.body_point_updates,
                "bytes": replay.mcap.len(),
                "duration_s": replay.duration_s,
            });
        }
        println!("{report}");
    } else {
        let mut text = report_text(&scene, &result, scene_ms, rollout_ms);
        if let Some(path) = &args.pose_file {
            text = text.replacen(
                "(random pose)",
                &format!("(pose file {})", path.display()),
                1,
            );
        }
        print!("{text}");
        if let (Some(path), Some(replay)) = (&args.mcap, &replay) {
            println!(
                "  replay   {} frames over {:.2} s, {:.1} MB -> {}",
                replay.frames,
                replay.duration_s,
                replay.mcap.len() as f64 / 1e6,
                path.display()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn outcome_json(outcome: &Outcome) -> (String, serde_json::Value) {
    match outcome {
        Outcome::Completed => (outcome.kind().as_str().into(), serde_json::Value::Null),
        Outcome::Diverged {
            step,
            phase,
            reason,
        } => (
            outcome.kind().as_str().into(),
            json!({ "step": step, "phase": phase, "reason": reason }),
        ),
    }
}

/// The JSON report: one object (field list in the README).
pub fn report_json(
    scene: &Scene,
    r: &Rollout,
    scene_ms: f64,
    rollout_ms: f64,
) -> serde_json::Value {
    let (outcome, diverged) = outcome_json(&r.outcome);
    let c = &r.counts;
    json!({
        "target": scene.spec.target,
        "seed": scene.seed,
        "pose": scene.spec.pose,
        "vary_blanket": scene.spec.vary_blanket,
        "vary_body": scene.spec.vary_body,
        "action": r.action.unit(),
        "action_space": r.action.space(),
        "pulls": r.pulls.iter().map(|p| json!({
            "grasp_m": p.grasp_m,
            "grasped_vertex_m": p.grasped_vertex_m,
            "via_m": p.via_m,
            "release_m": p.release_m,
            "clipped": p.clipped,
            "nearest_vertex_m": p.nearest_vertex_m,
        })).collect::<Vec<_>>(),
        "grasp_m": r.grasp_m,
        "grasped_vertex_m": r.grasped_vertex_m,
        "release_m": r.release_m,
        "reward": {
            "total": r.reward.total,
            "uncover_target": r.reward.uncover_target,
            "uncover_nontarget": r.reward.uncover_nontarget,
            "cover_head": r.reward.cover_head,
            "distance": r.reward.distance,
        },
        "counts": {
            "target_total": c.target_total,
            "target_uncovered": c.target_uncovered,
            "nontarget_total": c.nontarget_total,
            "nontarget_uncovered": c.nontarget_uncovered,
            "head_total": c.head_total,
            "head_covered": c.head_covered,
            "nontarget_pruned": c.nontarget_pruned,
            "head_pruned": c.head_pruned,
        },
        "tp": r.metrics.tp,
        "fp": r.metrics.fp,
        "fn": r.metrics.fn_,
        "f1": r.metrics.f1,
        "outcome": outcome,
        "diverged": diverged,
        "clipped": r.clipped,
        "nearest_vertex_m": r.nearest_vertex_m,
        "observation": scene.observation.0,
        "steps": { "lift": r.steps.lift, "move": r.steps.r#move, "hold": r.steps.hold, "settle": r.steps.settle },
        "substeps": scene.config.physics.substeps,
        "timing_ms": { "scene": scene_ms, "rollout": rollout_ms },
    })
}

/// Per body point: the class, and whether the blanket covers it after the drop and after the action.
pub fn points_json(scene: &Scene, r: &Rollout) -> serde_json::Value {
    json!({
        "classes": scene.classes,
        "covered_after_drop": scene.covered,
        "covered_final": r.covered,
    })
}

/// The short human-readable breakdown.
pub fn report_text(scene: &Scene, r: &Rollout, scene_ms: f64, rollout_ms: f64) -> String {
    let c = &r.counts;
    let m = &r.metrics;
    let pose = match scene.spec.pose {
        PoseMode::Nominal => "nominal pose",
        PoseMode::Random => "random pose",
    };
    let outcome = match &r.outcome {
        Outcome::Completed => r.outcome.kind().as_str().to_string(),
        Outcome::Diverged {
            step,
            phase,
            reason,
        } => format!("DIVERGED at step {step} ({phase:?}): {reason}"),
    };
    let mut s = String::new();
    s += &format!(
        "target {}   seed {} ({pose})   action {}\n",
        scene.spec.target, scene.seed, r.action
    );
    for (k, p) in r.pulls.iter().enumerate() {
        if r.pulls.len() > 1 {
            s += &format!("  pull {}\n", k + 1);
        }
        s += &format!(
            "  grasp    ({:+.3}, {:+.3}) m -> vertex ({:+.3}, {:+.3}) m, {:.1} cm away{}\n",
            p.grasp_m[0],
            p.grasp_m[1],
            p.grasped_vertex_m[0],
            p.grasped_vertex_m[1],
            p.nearest_vertex_m * 100.0,
            if p.clipped {
                "  [clipped: no vertex within 2.8 cm]"
            } else {
                ""
            }
        );
        if let Some(v) = p.via_m {
            s += &format!("  via      ({:+.3}, {:+.3}) m\n", v[0], v[1]);
        }
        s += &format!(
            "  release  ({:+.3}, {:+.3}) m, pull {:.2} m\n",
            p.release_m[0],
            p.release_m[1],
            p.path_length_m(p.grasped_vertex_m)
        );
    }
    s += &format!(
        "  reward   {:.1} = target {:+.1}, non-target {:+.1}, head {:+.1}, distance {:+.1}\n",
        r.reward.total,
        r.reward.uncover_target,
        r.reward.uncover_nontarget,
        r.reward.cover_head,
        r.reward.distance
    );
    s += &format!(
        "  points   target {}/{} uncovered; non-target {}/{} uncovered ({} pruned); head {}/{} covered ({} pruned)\n",
        c.target_uncovered,
        c.target_total,
        c.nontarget_uncovered,
        c.nontarget_total,
        c.nontarget_pruned,
        c.head_covered,
        c.head_total,
        c.head_pruned
    );
    s += &format!(
        "  F1       {:.3} (TP {}, FP {}, FN {})   outcome {outcome}\n",
        m.f1, m.tp, m.fp, m.fn_
    );
    s += &format!(
        "  steps    lift {}, move {}, hold {}, settle {} (x {} substeps)   time: scene {:.0} ms, rollout {:.0} ms\n",
        r.steps.lift,
        r.steps.r#move,
        r.steps.hold,
        r.steps.settle,
        scene.config.physics.substeps,
        scene_ms,
        rollout_ms
    );
    s
}
