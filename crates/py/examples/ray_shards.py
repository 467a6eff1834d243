"""One CMA-ES collection split into N shards run as Ray tasks, then merged into the single-machine file.

    python crates/py/examples/ray_shards.py --target legs --poses 64 --shards 8 --out-dir runs/legs
    python crates/py/examples/ray_shards.py --poses 64 --shards 8 --address ray-head:6379  # an existing cluster

Task K runs ``bedding.collect(..., poses=P, shard="K/N")`` (poses K, K+N, K+2N, ...) in a temporary directory of
whichever node Ray picks and returns the file's bytes, so the nodes need no shared file system; the driver writes
the shard files into ``--out-dir`` and joins them with ``bedding.merge`` into ``collect-<target>-seed<S>.jsonl``,
byte for byte the file of ``bedding.collect(poses=P)`` on one machine. A pose-count plan is what shards split: a
rollout budget (``--rollouts``) cannot be split exactly and runs as one task. ``--config FILE`` (a TOML file as for
``bedding --config``) is read on the driver and sent to every task as text. Existing files are never overwritten.
Needs ``pip install ray`` beside the ``bedding`` package on every node.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path
from typing import Any

import ray

import bedding


def collect_shard(
    target: str, seed: int, limit: dict[str, int], shard: str, config_toml: str | None
) -> tuple[bytes, dict[str, Any]]:
    """Collects one shard into a temporary file (on the node running the task); its bytes and the summary."""
    with tempfile.TemporaryDirectory(prefix="bedding-shard-") as d:
        config = None
        if config_toml is not None:
            path = Path(d) / "config.toml"
            path.write_text(config_toml)
            config = bedding.make_config(path)
        out = Path(d) / "shard.jsonl"
        summary = bedding.collect(target=target, seed=seed, shard=shard, config=config, out=out, **limit)
        return out.read_bytes(), summary


def run(
    *,
    target: str,
    seed: int,
    out_dir: Path,
    poses: int | None = None,
    rollouts: int | None = None,
    shards: int = 1,
    config_toml: str | None = None,
) -> dict[str, Any]:
    """Runs the shards as Ray tasks (Ray must be initialised) and merges them; the ``bedding.merge`` report."""
    if (poses is None) == (rollouts is None):
        raise ValueError("give exactly one of poses and rollouts")
    target = bedding.target_name(target)
    limit = {"poses": poses} if poses is not None else {"rollouts": rollouts}
    name = f"collect-{target}-seed{seed}"
    out = out_dir / f"{name}.jsonl"
    paths = [out_dir / f"{name}-shard{k}of{shards}.jsonl" for k in range(shards)]
    for path in [out, *paths]:
        if path.exists():
            raise FileExistsError(f"{path} exists; never overwritten")
    task = ray.remote(collect_shard)
    pending = [task.remote(target, seed, limit, f"{k}/{shards}", config_toml) for k in range(shards)]
    for path, (data, summary) in zip(paths, ray.get(pending)):
        with open(path, "xb") as f:
            f.write(data)
        print(f"shard {summary['shard'][0]}/{shards}: {summary['poses']} poses, {summary['rollouts']} rollouts")
    return bedding.merge(out, paths)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--target", default="lower-legs", help="target body part (a name, an alias or a code 0-15)")
    size = p.add_mutually_exclusive_group(required=True)
    size.add_argument("--poses", type=int, help="pose count P of the plan (split across the shards)")
    size.add_argument("--rollouts", type=int, help="rollout budget (one task: a budget cannot be split)")
    p.add_argument("--shards", type=int, help="number of shards N, one Ray task each (default 4; 1 with --rollouts)")
    p.add_argument("--seed", type=int, default=1, help="master seed of the plan (default 1)")
    p.add_argument("--config", type=Path, help="a TOML configuration, as for `bedding --config`")
    p.add_argument("--out-dir", type=Path, default=Path("."), help="where the shard files and the merged file go")
    p.add_argument("--address", help="address of a running Ray cluster (default: start a local Ray instance)")
    args = p.parse_args(argv)
    if args.shards is None:
        args.shards = 4 if args.poses is not None else 1
    if args.shards < 1:
        p.error("--shards must be at least 1")
    if args.rollouts is not None and args.shards != 1:
        p.error("--rollouts cannot be split into shards (a budget's cut depends on every earlier pose): use --poses")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    config_toml = args.config.read_text() if args.config else None
    os.makedirs(args.out_dir, exist_ok=True)
    if args.address:
        ray.init(address=args.address)
    else:
        ray.init(include_dashboard=False)
    try:
        report = run(
            target=args.target,
            seed=args.seed,
            out_dir=args.out_dir,
            poses=args.poses,
            rollouts=args.rollouts,
            shards=args.shards,
            config_toml=config_toml,
        )
    finally:
        ray.shutdown()
    print(f"wrote {report['out']} ({report['shards']} shards, {report['rollouts']} rollouts)")


if __name__ == "__main__":
    main()
