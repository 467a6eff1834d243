//! The opt-in action spaces through the library's files and policies (docs/ACTIONS.md): collections and models
//! record a space other than `pull`, pull files keep their bytes and older files read as `pull`, a model of one
//! space refuses to act in another, and the searches and the random policy follow the space's dimension.

use std::path::PathBuf;

use bedding::collect::{CollectConfig, Limit, PoseRun};
use bedding::dataset::{
    COLLECT_FORMAT, COLLECT_FORMAT_VERSION, Header, RolloutRecord, read_complete,
};
use bedding::ensemble::{Ensemble, EnsembleError};
use bedding::model::{DataProvenance, Model, ModelMetadata};
use bedding::policy::{LoadError, LoadOptions, Policy, RandomPolicy, load_policy};
use bedding::stop::StopToken;
use bedding::train::supervised::{SupervisedJob, train_supervised};
use human::Target;
use policy::mlp::{InputNormalisation, Mlp};
use policy::supervised::TrainConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use task::{ActionSpace, Counts, Observation, OutcomeKind, Reward};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bedding-spaces-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn provenance() -> DataProvenance {
    DataProvenance {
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
    }
}

/// An untrained model of `space` (Glorot weights from seed 1).
fn model(space: ActionSpace) -> Model {
    let mlp = Mlp::glorot(
        &mut ChaCha8Rng::seed_from_u64(1),
        InputNormalisation::None,
        space.dim(),
    )
    .unwrap();
    let meta = ModelMetadata::new(
        Target::LowerLegs,
        InputNormalisation::None,
        TrainConfig::default(),
        1,
        provenance(),
        0.0,
        None,
    )
    .in_space(space);
    Model::new(mlp, meta).unwrap()
}

fn observation() -> Observation {
    Observation([
        0.1, 0.2, 2.9, -0.1, 0.2, -2.9, 0.3, -0.3, 2.7, -0.3, -0.3, -2.7,
    ])
}

fn header(space: ActionSpace) -> Header {
    Header {
        format: COLLECT_FORMAT.into(),
        format_version: COLLECT_FORMAT_VERSION,
        bedding_version: env!("CARGO_PKG_VERSION").into(),
        target: Target::LowerLegs,
        seed: 1,
        limit: Limit::Poses(2),
        shard: [0, 1],
        vary_blanket: false,
        vary_body: false,
        action_space: space,
        warm_start: None,
        config_hash: "0000000000000000".into(),
        config: serde_json::json!({}),
    }
}

fn record(pose: u64, action: Vec<f32>) -> RolloutRecord {
    let t = pose as f32 / 4.0;
    RolloutRecord {
        pose,
        pose_seed: pose * 7,
        generation: 0,
        candidate: 0,
        evaluation: 0,
        observation: std::array::from_fn(|i| if i % 3 == 2 { 2.9 - t } else { 0.1 * t }),
        action,
        reward: Reward {
            total: 95.0,
            ..Reward::default()
        },
        counts: Counts::default(),
        f1: 0.5,
        outcome: OutcomeKind::Completed,
        diverged_step: None,
        clipped: false,
    }
}

