"""Episodes per second of the environments against the simulator's own times (``bedding sim --json`` timing_ms).

    python crates/py/examples/throughput.py --bedding target/release/bedding --episodes 12

Prints, for the same seeds and action: the Rust scene + rollout time of ``bedding sim`` (inside the process, no
start-up), one ``BeddingEnv`` (reset + step), and the vector environment on 1 and 2 threads. Runs alternate so that
a busy machine disturbs every row alike; the numbers are medians per episode.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import time

import gymnasium as gym
import numpy as np

import bedding
from bedding.env import BeddingEnv

ACTION = np.array([0.0, 0.476, 0.0, -0.514], dtype=np.float32)


def cli_ms(binary: str, seed: int) -> float:
    text = ",".join(str(x) for x in ACTION)
    out = subprocess.run(
        [binary, "--json", "--seed", str(seed), "sim", "--action", text], capture_output=True, text=True, check=True
    )
    t = json.loads(out.stdout)["timing_ms"]
    return t["scene"] + t["rollout"]


def env_ms(env: BeddingEnv, seed: int) -> float:
    t0 = time.perf_counter()
    env.reset(seed=seed)
    env.step(ACTION)
    return (time.perf_counter() - t0) * 1e3


def vec_ms(envs) -> float:
    """Per-episode wall time of one vector step: N rollouts, then N new scenes (the SAME_STEP autoreset)."""
    n = envs.num_envs
    t0 = time.perf_counter()
    envs.step(np.tile(ACTION, (n, 1)))
    return (time.perf_counter() - t0) * 1e3 / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bedding", required=True, help="the bedding binary")
    ap.add_argument("--episodes", type=int, default=12)
    ap.add_argument("--num-envs", type=int, default=4)
    args = ap.parse_args()

    env = BeddingEnv()
    vec = {
        t: gym.make_vec(bedding.ENV_ID, num_envs=args.num_envs, vectorization_mode="vector_entry_point", num_threads=t)
        for t in (1, 2)
    }
    rows: dict[str, list[float]] = {"bedding sim (scene + rollout)": [], "BeddingEnv reset + step": []}
    rows.update({f"vector env, {t} thread(s)": [] for t in vec})
    for envs in vec.values():
        envs.reset(seed=100)
    for k in range(args.episodes):
        seed = 100 + k
        rows["bedding sim (scene + rollout)"].append(cli_ms(args.bedding, seed))
        rows["BeddingEnv reset + step"].append(env_ms(env, seed))
        if k % args.num_envs == 0:
            for t, envs in vec.items():
                rows[f"vector env, {t} thread(s)"].append(vec_ms(envs))
    base = statistics.median(rows["bedding sim (scene + rollout)"])
    for name, values in rows.items():
        ms = statistics.median(values)
        print(f"{name:32s} {ms:8.1f} ms/episode  {1e3 / ms:6.2f} episodes/s  {ms / base:5.3f} x bedding sim")


if __name__ == "__main__":
    main()
