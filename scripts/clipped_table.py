#!/usr/bin/env python3
"""The clipped-grasp table of docs/NETWORKS.md section 3.9: per paper target and policy of docs/results (the
supervised protocol, each supervised preset, each PPO preset, the oracle), its mean F1 in the original conditions and
how many of its grasps were clipped (no blanket vertex within 2.8 cm of the commanded grasp point: the reference
rule still takes the 4 nearest vertices, a real gripper would close on nothing; docs/PHYSICS.md "The grasp").

Usage: scripts/clipped_table.py [RESULTS_JSON]   (default docs/results/results.json; prints markdown)
"""

import json
import sys


def cell(stats):
    """'F1 (clipped of episodes)' of one evaluation's statistics, '-' when it is missing."""
    if not stats:
        return "-"
    return f"{stats['mean_f1']:.2f} ({stats['clipped']} of {stats['episodes']})"


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "docs/results/results.json"
    with open(path) as f:
        results = json.load(f)
    first = results["targets"][0]
    supervised = [p["preset"] for p in first["supervised_presets"]]
    ppo = [p["preset"] for p in first["ppo"]]
    heads = ["supervised"] + [f"supervised {p}" for p in supervised] + [f"PPO {p}" for p in ppo] + ["oracle"]
    print("| target | " + " | ".join(f"{h} F1 (clipped)" for h in heads) + " |")
    print("|---|" + "---|" * len(heads))
    for t in results["targets"]:
        cells = [cell(t["original"])]
        cells += [cell(p["original"]) for p in t["supervised_presets"]]
        cells += [cell(p["original"]) for p in t["ppo"]]
        cells.append(cell(t["oracle"]))
        print(f"| {t['target']} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