fn write_collection(path: &std::path::Path, header: &Header, records: &[RolloutRecord]) {
    let mut text = serde_json::to_string(header).unwrap() + "\n";
    for r in records {
        text += &(serde_json::to_string(r).unwrap() + "\n");
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn model_of_one_space_refuses_another() {
    let d = dir("refuse");
    let path = d.join("via.safetensors");
    std::fs::write(&path, model(ActionSpace::ViaPoint).to_bytes().unwrap()).unwrap();
    let options = |space| LoadOptions {
        action_space: Some(space),
        ..LoadOptions::default()
    };
    let e = load_policy(&path, options(ActionSpace::Pull))
        .err()
        .expect("a via-point model refuses to act in pull");
    assert!(matches!(e, LoadError::WrongActionSpace { .. }));
    assert_eq!(
        e.to_string(),
        format!(
            "{}: the model acts in action space via-point, not pull",
            path.display()
        )
    );
    let policy = load_policy(&path, options(ActionSpace::ViaPoint)).unwrap();
    let action = policy.act(&observation(), 0).unwrap();
    assert_eq!(action.space(), ActionSpace::ViaPoint);
    assert_eq!(action.unit().len(), 6);
    // And the other way round: a pull model in the two-pulls space.
    let pull = d.join("pull.safetensors");
    std::fs::write(&pull, model(ActionSpace::Pull).to_bytes().unwrap()).unwrap();
    assert!(matches!(
        load_policy(&pull, options(ActionSpace::TwoPulls)),
        Err(LoadError::WrongActionSpace { .. })
    ));
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_pull_model_file_does_not_name_its_space_and_reads_back_as_pull() {
    let m = model(ActionSpace::Pull);
    let json = serde_json::to_string(m.metadata()).unwrap();
    assert!(!json.contains("action_space"), "{json}");
    let back = Model::from_bytes(&m.to_bytes().unwrap()).unwrap();
    assert_eq!(back.metadata().action_space, ActionSpace::Pull);
    let two = model(ActionSpace::TwoPulls);
    assert!(
        serde_json::to_string(two.metadata())
            .unwrap()
            .contains("\"action_space\":\"two-pulls\"")
    );
    let back = Model::from_bytes(&two.to_bytes().unwrap()).unwrap();
    assert_eq!(back.metadata().architecture, [12, 32, 32, 8]);
}

#[test]
fn metadata_naming_a_space_the_network_does_not_output_is_refused() {
    let pull_net = Mlp::glorot(
        &mut ChaCha8Rng::seed_from_u64(1),
        InputNormalisation::None,
        4,
    )
    .unwrap();
    let meta = model(ActionSpace::ViaPoint).metadata().clone();
    let e = Model::new(pull_net, meta).unwrap_err().to_string();
    assert!(e.contains("4 outputs, action space via-point has 6"), "{e}");
}

#[test]
fn a_pull_collection_header_does_not_name_its_space_and_older_headers_read_as_pull() {
    let json = serde_json::to_string(&header(ActionSpace::Pull)).unwrap();
    assert!(!json.contains("action_space"), "{json}");
    let back: Header = serde_json::from_str(&json).unwrap();
    assert_eq!(back.action_space, ActionSpace::Pull);
    let via = serde_json::to_string(&header(ActionSpace::ViaPoint)).unwrap();
    assert!(via.contains("\"action_space\":\"via-point\""), "{via}");
}

#[test]
fn a_collection_of_another_space_is_another_plan() {
    // Resume and merge compare headers field by field and name the first that differs.
    assert_eq!(
        header(ActionSpace::TwoPulls).first_difference(&header(ActionSpace::Pull)),
        Some("action_space")
    );
    assert_eq!(
        header(ActionSpace::TwoPulls).first_difference(&header(ActionSpace::TwoPulls)),
        None
    );
}

#[test]
fn a_record_whose_action_is_not_of_the_headers_space_is_refused() {
    let d = dir("width");
    let path = d.join("c.jsonl");
    write_collection(
        &path,
        &header(ActionSpace::ViaPoint),
        &[record(0, vec![0.1; 6]), record(1, vec![0.1; 4])],
    );
    let e = read_complete(&path).err().unwrap().to_string();
    assert_eq!(
        e,
        format!(
            "{}: line 3 has an action of 4 numbers, the header's action space via-point has 6",
            path.display()
        )
    );
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn supervised_training_on_a_via_point_collection_outputs_six_numbers() {
    let d = dir("train");
    let data = d.join("c.jsonl");
    let records: Vec<RolloutRecord> = (0..4)
        .map(|p| record(p, vec![0.1 * p as f32, 0.5, -0.2, 0.0, 0.3, -0.5]))
        .collect();
    write_collection(&data, &header(ActionSpace::ViaPoint), &records);
    let job = SupervisedJob {
        data,
        out: d.join("m.safetensors"),
        config: TrainConfig {
            epochs: 3,
            holdout_fraction: 0.0,
            ..TrainConfig::default()
        },
        seed: 1,
    };
    let outcome = train_supervised(&job, &StopToken::new(), |_| {}).unwrap();
    assert_eq!(outcome.model.metadata().action_space, ActionSpace::ViaPoint);
    assert_eq!(outcome.model.mlp().outputs(), 6);
    let back = Model::from_bytes(&std::fs::read(&job.out).unwrap()).unwrap();
    assert_eq!(back.act(&observation()).unwrap().unit().len(), 6);
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn random_actions_and_searches_follow_the_space_dimension() {
    for space in ActionSpace::ALL {
        let a = RandomPolicy { space }.act(&observation(), 7).unwrap();
        assert_eq!((a.space(), a.unit().len()), (space, space.dim()));
        let mut run = PoseRun::new(&CollectConfig::default(), space, 1, 0).unwrap();
        assert!(run.ask().iter().all(|c| c.len() == space.dim()));
    }
    // The pull's random draws are the first four of any space's: the same stream, in order.
    let pull = RandomPolicy::default().act(&observation(), 7).unwrap();
    let two = RandomPolicy {
        space: ActionSpace::TwoPulls,
    }
    .act(&observation(), 7)
    .unwrap();
    assert_eq!(pull.unit(), &two.unit()[..4]);
}

#[test]
fn the_searches_start_from_the_configured_pull() {
    let c = CollectConfig {
        x0: [0.25, 0.5, -0.75, -0.25],
        ..CollectConfig::default()
    };
    assert_eq!(c.start_mean(ActionSpace::Pull), c.x0.to_vec());
    // The via point halfway along the pull: the straight pull again (binary fractions, so exact).
    assert_eq!(
        c.start_mean(ActionSpace::ViaPoint),
        [0.25, 0.5, -0.25, 0.125, -0.75, -0.25]
    );
    assert_eq!(
        c.start_mean(ActionSpace::TwoPulls),
        [0.25, 0.5, -0.75, -0.25, 0.25, 0.5, -0.75, -0.25]
    );
}

#[test]
fn an_ensemble_acts_in_its_members_space_and_refuses_mixed_spaces() {
    let via = Ensemble::new(vec![
        model(ActionSpace::ViaPoint),
        model(ActionSpace::ViaPoint),
    ])
    .unwrap();
    let a = via.act(&observation()).unwrap();
    assert_eq!((a.space(), a.unit().len()), (ActionSpace::ViaPoint, 6));
    assert_eq!(
        Ensemble::new(vec![model(ActionSpace::Pull), model(ActionSpace::TwoPulls)]).unwrap_err(),
        EnsembleError::MixedSpaces {
            first: ActionSpace::Pull,
            other: ActionSpace::TwoPulls
        }
    );
}
