//! `bedding reproduce` end to end on ONE target with a tiny budget and a coarse blanket: RESULTS.md with the
//! paper's columns (supervised and PPO), the bounds, the budget, the wall times and the exact command; the PPO
//! models of both presets equal what `bedding train --algo ppo` writes and are evaluated on the supervised
//! model's poses; the rollout picture and the plots as valid PNGs; a rerun resumes the collection, reuses the
//! finished PPO checkpoints and the evaluation reports of unchanged inputs, and a recomputed report comes out the
//! same; bad flags are one-line errors.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{ok, png_size};

const FAST: &str =
    "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n[collect]\nmax_rollouts_per_pose = 16\n";

const ARGS: [&str; 17] = [
    "reproduce",
    "--targets",
    "upper-body",
    "--collect-rollouts",
    "48",
    "--episodes",
    "3",
    "--oracle-episodes",
    "2",
    // The coarse blanket rarely scores above the paper's 90: train on every rollout so a model exists.
    "--min-reward",
    "-1000",
    // One PPO iteration of the presets' 32 rollouts, both presets (the default).
    "--ppo-rollouts",
    "32",
    "--out",
    "out",
    "--threads",
    "2",
];

fn temp_dir(name: &str) -> PathBuf {
    let dir = common::fresh_dir("reproduce", name);
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    dir
}

fn bedding(dir: &Path, args: &[&str]) -> Output {
    common::bedding_with_config(dir, "fast.toml", args)
}

fn json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap()
}

/// The cells of the Markdown table row that starts with `start`.
fn row<'a>(md: &'a str, start: &str) -> Vec<&'a str> {
    let line = md
        .lines()
        .find(|l| l.starts_with(start))
        .unwrap_or_else(|| panic!("no row {start:?}:\n{md}"));
    line.trim_matches('|').split(" | ").map(str::trim).collect()
}

