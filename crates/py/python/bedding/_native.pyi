"""Type stubs of the native core ``bedding._native`` (PyO3)."""

from collections.abc import Callable, Sequence
from os import PathLike
from typing import Any, final

import numpy as np
import numpy.typing as npt

OBSERVATION_LEN: int
__version__: str

def target_names() -> list[str]:
    """The names of the 16 targets, in code order 0-15."""

def target_name(target: str | int) -> str:
    """The canonical name of a target given by name, alias or code (ValueError otherwise)."""

def observation_names() -> list[str]:
    """The names of the 12 observation components, in order."""

def eval_pose_seed(seed: int, episode: int) -> int:
    """The scene seed of episode ``episode`` of ``bedding eval --seed seed``: ``env.reset(seed=eval_pose_seed(seed,
    k))`` builds that episode's scene (poses a collection with the same seed never uses)."""

@final
class Config:
    """The whole configuration of ``bedding`` (immutable)."""

    @staticmethod
    def default() -> Config:
        """The built-in defaults (what ``bedding config`` prints)."""
    @staticmethod
    def load(path: str | PathLike[str]) -> Config:
        """Reads a TOML file over the defaults (OSError if unreadable, ValueError if invalid)."""
    @staticmethod
    def from_json(text: str) -> Config:
        """Reads the JSON text of a dict with the same keys and tables as the TOML file."""
    def to_toml(self) -> str:
        """The configuration as TOML text, in the format of ``bedding config``."""
    @property
    def seed(self) -> int:
        """The master seed."""
    @property
    def target(self) -> str:
        """The target's name."""
    @property
    def bed_half_extent_m(self) -> tuple[float, float]:
        """Half the mattress's width and length, metres."""
    @property
    def action_space(self) -> str:
        """The action space (``rollout.action_space``): ``pull``, ``via-point`` or ``two-pulls``."""
    @property
    def action_dim(self) -> int:
        """Numbers in one action of the action space: 4, 6 or 8."""
    def with_overrides(
        self,
        *,
        target: str | int | None = None,
        seed: int | None = None,
        substeps: int | None = None,
    ) -> Config:
        """A validated copy with the target, the master seed and the substeps replaced where given."""

@final
class ThreadPool:
    """A private pool of worker threads for parallel scene builds and rollouts."""

    def __init__(self, num_threads: int) -> None: ...
    @property
    def num_threads(self) -> int:
        """The number of threads."""

@final
class Scene:
    """A settled body with the dropped blanket, built exactly as ``bedding sim --seed S`` builds it."""

    @staticmethod
    def build(
        config: Config,
        seed: int,
        *,
        pose: str = "random",
        vary_blanket: bool = False,
        vary_body: bool = False,
    ) -> Scene:
        """Builds the scene of ``bedding sim --seed seed`` (GIL released)."""
    @property
    def seed(self) -> int: ...
    @property
    def target(self) -> str: ...
    @property
    def pose(self) -> str: ...
    @property
    def vary_blanket(self) -> bool: ...
    @property
    def vary_body(self) -> bool: ...
    @property
    def observation(self) -> npt.NDArray[np.float32]:
        """The 12-number pose observation."""
    @property
    def blanket_vertices(self) -> npt.NDArray[np.float32]:
        """The settled blanket's vertices, metres (V x 3)."""
    @property
    def triangles(self) -> npt.NDArray[np.uint32]:
        """The blanket's triangles (T x 3 vertex indices)."""
    @property
    def body_points(self) -> npt.NDArray[np.float32]:
        """The body points, metres (P x 3)."""
    @property
    def point_classes(self) -> npt.NDArray[np.uint8]:
        """0 target, 1 non-target, 2 head, per body point."""
    @property
    def covered(self) -> npt.NDArray[np.bool_]:
        """Which body points the settled blanket covers."""
    @property
    def capsules(self) -> npt.NDArray[np.float32]:
        """The body's capsules (C x 7: end a xyz, end b xyz, radius; metres)."""
    @property
    def counts(self) -> dict[str, int]:
        """The scored point sets after pruning."""
    @property
    def drop_steps(self) -> int: ...
    def rollout(self, action: npt.ArrayLike) -> Rollout:
        """Rolls out one action of the action space ((gx, gy, rx, ry) for a pull), each in [-1, 1]."""
    def rollout_batch(self, actions: npt.ArrayLike, *, pool: ThreadPool | None = None) -> list[Rollout]:
        """Rolls out every row of an N x D array (D the action space's dimension) in parallel."""
    def picture(self) -> npt.NDArray[np.uint8]:
        """The settled scene as an H x W x 3 picture."""

@final
class Rollout:
    """One rollout's result."""

    @property
    def reward(self) -> float:
        """``reward.total`` of ``bedding sim --json`` (a float32, widened)."""
    @property
    def action(self) -> npt.NDArray[np.float32]: ...
    @property
    def outcome(self) -> str:
        """ "completed" or "diverged"."""
    @property
    def blanket_vertices(self) -> npt.NDArray[np.float32]:
        """The blanket's vertices after the rollout, metres (V x 3)."""
    @property
    def covered(self) -> npt.NDArray[np.bool_]:
        """Which body points the blanket covers after the rollout."""
    @property
    def scene(self) -> Scene: ...
    def info(self) -> dict[str, Any]:
        """Reward terms, counts, TP/FP/FN/F1, outcome and divergence, clipped, grasp and release (metres)."""
    def picture(self) -> npt.NDArray[np.uint8]:
        """The before/after picture of ``bedding sim --png`` (H x W x 3)."""

