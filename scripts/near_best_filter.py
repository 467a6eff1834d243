#!/usr/bin/env python3
"""Filtered copies of collections for the conditioned model's near-best variants (docs/beyond/conditioned/README.md).

For each input collection it writes OUTDIR/<target>.jsonl (the target of its header) with the header and, per pose,
the completed rollouts that the filter keeps, in file order:

- every pose whose best reward is above SOLVED (default 90, the paper's filter) keeps its rollouts within DELTA
  reward points of that best: the cloud of near-optimal pulls CMA-ES leaves around a solved pose;
- every other pose keeps its best rollout (the earlier of equal rewards) if that is above 0, as `--best-per-pose
  --min-reward 0` would.

With `--solved -inf` every pose keeps its cloud within DELTA. `--relative F` instead keeps, on every pose, the rollouts
whose reward is at least (1 - F) times the pose's best (a cloud that shrinks with the best reward). `--cap K` keeps at
most a pose's K best of what the filter kept (the earlier of equal rewards first). `--only T,...` applies the filter
to those targets' collections alone: every other collection keeps each pose's best above 0 (the pairs of
`bedding train --best-per-pose --min-reward 0`).

Training on the copies with `bedding train --min-reward 0` (no `--best-per-pose`) then learns from exactly those pairs.

Usage: scripts/near_best_filter.py --delta 1 --out OUTDIR FILE...   (from the repository root)
       scripts/near_best_filter.py --relative 0.01 --out OUTDIR FILE...
       scripts/near_best_filter.py --solved=-inf --delta 2 --only entire-body --out OUTDIR FILE...
"""

import argparse
import json
import os
import sys


def kept_lines(lines, delta, solved, relative=None, cap=None):
    """The record lines of one collection (header excluded) that the filter keeps, in file order."""
    records = [json.loads(line) for line in lines]
    best = {}
    for i, r in enumerate(records):
        if r["outcome"] != "completed":
            continue
        reward = r["reward"]["total"]
        if r["pose"] not in best or reward > records[best[r["pose"]]]["reward"]["total"]:
            best[r["pose"]] = i
    keep = []
    for i, r in enumerate(records):
        if r["outcome"] != "completed" or r["pose"] not in best:
            continue
        top = records[best[r["pose"]]]["reward"]["total"]
        reward = r["reward"]["total"]
        if relative is not None:
            if reward >= top * (1 - relative) and reward > 0:
                keep.append(i)
        elif top > solved:
            if reward >= top - delta and reward > 0:
                keep.append(i)
        elif i == best[r["pose"]] and reward > 0:
            keep.append(i)
    if cap is not None:
        by_pose = {}
        for i in keep:
            by_pose.setdefault(records[i]["pose"], []).append(i)
        keep = sorted(
            i for kept in by_pose.values() for i in sorted(kept, key=lambda i: -records[i]["reward"]["total"])[:cap]
        )
    return [lines[i] for i in keep]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--delta", type=float, default=0.0, help="reward points below a solved pose's best still kept")
    ap.add_argument("--relative", type=float, help="keep rewards >= (1 - F) x the pose's best, on every pose")
    ap.add_argument("--solved", type=float, default=90.0, help="a pose is solved when its best reward is above this")
    ap.add_argument("--cap", type=int, help="keep at most each pose's K best of what the filter kept")
    ap.add_argument("--only", help="comma-separated targets the filter applies to (default: every collection's)")
    ap.add_argument("--out", required=True, help="directory for the copies (created; existing copies are refused)")
    ap.add_argument("files", nargs="+")
    a = ap.parse_args()
    if not (a.delta >= 0):
        sys.exit(f"error: --delta is {a.delta}, must be at least 0")
    if a.cap is not None and a.cap < 1:
        sys.exit(f"error: --cap is {a.cap}, must be at least 1")
    if a.relative is not None and not (0 <= a.relative < 1):
        sys.exit(f"error: --relative is {a.relative}, must be in [0, 1)")
    os.makedirs(a.out, exist_ok=True)
    collections = []
    for path in a.files:
        with open(path) as f:
            lines = f.read().splitlines()
        header = json.loads(lines[0])
        target = os.path.join(a.out, header["target"] + ".jsonl")
        if os.path.exists(target) or any(t == target for t, _, _ in collections):
            sys.exit(f"error: {target} exists or two files are for target {header['target']}; choose another --out")
        collections.append((target, header, lines))
    only = None if a.only is None else set(a.only.split(","))
    named = {header["target"] for _, header, _ in collections}
    if only is not None and not only <= named:
        sys.exit(f"error: --only names {', '.join(sorted(only - named))}, which no given collection is for")
    for target, header, lines in collections:
        if only is None or header["target"] in only:
            kept = kept_lines(lines[1:], a.delta, a.solved, a.relative, a.cap)
        else:
            # Each pose's best above 0: no pose counts as solved.
            kept = kept_lines(lines[1:], 0.0, float("inf"))
        with open(target + ".part", "w") as f:
            f.write("\n".join([lines[0]] + kept) + "\n")
        os.replace(target + ".part", target)
        print(f"{header['target']}: {len(kept)} of {len(lines) - 1} rollouts kept -> {target}")


if __name__ == "__main__":
    main()
