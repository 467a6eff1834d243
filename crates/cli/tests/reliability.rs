//! Reliability of the `bedding` binary, proven through the real executable:
//!
//! - every bad input of issue 7 is a one-line error with exit code 2 and leaves the working directory exactly as
//!   it was (no new, half-written or modified file); the table of cases and their exact messages is
//!   docs/RELIABILITY.md, which this test renders and compares (`UPDATE_RELIABILITY=1` rewrites it);
//! - a deliberately unstable configuration makes `sim --json` report a diverged outcome with its step and a finite
//!   reward;
//! - collect killed with SIGKILL at 10 seeded moments and resumed each time ends byte-identical to an
//!   uninterrupted run;
//! - data-file lines and config TOML hold under random and mutated bytes (proptest through the binary's parsers).

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use bedding::collect::Limit;
use bedding::dataset::{COLLECT_FORMAT, COLLECT_FORMAT_VERSION, Header, RolloutRecord};
use human::Target;
use rand::{RngExt, SeedableRng};
use task::{Counts, Reward};

mod common;

/// A valid observation (metres and radians in the bed frame).
const OBS: &str = "0.08,0.25,3.09,-0.12,0.24,-2.99,0.28,-0.34,2.69,-0.3,-0.3,-2.7";

/// A coarse, fast configuration for the runs that really simulate.
const FAST: &str =
    "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n[collect]\nmax_rollouts_per_pose = 16\n";

/// A fresh empty directory for one test or case.
fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bedding-rel-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn bedding(dir: &Path, args: &[String]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bedding"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Every file under `dir` with its bytes, sorted by path.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                out.insert(path.strip_prefix(dir).unwrap().to_path_buf(), bytes);
            }
        }
    }
    out
}

// ---------------------------------------------------------------- fixtures

/// A collection header of the fast plan shape, for `target`.
fn header(target: Target) -> Header {
    Header {
        format: COLLECT_FORMAT.into(),
        format_version: COLLECT_FORMAT_VERSION,
        bedding_version: env!("CARGO_PKG_VERSION").into(),
        target,
        seed: 1,
        limit: Limit::Poses(2),
        shard: [0, 1],
        vary_blanket: false,
        vary_body: false,
        action_space: task::ActionSpace::Pull,
        warm_start: None,
        config_hash: "0000000000000000".into(),
        config: serde_json::json!({}),
    }
}

/// One well-formed record of pose `pose`.
fn record(pose: u64, candidate: u32) -> RolloutRecord {
    RolloutRecord {
        pose,
        pose_seed: pose * 7,
        generation: 0,
        candidate,
        evaluation: candidate,
        observation: [
            0.1, 0.2, 2.9, -0.1, 0.2, -2.9, 0.3, -0.3, 2.7, -0.3, -0.3, -2.7,
        ],
        action: vec![0.1, 0.2, -0.1, -0.2],
        reward: Reward {
            total: 95.0,
            ..Reward::default()
        },
        counts: Counts::default(),
        f1: 0.5,
        outcome: task::OutcomeKind::Completed,
        diverged_step: None,
        clipped: false,
    }
}

fn json_line<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap() + "\n"
}

/// A collection file: `header`, then records of poses 0 and 1 (two each).
fn data_text(header: &Header) -> String {
    let mut text = json_line(header);
    for p in 0..2 {
        for c in 0..2 {
            text += &json_line(&record(p, c));
        }
    }
    text
}

/// The bytes of a valid model file with seeded weights, for target left-arm.
fn model_bytes() -> Vec<u8> {
    common::random_model(Target::LeftArm, 2).to_bytes().unwrap()
}

/// The bytes of an untrained PPO model (seed 1, tuned preset) acting in the via-point space, for target left-arm.
fn via_point_ppo_model_bytes() -> Vec<u8> {
    use policy::ppo::{Ppo, PpoConfig, Preset};
    let run = Ppo::new(PpoConfig::preset(Preset::Tuned), 1, 6).unwrap();
    bedding::ppo_model::PpoModel::from_run(
        &run,
        Target::LeftArm,
        task::ActionSpace::ViaPoint,
        Some(Preset::Tuned),
    )
    .unwrap()
    .to_bytes()
    .unwrap()
}

/// Splits a safetensors file into its JSON header and its data section.
fn split_safetensors(bytes: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    (header, bytes[8 + n..].to_vec())
}

