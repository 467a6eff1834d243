"""Shared fixtures: the ``bedding`` binary the parity tests compare with."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


def _target_dir() -> Path:
    return Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))


@pytest.fixture(scope="session")
def bedding_bin() -> Path:
    """The ``bedding`` binary: $BEDDING_BIN, else built with ``cargo build --release --bin bedding``."""
    given = os.environ.get("BEDDING_BIN")
    if given:
        path = Path(given)
        if not path.is_file():
            pytest.fail(f"BEDDING_BIN={given} is not a file")
        return path
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.skip("no bedding binary: BEDDING_BIN is not set and cargo is not on PATH")
    subprocess.run(
        [cargo, "build", "--release", "--locked", "--bin", "bedding"],
        cwd=REPO,
        check=True,
    )
    path = _target_dir() / "release" / "bedding"
    if not path.is_file():
        pytest.fail(f"cargo build succeeded but {path} does not exist")
    return path


def run_cli(bedding_bin: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """Runs the binary and returns the finished process (stdout, stderr, return code)."""
    return subprocess.run([str(bedding_bin), *args], capture_output=True, text=True, check=False)


def sim_json(bedding_bin: Path, *args: str) -> dict:
    """The report of ``bedding --json sim ...``."""
    done = run_cli(bedding_bin, "--json", *args)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def cli_error(bedding_bin: Path, *args: str) -> str:
    """The one-line message ``bedding`` prints (after ``error: ``) for a bad input, with exit code 2."""
    done = run_cli(bedding_bin, *args)
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    line = done.stderr.strip()
    assert "\n" not in line
    assert line.startswith("error: ")
    return line[len("error: ") :]
