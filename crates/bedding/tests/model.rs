//! Model files: bitwise round trip, PyTorch-compatible layout, and refusal of every kind of damaged or foreign file.

mod common;
use common::provenance;

use bedding::model::{MODEL_FORMAT_VERSION, Model, ModelMetadata};
use bedding::model_codec::METADATA_KEY;
use human::Target;
use policy::mlp::{InputNormalisation, Mlp};
use policy::supervised::TrainConfig;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use task::Observation;

fn model(seed: u64, normalisation: InputNormalisation) -> Model {
    let mlp = Mlp::glorot(
        &mut ChaCha8Rng::seed_from_u64(seed),
        normalisation.clone(),
        4,
    )
    .unwrap();
    let meta = ModelMetadata::new(
        Target::LeftArm,
        normalisation,
        TrainConfig::default(),
        seed,
        provenance(),
        0.01,
        Some(0.02),
    );
    Model::new(mlp, meta).unwrap()
}

fn observation() -> Observation {
    Observation([
        0.08, 0.25, 3.09, -0.12, 0.24, -2.99, 0.28, -0.34, 2.69, -0.3, -0.3, -2.7,
    ])
}

/// The header JSON of a safetensors file and the offset of its data.
fn header(bytes: &[u8]) -> (serde_json::Value, usize) {
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    (serde_json::from_slice(&bytes[8..8 + n]).unwrap(), 8 + n)
}

