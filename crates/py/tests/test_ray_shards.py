"""``examples/ray_shards.py`` on a local Ray instance: the shards of one collection run as Ray tasks and merge into
the bytes of the one-machine ``bedding.collect`` file. Ray is a pinned test dependency (scripts/test-all)."""

from __future__ import annotations

import importlib.util
import shutil
import tempfile
import time
from pathlib import Path

import pytest
import ray

import bedding

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "ray_shards.py"
# A coarse blanket and at most 16 rollouts per pose: a few poses take seconds.
FAST = "[physics]\nsubsteps = 3\n[grid]\nn_x = 20\nn_y = 27\n[collect]\nmax_rollouts_per_pose = 16\n"


def _load_example():
    """The example as a module. It is not put in ``sys.modules``, so Ray pickles its task function by value and the
    workers need not import the examples directory."""
    spec = importlib.util.spec_from_file_location("ray_shards_example", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray instance with two CPUs (its session files in a short temporary directory), shut down after."""
    temp = tempfile.mkdtemp(prefix="ray-")
    ray.init(num_cpus=2, include_dashboard=False, _temp_dir=temp, log_to_driver=False)
    try:
        yield
    finally:
        ray.shutdown()
        shutil.rmtree(temp, ignore_errors=True)


def test_ray_shards_merge_to_the_one_machine_file(local_ray, tmp_path: Path):
    example = _load_example()
    toml = tmp_path / "fast.toml"
    toml.write_text(FAST)
    started = time.perf_counter()
    report = example.run(target="legs", seed=7, out_dir=tmp_path, poses=4, shards=3, config_toml=toml.read_text())
    elapsed = time.perf_counter() - started
    one_machine = tmp_path / "one-machine.jsonl"
    bedding.collect(target="legs", poses=4, seed=7, config=bedding.make_config(toml), out=one_machine)
    merged = tmp_path / "collect-lower-legs-seed7.jsonl"
    assert report["out"] == str(merged)
    assert report["shards"] == 3
    assert merged.read_bytes() == one_machine.read_bytes()
    assert report["rollouts"] == one_machine.read_bytes().count(b"\n") - 1
    shard_files = sorted(tmp_path.glob("collect-lower-legs-seed7-shard*of3.jsonl"))
    assert len(shard_files) == 3
    assert elapsed < 120, f"the Ray run took {elapsed:.0f} s"


def test_ray_shards_never_overwrite_an_existing_file(tmp_path: Path):
    example = _load_example()
    taken = tmp_path / "collect-lower-legs-seed1-shard1of2.jsonl"
    taken.write_bytes(b"keep")
    with pytest.raises(FileExistsError):
        example.run(target="legs", seed=1, out_dir=tmp_path, poses=2, shards=2)
    assert taken.read_bytes() == b"keep"
    assert not (tmp_path / "collect-lower-legs-seed1.jsonl").exists()


def test_the_example_refuses_to_split_a_rollout_budget(capsys):
    example = _load_example()
    with pytest.raises(SystemExit) as caught:
        example.parse_args(["--rollouts", "64", "--shards", "2"])
    assert caught.value.code == 2
    assert "use --poses" in capsys.readouterr().err
    args = example.parse_args(["--poses", "8", "--shards", "2", "--target", "left-arm", "--address", "head:6379"])
    assert (args.poses, args.rollouts, args.shards, args.target, args.address) == (8, None, 2, "left-arm", "head:6379")
    assert example.parse_args(["--poses", "8"]).shards == 4
    assert example.parse_args(["--rollouts", "64"]).shards == 1