#[test]
fn one_target_writes_results_md_pictures_and_plots_and_a_rerun_resumes() {
    let dir = temp_dir("one");
    let stdout = ok(&bedding(&dir, &ARGS));
    assert!(stdout.contains("wrote out/RESULTS.md"), "{stdout}");
    assert!(
        stdout.contains("paper PPO  PPO paper  PPO tuned"),
        "{stdout}"
    );
    let out = dir.join("out");
    let md = std::fs::read_to_string(out.join("RESULTS.md")).unwrap();
    for needle in [
        "bedding --config fast.toml reproduce --targets upper-body --collect-rollouts 48 --episodes 3 --oracle-episodes 2 --min-reward -1000 --ppo-rollouts 32 --out out",
        "| target | paper supervised F1 | ours supervised F1 | ours supervised all-poses F1 | ours supervised ensemble F1 | paper PPO F1 | ours PPO paper F1 | ours PPO tuned F1 | random F1 | oracle F1 |",
        "| upper-body | supervised ensemble |",
        "| upper-body | supervised all-poses |",
        "[supervised all-poses varied body](upper-body/eval-supervised-all-poses-vary-body.png)",
        "| upper-body | 0.96 |",
        "91.5 (+-4.6)",
        "92.9 (+-3.4)",
        "| PPO training rollouts per target, preset paper | 32 (1 x 32 per iteration, 50 epochs, lr 5e-5) | 5000 (",
        "| PPO training rollouts per target, preset tuned | 32 (1 x 32 per iteration,",
        "| upper-body | PPO paper |",
        "| upper-body | PPO tuned |",
        "PPO train (all presets)",
        "[PPO tuned varied body](upper-body/eval-ppo-tuned-vary-body.png)",
        "oracle episodes (original conditions) | 2 |",
        "CMA-ES collection rollouts per target | 48 | 5000 |",
        "## Wall time per stage",
        "custom (--config)",
        "![upper-body: typical rollout](upper-body/rollout.png)",
    ] {
        assert!(md.contains(needle), "RESULTS.md lacks {needle:?}:\n{md}");
    }
    let t = out.join("upper-body");
    assert_eq!(
        png_size(&t.join("rollout.png")),
        (viz::render::IMAGE_WIDTH_PX, viz::render::IMAGE_HEIGHT_PX)
    );
    assert_eq!(png_size(&t.join("collect.png")), (1920, 464));
    assert_eq!(png_size(&t.join("train.png")), (640, 464));
    for name in ["original", "vary-blanket", "vary-body", "random", "oracle"] {
        assert_eq!(
            png_size(&t.join(format!("eval-{name}.png"))),
            (1280, 464),
            "{name}"
        );
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(t.join(format!("eval-{name}.json"))).unwrap())
                .unwrap();
        let expected = if name == "oracle" { 2 } else { 3 };
        assert_eq!(
            v["episode_results"].as_array().unwrap().len(),
            expected,
            "{name}"
        );
    }
    // Two panels (F1, reward) stacked.
    assert_eq!(png_size(&out.join("summary.png")), (1600, 44 + 2 * 420));
    let results = json(&out.join("results.json"));
    assert_eq!(results["complete"], true);
    // The build that produced the run is named in both reports (bedding::BUILD).
    assert_eq!(results["build"], bedding::BUILD);
    assert!(md.contains(&format!("(build {})", bedding::BUILD)), "{md}");
    assert_eq!(results["targets"][0]["collect"]["rollouts"], 48);
    assert!(results["targets"][0]["model"].is_object());
    assert_eq!(
        results["budget"]["ppo_presets"],
        serde_json::json!(["paper", "tuned"])
    );
    assert_eq!(results["budget"]["ppo_rollouts"], 32);

    // PPO: per preset a model, its log and checkpoint, a training plot, three evaluations on the supervised
    // model's poses, and the table's cells are those evaluations.
    let supervised = json(&t.join("eval-original.json"));
    let pose_seeds = |v: &serde_json::Value| -> Vec<u64> {
        v["episode_results"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["pose_seed"].as_u64().unwrap())
            .collect()
    };
    let f1_row = row(&md, "| upper-body | 0.96 | ");
    for (i, preset) in ["paper", "tuned"].into_iter().enumerate() {
        for file in [
            format!("ppo-{preset}.safetensors"),
            format!("ppo-{preset}.train.csv"),
            format!("ppo-{preset}.ckpt.json"),
        ] {
            assert!(t.join(&file).is_file(), "{file} is missing");
        }
        // The PPO log's columns as panels, two per row.
        let (w, h) = png_size(&t.join(format!("train-ppo-{preset}.png")));
        assert!(w == 1280 && h > 464, "{w} x {h}");
        for condition in ["original", "vary-blanket", "vary-body"] {
            let name = format!("eval-ppo-{preset}-{condition}");
            let v = json(&t.join(format!("{name}.json")));
            assert_eq!(v["episode_results"].as_array().unwrap().len(), 3, "{name}");
            assert_eq!(v["policy"], "ppo", "{name}: the deterministic mean action");
            assert!(
                v["model"]
                    .as_str()
                    .unwrap()
                    .ends_with(&format!("ppo-{preset}.safetensors")),
                "{name}"
            );
            assert_eq!(
                png_size(&t.join(format!("{name}.png"))),
                (1280, 464),
                "{name}"
            );
            if condition == "original" {
                assert_eq!(
                    pose_seeds(&v),
                    pose_seeds(&supervised),
                    "{name}: the same poses"
                );
                assert_eq!(
                    f1_row[6 + i],
                    format!("{:.2}", v["mean_f1"].as_f64().unwrap())
                );
            }
        }
        let r = &results["targets"][0]["ppo"][i];
        assert_eq!(r["preset"], preset);
        assert_eq!(
            (r["iterations"].as_u64(), r["rollouts"].as_u64()),
            (Some(1), Some(32))
        );
        assert_eq!(r["resumed_iterations"], 0);
        assert!(r["original"]["mean_f1"].is_number(), "{r}");
    }
    // The supervised preset: its model is what `bedding train --holdout 0` writes from the same collection, and it
    // is evaluated on the same poses; the table's cell and results.json are its original-conditions report.
    let preset = json(&t.join("eval-supervised-all-poses-original.json"));
    assert_eq!(pose_seeds(&preset), pose_seeds(&supervised));
    assert_eq!(
        f1_row[3],
        format!("{:.2}", preset["mean_f1"].as_f64().unwrap())
    );
    for condition in ["vary-blanket", "vary-body"] {
        let name = format!("eval-supervised-all-poses-{condition}");
        assert_eq!(
            json(&t.join(format!("{name}.json")))["episode_results"]
                .as_array()
                .unwrap()
                .len(),
            3,
            "{name}"
        );
        assert_eq!(png_size(&t.join(format!("{name}.png"))), (1280, 464));
    }
    let r = &results["targets"][0]["supervised_presets"][0];
    assert_eq!(r["preset"], "all-poses");
    assert_eq!(r["original"]["mean_f1"], preset["mean_f1"]);
    assert_eq!(r["model"]["pairs_holdout"], 0);
    ok(&bedding(
        &dir,
        &[
            "train",
            "--data",
            "out/upper-body/collect.jsonl",
            "--min-reward",
            "-1000",
            "--holdout",
            "0",
            "--out",
            "all-poses.safetensors",
        ],
    ));
    assert_eq!(
        std::fs::read(dir.join("all-poses.safetensors")).unwrap(),
        std::fs::read(t.join("model-all-poses.safetensors")).unwrap()
    );
    // The ensemble: five networks, the first the all-poses one, evaluated together on the same poses.
    assert_eq!(
        std::fs::read(t.join("model-ensemble-0.safetensors")).unwrap(),
        std::fs::read(t.join("model-all-poses.safetensors")).unwrap()
    );
    assert_ne!(
        std::fs::read(t.join("model-ensemble-1.safetensors")).unwrap(),
        std::fs::read(t.join("model-ensemble-0.safetensors")).unwrap()
    );
    let ensemble = json(&t.join("eval-supervised-ensemble-original.json"));
    assert_eq!(ensemble["policy"], "ensemble");
    assert_eq!(ensemble["model"].as_array().unwrap().len(), 5);
    assert_eq!(pose_seeds(&ensemble), pose_seeds(&supervised));
    assert_eq!(
        f1_row[4],
        format!("{:.2}", ensemble["mean_f1"].as_f64().unwrap())
    );

    // The paper preset's model is byte for byte what `bedding train --algo ppo` writes with the same flags.
    ok(&bedding(
        &dir,
        &[
            "train",
            "--algo",
            "ppo",
            "--target",
            "upper-body",
            "--preset",
            "paper",
            "--rollouts",
            "32",
            "--out",
            "alone.safetensors",
            "--threads",
            "2",
        ],
    ));
    assert_eq!(
        std::fs::read(dir.join("alone.safetensors")).unwrap(),
        std::fs::read(t.join("ppo-paper.safetensors")).unwrap()
    );
    assert_eq!(
        std::fs::read(dir.join("alone.train.csv")).unwrap(),
        std::fs::read(t.join("ppo-paper.train.csv")).unwrap()
    );

    // The rerun resumes the finished collection (nothing to simulate) and gives the same evaluation.
    let collect_before = std::fs::read(t.join("collect.jsonl")).unwrap();
    let eval_before: serde_json::Value =
        serde_json::from_slice(&std::fs::read(t.join("eval-original.json")).unwrap()).unwrap();
    let model_before = std::fs::read(t.join("model.safetensors")).unwrap();
    let ppo_before = std::fs::read(t.join("ppo-tuned.safetensors")).unwrap();
    let ppo_eval_before = std::fs::read(t.join("eval-ppo-tuned-original.json")).unwrap();
    let random_before = json(&t.join("eval-random.json"));
    // Reports with the same inputs are reused; a missing one and one whose fingerprint does not match are
    // computed again (and must come out the same).
    std::fs::remove_file(t.join("eval-original.json")).unwrap();
    let mut stale = random_before.clone();
    stale["inputs_fnv1a"] = serde_json::json!("0000000000000000");
    std::fs::write(t.join("eval-random.json"), stale.to_string()).unwrap();
    let rerun = bedding(&dir, &ARGS);
    ok(&rerun);
    let stderr = String::from_utf8_lossy(&rerun.stderr);
    assert_eq!(
        stderr.matches("(finished checkpoint, reused)").count(),
        2,
        "{stderr}"
    );
    // 17 reports: the model's 3, each supervised preset's 3, each PPO preset's 3, random, oracle; all but the two
    // above are reused.
    assert_eq!(
        stderr
            .matches("(same inputs as the report on disk, reused)")
            .count(),
        15,
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(t.join("eval-ppo-tuned-original.json")).unwrap(),
        ppo_eval_before
    );
    let random_after = json(&t.join("eval-random.json"));
    assert_eq!(random_after["inputs_fnv1a"], random_before["inputs_fnv1a"]);
    assert_eq!(
        random_after["episode_results"],
        random_before["episode_results"]
    );
    assert_eq!(
        std::fs::read(t.join("ppo-tuned.safetensors")).unwrap(),
        ppo_before
    );
    assert_eq!(
        json(&out.join("results.json"))["targets"][0]["ppo"][1]["resumed_iterations"],
        1
    );
    assert_eq!(
        std::fs::read(t.join("collect.jsonl")).unwrap(),
        collect_before
    );
    assert_eq!(
        std::fs::read(t.join("model.safetensors")).unwrap(),
        model_before
    );
    let eval_after: serde_json::Value =
        serde_json::from_slice(&std::fs::read(t.join("eval-original.json")).unwrap()).unwrap();
    assert_eq!(
        eval_after["episode_results"],
        eval_before["episode_results"]
    );
    assert_eq!(eval_after["mean_f1"], eval_before["mean_f1"]);
}

