//! MCAP replays: a short recording read back with the mcap crate and decoded as the official Foxglove message types,
//! and `bedding sim --mcap` end to end (including the size of the full-size demo replay).

use std::collections::BTreeMap;
use std::process::Command;

use foxglove::Decode;
use foxglove::messages::{FrameTransform, SceneUpdate};
use human::Target;
use serde_json::Value;
use task::{Action, PoseMode, Rollout, Scene, SceneSpec, TaskConfig};
use viz::replay::{
    BODY_POINTS_TOPIC, POSITION_GRID_M, Replay, SCENE_TOPIC, TF_TOPIC, control_step_ns,
    is_frame_step, point_state, record_rollout,
};

/// A tiny, fast task: a 12 x 16 blanket, 2 substeps, a short drop and a short schedule.
fn tiny_config() -> TaskConfig {
    let mut c = TaskConfig::default();
    c.grid.n_x = 12;
    c.grid.n_y = 16;
    c.physics.substeps = 2;
    c.blanket.drop_duration_s = 0.3;
    c.blanket.settle_max_s = 0.0;
    c.rollout.lift_height_m = 0.1;
    c.rollout.hold_steps = 5;
    c.rollout.settle_steps = 10;
    c
}

fn tiny_recording() -> (Scene, Rollout, Replay) {
    let spec = SceneSpec {
        target: Target::LowerLegs,
        pose: PoseMode::Nominal,
        vary_blanket: false,
        vary_body: false,
    };
    let scene = Scene::build(&tiny_config(), spec, 3).expect("the tiny scene builds");
    let action = Action::new([0.0, 0.5, 0.0, 0.2]).unwrap();
    let (rollout, replay) = record_rollout(&scene, &action).expect("records");
    (scene, rollout, replay)
}

/// One message, decoded as its Foxglove type.
struct Decoded {
    topic: String,
    log_time_ns: u64,
    message: Message,
}

enum Message {
    Transform(FrameTransform),
    Scene(SceneUpdate),
}

impl Decoded {
    fn scene(&self) -> &SceneUpdate {
        match &self.message {
            Message::Scene(s) => s,
            Message::Transform(_) => panic!("{} is not a scene update", self.topic),
        }
    }
}

fn decode(bytes: &[u8]) -> Vec<Decoded> {
    mcap::MessageStream::new(bytes)
        .expect("an MCAP file")
        .map(|m| {
            let m = m.expect("a readable message");
            let message = if m.channel.topic == TF_TOPIC {
                Message::Transform(FrameTransform::decode(&m.data[..]).expect("a FrameTransform"))
            } else {
                Message::Scene(SceneUpdate::decode(&m.data[..]).expect("a SceneUpdate"))
            };
            Decoded {
                topic: m.channel.topic.clone(),
                log_time_ns: m.log_time,
                message,
            }
        })
        .collect()
}

fn time_ns(t: &Option<foxglove::messages::Timestamp>) -> u64 {
    t.expect("a timestamp").total_nanos()
}

#[test]
fn a_short_replay_has_the_foxglove_channels_schemas_and_encodings() {
    let (_, _, replay) = tiny_recording();
    assert_eq!(&replay.mcap[..8], mcap::MAGIC);
    let summary = mcap::Summary::read(&replay.mcap)
        .unwrap()
        .expect("a summary section");
    let mut channels: Vec<(String, String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().expect("every channel has a schema");
            (
                c.topic.clone(),
                c.message_encoding.clone(),
                s.name.clone(),
                s.encoding.clone(),
            )
        })
        .collect();
    channels.sort();
    let expect = |t: &str, s: &str| {
        (
            t.to_string(),
            "protobuf".to_string(),
            s.to_string(),
            "protobuf".to_string(),
        )
    };
    assert_eq!(
        channels,
        vec![
            expect(BODY_POINTS_TOPIC, "foxglove.SceneUpdate"),
            expect(SCENE_TOPIC, "foxglove.SceneUpdate"),
            expect(TF_TOPIC, "foxglove.FrameTransform"),
        ]
    );
    // The chunks are zstd-compressed.
    assert!(!summary.chunk_indexes.is_empty());
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
    }
    let stats = summary.stats.expect("statistics");
    assert_eq!(
        stats.message_count as usize,
        2 * replay.frames + replay.body_point_updates
    );
}

