#!/usr/bin/env python3
"""Per-pose best rollouts of two collection files of the same plan (same target and master seed, so pose k is the
same scene in both), on the poses the first file has finished: rollouts used, poses with a best reward above 0 and
at or above 95, the mean and median best reward, the mean F1 of the best rollouts and the rollouts above the
training filter 90 (docs/beyond/BEYOND.md, "Warm-started collection").

Usage: scripts/compare_collections.py FIRST.jsonl SECOND.jsonl MAX_ROLLOUTS_PER_POSE_OF_FIRST
A pose of FIRST counts as finished when it used its allowance or reached reward 95; a torn last line is skipped, so
a collection still being written can be compared.
"""

import json
import statistics
import sys


def per_pose(path):
    poses = {}
    with open(path) as f:
        lines = f.read().splitlines()[1:]
    for line in lines:
        try:
            r = json.loads(line)
        except ValueError:
            continue
        poses.setdefault(r["pose"], []).append(r)
    return poses


def best(records):
    return max(records, key=lambda r: r["reward"]["total"])


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    first, second, cap = per_pose(sys.argv[1]), per_pose(sys.argv[2]), int(sys.argv[3])
    done = [
        k
        for k in sorted(first)
        if k in second and (len(first[k]) >= cap or any(r["reward"]["total"] >= 95 for r in first[k]))
    ]
    if not done:
        sys.exit("no finished pose in common")
    for k in done:
        if first[k][0]["observation"] != second[k][0]["observation"]:
            sys.exit(f"pose {k} is another scene in the two files: not the same plan")
    for name, c in (("first", first), ("second", second)):
        rewards = [best(c[k])["reward"]["total"] for k in done]
        print(
            f"{name}: poses {len(done)}, rollouts {sum(len(c[k]) for k in done)}, best > 0 on "
            f"{sum(b > 0 for b in rewards)}, solved (>= 95) {sum(b >= 95 for b in rewards)}, best reward mean "
            f"{statistics.mean(rewards):.1f} median {statistics.median(rewards):.1f}, mean F1 of the best "
            f"{statistics.mean(best(c[k])['f1'] for k in done):.3f}, rollouts above 90 "
            f"{sum(r['reward']['total'] > 90 for k in done for r in c[k])}"
        )


if __name__ == "__main__":
    main()
