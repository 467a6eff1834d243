//! MCAP replays: a short recording read back with the mcap crate and checked against the vendored Foxglove schemas,
//! and `bedding sim --mcap` end to end.

use std::collections::BTreeMap;
use std::process::Command;

use human::Target;
use serde_json::Value;
use task::{Action, PoseMode, Rollout, Scene, SceneSpec, TaskConfig};
use viz::replay::foxglove::{FRAME_TRANSFORM_JSON_SCHEMA, SCENE_UPDATE_JSON_SCHEMA};
use viz::replay::{
    BODY_POINTS_TOPIC, Replay, SCENE_TOPIC, TF_TOPIC, control_step_ns, is_frame_step, point_state,
    record_rollout,
};

/// The fields `foxglove.SceneEntity` requires (all of them).
const SCENE_ENTITY_FIELDS: [&str; 14] = [
    "timestamp",
    "frame_id",
    "id",
    "lifetime",
    "frame_locked",
    "metadata",
    "arrows",
    "cubes",
    "spheres",
    "cylinders",
    "lines",
    "triangles",
    "texts",
    "models",
];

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

/// A minimal JSON Schema checker for the subset the Foxglove schemas use: `type`, `properties`, `required`,
/// `items`, `minimum`, `maximum` and `oneOf` of `const`s. Stricter than JSON Schema in one way: a property the
/// schema does not define is an error (it would be a misspelt field).
fn check(schema: &Value, v: &Value, path: &str, errors: &mut Vec<String>) {
    if let Some(t) = schema.get("type").and_then(Value::as_str) {
        let ok = match t {
            "object" => v.is_object(),
            "array" => v.is_array(),
            "number" => v.is_number(),
            "integer" => v.is_i64() || v.is_u64(),
            "string" => v.is_string(),
            "boolean" => v.is_boolean(),
            other => {
                errors.push(format!("{path}: schema type {other} not handled"));
                true
            }
        };
        if !ok {
            errors.push(format!("{path}: expected {t}, got {v}"));
            return;
        }
    }
    if let Some(min) = schema.get("minimum").and_then(Value::as_f64)
        && v.as_f64().is_some_and(|x| x < min)
    {
        errors.push(format!("{path}: {v} < minimum {min}"));
    }
    if let Some(max) = schema.get("maximum").and_then(Value::as_f64)
        && v.as_f64().is_some_and(|x| x > max)
    {
        errors.push(format!("{path}: {v} > maximum {max}"));
    }
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array)
        && !options.iter().any(|o| o.get("const") == Some(v))
    {
        errors.push(format!("{path}: {v} is none of the allowed constants"));
    }
    if let (Some(obj), Some(props)) = (
        v.as_object(),
        schema.get("properties").and_then(Value::as_object),
    ) {
        for req in schema
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let key = req.as_str().unwrap();
            if !obj.contains_key(key) {
                errors.push(format!("{path}: required field {key} missing"));
            }
        }
        for (key, value) in obj {
            match props.get(key) {
                Some(sub) => check(sub, value, &format!("{path}.{key}"), errors),
                None => errors.push(format!("{path}: field {key} is not in the schema")),
            }
        }
    }
    if let (Some(items), Some(list)) = (schema.get("items"), v.as_array()) {
        for (i, item) in list.iter().enumerate() {
            check(items, item, &format!("{path}[{i}]"), errors);
        }
    }
}

fn violations(schema_text: &str, msg: &Value) -> Vec<String> {
    let schema: Value = serde_json::from_str(schema_text).unwrap();
    let mut errors = Vec::new();
    check(&schema, msg, "$", &mut errors);
    errors
}

/// One decoded message.
struct Decoded {
    topic: String,
    log_time_ns: u64,
    json: Value,
}

