"""The Gymnasium environment: registration, spaces, one-step episodes, seeding, info, picture, check_env."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bedding
from bedding.env import BeddingEnv

ACTION = np.array([0.0, 0.5, 0.0, -0.5], dtype=np.float32)


def test_importing_the_package_registers_the_environment():
    assert bedding.ENV_ID in gym.registry
    env = gym.make(bedding.ENV_ID, target="right-arm")
    assert isinstance(env.unwrapped, BeddingEnv)
    assert env.unwrapped.config.target == "right-arm"
    env.close()


def test_check_env_passes_without_warnings():
    env = gym.make(bedding.ENV_ID, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_spaces_are_float32_with_finite_bounds():
    env = BeddingEnv()
    assert env.observation_space.shape == (12,)
    assert env.observation_space.dtype == np.float32
    assert np.all(np.isfinite(env.observation_space.low))
    assert np.all(np.isfinite(env.observation_space.high))
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (4,), np.float32)


def test_the_action_space_follows_the_configured_space():
    for space, dim in [("pull", 4), ("via-point", 6), ("two-pulls", 8)]:
        env = BeddingEnv(config={"rollout": {"action_space": space}})
        assert env.config.action_space == space
        assert env.action_space == gym.spaces.Box(-1.0, 1.0, (dim,), np.float32)


def test_an_action_of_another_size_raises_value_error_and_the_right_size_steps():
    env = BeddingEnv(config={"rollout": {"action_space": "via-point"}})
    env.reset(seed=3)
    with pytest.raises(ValueError, match="expected 6 comma-separated numbers for action space via-point"):
        env.step(ACTION)
    # A via point at the release point is the pull, to the bit (docs/ACTIONS.md).
    via = np.array([0.0, 0.5, 0.0, -0.5, 0.0, -0.5], dtype=np.float32)
    _, reward, *_ = env.step(via)
    pull = BeddingEnv()
    pull.reset(seed=3)
    assert reward == pull.step(ACTION)[1]


def test_an_episode_is_one_step_and_info_carries_the_breakdown():
    env = BeddingEnv()
    obs, reset_info = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs in env.observation_space
    assert reset_info["seed"] == 3
    obs2, reward, terminated, truncated, info = env.step(ACTION)
    assert (terminated, truncated) == (True, False)
    np.testing.assert_array_equal(obs, obs2)
    assert isinstance(reward, float)
    assert reward == info["reward"]["total"]
    for key in (
        "counts",
        "tp",
        "fp",
        "fn",
        "f1",
        "outcome",
        "diverged",
        "clipped",
        "grasp_m",
        "release_m",
    ):
        assert key in info, key
    assert info["outcome"] == "completed" and info["diverged"] is None
    assert info["grasp_m"].shape == (2,)


def test_reset_without_a_seed_draws_from_np_random():
    a, b = BeddingEnv(), BeddingEnv()
    a.reset(seed=11)
    b.reset(seed=11)
    obs_a, info_a = a.reset()
    obs_b, info_b = b.reset()
    assert info_a["seed"] == info_b["seed"] != 11
    np.testing.assert_array_equal(obs_a, obs_b)


def test_render_returns_an_rgb_picture_before_and_after_the_step():
    env = BeddingEnv(render_mode="rgb_array")
    env.reset(seed=1)
    before = env.render()
    env.step(ACTION)
    after = env.render()
    for frame in (before, after):
        assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert before.shape == after.shape
    assert not np.array_equal(before, after)


def test_step_before_reset_raises():
    with pytest.raises(gym.error.ResetNeeded):
        BeddingEnv().step(ACTION)


def test_targets_accept_names_aliases_and_codes():
    assert bedding.target_names()[4] == BeddingEnv(target=4).config.target
    assert BeddingEnv(target="legs").config.target == "lower-legs"
    assert len(bedding.target_names()) == 16
