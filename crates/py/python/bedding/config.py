"""The ``config`` keyword argument: a TOML path, a dict with the same keys as ``bedding config``, or a Config."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from typing import Any, Union

from bedding._native import Config

ConfigLike = Union[str, "os.PathLike[str]", Mapping[str, Any], Config, None]
"""What the environments accept as ``config``."""


def _plain(value: Any, key: str) -> Any:
    """A dict value as JSON-ready data (numpy scalars and arrays become Python numbers and lists)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v, f"{key}.{k}" if key else str(k)) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, key) for v in value]
    if hasattr(value, "tolist"):
        return value.tolist()
    if value is None:
        raise ValueError(f"config: {key} is None (leave the key out to keep its default)")
    return value


def make_config(
    config: ConfigLike = None,
    *,
    target: Any = None,
    seed: int | None = None,
    substeps: int | None = None,
) -> Config:
    """Builds a validated :class:`Config` as the command line does: the defaults, then ``config`` (a TOML file's
    path, a dict with the same keys and tables, or a Config), then ``target`` (a name, an alias or a code 0-15),
    ``seed`` and ``substeps`` (XPBD substeps per control step).

    Raises:
        OSError: the TOML file cannot be read.
        ValueError: an unknown key, a bad value or an invalid target, with the command line's message.
        TypeError: ``config`` is none of the above.
    """
    if config is None:
        base = Config.default()
    elif isinstance(config, Config):
        base = config
    elif isinstance(config, (str, os.PathLike)):
        base = Config.load(os.fspath(config))
    elif isinstance(config, Mapping):
        base = Config.from_json(json.dumps(_plain(config, "")))
    else:
        raise TypeError(f"config must be a TOML path, a dict or a bedding.Config, not {type(config).__name__}")
    if target is None and seed is None and substeps is None:
        return base
    return base.with_overrides(target=target, seed=seed, substeps=substeps)