#[test]
fn every_frame_has_one_transform_one_scene_and_at_most_one_body_point_update() {
    let (scene, rollout, replay) = tiny_recording();
    let messages = decode(&replay.mcap);
    let mut frames: BTreeMap<u64, Vec<&str>> = BTreeMap::new();
    for m in &messages {
        frames
            .entry(m.log_time_ns)
            .or_default()
            .push(m.topic.as_str());
    }
    assert_eq!(frames.len(), replay.frames);
    // The schedule: the settled state, every step crossing a 1/30 s boundary, and the last step.
    let dt = control_step_ns(scene.config.physics.control_step_s);
    let steps = rollout.steps.total();
    let crossing = (0..steps).filter(|&k| is_frame_step(k, dt)).count();
    let last_is_crossing = is_frame_step(steps - 1, dt);
    assert_eq!(replay.frames, 1 + crossing + usize::from(!last_is_crossing));
    let times: Vec<u64> = frames.keys().copied().collect();
    assert_eq!(times[0], 0);
    assert_eq!(*times.last().unwrap(), u64::from(steps) * dt);
    for w in times.windows(2) {
        assert!(
            w[1] - w[0] <= 40_000_000,
            "frames at most 40 ms apart at 10 ms steps: {w:?}"
        );
    }
    for (i, (t, topics)) in frames.iter().enumerate() {
        let count = |name: &str| topics.iter().filter(|&&x| x == name).count();
        assert_eq!(count(TF_TOPIC), 1, "frame at {t} ns");
        assert_eq!(count(SCENE_TOPIC), 1, "frame at {t} ns");
        assert!(count(BODY_POINTS_TOPIC) <= 1, "frame at {t} ns");
        if i == 0 {
            assert_eq!(
                count(BODY_POINTS_TOPIC),
                1,
                "the first frame shows the points"
            );
        }
        assert_eq!(
            topics[0], TF_TOPIC,
            "the transform comes first in each frame"
        );
    }
    let updates = messages
        .iter()
        .filter(|m| m.topic == BODY_POINTS_TOPIC)
        .count();
    assert_eq!(updates, replay.body_point_updates);
}

#[test]
fn every_message_is_stamped_with_its_log_time_and_has_the_expected_entities() {
    let (scene, _, replay) = tiny_recording();
    for m in decode(&replay.mcap) {
        if let Message::Transform(tf) = &m.message {
            assert_eq!(
                time_ns(&tf.timestamp),
                m.log_time_ns,
                "message time = log time"
            );
            assert_eq!(
                (tf.parent_frame_id.as_str(), tf.child_frame_id.as_str()),
                ("bed", "gripper")
            );
            continue;
        }
        let update = m.scene();
        for e in &update.entities {
            assert_eq!(time_ns(&e.timestamp), m.log_time_ns, "entity {}", e.id);
            assert!(
                e.lifetime.is_some(),
                "entity {} has a lifetime (zero: forever)",
                e.id
            );
        }
        let ids: Vec<&str> = update.entities.iter().map(|e| e.id.as_str()).collect();
        if m.topic == SCENE_TOPIC {
            for id in ["mattress", "blanket", "gripper", "label"] {
                assert!(ids.contains(&id), "{id} missing from {ids:?}");
            }
            let capsules = ids.iter().filter(|id| id.starts_with("body/")).count();
            assert_eq!(capsules, scene.body.capsules().len());
        } else {
            assert_eq!(ids, ["body_points"]);
            assert_eq!(
                update.entities[0].spheres.len(),
                scene.points.positions.len()
            );
        }
    }
}

#[test]
fn the_last_frame_shows_the_final_blanket_coverage_reward_and_f1() {
    let (scene, rollout, replay) = tiny_recording();
    let messages = decode(&replay.mcap);
    let last_scene = messages
        .iter()
        .rev()
        .find(|m| m.topic == SCENE_TOPIC)
        .unwrap()
        .scene();
    let entity = |update: &SceneUpdate, id: &str| {
        update.entities.iter().find(|e| e.id == id).unwrap().clone()
    };
    let blanket = entity(last_scene, "blanket");
    let mesh = &blanket.triangles[0];
    assert_eq!(mesh.points.len(), rollout.cloth.positions.len());
    for (p, v) in mesh.points.iter().zip(&rollout.cloth.positions) {
        for (got, want) in [(p.x, v.x), (p.y, v.y), (p.z, v.z)] {
            assert!(
                (got - f64::from(want)).abs() <= POSITION_GRID_M / 2.0 + 1e-9,
                "{p:?} vs {v}"
            );
        }
    }
    assert_eq!(mesh.indices.len(), 3 * scene.mesh.triangles().len());
    let alpha = mesh.color.unwrap().a;
    assert!(
        alpha > 0.0 && alpha < 1.0,
        "the blanket is semi-transparent"
    );
    let text = entity(last_scene, "label").texts[0].text.clone();
    assert!(
        text.contains(&format!("final reward {:.1}", rollout.reward.total)),
        "{text}"
    );
    assert!(
        text.contains(&format!("F1 {:.3}", rollout.metrics.f1)),
        "{text}"
    );
    assert!(text.contains("settle"), "{text}");
    let first_scene = messages
        .iter()
        .find(|m| m.topic == SCENE_TOPIC)
        .unwrap()
        .scene();
    assert!(
        entity(first_scene, "label").texts[0]
            .text
            .contains("drop (settled)")
    );

    // The latest body-point colours are the final coverage.
    let last_points = messages
        .iter()
        .rev()
        .find(|m| m.topic == BODY_POINTS_TOPIC)
        .unwrap()
        .scene();
    let spheres = &last_points.entities[0].spheres;
    for ((s, &class), &covered) in spheres.iter().zip(&scene.classes).zip(&rollout.covered) {
        let rgb = point_state(class, covered).colour_rgb8();
        let c = s.color.unwrap();
        let got = [c.r, c.g, c.b].map(|c| (c * 255.0).round() as u8);
        assert_eq!(got, rgb);
    }
}