/// A safetensors file with the given header JSON (padded with spaces to 8 bytes) and data.
fn with_header(h: &serde_json::Value, data: &[u8]) -> Vec<u8> {
    let mut text = serde_json::to_string(h).unwrap();
    while !text.len().is_multiple_of(8) {
        text.push(' ');
    }
    let mut out = (text.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(text.as_bytes());
    out.extend_from_slice(data);
    out
}

/// Rewrites the bedding metadata JSON with `edit`.
fn edit_metadata(bytes: &[u8], edit: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    let (mut h, start) = header(bytes);
    let mut meta: serde_json::Value =
        serde_json::from_str(h["__metadata__"][METADATA_KEY].as_str().unwrap()).unwrap();
    edit(&mut meta);
    h["__metadata__"][METADATA_KEY] = serde_json::Value::String(meta.to_string());
    with_header(&h, &bytes[start..])
}

fn refused(bytes: &[u8]) -> String {
    let e = Model::from_bytes(bytes)
        .expect_err("the file must be refused")
        .to_string();
    assert_eq!(e.lines().count(), 1, "one-line error: {e:?}");
    e
}

#[test]
fn a_saved_model_loads_to_bitwise_identical_outputs() {
    for norm in [
        InputNormalisation::None,
        InputNormalisation::fit(&[[0.1; 12], [0.3; 12], [0.2; 12]]),
    ] {
        let m = model(4, norm);
        let bytes = m.to_bytes().unwrap();
        let back = Model::from_bytes(&bytes).unwrap();
        assert_eq!(back.metadata(), m.metadata());
        assert_eq!(
            back.mlp().parameters().unwrap(),
            m.mlp().parameters().unwrap()
        );
        let (a, b) = (
            m.act(&observation()).unwrap().unit().to_vec(),
            back.act(&observation()).unwrap().unit().to_vec(),
        );
        assert_eq!(
            a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(
            back.to_bytes().unwrap(),
            bytes,
            "saving again gives the same bytes"
        );
    }
}

#[test]
fn the_file_is_a_pytorch_sequential_state_dict_with_json_metadata() {
    let bytes = model(1, InputNormalisation::None).to_bytes().unwrap();
    let (h, _) = header(&bytes);
    for (name, shape) in [
        ("0.weight", [32, 12].as_slice()),
        ("0.bias", &[32]),
        ("2.weight", &[32, 32]),
        ("2.bias", &[32]),
        ("4.weight", &[4, 32]),
        ("4.bias", &[4]),
    ] {
        assert_eq!(h[name]["dtype"], "F32", "{name}");
        let got: Vec<usize> = serde_json::from_value(h[name]["shape"].clone()).unwrap();
        assert_eq!(got, shape, "{name}");
    }
    let meta: serde_json::Value =
        serde_json::from_str(h["__metadata__"][METADATA_KEY].as_str().unwrap()).unwrap();
    assert_eq!(meta["format"], "bedding-mlp");
    assert_eq!(meta["format_version"], MODEL_FORMAT_VERSION);
    assert_eq!(meta["target"], "left-arm");
    assert_eq!(meta["architecture"], serde_json::json!([12, 32, 32, 4]));
    assert_eq!(
        meta["activations"],
        serde_json::json!(["relu", "relu", "tanh"])
    );
    assert_eq!(meta["normalisation"]["kind"], "none");
    assert_eq!(meta["data"]["file_fnv1a"], "0123456789abcdef");
    assert_eq!(meta["training"]["batch_size"], 8);
}

#[test]
fn truncated_files_are_refused_at_every_cut() {
    let bytes = model(2, InputNormalisation::None).to_bytes().unwrap();
    let (_, start) = header(&bytes);
    for cut in [
        0,
        5,
        8,
        9,
        start / 2,
        start,
        start + 1,
        bytes.len() - 4,
        bytes.len() - 1,
    ] {
        let e = refused(&bytes[..cut]);
        assert!(
            e.contains("truncated") || e.contains("not a safetensors"),
            "cut {cut}: {e}"
        );
    }
    assert!(refused(&bytes[..bytes.len() - 1]).contains("truncated"));
    assert!(refused(&bytes[..start + 10]).contains("truncated"));
}

#[test]
fn random_bytes_and_other_files_are_not_safetensors() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let noise: Vec<u8> = (0..4096)
        .map(|_| rand::RngExt::random::<u8>(&mut rng))
        .collect();
    assert!(refused(&noise).contains("not a safetensors file"));
    assert!(refused(b"{\"format\":\"bedding-collect\"}\n").contains("not a safetensors file"));
    assert!(refused(b"").contains("not a safetensors file"));
}

#[test]
fn wrong_tensor_names_shapes_or_types_are_refused() {
    let bytes = model(3, InputNormalisation::None).to_bytes().unwrap();
    let (h, start) = header(&bytes);
    let data = &bytes[start..];
    // A renamed tensor.
    let mut renamed = h.clone();
    let t = renamed.as_object_mut().unwrap().remove("2.bias").unwrap();
    renamed["2.b"] = t;
    assert!(
        refused(&with_header(&renamed, data))
            .contains("model tensors: expected 0.bias, 0.weight, 2.bias")
    );
    // A wrong shape with the same number of elements.
    let mut reshaped = h.clone();
    reshaped["0.weight"]["shape"] = serde_json::json!([12, 32]);
    let e = refused(&with_header(&reshaped, data));
    assert!(
        e.contains("0.weight has shape [12, 32], expected [32, 12]"),
        "{e}"
    );
    // A wrong dtype with the same byte count.
    let mut retyped = h.clone();
    retyped["4.bias"]["dtype"] = "I32".into();
    assert!(refused(&with_header(&retyped, data)).contains("4.bias is I32, expected F32"));
    // A smaller network (a 12-16-... model) does not load.
    let mut smaller = h;
    let end = smaller["0.weight"]["data_offsets"][1].as_u64().unwrap();
    smaller["0.weight"]["shape"] = serde_json::json!([16, 12]);
    smaller["0.weight"]["data_offsets"] = serde_json::json!([end - 16 * 12 * 4, end]);
    assert!(
        refused(&with_header(&smaller, data)).contains("not a safetensors file"),
        "offsets must cover the data"
    );
}

#[test]
fn a_non_finite_weight_is_refused_naming_the_tensor() {
    let bytes = model(5, InputNormalisation::None).to_bytes().unwrap();
    let (h, start) = header(&bytes);
    let offset = h["2.weight"]["data_offsets"][0].as_u64().unwrap() as usize;
    for bad in [f32::NAN, f32::INFINITY] {
        let mut damaged = bytes.clone();
        damaged[start + offset + 4 * 7..start + offset + 4 * 8].copy_from_slice(&bad.to_le_bytes());
        let e = refused(&damaged);
        assert!(
            e.contains("2.weight") && e.contains("non-finite") && e.contains("index 7"),
            "{e}"
        );
    }
}

#[test]
fn edited_or_missing_metadata_is_refused() {
    let bytes = model(6, InputNormalisation::None).to_bytes().unwrap();
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|m| m["format_version"] = 2.into()),
            "format version 2, this bedding reads version 1",
        ),
        (
            Box::new(|m| m["format"] = "keras".into()),
            "format is \"keras\"",
        ),
        (
            Box::new(|m| m["architecture"] = serde_json::json!([12, 64, 64, 4])),
            "architecture [12, 64, 64, 4]",
        ),
        (
            Box::new(|m| m["activations"] = serde_json::json!(["tanh", "tanh", "tanh"])),
            "activations",
        ),
        (
            Box::new(|m| m["target"] = "elbows".into()),
            "model metadata:",
        ),
        (Box::new(|m| m["extra"] = 1.into()), "unknown field `extra`"),
        (
            Box::new(
                |m| m["normalisation"] = serde_json::json!({"kind": "standardise", "mean": vec![0.0; 12], "std": vec![0.0; 12]}),
            ),
            "std[0]",
        ),
        (
            Box::new(|m| m["training"]["batch_size"] = 0.into()),
            "batch_size",
        ),
        (
            Box::new(|m| {
                m.as_object_mut()
                    .unwrap()
                    .remove("data")
                    .map(|_| ())
                    .unwrap()
            }),
            "missing field `data`",
        ),
    ];
    for (edit, needle) in cases {
        let e = refused(&edit_metadata(&bytes, edit));
        assert!(e.contains(needle), "{needle}: {e}");
    }
    // No __metadata__ at all: a plain safetensors file of the right tensors.
    let (mut h, start) = header(&bytes);
    h.as_object_mut().unwrap().remove("__metadata__");
    assert!(refused(&with_header(&h, &bytes[start..])).contains("no \"bedding\" entry"));
}

