#!/usr/bin/env python3
"""The table of docs/beyond/conditioned/README.md: per target, the conditioned model's mean F1 and reward
(docs/beyond/conditioned/eval-T.json), the per-target supervised model's (docs/results/T/eval-original.json, the
six paper targets), the random floor (docs/results/T/eval-random.json, else docs/beyond/conditioned/eval-random-T.json)
and the CMA-ES oracle (docs/results/T/eval-oracle.json, the paper targets, its own episode count).

Usage: scripts/conditioned_table.py        (from the repository root; prints markdown)
"""

import json
import os

TARGETS = [
    "right-hand",
    "right-forearm",
    "right-arm",
    "right-foot",
    "right-lower-leg",
    "right-leg",
    "left-hand",
    "left-forearm",
    "left-arm",
    "left-foot",
    "left-lower-leg",
    "left-leg",
    "lower-legs",
    "upper-body",
    "lower-body",
    "entire-body",
]
CONDITIONED = "docs/beyond/conditioned"
RESULTS = "docs/results"


def report(path):
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def cell(r):
    return "-" if r is None else f"{r['mean_f1']:.3f} / {r['mean_reward']:+.1f}"


def main():
    print("| target | conditioned F1 / reward | per-target supervised F1 / reward | difference (F1) | random F1 | oracle F1 |")
    print("|---|---|---|---|---|---|")
    for t in TARGETS:
        c = report(f"{CONDITIONED}/eval-{t}.json")
        own = report(f"{RESULTS}/{t}/eval-original.json")
        rnd = report(f"{RESULTS}/{t}/eval-random.json") or report(f"{CONDITIONED}/eval-random-{t}.json")
        oracle = report(f"{RESULTS}/{t}/eval-oracle.json")
        diff = "-" if c is None or own is None else f"{c['mean_f1'] - own['mean_f1']:+.3f}"
        rnd_f1 = "-" if rnd is None else f"{rnd['mean_f1']:.3f}"
        oracle_f1 = "-" if oracle is None else f"{oracle['mean_f1']:.3f} ({oracle['episodes']} episodes)"
        print(f"| {t} | {cell(c)} | {cell(own)} | {diff} | {rnd_f1} | {oracle_f1} |")


if __name__ == "__main__":
    main()
