"""The native vector environment equals N single environments with the same seeds, whatever the thread count."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, VectorEnv

import bedding
from bedding.env import BeddingEnv
from bedding.vector import BeddingVectorEnv

N = 3
SEED = 40


def _actions(step: int) -> np.ndarray:
    rng = np.random.default_rng(step)
    return rng.uniform(-1.0, 1.0, size=(N, 4)).astype(np.float32)


def _singles(kwargs: dict, steps: int):
    """Per step: observations, rewards and final step infos of N single environments (SyncVectorEnv's seeding)."""
    envs = [BeddingEnv(**kwargs) for _ in range(N)]
    obs = [env.reset(seed=SEED + i)[0] for i, env in enumerate(envs)]
    history = [np.stack(obs)]
    rewards, infos = [], []
    for step in range(steps):
        actions = _actions(step)
        out = [env.step(actions[i]) for i, env in enumerate(envs)]
        rewards.append(np.array([o[1] for o in out]))
        infos.append([o[4] for o in out])
        history.append(np.stack([env.reset()[0] for env in envs]))
    return history, rewards, infos


def test_make_vec_returns_the_native_vector_env():
    envs = gym.make_vec(bedding.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", num_threads=1)
    assert isinstance(envs, VectorEnv)
    assert isinstance(envs.unwrapped, BeddingVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert envs.unwrapped.num_threads == 1
    assert envs.observation_space.shape == (2, 12)
    assert envs.action_space.shape == (2, 4)
    envs.close()


@pytest.mark.parametrize("num_threads", [1, 2])
def test_vector_env_equals_single_envs_with_the_same_seeds(num_threads):
    kwargs = {"target": "upper-body", "vary_blanket": True}
    history, rewards, infos = _singles(kwargs, steps=2)
    envs = gym.make_vec(
        bedding.ENV_ID,
        num_envs=N,
        vectorization_mode="vector_entry_point",
        num_threads=num_threads,
        **kwargs,
    )
    obs, _ = envs.reset(seed=SEED)
    np.testing.assert_array_equal(obs, history[0])
    for step in range(2):
        obs, reward, terminated, truncated, info = envs.step(_actions(step))
        np.testing.assert_array_equal(reward, rewards[step])
        assert reward.view(np.uint64).tolist() == rewards[step].view(np.uint64).tolist()
        assert terminated.all() and not truncated.any()
        np.testing.assert_array_equal(obs, history[step + 1])
        np.testing.assert_array_equal(info["final_obs"][0], history[step][0])
        final = info["final_info"]
        for i in range(N):
            assert final["counts"]["target_uncovered"][i] == infos[step][i]["counts"]["target_uncovered"]
            assert final["tp"][i] == infos[step][i]["tp"]
            assert final["outcome"][i] == infos[step][i]["outcome"]
    envs.close()


def test_vector_render_gives_one_picture_per_env():
    envs = BeddingVectorEnv(num_envs=2, num_threads=2, render_mode="rgb_array")
    envs.reset(seed=1)
    frames = envs.render()
    assert len(frames) == 2 and all(f.dtype == np.uint8 and f.shape[2] == 3 for f in frames)


def test_vector_env_rejects_bad_input():
    with pytest.raises(ValueError, match="--threads must be at least 1"):
        BeddingVectorEnv(num_envs=2, num_threads=0)
    envs = BeddingVectorEnv(num_envs=2, num_threads=1)
    envs.reset(seed=1)
    with pytest.raises(ValueError, match=r"expected shape \(2, 4\) for action space pull"):
        envs.step(np.zeros((3, 4), dtype=np.float32))
    with pytest.raises(ValueError, match="actions row 1: component 2 \\(release x\\) is 2"):
        envs.step(np.array([[0, 0, 0, 0], [0, 0, 2, 0]], dtype=np.float32))


def test_vector_env_takes_actions_of_the_configured_space():
    envs = BeddingVectorEnv(num_envs=2, num_threads=1, config={"rollout": {"action_space": "two-pulls"}})
    assert envs.single_action_space.shape == (8,)
    assert envs.action_space.shape == (2, 8)
    envs.reset(seed=1)
    with pytest.raises(ValueError, match=r"expected shape \(2, 8\) for action space two-pulls"):
        envs.step(np.zeros((2, 4), dtype=np.float32))
    _, rewards, *_ = envs.step(np.zeros((2, 8), dtype=np.float32))
    assert rewards.shape == (2,)
    envs.close()
