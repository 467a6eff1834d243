"""Stable-Baselines3 PPO, off the shelf, on ``bedding/BeddingManipulation-v0``, then a seeded evaluation.

    pip install stable-baselines3==2.9.2 torch   # beside the bedding package; torch is large (not in CI)
    python crates/py/examples/train_sb3.py --target lower-legs --episodes 3072 --envs 2 --seed 1

Training: SB3's ``PPO("MlpPolicy")`` with its defaults (64-64 tanh networks for actor and critic, a state-independent
Gaussian with initial sigma 1 unless ``--log-std-init``, learning rate 3e-4, 10 epochs, clip 0.2, no entropy bonus)
except ``n_steps`` (``--n-steps``, 64 per environment per update: SB3's 2048 would be one update in a few thousand
episodes) and ``batch_size`` 64, on ``--envs``
copies of the environment in SB3's own ``SubprocVecEnv`` (``--vec subproc``, one process each) or
``DummyVecEnv`` (``--vec dummy``, in this process), seeded by SB3 (``make_vec_env(seed=S)``: copy i starts at scene
seed S + i, later scenes come from its ``np_random``). Episodes are one step long, so ``--episodes`` is also
the number of environment steps; the reward is divided by 100 for training only (the task's rewards reach +100
and several hundred below zero, and SB3 clips the gradient norm of actor and critic together, so an unscaled critic
loss would drown the policy's gradient). Torch runs on one thread: the network is tiny and the simulator uses the cores.
Measured (crates/py/README.md): with sigma 1 the policy learns to move nothing (F1 0 on lower-legs and
right-lower-leg after 3072 episodes); ``--log-std-init -1`` (sigma 0.37) reaches F1 0.49 on lower-legs.

Evaluation: the deterministic policy (the Gaussian's mean, clipped to the action box) on 100 episodes whose scenes
are those of ``bedding eval --seed S --episodes 100``: episode k resets to scene seed
``bedding.eval_pose_seed(S, k)``, k = 0..99, poses never used in training. Prints the mean F1 and the mean reward
+- its standard deviation (the unscaled reward), comparable with the table of ``bedding eval`` (docs/results).
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import bedding

REWARD_SCALE = 100.0
"""Training rewards are the task's rewards divided by this."""


def make_env(target: str, scale: float = 1.0, **kwargs: Any) -> gym.Env:
    """The environment for ``target``; rewards divided by ``scale``."""
    env = gym.make(bedding.ENV_ID, target=target, **kwargs)
    if scale != 1.0:
        env = gym.wrappers.TransformReward(env, lambda r: r / scale)
    return env


def train(
    *,
    target: str,
    episodes: int,
    envs: int,
    seed: int,
    vec: str = "subproc",
    n_steps: int = 64,
    log_std_init: float = 0.0,
    verbose: int = 0,
) -> PPO:
    """PPO for ``episodes`` one-step episodes on ``envs`` environments (``n_steps`` each per update); the Gaussian's
    initial log standard deviation is ``log_std_init`` (SB3's default 0: sigma 1)."""
    vec_env = make_vec_env(
        make_env,
        n_envs=envs,
        seed=seed,
        env_kwargs={"target": target, "scale": REWARD_SCALE},
        vec_env_cls=SubprocVecEnv if vec == "subproc" else DummyVecEnv,
    )
    try:
        model = PPO(
            "MlpPolicy",
            vec_env,
            n_steps=n_steps,
            batch_size=64,
            policy_kwargs={"log_std_init": log_std_init},
            seed=seed,
            device="cpu",
            verbose=verbose,
        )
        model.learn(total_timesteps=episodes)
    finally:
        vec_env.close()
    return model


def evaluate(model: PPO, *, target: str, seed: int, episodes: int = 100) -> dict[str, float]:
    """The deterministic policy on the scenes of ``bedding eval --seed seed``: mean F1, mean and std of reward."""
    env = make_env(target)
    f1, reward = [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=bedding.eval_pose_seed(seed, k))
        action, _ = model.predict(obs, deterministic=True)
        _, r, _, _, info = env.step(np.clip(action, -1.0, 1.0))
        f1.append(info["f1"])
        reward.append(float(r))
    env.close()
    return {
        "episodes": episodes,
        "mean_f1": statistics.fmean(f1),
        "mean_reward": statistics.fmean(reward),
        "std_reward": statistics.pstdev(reward),
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--target", default="lower-legs", help="target body part (a name, an alias or a code 0-15)")
    p.add_argument("--episodes", type=int, default=3072, help="training budget in one-step episodes (default 3072)")
    p.add_argument("--envs", type=int, default=2, help="parallel environments (default 2)")
    p.add_argument("--vec", choices=["subproc", "dummy"], default="subproc", help="SB3 vector environment class")
    p.add_argument("--n-steps", type=int, default=64, help="steps per environment per PPO update (default 64)")
    p.add_argument("--log-std-init", type=float, default=0.0, help="initial log std of the policy (SB3 default 0)")
    p.add_argument("--seed", type=int, default=1, help="seed of training (SB3, torch, scenes) and evaluation")
    p.add_argument("--eval-episodes", type=int, default=100, help="evaluation episodes (default 100)")
    p.add_argument("--save", help="write the trained SB3 model here (a .zip), if given")
    p.add_argument("--verbose", action="store_true", help="print SB3's table after every update")
    args = p.parse_args(argv)
    if min(args.episodes, args.envs, args.n_steps, args.eval_episodes) < 1:
        p.error("--episodes, --envs, --n-steps and --eval-episodes must be at least 1")
    target = bedding.target_name(args.target)
    torch.set_num_threads(1)
    started = time.perf_counter()
    model = train(
        target=target,
        episodes=args.episodes,
        envs=args.envs,
        seed=args.seed,
        vec=args.vec,
        n_steps=args.n_steps,
        log_std_init=args.log_std_init,
        verbose=int(args.verbose),
    )
    trained = time.perf_counter() - started
    if args.save:
        model.save(args.save)
    result = evaluate(model, target=target, seed=args.seed, episodes=args.eval_episodes)
    total = time.perf_counter() - started
    print(
        f"target {target}: PPO (stable-baselines3) on {model.num_timesteps} episodes, {args.envs} {args.vec} envs, "
        f"n_steps {args.n_steps}, log_std_init {args.log_std_init}"
    )
    print(
        f"evaluation ({result['episodes']} episodes, scenes of `bedding eval --seed {args.seed}`): "
        f"mean F1 {result['mean_f1']:.3f}, mean reward {result['mean_reward']:.1f} +- {result['std_reward']:.1f}"
    )
    print(f"wall time: training {trained:.0f} s, total {total:.0f} s")


if __name__ == "__main__":
    main()
