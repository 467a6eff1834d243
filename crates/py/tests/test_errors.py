"""Bad input raises ValueError / OSError with the command line's one-line message; nothing kills the interpreter."""

from __future__ import annotations

import numpy as np
import pytest

import bedding
from bedding.env import BeddingEnv
from conftest import cli_error


def _message(excinfo: pytest.ExceptionInfo) -> str:
    return str(excinfo.value)


def test_an_unknown_target_has_the_cli_message(bedding_bin):
    expected = cli_error(bedding_bin, "sim", "--action", "0,0,0,0", "--target", "tail")
    with pytest.raises(ValueError) as excinfo:
        BeddingEnv(target="tail")
    assert _message(excinfo) == expected


@pytest.mark.parametrize(
    ("action", "text"),
    [
        ([0.0, 0.0, 1.5, 0.0], "0,0,1.5,0"),
        ([0.0, float("nan"), 0.0, 0.0], "0,NaN,0,0"),
        ([0.0, 0.0, 0.0], "0,0,0"),
    ],
)
def test_a_bad_action_has_the_cli_message(bedding_bin, action, text):
    expected = cli_error(bedding_bin, "sim", "--action", text)
    env = BeddingEnv()
    env.reset(seed=1)
    with pytest.raises(ValueError) as excinfo:
        env.step(np.array(action, dtype=np.float32))
    assert _message(excinfo) == expected


def test_an_unreadable_config_file_is_an_os_error_with_the_cli_message(bedding_bin, tmp_path):
    missing = tmp_path / "missing.toml"
    expected = cli_error(bedding_bin, "--config", str(missing), "config")
    with pytest.raises(OSError) as excinfo:
        BeddingEnv(config=missing)
    assert _message(excinfo) == expected


def test_a_bad_config_file_has_the_cli_message(bedding_bin, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("seed = 3\n[physics]\nsubstep = 3\n")
    expected = cli_error(bedding_bin, "--config", str(path), "config")
    with pytest.raises(ValueError) as excinfo:
        BeddingEnv(config=path)
    assert _message(excinfo) == expected


def test_an_invalid_config_value_has_the_cli_message(bedding_bin, tmp_path):
    path = tmp_path / "zero.toml"
    path.write_text("[physics]\nsubsteps = 0\n")
    expected = cli_error(bedding_bin, "--config", str(path), "sim", "--action", "0,0,0,0")
    with pytest.raises(ValueError) as excinfo:
        BeddingEnv(config={"physics": {"substeps": 0}})
    assert _message(excinfo) == expected


def test_an_unknown_config_dict_key_is_a_value_error():
    with pytest.raises(ValueError, match="^config: unknown field `substep`"):
        BeddingEnv(config={"physics": {"substep": 3}})
    with pytest.raises(ValueError, match="is None"):
        BeddingEnv(config={"seed": None})
    with pytest.raises(TypeError):
        BeddingEnv(config=3)


def test_bad_keyword_values_are_value_errors():
    with pytest.raises(ValueError, match="render_mode"):
        BeddingEnv(render_mode="human")
    with pytest.raises(ValueError, match="--pose"):
        BeddingEnv(pose="sitting")
    with pytest.raises(ValueError, match="^actions: expected an N x 4 array"):
        bedding.Scene.build(bedding.Config.default(), 1).rollout_batch(np.zeros(4))


def test_the_interpreter_survives_every_error():
    env = BeddingEnv()
    env.reset(seed=2)
    for bad in ([2, 0, 0, 0], [0, 0, 0, float("inf")], []):
        with pytest.raises(ValueError):
            env.step(np.array(bad, dtype=np.float32))
    assert env.step(np.zeros(4, dtype=np.float32))[2] is True
