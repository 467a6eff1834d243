//! The ensemble policy: the mean of its members' actions, members of one target only.

mod common;
use common::provenance;

use bedding::ensemble::{Ensemble, EnsembleError};
use bedding::model::{Model, ModelMetadata};
use human::Target;
use policy::mlp::{InputNormalisation, Mlp};
use policy::supervised::TrainConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use task::Observation;

/// An untrained network of `target` from `seed` (Glorot initialisation): members that act differently.
fn model(target: Target, seed: u64) -> Model {
    let mlp = Mlp::glorot(
        &mut ChaCha8Rng::seed_from_u64(seed),
        InputNormalisation::None,
        4,
    )
    .unwrap();
    let provenance = provenance();
    let meta = ModelMetadata::new(
        target,
        InputNormalisation::None,
        TrainConfig::default(),
        seed,
        provenance,
        0.01,
        None,
    );
    Model::new(mlp, meta).unwrap()
}

fn observation() -> Observation {
    Observation([
        0.18, 0.23, 2.83, -0.15, 0.24, -2.92, 0.26, -0.28, 3.08, -0.21, -0.42, -2.56,
    ])
}

#[test]
fn an_ensemble_of_one_network_twice_acts_as_that_network() {
    let m = model(Target::UpperBody, 1);
    let e = Ensemble::new(vec![m.clone(), m.clone()]).unwrap();
    assert_eq!(
        e.act(&observation()).unwrap().unit(),
        m.act(&observation()).unwrap().unit()
    );
}

#[test]
fn an_ensemble_acts_as_the_mean_of_its_members() {
    let members: Vec<Model> = (1..=3).map(|s| model(Target::UpperBody, s)).collect();
    let actions: Vec<Vec<f32>> = members
        .iter()
        .map(|m| m.act(&observation()).unwrap().unit().to_vec())
        .collect();
    assert_ne!(actions[0], actions[1], "the members must differ");
    let mean = Ensemble::new(members)
        .unwrap()
        .act(&observation())
        .unwrap()
        .unit()
        .to_vec();
    for k in 0..4 {
        // Summed in member order, then divided: the same operations as the ensemble.
        let expected = (actions[0][k] + actions[1][k] + actions[2][k]) / 3.0;
        assert_eq!(mean[k], expected, "component {k}");
    }
}

#[test]
fn members_of_different_targets_or_none_are_refused() {
    let e = Ensemble::new(vec![
        model(Target::UpperBody, 1),
        model(Target::LowerLegs, 2),
    ])
    .unwrap_err();
    assert_eq!(
        e,
        EnsembleError::MixedTargets {
            first: Target::UpperBody,
            other: Target::LowerLegs
        }
    );
    assert_eq!(Ensemble::new(vec![]).unwrap_err(), EnsembleError::Empty);
}
