//! Warm-started collection (`bedding collect --warm-start MODEL`, bedding::collect "Warm start"): each pose's
//! CMA-ES starts at the model's action for the pose, the header records the model, a resume needs the same model
//! and gives the bytes of an uninterrupted run, and what cannot be done with a warm start is refused in one line.

use std::path::{Path, PathBuf};

use bedding::collect::{
    CollectEnd, CollectJob, CollectRequest, Limit, PoseRun, Shard, WarmStartModel, collect_to_file,
    merge_shards,
};
use bedding::config::Config;
use bedding::dataset::read_complete;
use bedding::model::{DataProvenance, Model, ModelMetadata};
use bedding::stop::StopToken;
use human::Target;
use policy::mlp::{InputNormalisation, Mlp};
use policy::supervised::TrainConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use task::{ActionSpace, Observation};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bedding-warm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small, fast simulator (as the merge tests use) for lower-legs; two generations of 8 per pose at most.
fn config() -> Config {
    let mut c = Config {
        seed: 3,
        target: Target::LowerLegs,
        ..Config::default()
    };
    c.physics.substeps = 3;
    c.grid.n_x = 20;
    c.grid.n_y = 27;
    c.collect.max_rollouts_per_pose = 16;
    c
}

/// An untrained lower-legs model (Glorot weights from `seed`) written to `path`.
fn write_model(path: &Path, seed: u64) {
    let mlp = Mlp::glorot(
        &mut ChaCha8Rng::seed_from_u64(seed),
        InputNormalisation::None,
        ActionSpace::Pull.dim(),
    )
    .unwrap();
    let provenance = DataProvenance {
        file_fnv1a: "0123456789abcdef".into(),
        records: 2,
        pairs_selected: 2,
        pairs_train: 2,
        pairs_holdout: 0,
        poses_train: 2,
        poses_holdout: 0,
        collect_seed: 1,
        collect_config_hash: "0".repeat(16),
        files: Vec::new(),
    };
    let meta = ModelMetadata::new(
        Target::LowerLegs,
        InputNormalisation::None,
        TrainConfig::default(),
        1,
        provenance,
        0.0,
        None,
    );
    let model = Model::new(mlp, meta).unwrap();
    std::fs::write(path, model.to_bytes().unwrap()).unwrap();
}

fn job(out: &Path, warm_start: Option<&Path>, poses: u64) -> CollectJob {
    let config = config();
    CollectJob {
        warm_start: warm_start.map(|m| WarmStartModel::load(m, &config).unwrap()),
        config,
        limit: Limit::Poses(poses),
        shard: Shard::WHOLE,
        vary_blanket: false,
        vary_body: false,
        out: out.to_path_buf(),
        resume: false,
    }
}

fn run(job: &CollectJob) -> CollectEnd {
    collect_to_file(job, &StopToken::new(), |_| {}).unwrap()
}

#[test]
fn each_pose_starts_at_the_models_action_for_that_pose() {
    let d = dir("start");
    let model = d.join("model.safetensors");
    write_model(&model, 7);
    let warm = d.join("warm.jsonl");
    let cold = d.join("cold.jsonl");
    run(&job(&warm, Some(&model), 2));
    run(&job(&cold, None, 2));
    let warm = read_complete(&warm).unwrap();
    let cold = read_complete(&cold).unwrap();
    let policy = WarmStartModel::load(&model, &config()).unwrap();
    let c = config();
    for pose in 0..2u64 {
        let first: Vec<_> = warm
            .records
            .iter()
            .filter(|r| r.pose == pose && r.generation == 0)
            .collect();
        assert_eq!(first.len(), 8);
        let observation = Observation(first[0].observation);
        let x0 = policy.start(&observation, first[0].pose_seed).unwrap();
        // The model's action is not the configured start, so this is a real check of where CMA-ES began.
        assert_ne!(x0, c.collect.start_mean(ActionSpace::Pull));
        let mut expected =
            PoseRun::starting_at(&c.collect, ActionSpace::Pull, c.seed, pose, &x0).unwrap();
        let asked = expected.ask();
        for (r, a) in first.iter().zip(&asked) {
            let a: Vec<f32> = a.iter().map(|&v| v as f32).collect();
            assert_eq!(r.action, a, "pose {pose}");
        }
        let cold_first = cold
            .records
            .iter()
            .find(|r| r.pose == pose && r.generation == 0)
            .unwrap();
        assert_eq!(cold_first.observation, first[0].observation);
        assert_ne!(cold_first.action, first[0].action);
    }
}