#[test]
fn a_model_for_another_target_is_refused_when_a_target_is_requested() {
    let m = model(7, InputNormalisation::None);
    m.check_target(Target::LeftArm).unwrap();
    let e = m.check_target(Target::LowerLegs).unwrap_err().to_string();
    assert_eq!(e, "the model is for target left-arm, not lower-legs");
}

#[test]
fn metadata_that_does_not_describe_the_network_is_refused() {
    let mlp = Mlp::glorot(
        &mut ChaCha8Rng::seed_from_u64(1),
        InputNormalisation::None,
        4,
    )
    .unwrap();
    let meta = ModelMetadata::new(
        Target::LeftArm,
        InputNormalisation::fit(&[[1.0; 12], [2.0; 12]]),
        TrainConfig::default(),
        1,
        provenance(),
        0.0,
        None,
    );
    assert!(
        Model::new(mlp, meta)
            .unwrap_err()
            .to_string()
            .contains("normalisation differs")
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic_the_loader(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let _ = Model::from_bytes(&bytes);
    }

    #[test]
    fn mutated_model_files_are_refused_or_load_finite(pos in 0usize..8192, byte in any::<u8>(), cut in 0usize..8192) {
        let mut bytes = model(9, InputNormalisation::None).to_bytes().unwrap();
        let p = pos % bytes.len();
        bytes[p] = byte;
        bytes.truncate(bytes.len() - cut % 3);
        if let Ok(m) = Model::from_bytes(&bytes) {
            let a = m.act(&observation()).unwrap().unit().to_vec();
            prop_assert!(a.iter().all(|v| v.is_finite()));
        }
    }
}

/// The committed model files of docs/results (both learners) decode and re-encode to their very bytes: the one
/// codec writes what the two codecs it replaced wrote.
#[test]
fn committed_model_files_reencode_to_their_bytes() {
    let results = std::path::PathBuf::from(
        std::env::var("CARGO_MANIFEST_DIR").expect("cargo test sets CARGO_MANIFEST_DIR"),
    )
    .join("../../docs/results");
    let mut checked = 0;
    for target in std::fs::read_dir(&results).unwrap() {
        let dir = target.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        for name in [
            "model.safetensors",
            "ppo-paper.safetensors",
            "ppo-tuned.safetensors",
        ] {
            let path = dir.join(name);
            let Ok(bytes) = std::fs::read(&path) else {
                continue;
            };
            let again = match bedding::policy::ModelFile::from_bytes(&bytes).unwrap() {
                bedding::policy::ModelFile::Mlp(m) => m.to_bytes().unwrap(),
                bedding::policy::ModelFile::Ppo(m) => m.to_bytes().unwrap(),
            };
            assert!(again == bytes, "{} re-encodes differently", path.display());
            checked += 1;
        }
    }
    assert_eq!(checked, 18, "six targets x three model files");
}
