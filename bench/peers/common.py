"""Shared pieces of the peer harnesses: the exported scene, the reference schedule and the coverage scoring.

Everything here mirrors crates/task (rollout.rs, coverage.rs, reward.rs) so that a peer engine only has to supply
"step the world once" and "read the blanket vertices". Units are SI, frame z up, head toward -y.
"""

import json
import math
import os
import time

import numpy as np


def load_scene(directory):
    """The `bedding export` scene.json as a dict with numpy arrays for the big lists."""
    with open(os.path.join(directory, "scene.json")) as f:
        s = json.load(f)
    b = s["blanket"]
    b["flat_positions_m"] = np.asarray(b["flat_positions_m"], dtype=np.float64)
    b["settled_positions_m"] = np.asarray(b["settled_positions_m"], dtype=np.float64)
    b["triangles"] = np.asarray(b["triangles"], dtype=np.int64)
    p = s["points"]
    p["positions_m"] = np.asarray(p["positions_m"], dtype=np.float64)
    p["covered_after_drop"] = np.asarray(p["covered_after_drop"], dtype=bool)
    return s


def covered(points, vertices, radius_m):
    """Per point, whether some vertex lies strictly within radius_m in x-y (task::coverage, docs/REFERENCE.md 7.1)."""
    covered = np.zeros(len(points), dtype=bool)
    r2 = radius_m * radius_m
    v = vertices[:, :2]
    for start in range(0, len(points), 256):
        p = points[start : start + 256, :2]
        d2 = ((p[:, None, :] - v[None, :, :]) ** 2).sum(axis=2)
        covered[start : start + 256] = (d2 < r2).any(axis=1)
    return covered


def counts(classes, covered_initial, covered_final, prune=True):
    """task::reward::count: the scored point sets and what the action changed (docs/REFERENCE.md 7.2)."""
    c = {
        k: 0
        for k in (
            "target_total",
            "target_uncovered",
            "nontarget_total",
            "nontarget_uncovered",
            "head_total",
            "head_covered",
            "nontarget_pruned",
            "head_pruned",
        )
    }
    for cls, ci, cf in zip(classes, covered_initial, covered_final):
        if cls == "target":
            c["target_total"] += 1
            c["target_uncovered"] += int(not cf)
        elif cls == "non-target":
            if prune and not ci:
                c["nontarget_pruned"] += 1
                continue
            c["nontarget_total"] += 1
            c["nontarget_uncovered"] += int(not cf)
        else:
            if prune and ci:
                c["head_pruned"] += 1
                continue
            c["head_total"] += 1
            c["head_covered"] += int(cf)
    return c


def nearest_vertices(positions, xy, k):
    """The k vertices nearest to xy in the bed plane, nearest first, ties by index (task::nearest_vertices)."""
    d2 = (positions[:, 0] - xy[0]) ** 2 + (positions[:, 1] - xy[1]) ** 2
    order = np.lexsort((np.arange(len(d2)), d2))[:k]
    return [int(i) for i in order], math.sqrt(float(d2[order[0]]))


def schedule(scene, first_vertex, release_m):
    """The gripper targets of every control step: lift, move, hold (then the release and settle steps).

    Returns (targets per phase as lists of (x, y, z), settle step count), exactly task::rollout's sequence.
    """
    rc = scene["config"]["rollout"]
    top = scene["config"]["bed"]["top_z_m"]
    step = rc["step_length_m"]
    x0, y0, z0 = first_vertex
    lift = []
    k = 0
    while z0 + k * step <= top + rc["lift_height_m"]:
        k += 1
        lift.append((x0, y0, z0 + k * step))
    start = lift[-1] if lift else (x0, y0, z0)
    delta = (release_m[0] - x0, release_m[1] - y0)
    n = int(max(abs(math.floor(d / step)) for d in delta))
    move = [(start[0] + delta[0] * m / n, start[1] + delta[1] * m / n, start[2]) for m in range(1, n + 1)]
    end = move[-1] if move else start
    hold = [end] * rc["hold_steps"]
    return {"lift": lift, "move": move, "hold": hold}, rc["settle_steps"]


class PhaseClock:
    """CPU seconds (time.process_time) and wall seconds per named phase."""

    def __init__(self):
        self.cpu = {}
        self.wall = {}

    def run(self, name, fn):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        self.cpu[name] = self.cpu.get(name, 0.0) + time.process_time() - c0
        self.wall[name] = self.wall.get(name, 0.0) + time.perf_counter() - w0
        return out


def rollout_result(action, anchors, nearest_m, steps, clock, covered_initial, covered_final, counts_, final, **extra):
    """The per-action record every harness returns (the fields `compare` reads): the action, the grasp, the phase
    step counts, CPU and wall seconds per phase of `clock` (a PhaseClock), the scene and rollout CPU totals, the
    covered counts, the scored counts and whether the final vertices are finite; `extra` adds engine fields."""
    rollout_cpu = sum(clock.cpu[k] for k in ("grasp", "lift", "move", "hold", "settle")) + clock.cpu["score"]
    record = {
        "action": action["unit"],
        "anchors": anchors,
        "nearest_vertex_m": nearest_m,
        "steps": steps,
        "cpu_s": clock.cpu,
        "wall_s": clock.wall,
        "rollout_cpu_s": rollout_cpu,
        "scene_cpu_s": clock.cpu["build"] + clock.cpu["drop"],
    }
    record.update(extra)
    record.update(
        {
            "covered_after_drop": int(covered_initial.sum()),
            "covered_final": int(covered_final.sum()),
            "counts": counts_,
            "finite": bool(np.isfinite(final).all()),
        }
    )
    return record