/// The seed tests' run: upper-body only, 48 collection rollouts, 3 evaluation episodes, 2 oracle episodes, no
/// supervised presets, then `extra` and `--out` `out`.
fn small_run(extra: &[&'static str], out: &'static str) -> Vec<&'static str> {
    let mut a = vec![
        "reproduce",
        "--targets",
        "upper-body",
        "--collect-rollouts",
        "48",
        "--episodes",
        "3",
        "--oracle-episodes",
        "2",
        "--min-reward",
        "-1000",
        "--supervised-presets",
        "none",
    ];
    a.extend_from_slice(extra);
    a.extend_from_slice(&["--out", out]);
    a
}

/// `--seeds 2`: the second seed's whole run goes to OUT/seed-2, and OUT/RESULTS.md and results.json end with the
/// spread, whose cells are the two runs' own numbers.
#[test]
fn two_seeds_write_a_run_each_and_their_spread() {
    let dir = temp_dir("seeds");
    let args = small_run(&["--ppo-presets", "none", "--seeds", "2"], "out");
    ok(&bedding(&dir, &args));
    let out = dir.join("out");
    let f1 = |p: &Path| json(p)["mean_f1"].as_f64().unwrap();
    let (first, second) = (
        f1(&out.join("upper-body/eval-original.json")),
        f1(&out.join("seed-2/upper-body/eval-original.json")),
    );
    let seed2 = json(&out.join("seed-2/upper-body/eval-original.json"));
    assert_eq!(seed2["seed"], 2);
    assert_ne!(
        json(&out.join("upper-body/eval-original.json"))["episode_results"][0]["pose_seed"],
        seed2["episode_results"][0]["pose_seed"],
        "another seed, other poses"
    );
    let md = std::fs::read_to_string(out.join("RESULTS.md")).unwrap();
    assert!(
        md.contains("## Seeds (the whole pipeline with master seeds 1, 2)"),
        "{md}"
    );
    let cells = row(&md[md.find("## Seeds").unwrap()..], "| upper-body |");
    assert!(
        cells[1].ends_with(&format!("({first:.2}, {second:.2})")),
        "{cells:?}"
    );
    let v = json(&out.join("results.json"));
    assert_eq!(v["seeds"]["seeds"], serde_json::json!([1, 2]));
    assert!(out.join("seed-2/RESULTS.md").is_file());
}