/// Joins a JSON header (padded to 8 bytes with spaces, as safetensors writes it) and a data section.
fn join_safetensors(header: &serde_json::Value, data: &[u8]) -> Vec<u8> {
    let mut text = serde_json::to_string(header).unwrap();
    while !text.len().is_multiple_of(8) {
        text.push(' ');
    }
    let mut out = (text.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(text.as_bytes());
    out.extend_from_slice(data);
    out
}

/// The name of the first rank-2 tensor (a weight matrix) and its shape.
fn first_matrix(header: &serde_json::Value) -> (String, Vec<u64>) {
    let (name, info) = header
        .as_object()
        .unwrap()
        .iter()
        .find(|(k, v)| k.as_str() != "__metadata__" && v["shape"].as_array().unwrap().len() == 2)
        .unwrap();
    let shape = info["shape"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d.as_u64().unwrap())
        .collect();
    (name.clone(), shape)
}

/// A model file whose first weight matrix is stored transposed (same size, wrong shape).
fn model_wrong_shape() -> Vec<u8> {
    let (mut header, data) = split_safetensors(&model_bytes());
    let (name, shape) = first_matrix(&header);
    header[&name]["shape"] = serde_json::json!([shape[1], shape[0]]);
    join_safetensors(&header, &data)
}

/// A model file whose first weight matrix starts with a NaN.
fn model_nan_weight() -> Vec<u8> {
    let (header, mut data) = split_safetensors(&model_bytes());
    let (name, _) = first_matrix(&header);
    let start = header[&name]["data_offsets"][0].as_u64().unwrap() as usize;
    data[start..start + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    join_safetensors(&header, &data)
}

/// A model file whose bedding metadata claims another format version.
fn model_other_version() -> Vec<u8> {
    let (mut header, data) = split_safetensors(&model_bytes());
    let key = bedding::model_codec::METADATA_KEY;
    let mut meta: serde_json::Value =
        serde_json::from_str(header["__metadata__"][key].as_str().unwrap()).unwrap();
    meta["format_version"] = serde_json::json!(7);
    header["__metadata__"][key] = serde_json::Value::String(meta.to_string());
    join_safetensors(&header, &data)
}

/// A valid pose file: the person of seed 1.
fn pose_text() -> String {
    bedding::pose_file::PoseFile::drawn(
        &task::TaskConfig::default(),
        task::SceneSpec::new(Target::LowerLegs),
        1,
    )
    .to_json()
}

// ---------------------------------------------------------------- the bad-input cases

/// One bad input: the files it needs, the command line, and the exact one-line message expected.
struct Case {
    /// What kind of input is bad.
    input: &'static str,
    /// What is wrong with it.
    what: &'static str,
    /// Files written into the case's directory before the run.
    files: Vec<(&'static str, Vec<u8>)>,
    /// Hold an exclusive lock on this file during the run (a collect that is still running).
    locked: Option<&'static str>,
    /// Arguments after `bedding`, run in the case's directory.
    args: Vec<String>,
}

fn args(s: &[&str]) -> Vec<String> {
    s.iter().map(|a| a.to_string()).collect()
}

fn sim(action: &str) -> Vec<String> {
    args(&["sim", "--action", action])
}

fn act(obs: &str) -> Vec<String> {
    args(&["act", "--model", "m.safetensors", "--obs", obs])
}

fn sim_with_config(toml: &str) -> (Vec<(&'static str, Vec<u8>)>, Vec<String>) {
    (
        vec![("bad.toml", toml.as_bytes().to_vec())],
        args(&["--config", "bad.toml", "sim", "--action", "0,0,0,0"]),
    )
}

fn case(
    input: &'static str,
    what: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    args: Vec<String>,
) -> Case {
    Case {
        input,
        what,
        files,
        locked: None,
        args,
    }
}

fn cases() -> Vec<Case> {
    let model = || vec![("m.safetensors", model_bytes())];
    let data = |text: String| vec![("d.jsonl", text.into_bytes())];
    let legs = header(Target::LowerLegs);
    let good = data_text(&legs);
    let mut other_version = legs.clone();
    other_version.format_version = 2;
    let mut other_format = legs.clone();
    other_format.format = "something-else".into();
    let garbage_middle = {
        let mut lines: Vec<&str> = good.lines().collect();
        lines[2] = "{\"pose\": oops}";
        lines.join("\n") + "\n"
    };
    let newer_record = {
        let mut v = serde_json::to_value(record(0, 0)).unwrap();
        v["grip_force_n"] = serde_json::json!(3.0);
        json_line(&legs) + &v.to_string() + "\n" + &json_line(&record(0, 1))
    };
    let collect_resume = args(&[
        "--config",
        "fast.toml",
        "collect",
        "--poses",
        "2",
        "--out",
        "d.jsonl",
        "--resume",
        "--quiet",
    ]);
    let fast = ("fast.toml", FAST.as_bytes().to_vec());
    let mut out = vec![
        // Actions.
        case("action", "three numbers", vec![], sim("0.1,0.2,0.3")),
        case("action", "five numbers", vec![], sim("0,0,0,0,0")),
        case("action", "NaN", vec![], sim("0,NaN,0,0")),
        case("action", "infinite", vec![], sim("0,0,inf,0")),
        case("action", "out of [-1, 1]", vec![], sim("0,0,0,1.5")),
        case("action", "text", vec![], sim("left,0,0,0")),
        case("action", "empty", vec![], sim("")),
        // Observations.
        case(
            "observation",
            "eleven numbers",
            model(),
            act("1,2,3,4,5,6,7,8,9,10,11"),
        ),
        case(
            "observation",
            "NaN",
            model(),
            act(&OBS.replacen("3.09", "NaN", 1)),
        ),
        case(
            "observation",
            "infinite",
            model(),
            act(&OBS.replacen("0.28", "-inf", 1)),
        ),
        case(
            "observation",
            "knee far outside the bed",
            model(),
            act(&OBS.replacen("0.08", "5", 1)),
        ),
        case(
            "observation",
            "text",
            model(),
            act(&OBS.replacen("0.25", "knee", 1)),
        ),
        // Targets.
        case(
            "target",
            "unknown name",
            vec![],
            args(&["sim", "--action", "0,0,0,0", "--target", "elbows"]),
        ),
        case(
            "target",
            "code out of range",
            vec![],
            args(&["sim", "--action", "0,0,0,0", "--target", "16"]),
        ),
        case(
            "target",
            "unknown name (collect)",
            vec![],
            args(&[
                "collect", "--target", "tail", "--poses", "1", "--out", "c.jsonl",
            ]),
        ),
    ];
    // Config files.
    for (what, toml) in [
        ("unknown key", "[physics]\nsubstep = 3\n"),
        ("unknown section", "[physic]\nsubsteps = 3\n"),
        ("wrong type", "[physics]\nsubsteps = \"three\"\n"),
        ("zero substeps", "[physics]\nsubsteps = 0\n"),
        ("negative substeps", "[physics]\nsubsteps = -2\n"),
        ("too many substeps", "[physics]\nsubsteps = 100000\n"),
        ("zero time step", "[physics]\ncontrol_step_s = 0.0\n"),
        ("negative time step", "[physics]\ncontrol_step_s = -0.01\n"),
        ("NaN time step", "[physics]\ncontrol_step_s = nan\n"),
        ("absurd resolution", "[grid]\nn_x = 100000\nn_y = 100000\n"),
        ("not TOML", "this is not toml\n"),
    ] {
        let (files, a) = sim_with_config(toml);
        out.push(case("config", what, files, a));
    }
    out.push(case(
        "config",
        "missing file",
        vec![],
        args(&["--config", "nope.toml", "sim", "--action", "0,0,0,0"]),
    ));
    out.push(case(
        "config",
        "absurd CMA-ES population",
        vec![("bad.toml", b"[collect]\npopulation = 4000000000\n".to_vec())],
        args(&[
            "--config", "bad.toml", "collect", "--poses", "1", "--out", "c.jsonl",
        ]),
    ));
    out.push(case(
        "budget",
        "zero poses",
        vec![],
        args(&["collect", "--poses", "0", "--out", "c.jsonl"]),
    ));
    out.push(case(
        "budget",
        "rollouts below one generation",
        vec![],
        args(&["collect", "--rollouts", "3", "--out", "c.jsonl"]),
    ));
    out.push(case(
        "budget",
        "zero eval episodes",
        vec![],
        args(&["eval", "--policy", "random", "--episodes", "0"]),
    ));
    // Data files for train.
    let train = args(&[
        "train",
        "--data",
        "d.jsonl",
        "--out",
        "m.safetensors",
        "--epochs",
        "1",
    ]);
    out.push(case(
        "data (train)",
        "empty file",
        data(String::new()),
        train.clone(),
    ));
    out.push(case(
        "data (train)",
        "truncated last line",
        data(good[..good.len() - 20].to_string()),
        train.clone(),
    ));
    out.push(case(
        "data (train)",
        "garbage line",
        data(garbage_middle.clone()),
        train.clone(),
    ));
    out.push(case(
        "data (train)",
        "not a collection file",
        data("hello\nworld\n".into()),
        train.clone(),
    ));
    out.push(case(
        "data (train)",
        "another format version",
        data(data_text(&other_version)),
        train.clone(),
    ));
    out.push(case(
        "data (train)",
        "another format",
        data(data_text(&other_format)),
        train.clone(),
    ));
    out.push(case(
        "data (train)",
        "a newer version's record",
        data(newer_record),
        train.clone(),
    ));
    out.push(case("data (train)", "missing file", vec![], train.clone()));
    // Several data files (a conditioned model): one per target, no file twice, one action space, and --out.
    let mut legs_other_seed = legs.clone();
    legs_other_seed.seed = 2;
    let mut via = header(Target::LeftArm);
    via.action_space = task::ActionSpace::ViaPoint;
    let two = |a: String, b: String| vec![("d.jsonl", a.into_bytes()), ("e.jsonl", b.into_bytes())];
    let train_two = args(&[
        "train",
        "--data",
        "d.jsonl",
        "--data",
        "e.jsonl",
        "--out",
        "m.safetensors",
        "--epochs",
        "1",
    ]);
    out.push(case(
        "data (train, several)",
        "two files of one target",
        two(good.clone(), data_text(&legs_other_seed)),
        train_two.clone(),
    ));
    out.push(case(
        "data (train, several)",
        "two files in different action spaces",
        two(good.clone(), {
            let mut text = json_line(&via);
            for p in 0..2 {
                let mut r = record(p, 0);
                r.action = vec![0.1, 0.2, -0.1, -0.2, 0.0, 0.3];
                text += &json_line(&r);
            }
            text
        }),
        train_two.clone(),
    ));
    out.push(case(
        "data (train, several)",
        "the same collection twice",
        two(good.clone(), good.clone()),
        train_two.clone(),
    ));
    out.push(case(
        "data (train, several)",
        "one file given twice",
        data(good.clone()),
        args(&[
            "train",
            "--data",
            "d.jsonl",
            "--data",
            "d.jsonl",
            "--out",
            "m.safetensors",
        ]),
    ));
    out.push(case(
        "data (train, several)",
        "several files without --out",
        two(good.clone(), data_text(&header(Target::LeftArm))),
        args(&["train", "--data", "d.jsonl", "--data", "e.jsonl"]),
    ));
    // Data files for merge.
    let mut a = legs.clone();
    a.shard = [0, 2];
    let mut b = header(Target::LeftArm);
    b.shard = [1, 2];
    out.push(case(
        "data (merge)",
        "another target's shard",
        vec![
            ("a.jsonl", json_line(&a).into_bytes()),
            ("b.jsonl", json_line(&b).into_bytes()),
        ],
        args(&["merge", "all.jsonl", "a.jsonl", "b.jsonl"]),
    ));
    out.push(case(
        "data (merge)",
        "truncated last line",
        vec![("a.jsonl", good.as_bytes()[..good.len() - 3].to_vec())],
        args(&["merge", "all.jsonl", "a.jsonl"]),
    ));
    // Data files for collect --resume.
    out.push(case(
        "data (collect --resume)",
        "another target's file",
        vec![
            fast.clone(),
            ("d.jsonl", data_text(&header(Target::LeftArm)).into_bytes()),
        ],
        collect_resume.clone(),
    ));
    out.push(case(
        "data (collect --resume)",
        "another version's file",
        vec![
            fast.clone(),
            ("d.jsonl", data_text(&other_version).into_bytes()),
        ],
        collect_resume.clone(),
    ));
    out.push(case(
        "data (collect --resume)",
        "garbage line",
        vec![fast.clone(), ("d.jsonl", garbage_middle.into_bytes())],
        collect_resume.clone(),
    ));
    // Model files.
    let act_with = |bytes: Vec<u8>| (vec![("m.safetensors", bytes)], act(OBS));
    for (what, bytes) in [
        ("truncated", model_bytes()[..100].to_vec()),
        ("empty", Vec::new()),
        (
            "not safetensors",
            b"this is a text file, not a model\n".to_vec(),
        ),
        ("wrong tensor shape", model_wrong_shape()),
        ("non-finite weight", model_nan_weight()),
        ("another format version", model_other_version()),
    ] {
        let (files, a) = act_with(bytes);
        out.push(case("model", what, files, a));
    }
    out.push(case(
        "model",
        "another target's model",
        model(),
        args(&[
            "act",
            "--model",
            "m.safetensors",
            "--obs",
            OBS,
            "--target",
            "legs",
        ]),
    ));
    out.push(case(
        "model",
        "missing file",
        vec![],
        args(&["eval", "--model", "none.safetensors"]),
    ));
    // A target-conditioned model (trained on left-arm and lower-legs) needs a --target it was trained on.
    let conditioned = || {
        vec![(
            "c.safetensors",
            common::random_conditioned_model(&[Target::LeftArm, Target::LowerLegs], 2)
                .to_bytes()
                .unwrap(),
        )]
    };
    out.push(case(
        "model",
        "conditioned model without --target (act)",
        conditioned(),
        args(&["act", "--model", "c.safetensors", "--obs", OBS]),
    ));
    out.push(case(
        "model",
        "conditioned model without --target (eval)",
        conditioned(),
        args(&["eval", "--model", "c.safetensors", "--episodes", "1"]),
    ));
    out.push(case(
        "model",
        "conditioned model, a target it was not trained on",
        conditioned(),
        args(&[
            "eval",
            "--model",
            "c.safetensors",
            "--target",
            "upper-body",
            "--episodes",
            "1",
        ]),
    ));
    out.push(case(
        "model",
        "conditioned model in an ensemble",
        [conditioned(), model()].concat(),
        args(&[
            "eval",
            "--model",
            "c.safetensors",
            "--model",
            "m.safetensors",
            "--target",
            "left-arm",
            "--episodes",
            "1",
        ]),
    ));
    // Output paths.
    out.push(case(
        "output path",
        "sim --png in a missing directory",
        vec![],
        args(&["sim", "--action", "0,0,0,0", "--png", "no/such/dir/a.png"]),
    ));
    out.push(case(
        "output path",
        "train --out in a missing directory",
        data(good.clone()),
        args(&[
            "train",
            "--data",
            "d.jsonl",
            "--out",
            "no/dir/m.safetensors",
        ]),
    ));
    out.push(case(
        "output path",
        "train --out over its data",
        data(good.clone()),
        args(&["train", "--data", "d.jsonl", "--out", "d.jsonl"]),
    ));
    out.push(case(
        "output path",
        "collect --out in a missing directory",
        vec![],
        args(&["collect", "--poses", "1", "--out", "no/dir/c.jsonl"]),
    ));
    out.push(case(
        "output path",
        "collect over an existing file",
        data(good.clone()),
        args(&["collect", "--poses", "1", "--out", "d.jsonl"]),
    ));
    out.push(case(
        "output path",
        "merge over an existing file",
        data(good.clone()),
        args(&["merge", "d.jsonl", "d.jsonl"]),
    ));
    // A blanket drop that diverges (the solver's speed limit below the free-fall speed) is a configuration error.
    out.push(case(
        "divergence",
        "the blanket drop diverges (eval)",
        vec![(
            "bad.toml",
            b"[grid]\nn_x = 20\nn_y = 27\n[cloth]\nmax_speed_m_s = 0.5\n".to_vec(),
        )],
        args(&[
            "--config",
            "bad.toml",
            "eval",
            "--policy",
            "random",
            "--episodes",
            "1",
        ]),
    ));
    // Pose files (docs/POSE.md).
    let pose_with = |edit: &dyn Fn(&mut serde_json::Value)| -> Vec<(&'static str, Vec<u8>)> {
        let mut v: serde_json::Value = serde_json::from_str(&pose_text()).unwrap();
        edit(&mut v);
        vec![("p.json", v.to_string().into_bytes())]
    };
    let sim_pose = args(&["sim", "--action", "0,0,0,0", "--pose-file", "p.json"]);
    out.push(case(
        "pose file",
        "missing file",
        vec![],
        args(&["sim", "--action", "0,0,0,0", "--pose-file", "nope.json"]),
    ));
    out.push(case(
        "pose file",
        "not JSON",
        vec![("p.json", b"joint angles: 0.1\n".to_vec())],
        sim_pose.clone(),
    ));
    out.push(case(
        "pose file",
        "another format",
        pose_with(&|v| v["format"] = serde_json::json!("bedding-mlp")),
        sim_pose.clone(),
    ));
    out.push(case(
        "pose file",
        "another format version",
        pose_with(&|v| v["format_version"] = serde_json::json!(2)),
        sim_pose.clone(),
    ));
    out.push(case(
        "pose file",
        "a joint missing",
        pose_with(&|v| {
            v["joint_angles_rad"]
                .as_object_mut()
                .unwrap()
                .remove("left_knee");
        }),
        sim_pose.clone(),
    ));
    out.push(case(
        "pose file",
        "an unknown joint",
        pose_with(&|v| v["joint_angles_rad"]["tail"] = serde_json::json!(0.0)),
        sim_pose.clone(),
    ));
    out.push(case(
        "pose file",
        "an angle outside its joint's limits (act)",
        [
            pose_with(&|v| v["joint_angles_rad"]["right_elbow"] = serde_json::json!(1.0)),
            model(),
        ]
        .concat(),
        args(&["act", "--model", "m.safetensors", "--pose-file", "p.json"]),
    ));
    out.push(case(
        "pose file",
        "an angle that is text (plan)",
        pose_with(&|v| v["joint_angles_rad"]["waist_y"] = serde_json::json!("bent")),
        args(&["plan", "--pose-file", "p.json"]),
    ));
    out.push(case(
        "pose file",
        "height out of range",
        pose_with(&|v| v["body_shape"]["height_m"] = serde_json::json!(1.2)),
        sim_pose.clone(),
    ));
    out.push(case(
        "pose file",
        "body shape missing",
        pose_with(&|v| {
            v.as_object_mut().unwrap().remove("body_shape");
        }),
        sim_pose.clone(),
    ));
    out.push(case(
        "pose file",
        "sim --write-pose over an existing file",
        pose_with(&|_| {}),
        args(&["sim", "--action", "0,0,0,0", "--write-pose", "p.json"]),
    ));
    // Planner budgets.
    out.push(case(
        "budget",
        "zero plan rollouts",
        vec![],
        args(&["plan", "--rollouts", "0"]),
    ));
    out.push(case(
        "budget",
        "negative plan seconds",
        vec![],
        args(&["plan", "--seconds=-1"]),
    ));
    out.push(case(
        "budget",
        "zero plan rollouts (eval)",
        vec![],
        args(&["eval", "--policy", "plan", "--plan-rollouts", "0"]),
    ));
    out.push(case(
        "budget",
        "plan population below 3 (eval)",
        vec![],
        args(&["eval", "--policy", "plan", "--plan-population", "2"]),
    ));
    // Two collects.
    let mut locked = case(
        "lock",
        "a second collect on a file in use",
        vec![fast, ("d.jsonl", json_line(&legs).into_bytes())],
        collect_resume,
    );
    locked.locked = Some("d.jsonl");
    out.push(locked);
    // Action spaces (docs/ACTIONS.md).
    out.push(case(
        "action space",
        "unknown name",
        vec![],
        args(&["sim", "--action-space", "spiral", "--action", "0,0,0,0"]),
    ));
    out.push(case(
        "action space",
        "four numbers for via-point",
        vec![],
        args(&["sim", "--action-space", "via-point", "--action", "0,0,0,0"]),
    ));
    out.push(case(
        "action space",
        "a pull model asked for two pulls (act)",
        model(),
        args(&[
            "act",
            "--model",
            "m.safetensors",
            "--obs",
            OBS,
            "--action-space",
            "two-pulls",
        ]),
    ));
    out.push(case(
        "action space",
        "a pull model asked for a via point (eval)",
        model(),
        args(&[
            "eval",
            "--model",
            "m.safetensors",
            "--action-space",
            "via-point",
        ]),
    ));
    out.push(case(
        "action space",
        "a via-point PPO model asked for a pull (act)",
        vec![("m.safetensors", via_point_ppo_model_bytes())],
        act(OBS),
    ));
    // Warm-started collection (bedding::collect, "Warm start"): nothing is written when it is refused.
    out.push(case(
        "warm start",
        "a model of another target",
        model(),
        args(&[
            "collect",
            "--target",
            "lower-legs",
            "--poses",
            "1",
            "--out",
            "w.jsonl",
            "--warm-start",
            "m.safetensors",
        ]),
    ));
    out.push(case(
        "warm start",
        "with shards",
        model(),
        args(&[
            "collect",
            "--target",
            "left-arm",
            "--poses",
            "2",
            "--shard",
            "0/2",
            "--out",
            "w.jsonl",
            "--warm-start",
            "m.safetensors",
        ]),
    ));
    out.push(case(
        "warm start",
        "a missing model file",
        vec![],
        args(&[
            "collect",
            "--target",
            "left-arm",
            "--poses",
            "1",
            "--out",
            "w.jsonl",
            "--warm-start",
            "absent.safetensors",
        ]),
    ));
    out
}

/// What the binary did on one case.
struct Observed {
    code: Option<i32>,
    stderr: String,
    stdout_empty: bool,
    unchanged: bool,
}

fn run_case(index: usize, c: &Case) -> Observed {
    let dir = fresh_dir(&format!("case{index}"));
    for (name, bytes) in &c.files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    let _lock = c.locked.map(|name| {
        let f = File::options()
            .read(true)
            .append(true)
            .open(dir.join(name))
            .unwrap();
        f.try_lock().unwrap();
        f
    });
    let before = snapshot(&dir);
    let out = bedding(&dir, &c.args);
    let unchanged = snapshot(&dir) == before;
    std::fs::remove_dir_all(&dir).unwrap();
    Observed {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout_empty: out.stdout.is_empty(),
        unchanged,
    }
}

fn shell_quote(a: &str) -> String {
    if !a.is_empty()
        && a.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.,/=+".contains(c))
    {
        a.to_string()
    } else {
        format!("'{a}'")
    }
}

fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// The table row of case `i` (0-based) with the message the binary printed.
fn row(i: usize, c: &Case, message: &str) -> String {
    let command: Vec<String> = c.args.iter().map(|a| shell_quote(a)).collect();
    format!(
        "| {} | {} | {} | `bedding {}` | {} |\n",
        i + 1,
        c.input,
        c.what,
        cell(&command.join(" ")),
        cell(message)
    )
}

/// docs/RELIABILITY.md from the cases and the messages the binary printed.
fn render(cases: &[Case], messages: &[String]) -> String {
    let mut s = String::from(
        "# Reliability: bad inputs and their messages\n\n\
         GENERATED by `crates/cli/tests/reliability.rs` (run `UPDATE_RELIABILITY=1 cargo test -p cli --test reliability`\n\
         to regenerate); the test fails when this file and the binary disagree.\n\n\
         Every case below runs the real `bedding` binary in an empty directory holding only the listed input files.\n\
         Each one exits with code 2, prints exactly one line on stderr (`error: ` and the message shown), prints\n\
         nothing on stdout, and leaves every file in the directory byte-for-byte as it was: no output, temporary or\n\
         half-written file is created and no input is modified. Files named in a command (`m.safetensors`, `d.jsonl`,\n\
         `bad.toml`, `fast.toml`, ...) are the case's fixtures; `fast.toml` is a coarse blanket configuration.\n\n\
         Beyond this table the same test proves that a diverging configuration is reported as\n\
         `\"outcome\": \"diverged\"` with its control step and a finite reward, that `collect` killed with SIGKILL at 10\n\
         seeded moments and resumed each time writes the bytes of an uninterrupted run, that SIGTERM (exit code 143)\n\
         or SIGINT / Ctrl-C (exit code 130) stops `collect` after the generation in progress with the one-line\n\
         message `interrupted by SIGTERM: FILE holds N rollouts in whole generations; run the same command with\n\
         --resume to continue` (a second signal exits at once), that the oracle evaluation is identical with 1 and 2\n\
         threads, and that the data-file and config parsers return errors (never panic) on random and mutated input.\n\
         Not covered: a blanket drop that diverges (`the blanket drop diverged at control step K`) ends `collect` and\n\
         `eval` with exit code 2 instead of being recorded, because such a pose has no observation to record.\n\n\
         | # | input | case | command | message |\n|---|---|---|---|---|\n",
    );
    for (i, (c, m)) in cases.iter().zip(messages).enumerate() {
        s += &row(i, c, m);
    }
    s
}

#[test]
fn every_bad_input_is_one_line_exit_2_and_leaves_no_file_and_the_table_is_current() {
    let cases = cases();
    assert!(cases.len() >= 25, "issue 7 asks for at least 25 cases");
    let mut failures = Vec::new();
    let mut messages = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let o = run_case(i, c);
        let label = format!(
            "case {} ({}: {}) `bedding {}`",
            i + 1,
            c.input,
            c.what,
            c.args.join(" ")
        );
        let message = o
            .stderr
            .strip_prefix("error: ")
            .and_then(|m| m.strip_suffix('\n'))
            .unwrap_or(&o.stderr)
            .to_string();
        if o.code != Some(2) {
            failures.push(format!(
                "{label}: exit code {:?}, stderr {:?}",
                o.code, o.stderr
            ));
        }
        if !o.stderr.starts_with("error: ") || o.stderr.lines().count() != 1 {
            failures.push(format!("{label}: not one `error:` line: {:?}", o.stderr));
        }
        if o.stderr.contains("panicked") {
            failures.push(format!("{label}: panicked: {:?}", o.stderr));
        }
        if !o.stdout_empty {
            failures.push(format!("{label}: printed on stdout"));
        }
        if !o.unchanged {
            failures.push(format!(
                "{label}: the directory changed (a file was written or modified)"
            ));
        }
        messages.push(message);
    }
    let path = format!(
        "{}/../../docs/RELIABILITY.md",
        std::env::var("CARGO_MANIFEST_DIR").expect("cargo test sets CARGO_MANIFEST_DIR")
    );
    let rendered = render(&cases, &messages);
    if std::env::var_os("UPDATE_RELIABILITY").is_some() {
        std::fs::write(&path, &rendered).unwrap();
    } else {
        let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
        // Each case's exact message is the one its row of the committed table states.
        let rows: Vec<&str> = on_disk
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| # "))
            .collect();
        for (i, (c, m)) in cases.iter().zip(&messages).enumerate() {
            let expected = rows.get(i).copied().unwrap_or("(no row)");
            let got = row(i, c, m);
            if got.trim_end() != expected {
                failures.push(format!(
                    "case {}: the binary says\n  {}\nthe table says\n  {expected}",
                    i + 1,
                    got.trim_end()
                ));
            }
        }
        if on_disk != rendered {
            failures.push(
                "docs/RELIABILITY.md differs from the binary's messages: run UPDATE_RELIABILITY=1 cargo test -p cli --test reliability"
                    .to_string(),
            );
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ---------------------------------------------------------------- divergence

/// A gripper step of 60 cm per 10 ms control step moves the grasped vertices at 60 m/s, above the solver's
/// 50 m/s speed limit (`cloth.max_speed_m_s`): the rollout diverges at its first lift step, after a stable drop.
/// (30 cm steps used to diverge too, but only because the dragged flap was pulled through the old mattress slab.)
const DIVERGING: &str = "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n[collect]\nmax_rollouts_per_pose = 16\n[rollout]\nstep_length_m = 0.6\n";

fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn an_unstable_configuration_is_reported_as_diverged_with_its_step_and_a_finite_reward() {
    let dir = fresh_dir("diverge");
    std::fs::write(dir.join("d.toml"), DIVERGING).unwrap();
    let v = json_of(&bedding(
        &dir,
        &args(&[
            "--config",
            "d.toml",
            "--json",
            "sim",
            "--action",
            "0,0.5,0,-0.5",
        ]),
    ));
    assert_eq!(v["outcome"], "diverged", "{v}");
    assert!(
        v["diverged"]["phase"].is_string(),
        "the phase is reported: {v}"
    );
    assert!(v["diverged"]["step"].is_u64(), "the step is reported: {v}");
    let total = v["reward"]["total"].as_f64().expect("a numeric reward");
    assert!(total.is_finite() && total < 0.0, "reward {total}");

    // collect records the diverged rollouts and finishes the plan (both poses).
    let out = bedding(
        &dir,
        &args(&[
            "--config", "d.toml", "collect", "--poses", "2", "--quiet", "--out", "c.jsonl",
        ]),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("c.jsonl")).unwrap();
    let records: Vec<RolloutRecord> = text
        .lines()
        .skip(1)
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // Every rollout diverges with nearly the same worst reward, so CMA-ES may stop a pose on flat fitness
    // after its first generation: whole generations of 8 for both poses, at most 16 rollouts each.
    for pose in 0..2 {
        let n = records.iter().filter(|r| r.pose == pose).count();
        assert!(n > 0 && n % 8 == 0 && n <= 16, "pose {pose}: {n} rollouts");
    }
    let diverged: Vec<_> = records
        .iter()
        .filter(|r| r.outcome == task::OutcomeKind::Diverged)
        .collect();
    assert!(!diverged.is_empty(), "some rollouts diverge");
    assert!(
        diverged
            .iter()
            .all(|r| r.diverged_step.is_some() && r.reward.total.is_finite())
    );

    // eval counts them.
    let v = json_of(&bedding(
        &dir,
        &args(&[
            "--config",
            "d.toml",
            "--json",
            "eval",
            "--policy",
            "random",
            "--episodes",
            "3",
        ]),
    ));
    let diverged = v["diverged"].as_u64().expect("a diverged count");
    let episodes = v["episode_results"].as_array().unwrap();
    let counted = episodes.iter().filter(|e| e["diverged"] == true).count() as u64;
    assert!(diverged >= 1 && diverged == counted, "{v}");
    assert!(v["mean_reward"].as_f64().unwrap().is_finite());
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------- crash safety

fn line_count(path: &Path) -> usize {
    std::fs::read(path)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

fn spawn_collect(dir: &Path, out: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_bedding"))
        .current_dir(dir)
        .args(args(&[
            "--config",
            "fast.toml",
            "collect",
            "--rollouts",
            "96",
            "--quiet",
            "--resume",
            "--out",
            out,
        ]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn collect_killed_at_ten_seeded_moments_and_resumed_writes_the_uninterrupted_bytes() {
    let dir = fresh_dir("crash");
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    let timer = Instant::now();
    let mut whole = spawn_collect(&dir, "whole.jsonl");
    assert!(whole.wait().unwrap().success());
    // The kill moments scale with how long the run takes on this machine and build (a fixed range let a fast
    // simulator finish before enough kills landed).
    let whole_ms = timer.elapsed().as_secs_f64() * 1e3;
    let expected = std::fs::read(dir.join("whole.jsonl")).unwrap();
    assert_eq!(
        expected.iter().filter(|&&b| b == b'\n').count(),
        97,
        "header + 96 records"
    );
    let part = dir.join("part.jsonl");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut kills = 0;
    let start = Instant::now();
    while kills < 10 {
        let before = line_count(&part);
        let mut child = spawn_collect(&dir, "part.jsonl");
        // A random moment: anywhere from process start-up to most of the way through what is left of the run.
        let left = (97 - before.min(97)) as f64 / 97.0;
        let latest_ms = (0.9 * whole_ms * left).max(10.0);
        let delay = Duration::from_secs_f64(rng.random_range(5.0..latest_ms) / 1e3);
        std::thread::sleep(delay);
        if child.try_wait().unwrap().is_some() {
            break; // finished before the kill: nothing left to interrupt
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
        // Progress is kept: a killed run never loses whole generations already on disk.
        assert!(
            line_count(&part) + 8 >= before,
            "a kill lost stored generations"
        );
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the crash test is too slow"
        );
    }
    let mut last = spawn_collect(&dir, "part.jsonl");
    assert!(last.wait().unwrap().success());
    assert!(
        kills >= 5,
        "only {kills} kills landed before the run finished"
    );
    assert!(
        std::fs::read(&part).unwrap() == expected,
        "after {kills} kills and resumes the file differs from the uninterrupted run"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------- parsers under arbitrary input

mod parsers {
    use super::*;
    use proptest::prelude::*;

    /// Runs `merge` (header and record parsing, plan replay, no simulation) on `bytes`.
    fn merge_outcome(dir: &Path, bytes: &[u8]) -> Output {
        let _ = std::fs::remove_file(dir.join("all.jsonl"));
        std::fs::write(dir.join("d.jsonl"), bytes).unwrap();
        bedding(dir, &args(&["merge", "all.jsonl", "d.jsonl"]))
    }

    fn assert_clean(out: &Output) {
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{err}");
        match out.status.code() {
            Some(0) => {}
            Some(2) => assert!(
                err.starts_with("error: ") && err.lines().count() == 1,
                "{err:?}"
            ),
            other => panic!("exit {other:?}: {err}"),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        #[test]
        fn data_files_of_random_bytes_are_refused_cleanly(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let dir = fresh_dir("prop-random");
            let out = merge_outcome(&dir, &bytes);
            assert_clean(&out);
            prop_assert!(!dir.join("all.jsonl").exists() || out.status.success());
        }

        #[test]
        fn mutated_data_files_are_refused_cleanly_or_read(
            edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
            cut in any::<prop::sample::Index>(),
        ) {
            let dir = fresh_dir("prop-mutated");
            let mut bytes = data_text(&header(Target::LowerLegs)).into_bytes();
            for (at, b) in edits {
                let i = at.index(bytes.len());
                bytes[i] = b;
            }
            bytes.truncate(cut.index(bytes.len() + 1).max(1));
            let out = merge_outcome(&dir, &bytes);
            assert_clean(&out);
            prop_assert!(!dir.join("all.jsonl").exists() || out.status.success());
        }

        #[test]
        fn config_files_of_random_text_never_panic(text in "\\PC{0,200}") {
            let path = std::env::temp_dir().join(format!("bedding-rel-prop-{}.toml", std::process::id()));
            std::fs::write(&path, &text).unwrap();
            if let Ok(c) = cli::config::Config::load(&path) {
                let _ = c.validate();
            }
        }

        #[test]
        fn mutated_default_configs_load_or_fail_with_one_line(
            edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<char>()), 1..6),
        ) {
            let mut chars: Vec<char> = cli::config::Config::default_toml().chars().collect();
            for (at, c) in edits {
                let i = at.index(chars.len());
                chars[i] = c;
            }
            let text: String = chars.into_iter().collect();
            let path = std::env::temp_dir().join(format!("bedding-rel-prop-m-{}.toml", std::process::id()));
            std::fs::write(&path, &text).unwrap();
            match cli::config::Config::load(&path) {
                Ok(c) => {
                    if let Err(e) = c.validate() {
                        prop_assert_eq!(e.to_string().lines().count(), 1);
                    }
                }
                Err(e) => prop_assert_eq!(format!("{e:#}").lines().count(), 1, "{:#}", e),
            }
        }
    }
}

// ---------------------------------------------------------------- signals

/// Sends `signal` (`TERM`, `INT`) to the child with the `kill` command.
fn send_signal(child: &Child, signal: &str) {
    let status = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(child.id().to_string())
        .status()
        .expect("the kill command runs");
    assert!(status.success());
}

#[test]
fn sigterm_and_sigint_stop_collect_between_generations_and_resume_gives_the_uninterrupted_bytes() {
    let dir = fresh_dir("signal");
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    assert!(spawn_collect(&dir, "whole.jsonl").wait().unwrap().success());
    let expected = std::fs::read(dir.join("whole.jsonl")).unwrap();
    let part = dir.join("part.jsonl");
    for (signal, code, name) in [("TERM", 143, "SIGTERM"), ("INT", 130, "SIGINT")] {
        let child = Command::new(env!("CARGO_BIN_EXE_bedding"))
            .current_dir(&dir)
            .args(args(&[
                "--config",
                "fast.toml",
                "collect",
                "--rollouts",
                "96",
                "--quiet",
                "--resume",
                "--out",
                "part.jsonl",
            ]))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Wait for one more generation than the file holds, then signal.
        let target = line_count(&part).max(1) + 8;
        let start = Instant::now();
        while line_count(&part) < target && start.elapsed() < Duration::from_secs(30) {
            std::thread::sleep(Duration::from_millis(5));
        }
        send_signal(&child, signal);
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{err:?}");
        assert!(
            err.starts_with(&format!("interrupted by {name}: part.jsonl holds "))
                && err.contains("run the same command with --resume to continue"),
            "{err:?}"
        );
        // Consistent: a header and whole generations of 8, nothing torn.
        let bytes = std::fs::read(&part).unwrap();
        assert_eq!(bytes.last(), Some(&b'\n'));
        let records = line_count(&part) - 1;
        assert!(
            records.is_multiple_of(8) && records < 96,
            "{records} records after {name}"
        );
        assert!(
            expected.starts_with(&bytes),
            "the stopped file is a prefix of the full run"
        );
    }
    assert!(spawn_collect(&dir, "part.jsonl").wait().unwrap().success());
    assert!(
        std::fs::read(&part).unwrap() == expected,
        "resumed file differs"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------- determinism

#[test]
fn the_oracle_evaluation_is_identical_with_one_and_two_threads() {
    let dir = fresh_dir("oracle-threads");
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    let run = |threads: &str| {
        let mut v = json_of(&bedding(
            &dir,
            &args(&[
                "--config",
                "fast.toml",
                "--threads",
                threads,
                "--json",
                "eval",
                "--policy",
                "oracle",
                "--episodes",
                "2",
                "--oracle-rollouts",
                "16",
            ]),
        ));
        v["timing"] = serde_json::Value::Null;
        v
    };
    assert_eq!(run("1"), run("2"));
    std::fs::remove_dir_all(&dir).unwrap();
}