#[test]
fn the_metadata_record_names_the_rollout_and_its_score() {
    let (_, rollout, replay) = tiny_recording();
    let summary = mcap::Summary::read(&replay.mcap).unwrap().unwrap();
    let index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == viz::replay::METADATA_NAME)
        .expect("a metadata record");
    let record = mcap::read::metadata(&replay.mcap, index).unwrap();
    assert_eq!(record.metadata["reward"], rollout.reward.total.to_string());
    assert_eq!(record.metadata["target"], "lower-legs");
}

#[test]
fn replays_are_deterministic_and_the_rollout_is_the_plain_one() {
    let (scene, rollout, replay) = tiny_recording();
    let plain = task::rollout(&scene, &rollout.action);
    assert_eq!(plain.cloth.positions, rollout.cloth.positions);
    assert_eq!(plain.reward, rollout.reward);
    let (_, again) = record_rollout(&scene, &rollout.action).unwrap();
    assert_eq!(again.mcap, replay.mcap);
}

#[test]
fn bedding_sim_writes_an_mcap_file() {
    let dir = std::env::temp_dir().join(format!("bedding-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("replay.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_bedding"))
        .args([
            "sim",
            "--action",
            "0,0.5,0,0.2",
            "--pose",
            "nominal",
            "--substeps",
            "2",
            "--json",
            "--mcap",
        ])
        .arg(&path)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let bytes = std::fs::read(&path).expect("the file exists");
    assert_eq!(&bytes[..8], b"\x89MCAP0\r\n", "MCAP magic");
    assert_eq!(
        &bytes[bytes.len() - 8..],
        b"\x89MCAP0\r\n",
        "a finished file ends with the magic too"
    );
    assert_eq!(report["replay"]["bytes"].as_u64(), Some(bytes.len() as u64));
    assert!(report["replay"]["frames"].as_u64().unwrap() > 10);
    // Atomic write: no temporary file is left beside it.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    std::fs::remove_dir_all(&dir).unwrap();

    let bad = Command::new(env!("CARGO_BIN_EXE_bedding"))
        .args([
            "sim",
            "--action",
            "0,0,0,0",
            "--mcap",
            "/nonexistent/dir/x.mcap",
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("does not exist"));
}

#[test]
fn the_full_size_demo_replay_is_at_most_three_megabytes() {
    let dir = std::env::temp_dir().join(format!("bedding-mcap-demo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("demo.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_bedding"))
        .args([
            "sim",
            "--action",
            "0,0.476,0,-0.514",
            "--target",
            "lower-legs",
            "--mcap",
        ])
        .arg(&path)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&path).unwrap();
    // 33.8 MB of uncompressed JSON before the protobuf messages and zstd chunks.
    assert!(bytes.len() <= 3_000_000, "{} bytes", bytes.len());
    let messages = decode(&bytes);
    // One transform and one scene per frame (95 frames), plus the body-point updates.
    assert!(messages.len() > 2 * 90, "{} messages", messages.len());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bedding_eval_writes_one_mcap_replay_per_recorded_episode() {
    let dir = std::env::temp_dir().join(format!("bedding-mcap-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("cheap.toml");
    std::fs::write(
        &config,
        "[physics]\nsubsteps = 2\n\n[grid]\nn_x = 20\nn_y = 27\n",
    )
    .unwrap();
    let path = dir.join("eval.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_bedding"))
        .args(["--json", "--config"])
        .arg(&config)
        .args([
            "eval",
            "--policy",
            "random",
            "--target",
            "legs",
            "--episodes",
            "3",
            "--mcap-episodes",
            "2",
            "--mcap",
        ])
        .arg(&path)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for k in 0..2 {
        let bytes = std::fs::read(dir.join(format!("eval-ep{k}.mcap")))
            .expect("one file per recorded episode");
        assert_eq!(&bytes[..8], b"\x89MCAP0\r\n", "MCAP magic");
        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("a summary section");
        let stats = summary.stats.expect("statistics");
        assert!(
            stats.message_count > 10,
            "episode {k}: {} messages",
            stats.message_count
        );
    }
    assert!(
        !dir.join("eval-ep2.mcap").exists(),
        "only the first two episodes are recorded"
    );
    // Asking for more recorded episodes than evaluated ones is a one-line error before any work.
    let bad = Command::new(env!("CARGO_BIN_EXE_bedding"))
        .args([
            "eval",
            "--policy",
            "random",
            "--episodes",
            "1",
            "--mcap-episodes",
            "2",
            "--mcap",
        ])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--mcap-episodes"));
    std::fs::remove_dir_all(&dir).unwrap();
}
