//! PPO in every action space (docs/ACTIONS.md, docs/NETWORKS.md §3): a via-point or two-pulls run trains an
//! actor as wide as its space, resumes bit-identically, and writes a model that records the space, keeps its
//! width through a save and load, acts in that space only, and is refused when its tensors have another width.

use std::path::PathBuf;

use bedding::policy::{LoadError, LoadOptions, load_policy};
use bedding::ppo_model::PpoModel;
use bedding::stop::StopToken;
use bedding::train::ppo::{PpoEnd, PpoJob, ResumeError, read_checkpoint, train_ppo};
use human::Target;
use policy::ppo::{Ppo, PpoConfig, PpoError, Preset};
use task::{ActionSpace, Observation, TaskConfig};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bedding-ppo-spaces-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A coarse blanket acting in `space`, so a rollout takes a fraction of a second.
fn task(space: ActionSpace) -> TaskConfig {
    let mut t = TaskConfig::default();
    t.physics.substeps = 3;
    t.grid.n_x = 20;
    t.grid.n_y = 27;
    t.rollout.action_space = space;
    t
}

/// Two rollouts per iteration, one epoch: `rollouts / 2` tiny iterations.
fn job(space: ActionSpace, preset: Preset, rollouts: u64, out: PathBuf, resume: bool) -> PpoJob {
    PpoJob {
        target: Target::LowerLegs,
        preset,
        config: PpoConfig {
            rollouts_per_iteration: 2,
            epochs: 1,
            ..PpoConfig::preset(preset)
        },
        seed: 5,
        task: task(space),
        rollouts,
        checkpoint_every: 1,
        out,
        resume,
    }
}

fn observation() -> Observation {
    Observation([
        0.1, 0.2, 2.9, -0.1, 0.2, -2.9, 0.3, -0.3, 2.7, -0.3, -0.3, -2.7,
    ])
}

fn options(space: ActionSpace) -> LoadOptions {
    LoadOptions {
        action_space: Some(space),
        ..LoadOptions::default()
    }
}

#[test]
fn via_point_and_two_pulls_ppo_train_and_their_models_act_only_in_their_space() {
    let d = dir("train");
    for (space, preset, other) in [
        (ActionSpace::ViaPoint, Preset::Paper, ActionSpace::Pull),
        (ActionSpace::TwoPulls, Preset::Tuned, ActionSpace::ViaPoint),
    ] {
        let out = d.join(format!("{space}.safetensors"));
        let done = train_ppo(
            &job(space, preset, 4, out.clone(), false),
            &StopToken::new(),
            |_| {},
        )
        .unwrap();
        assert_eq!(done.end, PpoEnd::Finished);
        assert_eq!(
            (done.run.iteration(), done.run.action_dim()),
            (2, space.dim())
        );
        assert_eq!(
            done.run
                .actor()
                .mean_action(&observation().0)
                .unwrap()
                .len(),
            space.dim()
        );
        // The file records the space, reads back with the actor's width and re-encodes to its bytes.
        let bytes = std::fs::read(&out).unwrap();
        let model = PpoModel::from_bytes(&bytes).unwrap();
        assert_eq!(model.metadata().action_space, space);
        assert_eq!(model.actor().action_dim(), space.dim());
        assert_eq!(model.to_bytes().unwrap(), bytes);
        let action = model.act(&observation()).unwrap();
        assert_eq!((action.space(), action.unit().len()), (space, space.dim()));
        // Through the one loader of eval and act: its own space acts, another is refused.
        let policy = load_policy(&out, options(space)).unwrap();
        assert_eq!(policy.act(&observation(), 0).unwrap().space(), space);
        let e = load_policy(&out, options(other))
            .err()
            .expect("another space is refused");
        assert!(matches!(e, LoadError::WrongActionSpace { .. }), "{e}");
        assert_eq!(
            e.to_string(),
            format!(
                "{}: the model acts in action space {space}, not {other}",
                out.display()
            )
        );
    }
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_via_point_run_resumed_from_its_checkpoint_writes_the_uninterrupted_model() {
    let d = dir("resume");
    let (whole, part) = (d.join("whole.safetensors"), d.join("part.safetensors"));
    let space = ActionSpace::ViaPoint;
    let stop = StopToken::new();
    train_ppo(
        &job(space, Preset::Tuned, 6, whole.clone(), false),
        &stop,
        |_| {},
    )
    .unwrap();
    train_ppo(
        &job(space, Preset::Tuned, 4, part.clone(), false),
        &stop,
        |_| {},
    )
    .unwrap();
    let ckpt = bedding::train::ppo::checkpoint_path(&part);
    // The checkpoint names its width; it resumes only in its own space.
    let text = std::fs::read_to_string(&ckpt).unwrap();
    assert!(text.contains("\"action_dim\":6"));
    let config = job(space, Preset::Tuned, 6, part.clone(), true).config;
    let e = read_checkpoint(
        &ckpt,
        Target::LowerLegs,
        Preset::Tuned,
        &config,
        5,
        &task(ActionSpace::TwoPulls),
    )
    .unwrap_err();
    assert!(matches!(e, ResumeError::OtherActionSpace { .. }), "{e}");
    assert_eq!(
        e.to_string(),
        "the checkpoint is for action space via-point, not two-pulls"
    );
    train_ppo(
        &job(space, Preset::Tuned, 6, part.clone(), true),
        &stop,
        |_| {},
    )
    .unwrap();
    assert_eq!(
        std::fs::read(&part).unwrap(),
        std::fs::read(&whole).unwrap()
    );
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_model_whose_actor_width_disagrees_with_its_space_is_a_format_error() {
    let run = Ppo::new(PpoConfig::preset(Preset::Tuned), 1, 6).unwrap();
    let e = PpoModel::from_run(&run, Target::LowerLegs, ActionSpace::Pull, None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "the actor has 6 outputs; action space pull needs 4"
    );
    // A via-point file whose metadata is changed to name two pulls (names of equal length, so only the metadata
    // changes): the 6-wide tensors do not fit 8 numbers.
    let bytes = PpoModel::from_run(&run, Target::LowerLegs, ActionSpace::ViaPoint, None)
        .unwrap()
        .to_bytes()
        .unwrap();
    let (from, to) = (b"via-point", b"two-pulls");
    let at = bytes
        .windows(from.len())
        .position(|w| w == from)
        .expect("the metadata names the space");
    let mut tampered = bytes.clone();
    tampered[at..at + from.len()].copy_from_slice(to);
    let e = PpoModel::from_bytes(&tampered).unwrap_err();
    assert!(matches!(e, PpoError::Format(_)), "{e}");
    assert_eq!(
        e.to_string(),
        "action space two-pulls: tensor actor.log_std is not 8 finite numbers"
    );
}
