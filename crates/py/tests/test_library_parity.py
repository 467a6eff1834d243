"""``bedding.collect`` / ``train`` / ``evaluate`` write the same bytes and reports as ``bedding collect`` /
``train`` / ``eval``, stop cleanly on KeyboardInterrupt, and refuse bad input with the CLI's messages."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import bedding
from conftest import cli_error, run_cli

TRAIN_FLAGS = {"epochs": 3, "min_reward": -1000.0, "holdout": 0.0}
TRAIN_ARGS = ["--epochs", "3", "--min-reward", "-1000", "--holdout", "0"]


@pytest.fixture(scope="module")
def collections(bedding_bin: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The same 48-rollout collection, once by the binary and once by the package."""
    d = tmp_path_factory.mktemp("collect")
    a, b = d / "cli.jsonl", d / "py.jsonl"
    done = run_cli(
        bedding_bin, "--seed", "1", "collect", "--target", "legs", "--rollouts", "48", "--quiet", "--out", str(a)
    )
    assert done.returncode == 0, done.stderr
    bedding.collect(target="legs", rollouts=48, seed=1, out=b)
    return a, b


def test_collect_writes_the_bytes_of_the_cli(collections):
    a, b = collections
    assert a.read_bytes() == b.read_bytes()


def test_collect_reports_progress_per_generation(tmp_path: Path):
    events: list[dict] = []
    summary = bedding.collect(target="legs", rollouts=16, seed=1, out=tmp_path / "c.jsonl", progress=events.append)
    assert events[0]["event"] == "opened"
    assert [e["rollouts_done"] for e in events[1:]] == [8, 16]
    assert summary["rollouts"] == 16


def test_an_interrupted_collect_resumes_to_the_bytes_of_an_uninterrupted_one(collections, tmp_path: Path):
    out = tmp_path / "stopped.jsonl"

    def interrupt(event: dict) -> None:
        if event.get("rollouts_done") == 16:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        bedding.collect(target="legs", rollouts=48, seed=1, out=out, progress=interrupt)
    partial = out.read_bytes()
    assert partial.count(b"\n") < collections[0].read_bytes().count(b"\n")
    bedding.collect(target="legs", rollouts=48, seed=1, out=out, resume=True)
    assert out.read_bytes() == collections[0].read_bytes()