/// `--seeds 2 --seeds-ppo first`: the first seed trains PPO, the second runs everything else, and the spread says
/// so; the second seed's supervised numbers are those of a run without PPO at that seed.
#[test]
fn ppo_on_the_first_seed_only_leaves_the_further_seeds_without_ppo() {
    let dir = temp_dir("seeds-ppo");
    ok(&bedding(
        &dir,
        &small_run(
            &[
                "--ppo-presets",
                "tuned",
                "--ppo-rollouts",
                "32",
                "--seeds",
                "2",
                "--seeds-ppo",
                "first",
            ],
            "out",
        ),
    ));
    let out = dir.join("out");
    assert!(out.join("upper-body/ppo-tuned.safetensors").is_file());
    assert!(
        out.join("upper-body/eval-ppo-tuned-original.json")
            .is_file()
    );
    assert!(out.join("seed-2/upper-body/eval-original.json").is_file());
    assert!(!out.join("seed-2/upper-body/ppo-tuned.safetensors").exists());
    assert!(
        !out.join("seed-2/upper-body/eval-ppo-tuned-original.json")
            .exists()
    );
    let md = std::fs::read_to_string(out.join("RESULTS.md")).unwrap();
    let seeds = &md[md.find("## Seeds").unwrap()..];
    assert!(seeds.contains("`--seeds-ppo first`"), "{seeds}");
    let v = json(&out.join("results.json"));
    assert_eq!(v["seeds"]["ppo_seeds"], "first");
    let ppo = &v["seeds"]["targets"][0]["policies"]["PPO tuned"];
    assert_eq!(ppo["per_seed_f1"].as_array().unwrap().len(), 1, "{ppo}");
    // The second seed alone, with no PPO asked for, gives the same supervised evaluation.
    ok(&bedding(&dir, &{
        let mut a = vec!["--seed", "2"];
        a.extend(small_run(&["--ppo-presets", "none"], "alone"));
        a
    }));
    assert_eq!(
        json(&dir.join("alone/upper-body/eval-original.json"))["episode_results"],
        json(&out.join("seed-2/upper-body/eval-original.json"))["episode_results"]
    );
}

