//! Target-conditioned supervised models: one network for several targets (the observation followed by a one-hot of
//! the target). Their file round trip, their actions per target, their refusals, training on several collection
//! files, and the per-target models' bytes and actions left unchanged by the generalised network.

mod common;
use common::provenance;

use std::path::{Path, PathBuf};

use bedding::collect::Limit;
use bedding::dataset::{COLLECT_FORMAT, COLLECT_FORMAT_VERSION, Header, RolloutRecord};
use bedding::model::{
    CONDITIONED_INPUT_LEN, Model, ModelError, ModelMetadata, conditioned_input_names, one_hot,
};
use bedding::policy::{LoadError, LoadOptions, Policy, load_policy};
use bedding::stop::StopToken;
use bedding::train::supervised::{
    ConditionedJob, SupervisedError, SupervisedJob, train_conditioned, train_supervised,
};
use human::Target;
use policy::mlp::{InputNormalisation, Mlp};
use policy::supervised::TrainConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use task::{ActionSpace, Counts, Observation, OutcomeKind, Reward};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bedding-cond-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An untrained conditioned model for `targets` (Glorot weights from `seed`).
fn conditioned(targets: &[Target], seed: u64) -> Model {
    let mlp = Mlp::glorot_with_inputs(
        &mut ChaCha8Rng::seed_from_u64(seed),
        InputNormalisation::None,
        CONDITIONED_INPUT_LEN,
        4,
    )
    .unwrap();
    let meta = ModelMetadata::new(
        Target::LowerLegs,
        InputNormalisation::None,
        TrainConfig::default(),
        seed,
        provenance(),
        0.01,
        None,
    )
    .conditioned_on(targets);
    Model::new(mlp, meta).unwrap()
}

fn observation() -> Observation {
    Observation([
        0.08, 0.25, 3.09, -0.12, 0.24, -2.99, 0.28, -0.34, 2.69, -0.3, -0.3, -2.7,
    ])
}

