"""The native vector environment: all N environments are built and stepped in Rust, in parallel on a private
thread pool, with the GIL released.

``gymnasium.make_vec("bedding/BeddingManipulation-v0", num_envs=N, vectorization_mode="vector_entry_point",
num_threads=T)`` returns a :class:`BeddingVectorEnv`. Sub-environment ``i`` behaves exactly as a single
:class:`bedding.env.BeddingEnv` reset with the same seed (``seed + i`` for an integer ``seed``, as
``gymnasium.vector.SyncVectorEnv`` does), whatever ``T`` is. Episodes are one step, so the autoreset mode is
``SAME_STEP``: ``step`` returns the next episodes' observations, with the finished ones' in ``info["final_obs"]``
and their step infos in ``info["final_info"]``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from bedding._native import Rollout, Scene, ThreadPool, build_scenes, rollout_pairs
from bedding.config import ConfigLike, make_config
from bedding.env import _check_render_mode
from bedding.spaces import action_space, draw_scene_seed, observation_space


class BeddingVectorEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """N bedding environments stepped together in Rust.

    Args:
        num_envs: the number of sub-environments (at least 1).
        num_threads: worker threads of the private pool (default: the machine's cores); results do not depend
            on it.
        target, vary_blanket, vary_body, config, render_mode, pose, substeps: as for
            :class:`bedding.env.BeddingEnv`.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": ["rgb_array"],
        "render_fps": 1,
        "autoreset_mode": AutoresetMode.SAME_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        num_threads: int | None = None,
        target: Any = None,
        vary_blanket: bool = False,
        vary_body: bool = False,
        config: ConfigLike = None,
        render_mode: str | None = None,
        pose: str = "random",
        substeps: int | None = None,
    ) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        _check_render_mode(render_mode, self.metadata["render_modes"])
        if pose not in ("random", "nominal"):
            raise ValueError(f"--pose: invalid value '{pose}' (possible values: nominal, random)")
        self.num_envs = int(num_envs)
        self.config = make_config(config, target=target, substeps=substeps)
        self.vary_blanket = bool(vary_blanket)
        self.vary_body = bool(vary_body)
        self.pose = pose
        self.render_mode = render_mode
        self.pool = ThreadPool(num_threads if num_threads is not None else (os.cpu_count() or 1))
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = action_space(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._scenes: list[Scene] | None = None
        self._rollouts: list[Rollout] | None = None

    @property
    def num_threads(self) -> int:
        """The private pool's thread count."""
        return self.pool.num_threads

    @property
    def scenes(self) -> list[Scene] | None:
        """The current scenes (None before the first reset)."""
        return None if self._scenes is None else list(self._scenes)

    def _scene_seeds(self, seeds: Sequence[int | None]) -> list[int]:
        """Reseeds each sub-environment's ``np_random`` like ``Env.reset(seed=...)``, then draws its scene seed."""
        out = []
        for i, seed in enumerate(seeds):
            if seed is not None:
                self._rngs[i], _ = seeding.np_random(int(seed))
                out.append(int(seed))
            else:
                if self._rngs[i] is None:
                    self._rngs[i], _ = seeding.np_random()
                out.append(draw_scene_seed(self._rngs[i]))
        return out

    def _build(self, scene_seeds: list[int]) -> list[Scene]:
        return build_scenes(
            self.config,
            scene_seeds,
            pose=self.pose,
            vary_blanket=self.vary_blanket,
            vary_body=self.vary_body,
            pool=self.pool,
        )

    def _reset_infos(self, scenes: list[Scene]) -> dict[str, Any]:
        infos: dict[str, Any] = {}
        for i, scene in enumerate(scenes):
            infos = self._add_info(infos, {"seed": scene.seed, "counts": scene.counts}, i)
        return infos

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Builds every sub-environment's scene in parallel; an integer ``seed`` seeds sub-environment i with
        ``seed + i``, a list gives one seed (or None) per sub-environment."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: {len(seeds)} seeds for {self.num_envs} environments")
        self._scenes = self._build(self._scene_seeds(seeds))
        self._rollouts = None
        obs = np.stack([s.observation for s in self._scenes])
        return obs, self._reset_infos(self._scenes)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Rolls out ``actions[i]`` in sub-environment i (all in parallel), then resets every one of them (each
        draws its next scene seed from its own ``np_random``)."""
        if self._scenes is None:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        actions = np.asarray(actions, dtype=np.float32)
        dim = self.config.action_dim
        if actions.shape != (self.num_envs, dim):
            raise ValueError(
                f"actions: expected shape ({self.num_envs}, {dim}) for action space {self.config.action_space}, "
                f"got {tuple(actions.shape)}"
            )
        scenes = self._scenes
        rollouts = rollout_pairs(scenes, actions, pool=self.pool)
        rewards = np.array([r.reward for r in rollouts], dtype=np.float64)
        terminations = np.ones(self.num_envs, dtype=np.bool_)
        truncations = np.zeros(self.num_envs, dtype=np.bool_)
        infos: dict[str, Any] = {}
        for i, (scene, rollout) in enumerate(zip(scenes, rollouts)):
            final = {"final_obs": scene.observation, "final_info": rollout.info()}
            infos = self._add_info(infos, final, i)
        self._rollouts = rollouts
        self._scenes = self._build(self._scene_seeds([None] * self.num_envs))
        obs = np.stack([s.observation for s in self._scenes])
        for i, scene in enumerate(self._scenes):
            infos = self._add_info(infos, {"seed": scene.seed, "counts": scene.counts}, i)
        return obs, rewards, terminations, truncations, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One picture per sub-environment: the before/after picture of its last rollout (the settled scene after
        a reset)."""
        if self.render_mode is None:
            return None
        if self._rollouts is not None:
            return tuple(r.picture() for r in self._rollouts)
        if self._scenes is not None:
            return tuple(s.picture() for s in self._scenes)
        raise ResetNeeded("Cannot call env.render() before calling env.reset()")

    def close_extras(self, **kwargs: Any) -> None:
        """Drops the scenes."""
        self._scenes = None
        self._rollouts = None