@pytest.fixture(scope="module")
def models(bedding_bin: Path, collections, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    """The same model, trained once by the binary and once by the package."""
    d = tmp_path_factory.mktemp("train")
    a, b = d / "cli.safetensors", d / "py.safetensors"
    done = run_cli(bedding_bin, "train", "--data", str(collections[0]), "--out", str(a), *TRAIN_ARGS)
    assert done.returncode == 0, done.stderr
    epochs: list[dict] = []
    report = bedding.train(collections[0], out=b, progress=epochs.append, **TRAIN_FLAGS)
    return a, b, {"report": report, "epochs": epochs}


def test_train_writes_the_model_and_log_of_the_cli(models):
    a, b, _ = models
    assert a.read_bytes() == b.read_bytes()
    assert a.with_suffix(".train.csv").read_bytes() == b.with_suffix(".train.csv").read_bytes()


def test_train_reports_every_epoch(models):
    _, b, run = models
    assert [e["epoch"] for e in run["epochs"]] == [1, 2, 3]
    assert run["report"]["model"] == str(b)
    assert run["report"]["target"] == "lower-legs"  # the alias resolves to the canonical name


def test_evaluate_returns_the_report_of_the_cli(bedding_bin: Path, models):
    a = models[0]
    done = run_cli(bedding_bin, "--json", "eval", "--model", str(a), "--episodes", "3")
    assert done.returncode == 0, done.stderr
    expected = json.loads(done.stdout)
    del expected["timing"]
    episodes: list[dict] = []
    report = bedding.evaluate(a, episodes=3, progress=episodes.append)
    assert report == expected
    assert sorted(e["episode"] for e in episodes) == [0, 1, 2]


def test_evaluate_random_matches_the_cli(bedding_bin: Path):
    done = run_cli(
        bedding_bin, "--json", "--seed", "4", "eval", "--policy", "random", "--episodes", "2", "--target", "legs"
    )
    assert done.returncode == 0, done.stderr
    expected = json.loads(done.stdout)
    del expected["timing"]
    assert bedding.evaluate(policy="random", episodes=2, target="legs", seed=4) == expected


def test_eval_pose_seed_names_the_scenes_of_the_evaluation_episodes():
    episodes: list[dict] = []
    bedding.evaluate(policy="random", episodes=3, target="legs", seed=4, progress=episodes.append)
    seeds = {e["episode"]: e["pose_seed"] for e in episodes}
    assert seeds == {k: bedding.eval_pose_seed(4, k) for k in range(3)}
    assert len(set(seeds.values())) == 3
    assert bedding.eval_pose_seed(5, 0) != seeds[0]


@pytest.mark.parametrize(
    ("cli_args", "call"),
    [
        (
            ["collect", "--target", "nose", "--rollouts", "8"],
            lambda d: bedding.collect(target="nose", rollouts=8, out=d / "x"),
        ),
        (["collect", "--shard", "3/2", "--poses", "2"], lambda d: bedding.collect(shard="3/2", poses=2, out=d / "x")),
        (["collect", "--shard", "0/2"], lambda d: bedding.collect(shard="0/2", out=d / "x")),
        (["eval", "--episodes", "2"], lambda d: bedding.evaluate(episodes=2)),
        (["eval", "--policy", "random", "--sample"], lambda d: bedding.evaluate(policy="random", sample=True)),
        (["eval", "--policy", "random", "--episodes", "0"], lambda d: bedding.evaluate(policy="random", episodes=0)),
    ],
)
def test_bad_input_is_a_value_error_with_the_cli_message(bedding_bin: Path, tmp_path: Path, cli_args, call):
    message = cli_error(bedding_bin, *cli_args)
    with pytest.raises(ValueError) as caught:
        call(tmp_path)
    assert str(caught.value) == message


def test_a_missing_data_file_is_an_os_error_with_the_cli_message(bedding_bin: Path, tmp_path: Path):
    missing = tmp_path / "missing.jsonl"
    message = cli_error(bedding_bin, "train", "--data", str(missing))
    with pytest.raises(OSError) as caught:
        bedding.train(missing)
    assert str(caught.value) == message


def test_a_bad_train_setting_names_the_flag(bedding_bin: Path, collections):
    message = cli_error(bedding_bin, "train", "--data", str(collections[0]), "--holdout", "1.5")
    with pytest.raises(ValueError) as caught:
        bedding.train(collections[0], holdout=1.5)
    assert str(caught.value) == message


def test_pairs_per_pose_without_best_per_pose_is_refused_as_the_cli_refuses_it(bedding_bin: Path, collections):
    message = cli_error(bedding_bin, "train", "--data", str(collections[0]), "--pairs-per-pose", "3")
    with pytest.raises(ValueError) as caught:
        bedding.train(collections[0], pairs_per_pose=3)
    assert str(caught.value) == message


PPO_FLAGS = {"target": "legs", "rollouts": 16, "batch_rollouts": 8, "ppo_epochs": 2}
PPO_ARGS = ["--target", "legs", "--rollouts", "16", "--batch-rollouts", "8", "--ppo-epochs", "2"]


def _ppo_files(model: Path) -> list[bytes]:
    return [
        model.read_bytes(),
        model.with_suffix(".train.csv").read_bytes(),
        model.with_suffix(".ckpt.json").read_bytes(),
    ]


def test_train_ppo_writes_the_files_of_the_cli(bedding_bin: Path, tmp_path: Path):
    a, b = tmp_path / "cli.safetensors", tmp_path / "py.safetensors"
    done = run_cli(bedding_bin, "train", "--algo", "ppo", *PPO_ARGS, "--out", str(a))
    assert done.returncode == 0, done.stderr
    report = bedding.train_ppo(out=b, **PPO_FLAGS)
    assert report["iterations"] == 2
    assert _ppo_files(a) == _ppo_files(b)


def test_train_ppo_with_an_entropy_bonus_writes_the_files_of_the_cli(bedding_bin: Path, tmp_path: Path):
    a, b = tmp_path / "cli.safetensors", tmp_path / "py.safetensors"
    done = run_cli(bedding_bin, "train", "--algo", "ppo", *PPO_ARGS, "--entropy-coeff", "0.05", "--out", str(a))
    assert done.returncode == 0, done.stderr
    bedding.train_ppo(out=b, entropy_coeff=0.05, **PPO_FLAGS)
    assert _ppo_files(a) == _ppo_files(b)
    assert '"entropy_coeff":0.05' in b.with_suffix(".ckpt.json").read_text()
    message = cli_error(bedding_bin, "train", "--algo", "ppo", *PPO_ARGS, "--entropy-coeff=-1")
    with pytest.raises(ValueError) as caught:
        bedding.train_ppo(out=tmp_path / "bad.safetensors", entropy_coeff=-1.0, **PPO_FLAGS)
    assert str(caught.value) == message


def test_an_interrupted_ppo_run_resumes_to_the_files_of_an_uninterrupted_one(tmp_path: Path):
    a, b = tmp_path / "whole.safetensors", tmp_path / "stopped.safetensors"
    bedding.train_ppo(out=a, **PPO_FLAGS)

    def interrupt(event: dict) -> None:
        if event["iteration"] == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        bedding.train_ppo(out=b, progress=interrupt, **PPO_FLAGS)
    assert not b.exists()
    bedding.train_ppo(out=b, resume=True, **PPO_FLAGS)
    assert _ppo_files(a) == _ppo_files(b)