def build_scenes(
    config: Config,
    seeds: list[int],
    *,
    pose: str = "random",
    vary_blanket: bool = False,
    vary_body: bool = False,
    pool: ThreadPool | None = None,
) -> list[Scene]:
    """Builds one scene per seed in parallel (GIL released)."""

def rollout_pairs(scenes: list[Scene], actions: npt.ArrayLike, *, pool: ThreadPool | None = None) -> list[Rollout]:
    """Rolls out actions[i] on scenes[i] in parallel (GIL released)."""

@final
class Policy:
    """A trained model file of ``bedding train`` (supervised MLP or PPO)."""

    @property
    def target(self) -> str:
        """The target it acts for: the model's, or the one a conditioned model was loaded for."""
    @property
    def targets(self) -> list[str] | None:
        """A conditioned model's trained targets (code order); None for a per-target model."""
    @property
    def kind(self) -> str:
        """ "mlp" or "ppo"."""
    def act(self, observation: npt.ArrayLike, *, sample: bool = False, seed: int = 1) -> npt.NDArray[np.float32]:
        """The action for a 12-number observation (``bedding act``)."""

def load_policy(path: str | PathLike[str], *, target: str | None = None) -> Policy:
    """Reads a model file (OSError if unreadable, ValueError if invalid or of another target). A conditioned model
    (``bedding train`` with several ``--data``) needs ``target``, one of its trained targets, and acts for it."""

def collect(
    *,
    target: str | int | None = None,
    rollouts: int | None = None,
    poses: int | None = None,
    out: str | PathLike[str] | None = None,
    resume: bool = False,
    vary_blanket: bool = False,
    vary_body: bool = False,
    shard: str | None = None,
    warm_start: str | PathLike[str] | None = None,
    seed: int | None = None,
    config: Config | None = None,
    progress: Callable[[dict[str, Any]], object] | None = None,
) -> dict[str, Any]:
    """``bedding collect``: the CMA-ES collection into a resumable JSON Lines file (the CLI's bytes); returns the
    summary of ``bedding --json collect`` without timing. ``rollouts`` defaults to 5000 (or ``poses`` instead);
    ``shard`` is ``"K/N"``; ``warm_start`` a model file whose action starts each pose's CMA-ES. Ctrl-C stops after
    a whole generation and raises KeyboardInterrupt."""

def merge(out: str | PathLike[str], files: Sequence[str | PathLike[str]]) -> dict[str, Any]:
    """``bedding merge OUT FILE...``: joins the finished shard files of one collection plan (``collect(...,
    shard="K/N")``) into the new file ``out`` in pose order, for a pose-count plan the bytes of the unsharded
    collection; returns the summary of ``bedding --json merge`` (``out``, ``shards``, ``rollouts``). An existing
    ``out`` raises FileExistsError (never overwritten), an unreadable shard OSError, other plans or a missing,
    repeated or unfinished shard ValueError, each with the CLI's one-line message."""

def train(
    data: str | PathLike[str],
    *,
    out: str | PathLike[str] | None = None,
    epochs: int = 100,
    batch_size: int = 8,
    learning_rate: float = 1e-3,
    min_reward: float = 90.0,
    best_per_pose: bool = False,
    pairs_per_pose: int = 1,
    standardise: bool = False,
    holdout: float = 0.1,
    seed: int | None = None,
    config: Config | None = None,
    progress: Callable[[dict[str, Any]], object] | None = None,
) -> dict[str, Any]:
    """``bedding train --algo mlp``: the supervised policy (the CLI's model and log bytes); returns the report of
    ``bedding --json train`` without timing. ``progress`` sees every epoch; Ctrl-C stops, writes nothing, raises."""

def train_ppo(
    *,
    target: str | int | None = None,
    rollouts: int = 5000,
    out: str | PathLike[str] | None = None,
    preset: str = "tuned",
    batch_rollouts: int | None = None,
    ppo_epochs: int | None = None,
    entropy_coeff: float | None = None,
    checkpoint_every: int = 10,
    resume: bool = False,
    seed: int | None = None,
    config: Config | None = None,
    progress: Callable[[dict[str, Any]], object] | None = None,
) -> dict[str, Any]:
    """``bedding train --algo ppo``: PPO on fresh poses (the CLI's model, log and checkpoint bytes); returns the
    report of ``bedding --json train --algo ppo`` without timing. Ctrl-C stops before the next iteration, writes a
    checkpoint that ``resume=True`` continues, and raises KeyboardInterrupt."""

def evaluate(
    model: str | PathLike[str] | None = None,
    *,
    episodes: int = 100,
    vary_blanket: bool = False,
    vary_body: bool = False,
    policy: str = "model",
    target: str | int | None = None,
    oracle_rollouts: int = 300,
    sample: bool = False,
    seed: int | None = None,
    config: Config | None = None,
    progress: Callable[[dict[str, Any]], object] | None = None,
) -> dict[str, Any]:
    """``bedding eval``: the report of ``bedding --json eval`` without timing; ``policy`` is "model", "random" or
    "oracle". ``progress`` sees every episode as it finishes."""
