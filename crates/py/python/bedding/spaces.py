"""The observation and action spaces shared by the single and the vector environment."""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from bedding._native import Config

#: Margin around the mattress for the joint positions of the observation, metres.
POSITION_MARGIN_M = 1.0


def observation_space(config: Config) -> spaces.Box:
    """The 12-number observation: x, y (metres, within the mattress plus a 1 m margin) and yaw (radians, in
    [-pi, pi]) of the right knee, left knee, right elbow and left elbow; float32, finite bounds."""
    half_x, half_y = config.bed_half_extent_m
    reach = max(half_x, half_y) + POSITION_MARGIN_M
    one = np.array([reach, reach, math.pi], dtype=np.float32)
    high = np.tile(one, 4)
    return spaces.Box(low=-high, high=high, dtype=np.float32)


def action_space(config: Config) -> spaces.Box:
    """The action of the configured action space (``rollout.action_space``, docs/ACTIONS.md) in normalised bed
    units, each in [-1, 1]: (gx, gy, rx, ry) for ``pull``, (gx, gy, vx, vy, rx, ry) for ``via-point``, both pulls'
    four for ``two-pulls``."""
    return spaces.Box(low=-1.0, high=1.0, shape=(config.action_dim,), dtype=np.float32)


def draw_scene_seed(rng: np.random.Generator) -> int:
    """A scene seed drawn from an environment's ``np_random`` (``reset()`` without a seed)."""
    return int(rng.integers(0, 2**63, dtype=np.int64))
