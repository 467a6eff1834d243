"""``load_policy(path).act(obs)`` gives the action ``bedding act --model path --obs obs --json`` prints."""

from __future__ import annotations

import json

import numpy as np
import pytest

import bedding
from conftest import REPO, cli_error, run_cli

RESULTS = REPO / "docs" / "results" / "left-arm"


def _cli_action(bedding_bin, model, obs):
    text = ",".join(str(x) for x in obs)
    done = run_cli(bedding_bin, "--json", "act", "--model", str(model), "--obs", text)
    assert done.returncode == 0, done.stderr
    return np.asarray(json.loads(done.stdout)["action"], dtype=np.float32)


@pytest.mark.parametrize("name", ["model.safetensors", "ppo-tuned.safetensors"])
def test_act_matches_the_cli(bedding_bin, name):
    model = RESULTS / name
    policy = bedding.load_policy(model, target="left-arm")
    assert policy.target == "left-arm"
    assert policy.kind == ("mlp" if name == "model.safetensors" else "ppo")
    obs = bedding.Scene.build(bedding.Config.default(), 4).observation
    np.testing.assert_array_equal(policy.act(obs), _cli_action(bedding_bin, model, obs))


def test_a_sampled_ppo_action_matches_the_cli(bedding_bin):
    model = RESULTS / "ppo-paper.safetensors"
    obs = bedding.Scene.build(bedding.Config.default(), 4).observation
    got = bedding.load_policy(model).act(obs, sample=True, seed=9)
    assert not np.array_equal(got, bedding.load_policy(model).act(obs))
    text = ",".join(str(x) for x in obs)
    done = run_cli(
        bedding_bin,
        "--json",
        "--seed",
        "9",
        "act",
        "--sample",
        "--model",
        str(model),
        "--obs",
        text,
    )
    assert done.returncode == 0, done.stderr
    np.testing.assert_array_equal(got, np.asarray(json.loads(done.stdout)["action"], dtype=np.float32))


def test_bad_model_inputs_have_the_cli_messages(bedding_bin, tmp_path):
    missing = tmp_path / "none.safetensors"
    obs_text = ",".join(["0"] * 12)
    expected = cli_error(bedding_bin, "act", "--model", str(missing), "--obs", obs_text)
    with pytest.raises(OSError) as excinfo:
        bedding.load_policy(missing)
    assert str(excinfo.value) == expected

    model = RESULTS / "model.safetensors"
    expected = cli_error(bedding_bin, "act", "--model", str(model), "--obs", obs_text, "--target", "right-arm")
    with pytest.raises(ValueError) as excinfo:
        bedding.load_policy(model, target="right-arm")
    assert str(excinfo.value) == expected

    garbage = tmp_path / "garbage.safetensors"
    garbage.write_bytes(b"not a model")
    with pytest.raises(ValueError):
        bedding.load_policy(garbage)

    bad_obs = ",".join(["0"] * 11 + ["nan"])
    expected = cli_error(bedding_bin, "act", "--model", str(model), "--obs", bad_obs)
    with pytest.raises(ValueError) as excinfo:
        bedding.load_policy(model).act([0.0] * 11 + [float("nan")])
    assert str(excinfo.value) == expected


def test_a_conditioned_model_acts_for_the_target_it_is_loaded_for(bedding_bin, tmp_path):
    model = tmp_path / "conditioned.safetensors"
    data = [REPO / "docs" / "results" / t / "collect.jsonl" for t in ("left-arm", "lower-legs")]
    done = run_cli(
        bedding_bin, "train", "--epochs", "2", "--data", str(data[0]), "--data", str(data[1]), "--out", str(model)
    )
    assert done.returncode == 0, done.stderr
    obs = bedding.Scene.build(bedding.Config.default(), 4).observation
    text = ",".join(str(x) for x in obs)
    actions = {}
    for target in ("left-arm", "lower-legs"):
        policy = bedding.load_policy(model, target=target)
        assert policy.target == target
        assert policy.targets == ["left-arm", "lower-legs"]
        done = run_cli(bedding_bin, "--json", "act", "--model", str(model), "--obs", text, "--target", target)
        assert done.returncode == 0, done.stderr
        cli = np.asarray(json.loads(done.stdout)["action"], dtype=np.float32)
        actions[target] = policy.act(obs)
        np.testing.assert_array_equal(actions[target], cli)
    assert not np.array_equal(actions["left-arm"], actions["lower-legs"])
    assert bedding.load_policy(RESULTS / "model.safetensors").targets is None
    for target in (None, "upper-body"):
        args = ["act", "--model", str(model), "--obs", text] + (["--target", target] if target else [])
        expected = cli_error(bedding_bin, *args)
        with pytest.raises(ValueError) as excinfo:
            bedding.load_policy(model, target=target)
        assert str(excinfo.value) == expected
