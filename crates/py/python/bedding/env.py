"""``bedding/BeddingManipulation-v0``: one bedding-manipulation episode per reset.

``reset(seed=S)`` builds exactly the scene ``bedding sim --seed S`` builds (same configuration, target and
variations), and ``step(a)`` rolls out ``a`` from it: the reward has the bits of ``reward.total`` of
``bedding sim --seed S --action a --json``. Episodes are one step long.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded

from bedding._native import Rollout, Scene
from bedding.config import ConfigLike, make_config
from bedding.spaces import action_space, draw_scene_seed, observation_space


def _check_render_mode(render_mode: str | None, modes: list[str]) -> None:
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode: invalid value {render_mode!r} (possible values: {', '.join(modes)})")


class BeddingEnv(gym.Env[np.ndarray, np.ndarray]):
    """The bedding-manipulation task of "Bodies Uncovered" as a one-step Gymnasium environment.

    Args:
        target: the body part to uncover: one of the 16 names (``lower-legs``, ``right-arm``, ...), an alias
            (``legs``) or the reference's code 0-15; default: the configuration's (``lower-legs``).
        vary_blanket: draw the blanket's drop pose (``bedding sim --vary-blanket``).
        vary_body: draw the body shape (``bedding sim --vary-body``).
        config: a TOML file's path or a dict with the same keys as ``bedding config``, or a
            :class:`bedding.Config`.
        render_mode: ``None`` or ``"rgb_array"`` (the before/after picture of ``bedding sim --png``).
        pose: ``"random"`` (default) or ``"nominal"`` (``bedding sim --pose``).
        substeps: XPBD substeps per control step (``bedding sim --substeps``).

    Observation: 12 float32 (x, y in metres and yaw in radians of both knees and both elbows).
    Action: Box(-1, 1, (4,), float32): grasp x, grasp y, release x, release y in normalised bed units; with
    ``rollout.action_space`` ``via-point`` (6,) with a via point between them, ``two-pulls`` (8,) two pulls
    (docs/ACTIONS.md). An action of another size raises ValueError.
    Reward: the task's reward (float32 widened to float). ``terminated`` is always True, ``truncated`` False.
    ``info`` of ``step``: ``reward`` (total and the four terms), ``counts``, ``tp``, ``fp``, ``fn``, ``f1``,
    ``outcome`` and ``diverged`` (step, phase, reason), ``clipped``, ``grasp_m``, ``grasped_vertex_m``,
    ``release_m`` (metres, of the first pull), ``nearest_vertex_m``, ``action_space``, ``pulls`` (each pull's points),
    ``steps``, ``seed``, ``target``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 1}  # noqa: RUF012

    def __init__(
        self,
        target: Any = None,
        vary_blanket: bool = False,
        vary_body: bool = False,
        config: ConfigLike = None,
        render_mode: str | None = None,
        pose: str = "random",
        substeps: int | None = None,
    ) -> None:
        _check_render_mode(render_mode, self.metadata["render_modes"])
        if pose not in ("random", "nominal"):
            raise ValueError(f"--pose: invalid value '{pose}' (possible values: nominal, random)")
        self.config = make_config(config, target=target, substeps=substeps)
        self.vary_blanket = bool(vary_blanket)
        self.vary_body = bool(vary_body)
        self.pose = pose
        self.render_mode = render_mode
        self.observation_space = observation_space(self.config)
        self.action_space = action_space(self.config)
        self._scene: Scene | None = None
        self._rollout: Rollout | None = None

    @property
    def scene(self) -> Scene | None:
        """The current scene (None before the first reset)."""
        return self._scene

    @property
    def last_rollout(self) -> Rollout | None:
        """The rollout of the last step (None after a reset)."""
        return self._rollout

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Builds the scene of ``bedding sim --seed seed`` (a seed drawn from ``np_random`` when None).

        ``options`` may hold ``scene_seed``: build that scene without reseeding ``np_random``.
        """
        super().reset(seed=seed)
        if options is not None and "scene_seed" in options:
            scene_seed = int(options["scene_seed"])
        elif seed is not None:
            scene_seed = int(seed)
        else:
            scene_seed = draw_scene_seed(self.np_random)
        self._scene = Scene.build(
            self.config,
            scene_seed,
            pose=self.pose,
            vary_blanket=self.vary_blanket,
            vary_body=self.vary_body,
        )
        self._rollout = None
        return self._scene.observation, {"seed": scene_seed, "counts": self._scene.counts}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Rolls out ``action`` from the scene; the episode ends (``terminated=True``)."""
        if self._scene is None:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        self._rollout = self._scene.rollout(np.asarray(action, dtype=np.float32))
        return (
            self._scene.observation,
            float(self._rollout.reward),
            True,
            False,
            self._rollout.info(),
        )

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """The before/after picture of the last step (the settled scene after a reset), H x W x 3 uint8."""
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Pass render_mode="rgb_array" to gymnasium.make.'
            )
            return None
        if self._rollout is not None:
            return self._rollout.picture()
        if self._scene is not None:
            return self._scene.picture()
        raise ResetNeeded("Cannot call env.render() before calling env.reset()")
