"""bedding: the "Bodies Uncovered" bedding-manipulation task over a fast Rust simulator.

A robot grasps a blanket lying over a person in bed at one point, pulls it in a straight line and lets go; the
body points left uncovered are scored. This package offers

- a Gymnasium environment, registered on import as ``bedding/BeddingManipulation-v0``
  (:class:`bedding.env.BeddingEnv`), and a native vector environment
  (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``, :class:`bedding.vector.BeddingVectorEnv`);
- the lower-level API: :class:`Config`, :class:`Scene` (built from a seed exactly as ``bedding sim --seed S``),
  :meth:`Scene.rollout` / :meth:`Scene.rollout_batch`, :class:`Rollout`, :func:`build_scenes`,
  :func:`rollout_pairs` and :class:`ThreadPool`;
- :func:`load_policy`: a model file of ``bedding train`` and its actions (``bedding act``);
- :func:`collect`, :func:`train`, :func:`train_ppo`, :func:`evaluate`: ``bedding collect``, ``bedding train``
  (``--algo mlp`` / ``ppo``) and ``bedding eval`` as functions (the same files and reports), with a ``progress``
  callback; Ctrl-C stops them cleanly and raises :class:`KeyboardInterrupt` (a collection or a PPO run stays
  resumable with ``resume=True``); :func:`eval_pose_seed`: the scene seed of an episode of ``bedding eval``;
- :func:`merge`: ``bedding merge``, the shard files of one collection (``collect(..., shard="K/N")``) joined into
  the bytes of the unsharded file.

Bad input raises :class:`ValueError` (or :class:`OSError` for a file) with the command line's one-line message.
"""

from __future__ import annotations

import gymnasium

from bedding._native import (
    OBSERVATION_LEN,
    Config,
    Policy,
    Rollout,
    Scene,
    ThreadPool,
    __version__,
    build_scenes,
    collect,
    eval_pose_seed,
    evaluate,
    load_policy,
    merge,
    observation_names,
    rollout_pairs,
    target_name,
    target_names,
    train,
    train_ppo,
)
from bedding.config import make_config

ENV_ID = "bedding/BeddingManipulation-v0"
"""The Gymnasium id of the environment."""

__all__ = [
    "ENV_ID",
    "OBSERVATION_LEN",
    "Config",
    "Policy",
    "Rollout",
    "Scene",
    "ThreadPool",
    "__version__",
    "build_scenes",
    "collect",
    "eval_pose_seed",
    "evaluate",
    "load_policy",
    "make_config",
    "merge",
    "observation_names",
    "rollout_pairs",
    "target_name",
    "target_names",
    "train",
    "train_ppo",
]


def _register() -> None:
    """Registers ``bedding/BeddingManipulation-v0`` (once; importing the package twice is harmless)."""
    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=ENV_ID,
        entry_point="bedding.env:BeddingEnv",
        vector_entry_point="bedding.vector:BeddingVectorEnv",
        nondeterministic=False,
    )


_register()