fn decode(bytes: &[u8]) -> Vec<Decoded> {
    mcap::MessageStream::new(bytes)
        .expect("an MCAP file")
        .map(|m| {
            let m = m.expect("a readable message");
            Decoded {
                topic: m.channel.topic.clone(),
                log_time_ns: m.log_time,
                json: serde_json::from_slice(&m.data).expect("every message is JSON"),
            }
        })
        .collect()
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
            "json".to_string(),
            s.to_string(),
            "jsonschema".to_string(),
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
    // The embedded schema text is the vendored schema.
    for s in summary.schemas.values() {
        let text = std::str::from_utf8(&s.data).unwrap();
        let vendored = if s.name == "foxglove.SceneUpdate" {
            SCENE_UPDATE_JSON_SCHEMA
        } else {
            FRAME_TRANSFORM_JSON_SCHEMA
        };
        assert_eq!(text, vendored, "{}", s.name);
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
fn every_message_has_every_field_foxglove_requires() {
    let (scene, _, replay) = tiny_recording();
    for m in decode(&replay.mcap) {
        let schema = if m.topic == TF_TOPIC {
            FRAME_TRANSFORM_JSON_SCHEMA
        } else {
            SCENE_UPDATE_JSON_SCHEMA
        };
        let errors = violations(schema, &m.json);
        assert!(
            errors.is_empty(),
            "{} at {} ns: {:?}",
            m.topic,
            m.log_time_ns,
            &errors[..errors.len().min(5)]
        );
        let time = if m.topic == TF_TOPIC {
            &m.json["timestamp"]
        } else {
            &m.json["entities"][0]["timestamp"]
        };
        let ns = time["sec"].as_u64().unwrap() * 1_000_000_000 + time["nsec"].as_u64().unwrap();
        assert_eq!(ns, m.log_time_ns, "message time = log time");
        if m.topic == TF_TOPIC {
            assert_eq!(
                (
                    m.json["parent_frame_id"].as_str(),
                    m.json["child_frame_id"].as_str()
                ),
                (Some("bed"), Some("gripper"))
            );
            continue;
        }
        for e in m.json["entities"].as_array().unwrap() {
            let obj = e.as_object().unwrap();
            for field in SCENE_ENTITY_FIELDS {
                assert!(obj.contains_key(field), "entity {} lacks {field}", e["id"]);
            }
            assert!(e["timestamp"]["sec"].is_u64() && e["timestamp"]["nsec"].is_u64());
            assert!(e["lifetime"]["sec"].is_i64() && e["lifetime"]["nsec"].is_u64());
        }
        let ids: Vec<&str> = m.json["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["id"].as_str().unwrap())
            .collect();
        if m.topic == SCENE_TOPIC {
            for id in ["mattress", "blanket", "gripper", "label"] {
                assert!(ids.contains(&id), "{id} missing from {ids:?}");
            }
            let capsules = ids.iter().filter(|id| id.starts_with("body/")).count();
            assert_eq!(capsules, scene.body.capsules().len());
        } else {
            assert_eq!(ids, ["body_points"]);
            assert_eq!(
                m.json["entities"][0]["spheres"].as_array().unwrap().len(),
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
        .unwrap();
    let entity = |id: &str| {
        last_scene.json["entities"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["id"] == id)
            .unwrap()
            .clone()
    };
    let blanket = entity("blanket");
    let mesh = &blanket["triangles"][0];
    let points = mesh["points"].as_array().unwrap();
    assert_eq!(points.len(), rollout.cloth.positions.len());
    for (p, v) in points.iter().zip(&rollout.cloth.positions) {
        for (axis, want) in [("x", v.x), ("y", v.y), ("z", v.z)] {
            assert!(
                (p[axis].as_f64().unwrap() - f64::from(want)).abs() < 1e-4,
                "{p} vs {v}"
            );
        }
    }
    assert_eq!(
        mesh["indices"].as_array().unwrap().len(),
        3 * scene.mesh.triangles().len()
    );
    let alpha = mesh["color"]["a"].as_f64().unwrap();
    assert!(
        alpha > 0.0 && alpha < 1.0,
        "the blanket is semi-transparent"
    );
    let text = entity("label")["texts"][0]["text"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        text.contains(&format!("final reward {:.1}", rollout.reward.total)),
        "{text}"
    );
    assert!(
        text.contains(&format!("F1 {:.3}", rollout.metrics.f1)),
        "{text}"
    );
    assert!(text.contains("settle"), "{text}");
    let first_scene = messages.iter().find(|m| m.topic == SCENE_TOPIC).unwrap();
    assert!(first_scene.json.to_string().contains("drop (settled)"));

    // The latest body-point colours are the final coverage.
    let last_points = messages
        .iter()
        .rev()
        .find(|m| m.topic == BODY_POINTS_TOPIC)
        .unwrap();
    let spheres = last_points.json["entities"][0]["spheres"]
        .as_array()
        .unwrap();
    for ((s, &class), &covered) in spheres.iter().zip(&scene.classes).zip(&rollout.covered) {
        let rgb = point_state(class, covered).colour_rgb8();
        let got = [&s["color"]["r"], &s["color"]["g"], &s["color"]["b"]]
            .map(|c| (c.as_f64().unwrap() * 255.0).round() as u8);
        assert_eq!(got, rgb);
    }
}

#[test]
fn the_checker_rejects_an_entity_without_models_and_a_misspelt_field() {
    let (_, _, replay) = tiny_recording();
    let m = decode(&replay.mcap)
        .into_iter()
        .find(|m| m.topic == SCENE_TOPIC)
        .unwrap();
    let mut broken = m.json.clone();
    broken["entities"][0]
        .as_object_mut()
        .unwrap()
        .remove("models");
    assert!(
        violations(SCENE_UPDATE_JSON_SCHEMA, &broken)
            .iter()
            .any(|e| e.contains("models"))
    );
    let mut misspelt = m.json.clone();
    misspelt["entities"][0]["colour"] = Value::Bool(true);
    assert!(!violations(SCENE_UPDATE_JSON_SCHEMA, &misspelt).is_empty());
    let mut bad_time = m.json;
    bad_time["entities"][0]["timestamp"]["nsec"] = Value::from(1_000_000_000u64);
    assert!(!violations(SCENE_UPDATE_JSON_SCHEMA, &bad_time).is_empty());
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
