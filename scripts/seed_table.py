#!/usr/bin/env python3
"""The master-seed table of docs/NETWORKS.md section 4.1: per paper target, the supervised variant (the committed
protocol or a preset) with the highest mean F1 over the seeds of a `bedding reproduce --seeds N` run, its mean and
sample standard deviation, each seed's value, the paper's CMA-ES column and the oracle on each seed.

Usage: scripts/seed_table.py [RESULTS_JSON]   (default docs/results/results.json, which holds `seeds`; prints markdown)
"""

import json
import sys

# The paper's CMA-ES-data policy, mean F1 (Bodies Uncovered, Table I; docs/REFERENCE.md section 14.1).
PAPER_SUPERVISED_F1 = {
    "right-lower-leg": 0.78,
    "left-arm": 0.20,
    "lower-legs": 0.93,
    "upper-body": 0.96,
    "lower-body": 0.91,
    "entire-body": 0.94,
}

NAMES = {"supervised": "committed protocol"}


def values(cells):
    """Each seed's F1, three decimals, comma-separated."""
    return ", ".join(f"{v:.3f}" for v in cells)


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "docs/results/results.json"
    with open(path) as f:
        results = json.load(f)
    if "seeds" not in results:
        sys.exit(f"{path}: no `seeds` (written by `bedding reproduce --seeds N` with N >= 2)")
    heads = ["target", "best variant (mean over the seeds)", "mean +- std", "per seed", "paper's CMA-ES column"]
    print("| " + " | ".join(heads + ["oracle per seed"]) + " |")
    print("|---|---|---|---|---|---|")
    for target in results["seeds"]["targets"]:
        policies = target["policies"]
        supervised = {k: v for k, v in policies.items() if k.startswith("supervised")}
        name, best = max(supervised.items(), key=lambda kv: kv[1]["mean_f1"])
        label = NAMES.get(name, "`" + name.removeprefix("supervised ") + "`")
        std = "-" if best["std_f1"] is None else f"{best['std_f1']:.3f}"
        paper = PAPER_SUPERVISED_F1.get(target["target"])
        print(
            f"| {target['target']} | {label} | {best['mean_f1']:.3f} +- {std} | {values(best['per_seed_f1'])} | "
            f"{'-' if paper is None else f'{paper:.2f}'} | {values(policies['oracle']['per_seed_f1'])} |"
        )


if __name__ == "__main__":
    main()