#[test]
fn the_header_names_the_model_and_a_resume_needs_the_same_one() {
    let d = dir("header");
    let (a, b) = (d.join("a.safetensors"), d.join("b.safetensors"));
    write_model(&a, 7);
    write_model(&b, 8);
    let out = d.join("warm.jsonl");
    run(&job(&out, Some(&a), 1));
    let stored = read_complete(&out).unwrap();
    let w = stored
        .header
        .warm_start
        .expect("the header names the warm start");
    assert_eq!(w.model, a.display().to_string());
    assert_eq!(
        w.model_fnv1a,
        bedding::dataset::fnv1a_hex(&std::fs::read(&a).unwrap())
    );
    let mut resumed = job(&out, Some(&b), 1);
    resumed.resume = true;
    let err = collect_to_file(&resumed, &StopToken::new(), |_| {}).unwrap_err();
    assert!(format!("{err:#}").contains("warm_start"), "{err:#}");
    let mut same = job(&out, Some(&a), 1);
    same.resume = true;
    match run(&same) {
        CollectEnd::Finished(s) => assert_eq!(s.rollouts_simulated, 0),
        other => panic!("{other:?}"),
    }
    // A cold collection's header line does not name a warm start at all (its bytes are unchanged).
    let cold = d.join("cold.jsonl");
    run(&job(&cold, None, 1));
    assert!(
        !read_complete(&cold)
            .unwrap()
            .header_line
            .contains("warm_start")
    );
}

#[test]
fn an_interrupted_warm_started_collection_resumes_to_the_uninterrupted_bytes() {
    let d = dir("resume");
    let model = d.join("model.safetensors");
    write_model(&model, 7);
    let whole = d.join("whole.jsonl");
    run(&job(&whole, Some(&model), 2));
    let part = d.join("part.jsonl");
    let stop = StopToken::new();
    let end = collect_to_file(&job(&part, Some(&model), 2), &stop, |_| stop.request()).unwrap();
    assert!(
        matches!(end, CollectEnd::Stopped { stored_rollouts: 8 }),
        "{end:?}"
    );
    let mut resumed = job(&part, Some(&model), 2);
    resumed.resume = true;
    run(&resumed);
    assert_eq!(
        std::fs::read(&part).unwrap(),
        std::fs::read(&whole).unwrap()
    );
}

#[test]
fn a_warm_start_of_another_target_or_with_shards_is_refused_in_one_line() {
    let d = dir("refuse");
    let model = d.join("model.safetensors");
    write_model(&model, 7);
    let request = |target: &str, shard: Option<&str>| CollectRequest {
        target: Some(target.into()),
        poses: Some(2),
        out: Some(d.join("x.jsonl")),
        shard: shard.map(Into::into),
        warm_start: Some(model.clone()),
        ..CollectRequest::default()
    };
    let err = request("left-arm", None).into_job(config()).unwrap_err();
    let msg = format!("{err:#}");
    assert!(
        msg.starts_with("--warm-start") && msg.contains("left-arm"),
        "{msg}"
    );
    assert!(!msg.contains('\n'), "{msg}");
    let sharded = request("lower-legs", Some("0/2"))
        .into_job(config())
        .unwrap();
    let err = collect_to_file(&sharded, &StopToken::new(), |_| {}).unwrap_err();
    assert!(format!("{err:#}").contains("--shard"), "{err:#}");
    assert!(!d.join("x.jsonl").exists(), "nothing is written");
    let missing = CollectRequest {
        warm_start: Some(d.join("absent.safetensors")),
        ..request("lower-legs", None)
    };
    let err = missing.into_job(config()).unwrap_err();
    assert!(format!("{err:#}").contains("absent.safetensors"), "{err:#}");
}

#[test]
fn merge_refuses_a_warm_started_collection() {
    let d = dir("merge");
    let model = d.join("model.safetensors");
    write_model(&model, 7);
    let out = d.join("warm.jsonl");
    run(&job(&out, Some(&model), 1));
    let err = merge_shards(&[&out]).unwrap_err();
    assert!(err.to_string().contains("warm-started"), "{err}");
}