fn bits(a: &[f32]) -> Vec<u32> {
    a.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn a_conditioned_model_round_trips_through_its_file() {
    let m = conditioned(&[Target::UpperBody, Target::LeftArm], 3);
    let meta = m.metadata();
    // Code order, the first trained target as `target`, 28 named inputs.
    assert_eq!(
        meta.conditioned.as_ref().unwrap().targets,
        [Target::LeftArm, Target::UpperBody]
    );
    assert_eq!(meta.target, Target::LeftArm);
    assert_eq!(meta.inputs, conditioned_input_names());
    assert_eq!(meta.inputs.len(), 28);
    assert_eq!(meta.inputs[12], "target=right-hand");
    assert_eq!(meta.inputs[27], "target=entire-body");
    assert_eq!(meta.architecture, [28, 32, 32, 4]);
    let bytes = m.to_bytes().unwrap();
    let back = Model::from_bytes(&bytes).unwrap();
    assert_eq!(back.metadata(), m.metadata());
    assert_eq!(back.to_bytes().unwrap(), bytes, "re-saved byte for byte");
    for t in [Target::LeftArm, Target::UpperBody] {
        assert_eq!(
            bits(m.act_for(t, &observation()).unwrap().unit()),
            bits(back.act_for(t, &observation()).unwrap().unit())
        );
    }
    // The file says it is conditioned; the tensor is [32, 28].
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.contains(r#"\"conditioned\":{\"targets\":[\"left-arm\",\"upper-body\"]}"#));
    assert!(text.contains(r#""0.weight":{"dtype":"F32","shape":[32,28]"#));
}

#[test]
fn a_conditioned_model_acts_differently_for_two_targets_on_one_observation() {
    let m = conditioned(&Target::ALL, 1);
    let a = m.act_for(Target::LeftArm, &observation()).unwrap();
    let b = m.act_for(Target::LowerLegs, &observation()).unwrap();
    assert_ne!(a.unit(), b.unit());
    // The action is the network on the observation followed by the target's one-hot.
    let mut hot = one_hot(Target::LowerLegs);
    assert_eq!(hot.len(), 16);
    assert_eq!(hot[Target::LowerLegs.code() as usize], 1.0);
    assert_eq!(hot.iter().sum::<f32>(), 1.0);
    let y = m.mlp().predict_with(&observation().0, &hot).unwrap();
    assert_eq!(bits(&y), bits(b.unit()));
    hot[Target::LowerLegs.code() as usize] = 0.0;
    hot[Target::LeftArm.code() as usize] = 1.0;
    assert_eq!(
        bits(&m.mlp().predict_with(&observation().0, &hot).unwrap()),
        bits(a.unit())
    );
}

#[test]
fn a_conditioned_model_refuses_a_target_it_was_not_trained_on() {
    let m = conditioned(&[Target::LeftArm, Target::LowerLegs], 2);
    let e = m
        .act_for(Target::UpperBody, &observation())
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "the conditioned model was trained for left-arm, lower-legs, not upper-body"
    );
    assert!(matches!(
        m.act(&observation()),
        Err(ModelError::NeedsTarget { .. })
    ));
    // The loader: a target is required and must be a trained one; the policy serves any of them.
    let d = dir("refuse");
    let path = d.join("c.safetensors");
    std::fs::write(&path, m.to_bytes().unwrap()).unwrap();
    let load = |target| {
        load_policy(
            &path,
            LoadOptions {
                target,
                ..LoadOptions::default()
            },
        )
    };
    assert!(matches!(load(None), Err(LoadError::NeedsTarget { .. })));
    let e = load(Some(Target::UpperBody)).err().unwrap().to_string();
    assert!(
        e.ends_with("the conditioned model was trained for left-arm, lower-legs, not upper-body"),
        "{e}"
    );
    assert!(!e.contains('\n'));
    let p = load(Some(Target::LowerLegs)).unwrap();
    assert_eq!(
        p.target(),
        None,
        "a conditioned policy serves several targets"
    );
    assert_eq!(
        p.act(&observation(), 1).unwrap().unit(),
        m.act_for(Target::LowerLegs, &observation()).unwrap().unit()
    );
    // Not an ensemble member.
    assert!(
        bedding::ensemble::Ensemble::new(vec![m.clone()])
            .unwrap_err()
            .to_string()
            .contains("conditioned")
    );
    // A damaged conditioned header is refused with one line.
    let mut meta = m.metadata().clone();
    meta.conditioned.as_mut().unwrap().targets = vec![Target::LowerLegs, Target::LeftArm];
    assert!(
        Model::new(m.mlp().clone(), meta).is_err(),
        "not in code order"
    );
}

#[test]
fn a_conditioned_policy_plays_each_episode_for_its_scene_target() {
    use bedding::policy::{ConditionedPolicy, EpisodeSeeds};
    let m = conditioned(&[Target::LeftArm, Target::LowerLegs], 4);
    // Loaded for left-arm, it plays a lower-legs scene with lower-legs' one-hot.
    let policy = ConditionedPolicy::new(m.clone(), Target::LeftArm).unwrap();
    let config = bedding::config::Config::default();
    let mut task = config.task();
    task.grid.n_x = 20;
    task.grid.n_y = 27;
    task.physics.substeps = 3;
    let scene = task::Scene::build(&task, task::SceneSpec::new(Target::LowerLegs), 11).unwrap();
    let seeds = EpisodeSeeds {
        plan_seed: 1,
        index: 0,
        pose_seed: 11,
    };
    let played = policy.play(&scene, &seeds).unwrap();
    let expected = m.act_for(Target::LowerLegs, &scene.observation).unwrap();
    assert_eq!(played.action, expected.unit());
    let other = task::Scene::build(&task, task::SceneSpec::new(Target::UpperBody), 11).unwrap();
    assert!(policy.play(&other, &seeds).is_err());
}

// ------------------------------------------------------------------ training on several files

fn header(target: Target, space: ActionSpace) -> Header {
    Header {
        format: COLLECT_FORMAT.into(),
        format_version: COLLECT_FORMAT_VERSION,
        bedding_version: env!("CARGO_PKG_VERSION").into(),
        target,
        seed: 1,
        limit: Limit::Poses(8),
        shard: [0, 1],
        vary_blanket: false,
        vary_body: false,
        action_space: space,
        warm_start: None,
        config_hash: "0000000000000000".into(),
        config: serde_json::json!({}),
    }
}

/// A collection of 8 poses, one good record each (reward 95) whose action depends on `shift`, and one poor one.
fn write_collection(path: &Path, target: Target, space: ActionSpace, shift: f32) {
    let mut text = serde_json::to_string(&header(target, space)).unwrap() + "\n";
    for pose in 0..8u64 {
        let t = pose as f32 / 8.0;
        for (c, total) in [(0u32, 95.0f32), (1, 10.0)] {
            let r = RolloutRecord {
                pose,
                pose_seed: pose * 7,
                generation: 0,
                candidate: c,
                evaluation: c,
                observation: std::array::from_fn(|i| if i % 3 == 2 { 2.9 - t } else { 0.1 * t }),
                action: (0..space.dim())
                    .map(|k| (shift + 0.1 * k as f32 * t).clamp(-1.0, 1.0))
                    .collect(),
                reward: Reward {
                    total,
                    ..Reward::default()
                },
                counts: Counts::default(),
                f1: 0.5,
                outcome: OutcomeKind::Completed,
                diverged_step: None,
                clipped: false,
            };
            text += &(serde_json::to_string(&r).unwrap() + "\n");
        }
    }
    std::fs::write(path, text).unwrap();
}

fn quick() -> TrainConfig {
    TrainConfig {
        epochs: 100,
        ..TrainConfig::default()
    }
}

#[test]
fn training_on_two_collection_files_makes_one_conditioned_model_with_per_file_provenance() {
    let d = dir("train");
    let (a, b) = (d.join("arm.jsonl"), d.join("legs.jsonl"));
    write_collection(&a, Target::LeftArm, ActionSpace::Pull, 0.6);
    write_collection(&b, Target::LowerLegs, ActionSpace::Pull, -0.6);
    let job = ConditionedJob {
        data: vec![b.clone(), a.clone()],
        out: d.join("c.safetensors"),
        config: quick(),
        seed: 1,
    };
    let done = train_conditioned(&job, &StopToken::new(), |_| {}).unwrap();
    let meta = done.model.metadata();
    assert_eq!(
        meta.conditioned.as_ref().unwrap().targets,
        [Target::LeftArm, Target::LowerLegs]
    );
    let data = &meta.data;
    assert_eq!(data.files.len(), 2);
    assert_eq!(
        (data.files[0].name.as_str(), data.files[0].target),
        (b.display().to_string().as_str(), Target::LowerLegs)
    );
    assert_eq!(data.files[1].target, Target::LeftArm);
    for f in &data.files {
        // The pair filter per file: 8 of 16 records; one pose in ten, rounded up to one, held out per file.
        assert_eq!((f.records, f.pairs_selected), (16, 8));
        assert_eq!((f.pairs_holdout, f.poses_holdout, f.poses_train), (1, 1, 7));
        assert_eq!(f.file_fnv1a.len(), 16);
    }
    assert_eq!(
        (data.records, data.pairs_selected, data.pairs_train),
        (32, 16, 14)
    );
    // Each file splits as it would alone (a fresh split stream per file).
    let alone = train_supervised(
        &SupervisedJob {
            data: b.clone(),
            out: d.join("legs.safetensors"),
            config: quick(),
            seed: 1,
        },
        &StopToken::new(),
        |_| {},
    )
    .unwrap();
    assert_eq!(
        alone.model.metadata().data.poses_holdout,
        data.files[0].poses_holdout
    );
    assert_eq!(alone.trained.split.holdout_poses, {
        let mut p: Vec<u64> = done
            .trained
            .split
            .holdout
            .iter()
            .filter(|p| p.condition[Target::LowerLegs.code() as usize] == 1.0)
            .map(|p| p.pose)
            .collect();
        p.dedup();
        p
    });
    // The file is read back, and the two targets' actions follow their data (+0.6 and -0.6 in the first component).
    let model = Model::from_bytes(&std::fs::read(&job.out).unwrap()).unwrap();
    let obs = Observation(std::array::from_fn(|i| if i % 3 == 2 { 2.6 } else { 0.03 }));
    let arm = model.act_for(Target::LeftArm, &obs).unwrap().unit()[0];
    let legs = model.act_for(Target::LowerLegs, &obs).unwrap().unit()[0];
    assert!(arm > 0.3 && legs < -0.3, "arm {arm}, legs {legs}");
    // A single-file training writes no per-file list (the per-target file keeps its layout).
    assert!(alone.model.metadata().data.files.is_empty());
    assert!(alone.model.metadata().conditioned.is_none());
}

#[test]
fn several_files_of_one_target_or_space_mixes_or_a_file_twice_are_refused() {
    let d = dir("rules");
    let (a, b, c, v) = (
        d.join("a.jsonl"),
        d.join("b.jsonl"),
        d.join("c.jsonl"),
        d.join("v.jsonl"),
    );
    write_collection(&a, Target::LeftArm, ActionSpace::Pull, 0.5);
    write_collection(&b, Target::LeftArm, ActionSpace::Pull, 0.2);
    write_collection(&v, Target::LowerLegs, ActionSpace::ViaPoint, 0.2);
    std::fs::copy(&a, &c).unwrap();
    let run = |data: Vec<PathBuf>| {
        let job = ConditionedJob {
            data,
            out: d.join("m.safetensors"),
            config: quick(),
            seed: 1,
        };
        match train_conditioned(&job, &StopToken::new(), |_| {}) {
            Err(SupervisedError::Data(m)) => m,
            other => panic!("{other:?}"),
        }
    };
    assert!(run(vec![a.clone(), a.clone()]).contains("given twice"));
    assert!(run(vec![a.clone(), c.clone()]).contains("hold the same collection"));
    let e = run(vec![a.clone(), b.clone()]);
    assert!(
        e.contains("both for target left-arm") && e.contains("bedding merge"),
        "{e}"
    );
    let e = run(vec![a.clone(), v.clone()]);
    assert!(e.contains("different action spaces"), "{e}");
    for e in [run(vec![a.clone(), b]), run(vec![a, v])] {
        assert!(!e.contains('\n'));
    }
    assert!(!d.join("m.safetensors").exists());
}

// ------------------------------------------------------------------ the per-target models are unchanged

/// The committed per-target models (docs/results/*/model*.safetensors), and the action bits of each for
/// [`observation`], as computed by bedding before the input width was generalised (commit b729921).
const COMMITTED: &str = include_str!("data/committed_model_actions.txt");

#[test]
fn the_committed_twelve_wide_models_load_act_identically_and_resave_byte_identically() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut checked = 0;
    for line in COMMITTED
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
    {
        let mut cols = line.split_whitespace();
        let (path, expected) = (cols.next().unwrap(), cols.next().unwrap());
        let bytes = std::fs::read(root.join(path)).unwrap();
        let model = Model::from_bytes(&bytes).unwrap();
        assert!(!model.is_conditioned());
        assert_eq!(model.mlp().inputs(), 12);
        let resaved = model.to_bytes().unwrap();
        assert_eq!(resaved, bytes, "{path} re-saves byte for byte");
        // For hand checks (md5sum of the re-saved files against the committed ones).
        if let Some(out) = std::env::var_os("BEDDING_RESAVE_DIR") {
            let file = Path::new(&out).join(path.replace('/', "__"));
            std::fs::write(file, &resaved).unwrap();
        }
        let action = model.act(&observation()).unwrap();
        let got: Vec<String> = action
            .unit()
            .iter()
            .map(|x| format!("{:08x}", x.to_bits()))
            .collect();
        assert_eq!(got.join(","), expected, "{path} acts as before");
        // act_for its own target is act.
        assert_eq!(
            model
                .act_for(model.metadata().target, &observation())
                .unwrap()
                .unit(),
            action.unit()
        );
        checked += 1;
    }
    assert!(checked >= 6, "{checked} models checked");
}
