//! Helpers shared by the `bedding` binary's integration tests (each test file is its own crate and uses a part of
//! them, hence the `dead_code` allowance).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use bedding::model::{DataProvenance, Model, ModelMetadata};
use human::Target;
use policy::mlp::{InputNormalisation, Mlp};
use policy::supervised::TrainConfig;
use rand::SeedableRng;

/// A fresh, empty directory `bedding-<suite>-<name>-<pid>` under the system's temporary directory.
pub fn fresh_dir(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bedding-{suite}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs the binary with `args` in the current directory.
pub fn bedding(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bedding"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Runs the binary in `dir` with `--config <config>` before `args`.
pub fn bedding_with_config(dir: &Path, config: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bedding"))
        .current_dir(dir)
        .arg("--config")
        .arg(config)
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The standard output of a successful run (the test fails with its standard error otherwise).
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// Width and height of a PNG file, pixels (from its IHDR chunk).
pub fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (be(16), be(20))
}

/// A valid supervised model for `target` with Glorot weights drawn from `seed` (untrained) and placeholder
/// provenance.
pub fn random_model(target: Target, seed: u64) -> Model {
    let mlp = Mlp::glorot(
        &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        InputNormalisation::None,
        4,
    )
    .unwrap();
    let data = DataProvenance {
        file_fnv1a: "0".repeat(16),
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
        target,
        InputNormalisation::None,
        TrainConfig::default(),
        1,
        data,
        0.0,
        None,
    );
    Model::new(mlp, meta).unwrap()
}

/// A valid target-conditioned supervised model trained (placeholder provenance, untrained Glorot weights drawn from
/// `seed`) for `targets`: 28 inputs, the observation then the target's one-hot.
pub fn random_conditioned_model(targets: &[Target], seed: u64) -> Model {
    let mlp = Mlp::glorot_with_inputs(
        &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        InputNormalisation::None,
        bedding::model::CONDITIONED_INPUT_LEN,
        4,
    )
    .unwrap();
    let base = random_model(targets[0], seed);
    let meta = base.metadata().clone().conditioned_on(targets);
    Model::new(mlp, meta).unwrap()
}