#[test]
fn bad_targets_and_budgets_are_one_line_errors() {
    let dir = temp_dir("bad");
    for (args, needle) in [
        (
            vec!["reproduce", "--targets", "upper-body,tail", "--out", "o"],
            "--targets",
        ),
        (
            vec!["reproduce", "--episodes", "0", "--out", "o"],
            "--episodes",
        ),
        (
            vec!["reproduce", "--collect-rollouts", "3", "--out", "o"],
            "--collect-rollouts",
        ),
        (
            vec!["reproduce", "--ppo-presets", "bogus", "--out", "o"],
            "--ppo-presets: unknown preset \"bogus\" (paper, tuned or none)",
        ),
        (
            vec!["reproduce", "--ppo-presets", "none,tuned", "--out", "o"],
            "--ppo-presets",
        ),
        (
            vec!["reproduce", "--ppo-rollouts", "0", "--out", "o"],
            "--ppo-rollouts must be at least 1",
        ),
        (
            vec!["reproduce", "--seeds", "0", "--out", "o"],
            "--seeds must be at least 1",
        ),
        (
            vec!["reproduce", "--seeds-ppo", "some", "--out", "o"],
            "--seeds-ppo \"some\": expected all or first",
        ),
        (
            vec!["reproduce", "--supervised-presets", "bogus", "--out", "o"],
            "--supervised-presets: unknown preset \"bogus\" (all-poses, ensemble or none)",
        ),
    ] {
        let out = bedding(&dir, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err:?}");
        assert!(err.contains(needle), "{err:?} lacks {needle:?}");
    }
    assert!(
        !dir.join("o").exists(),
        "nothing is written before the flags are checked"
    );
}
