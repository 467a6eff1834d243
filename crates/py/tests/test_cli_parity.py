"""``reset(seed=S)`` + ``step(a)`` reproduce ``bedding sim --seed S --action a --json`` bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import bedding
from bedding.env import BeddingEnv
from conftest import sim_json

COUNT_KEYS = (
    "target_total",
    "target_uncovered",
    "nontarget_total",
    "nontarget_uncovered",
    "head_total",
    "head_covered",
    "nontarget_pruned",
    "head_pruned",
)


def _pairs() -> list[tuple[int, np.ndarray, dict]]:
    """20 (seed, action, env kwargs) cases: random actions as float32 (printed as their shortest round-trip
    decimals, which the CLI parses to the same float32), a few targets and variations."""
    rng = np.random.default_rng(20260417)
    variants: list[dict] = [
        {},
        {"target": "right-arm"},
        {"target": "upper-body", "vary_blanket": True},
        {"target": "3", "vary_body": True},
        {"target": "legs", "vary_blanket": True, "vary_body": True},
    ]
    cases = []
    for k in range(20):
        action = rng.uniform(-1.0, 1.0, size=4).astype(np.float32)
        cases.append((int(rng.integers(0, 2**32)), action, variants[k % len(variants)]))
    return cases


def _cli_args(seed: int, action: np.ndarray, kwargs: dict) -> list[str]:
    args = ["--seed", str(seed), "sim", "--action", ",".join(str(x) for x in action)]
    if "target" in kwargs:
        args += ["--target", kwargs["target"]]
    if kwargs.get("vary_blanket"):
        args.append("--vary-blanket")
    if kwargs.get("vary_body"):
        args.append("--vary-body")
    return args


@pytest.mark.parametrize(("seed", "action", "kwargs"), _pairs())
def test_step_reproduces_the_cli_reward_bits_and_counts(bedding_bin, seed, action, kwargs):
    report = sim_json(bedding_bin, *_cli_args(seed, action, kwargs))
    env = BeddingEnv(**kwargs)
    obs, _ = env.reset(seed=seed)
    _, reward, terminated, truncated, info = env.step(action)

    # The CLI prints the float32 reward as its shortest round-trip decimal: parsed as float32 it is the same value,
    # and widening both to float64 must give the same bits.
    cli_reward = np.float64(np.float32(report["reward"]["total"]))
    assert np.float64(reward).view(np.uint64) == cli_reward.view(np.uint64)
    for term in ("uncover_target", "uncover_nontarget", "cover_head", "distance"):
        assert np.float32(info["reward"][term]) == np.float32(report["reward"][term]), term
    for key in COUNT_KEYS:
        assert info["counts"][key] == report["counts"][key], key
    assert (info["tp"], info["fp"], info["fn"]) == (report["tp"], report["fp"], report["fn"])
    assert info["outcome"] == report["outcome"]
    assert info["clipped"] == report["clipped"]
    assert info["target"] == report["target"]
    np.testing.assert_array_equal(obs, np.asarray(report["observation"], dtype=np.float32))
    np.testing.assert_array_equal(info["release_m"], np.asarray(report["release_m"], dtype=np.float32))
    assert terminated is True
    assert truncated is False


def test_a_toml_config_file_builds_the_cli_scene(bedding_bin, tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text("[physics]\nsubsteps = 3\n\n[reward]\ndistance_penalty = 2.0\n")
    action = np.array([0.1, 0.4, -0.2, -0.6], dtype=np.float32)
    report = sim_json(bedding_bin, "--config", str(path), "--seed", "7", "sim", "--action", "0.1,0.4,-0.2,-0.6")
    env = BeddingEnv(config=path)
    env.reset(seed=7)
    _, reward, _, _, info = env.step(action)
    assert np.float32(reward) == np.float32(report["reward"]["total"])
    assert info["counts"] == report["counts"]

    same = BeddingEnv(config={"physics": {"substeps": 3}, "reward": {"distance_penalty": 2.0}})
    same.reset(seed=7)
    assert np.float32(same.step(action)[1]) == np.float32(report["reward"]["total"])


def test_the_default_config_is_the_cli_default(bedding_bin):
    from conftest import run_cli

    done = run_cli(bedding_bin, "config")
    assert done.returncode == 0
    assert bedding.Config.default().to_toml() == done.stdout
