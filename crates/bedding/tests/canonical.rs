//! Files written before a later configuration key existed still match the configuration that holds that key at its
//! default (`bedding::canonical`): the committed run's collections and reports stay reusable.

use std::io::BufRead;
use std::path::{Path, PathBuf};

use bedding::config::Config;
use bedding::evaluate::EvalConfig;
use bedding::pipeline::eval::run_eval;
use bedding::policy::{LoadOptions, load_policy};
use human::Target;

fn committed(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs/results")
        .join(path)
}

fn header_hash(path: &Path) -> String {
    let file = std::fs::File::open(path).unwrap();
    let first = std::io::BufReader::new(file)
        .lines()
        .next()
        .unwrap()
        .unwrap();
    let header: serde_json::Value = serde_json::from_str(&first).unwrap();
    header["config_hash"].as_str().unwrap().to_string()
}

#[test]
fn a_committed_collection_has_the_hash_of_the_default_configuration() {
    let config = Config {
        target: Target::UpperBody,
        ..Config::default()
    };
    assert_eq!(
        header_hash(&committed("upper-body/collect.jsonl")),
        config.hash()
    );
}

#[test]
fn a_later_key_off_its_default_is_another_configuration() {
    let mut config = Config {
        target: Target::UpperBody,
        ..Config::default()
    };
    config.cloth.self_collision = true;
    assert_ne!(
        header_hash(&committed("upper-body/collect.jsonl")),
        config.hash()
    );
}

#[test]
fn a_committed_evaluation_report_is_reused_under_the_default_configuration() {
    let dir = std::env::temp_dir().join(format!("bedding-canonical-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(
        committed("upper-body/eval-original.json"),
        dir.join("eval-original.json"),
    )
    .unwrap();
    let model = committed("upper-body/model.safetensors");
    let policy = load_policy(&model, LoadOptions::default()).unwrap();
    let mut reused = false;
    let (report, seconds) = run_eval(
        &Config::default(),
        Target::UpperBody,
        policy.as_ref(),
        None,
        EvalConfig::default(),
        &dir,
        "original",
        &[model.as_path()],
        &mut |e| {
            if let bedding::pipeline::events::PipelineEvent::Evaluating { reused: r, .. } = e {
                reused = r;
            }
        },
    )
    .unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(reused, "the committed report was recomputed");
    assert_eq!(seconds, 0.0);
    assert_eq!(report.summary.episodes, 100);
}
