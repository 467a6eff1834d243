"""``bedding.merge`` joins the shards of one collection into the bytes of the unsharded ``bedding.collect`` file,
returns the report of ``bedding --json merge`` and refuses bad sets with the CLI's one-line messages."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import bedding
from conftest import cli_error, run_cli

# A coarse blanket and at most 16 rollouts per pose keep a collection of a few poses to seconds.
FAST = "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n[collect]\nmax_rollouts_per_pose = 16\n"
POSES = 3


@pytest.fixture(scope="module")
def plan(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One 3-pose plan collected whole and as shards 0/2 and 1/2, and a shard 1/2 of another seed."""
    d = tmp_path_factory.mktemp("merge")
    toml = d / "fast.toml"
    toml.write_text(FAST)
    config = bedding.make_config(toml)
    files = {"dir": d, "toml": toml}
    for name, seed, shard in [("whole", 2, None), ("s0", 2, "0/2"), ("s1", 2, "1/2"), ("other", 3, "1/2")]:
        files[name] = d / f"{name}.jsonl"
        bedding.collect(target="legs", poses=POSES, seed=seed, shard=shard, config=config, out=files[name])
    return files


def test_merged_shards_are_the_bytes_of_the_unsharded_collection(plan, tmp_path: Path):
    out = tmp_path / "merged.jsonl"
    report = bedding.merge(out, [plan["s1"], plan["s0"]])
    whole = plan["whole"].read_bytes()
    assert out.read_bytes() == whole
    assert report == {"out": str(out), "shards": 2, "rollouts": whole.count(b"\n") - 1}
    # The shards really are parts: neither holds every pose.
    assert all(plan[s].read_bytes().count(b"\n") < whole.count(b"\n") for s in ("s0", "s1"))


def test_merge_returns_the_report_and_file_of_the_cli(bedding_bin: Path, plan, tmp_path: Path):
    a, b = tmp_path / "cli.jsonl", tmp_path / "py.jsonl"
    done = run_cli(bedding_bin, "--json", "merge", str(a), str(plan["s0"]), str(plan["s1"]))
    assert done.returncode == 0, done.stderr
    assert bedding.merge(b, [plan["s0"], plan["s1"]]) == json.loads(done.stdout) | {"out": str(b)}
    assert a.read_bytes() == b.read_bytes()


def test_an_existing_out_is_a_file_exists_error_and_is_left_untouched(bedding_bin: Path, plan, tmp_path: Path):
    out = tmp_path / "taken.jsonl"
    out.write_bytes(b"precious")
    shards = [str(plan["s0"]), str(plan["s1"])]
    message = cli_error(bedding_bin, "merge", str(out), *shards)
    with pytest.raises(FileExistsError) as caught:
        bedding.merge(out, shards)
    assert str(caught.value) == message
    assert out.read_bytes() == b"precious"


@pytest.mark.parametrize(
    ("error", "names", "expected"),
    [
        (ValueError, ["s0", "other"], "belong to different plans (seed differs)"),
        (ValueError, ["s0"], "shard 1/2 is missing (1 of 2 files given)"),
        (ValueError, ["s0", "s0"], "are both shard 0/2"),
        (OSError, ["s0", "missing"], "No such file or directory"),
        (ValueError, ["s0", "cut"], "shard 1/2 is unfinished; finish it with `bedding collect --resume`"),
    ],
    ids=["mixed-plans", "missing-shard", "repeated-shard", "missing-file", "unfinished-shard"],
)
def test_bad_shard_sets_raise_the_cli_message(bedding_bin: Path, plan, tmp_path: Path, error, names, expected):
    cut = tmp_path / "cut.jsonl"
    lines = plan["s1"].read_bytes().splitlines(keepends=True)
    cut.write_bytes(b"".join(lines[:-8]))  # the last generation (population 8) cut off
    paths = {**plan, "missing": tmp_path / "missing.jsonl", "cut": cut}
    files = [str(paths[n]) for n in names]
    out = tmp_path / "out.jsonl"
    message = cli_error(bedding_bin, "merge", str(out), *files)
    with pytest.raises(error) as caught:
        bedding.merge(out, files)
    assert str(caught.value) == message
    assert expected in message
    assert not isinstance(caught.value, FileExistsError)
    assert not out.exists()
