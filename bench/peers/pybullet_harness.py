#!/usr/bin/env python3
"""PyBullet peer: the exported bedding scene with the reference's soft-body blanket (docs/REFERENCE.md 1.1, 5.2, 6).

Usage: pybullet_harness.py SCENE_DIR [--actions 0,1] [--drop-steps 100] [--json]

SCENE_DIR is the output of `bedding export --out SCENE_DIR`. The script re-executes itself in a cached virtualenv
with pybullet (a manylinux wheel from PyPI: nothing is compiled). For every action it rebuilds the world and drops
the blanket (PyBullet cannot restore a deformable world's state), then runs the reference schedule (grasp the 4
nearest vertices, lift to 0.40 m above the mattress, move in 5 mm steps, hold 20, release, settle 50) and scores
coverage with the same 2.8 cm planar rule and pruning as ours. CPU seconds (process_time) are reported per phase.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer_venv  # noqa: E402

peer_venv.ensure_venv(["pybullet==3.2.7", "numpy"], "pybullet")

import numpy as np  # noqa: E402
import pybullet as p  # noqa: E402

import common  # noqa: E402

# docs/REFERENCE.md 5.2: one loadSoftBody call, every value explicit.
SOFT_BODY = dict(
    mass=0.15,
    useNeoHookean=0,
    useBendingSprings=1,
    useMassSpring=1,
    springElasticStiffness=1.0,
    springDampingStiffness=0.0005,
    springDampingAllDirections=1,
    springBendingStiffness=0.0,
    useSelfCollision=1,
    useFaceContact=1,
    collisionMargin=0.006,
    frictionCoeff=0.5,
)
SUBSTEPS = 4  # docs/REFERENCE.md 1.1
SOLVER_ITERATIONS = 4


def quat_z_to(direction):
    """Quaternion (x, y, z, w) turning +z onto the unit vector `direction` (PyBullet capsules lie along local z)."""
    d = np.asarray(direction, dtype=np.float64)
    d /= np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -0.999999:
        return (1.0, 0.0, 0.0, 0.0)
    axis = np.cross(z, d)
    w = 1.0 + c
    q = np.array([axis[0], axis[1], axis[2], w])
    q /= np.linalg.norm(q)
    return tuple(q)


def build_world(scene, scene_dir):
    """Connects, builds floor, mattress, capsules and the flat blanket; returns the soft body id."""
    cfg = scene["config"]
    client = p.connect(p.DIRECT)
    p.resetSimulation(p.RESET_USE_DEFORMABLE_WORLD)
    p.setTimeStep(cfg["physics"]["control_step_s"])
    p.setGravity(0, 0, -9.81)
    plane = p.createCollisionShape(p.GEOM_PLANE)
    p.createMultiBody(0, plane, basePosition=[0, 0, scene["floor_z_m"]])
    lo, hi = np.array(scene["mattress"]["min_m"]), np.array(scene["mattress"]["max_m"])
    box = p.createCollisionShape(p.GEOM_BOX, halfExtents=list((hi - lo) / 2))
    p.createMultiBody(0, box, basePosition=list((hi + lo) / 2))
    for cap in scene["capsules"]:
        a, b = np.array(cap["a_m"]), np.array(cap["b_m"])
        length = float(np.linalg.norm(b - a))
        if length < 1e-6:
            shape = p.createCollisionShape(p.GEOM_SPHERE, radius=cap["radius_m"])
            orn = (0, 0, 0, 1)
        else:
            shape = p.createCollisionShape(p.GEOM_CAPSULE, radius=cap["radius_m"], height=length)
            orn = quat_z_to(b - a)
        p.createMultiBody(0, shape, basePosition=list((a + b) / 2), baseOrientation=orn)
    # The exported flat blanket is already in world coordinates (placed at the drop pose).
    soft = p.loadSoftBody(os.path.join(scene_dir, "blanket.obj"), basePosition=[0, 0, 0], scale=1.0, **SOFT_BODY)
    p.setPhysicsEngineParameter(numSubSteps=SUBSTEPS, numSolverIterations=SOLVER_ITERATIONS)
    return client, soft


def vertices(soft):
    n, verts = p.getMeshData(soft, -1, flags=p.MESH_DATA_SIMULATION_MESH)
    return np.asarray(verts, dtype=np.float64)


def run_action(scene, scene_dir, action, drop_steps):
    clock = common.PhaseClock()
    client, soft = clock.run("build", lambda: build_world(scene, scene_dir))
    n_expected = len(scene["blanket"]["flat_positions_m"])

    def drop():
        for _ in range(drop_steps):
            p.stepSimulation()
        return vertices(soft)

    settled = clock.run("drop", drop)
    if len(settled) != n_expected:
        raise SystemExit(f"pybullet reports {len(settled)} blanket vertices, the export has {n_expected}")
    radius = scene["config"]["reward"]["cover_radius_m"]
    points = scene["points"]["positions_m"]
    classes = scene["points"]["classes"]
    covered0 = clock.run("score", lambda: common.covered(points, settled, radius))

    rc = scene["config"]["rollout"]

    def grasp():
        anchors, nearest = common.nearest_vertices(settled, action["grasp_m"], rc["grasp_vertices"])
        first = settled[anchors[0]]
        sphere_shape = p.createCollisionShape(p.GEOM_SPHERE, radius=rc["gripper_radius_m"])
        sphere = p.createMultiBody(0, sphere_shape, basePosition=list(first))
        ids = [p.createSoftBodyAnchor(soft, i, sphere, -1) for i in anchors]
        return anchors, nearest, first, sphere, ids

    anchors, nearest, first, sphere, anchor_ids = clock.run("grasp", grasp)
    targets, settle_steps = common.schedule(scene, tuple(first), action["release_m"])
    steps = {}
    for phase in ("lift", "move", "hold"):

        def go(ts=targets[phase]):
            for t in ts:
                p.resetBasePositionAndOrientation(sphere, t, (0, 0, 0, 1))
                p.stepSimulation()

        clock.run(phase, go)
        steps[phase] = len(targets[phase])

    def settle():
        for a in anchor_ids:
            p.removeConstraint(a)
        for _ in range(settle_steps):
            p.stepSimulation()
        return vertices(soft)

    final = clock.run("settle", settle)
    steps["settle"] = settle_steps
    covered1 = clock.run("score", lambda: common.covered(points, final, radius))
    c = common.counts(classes, covered0, covered1, scene["config"]["reward"]["prune"])
    p.disconnect(client)
    return common.rollout_result(action, anchors, nearest, steps, clock, covered0, covered1, c, final)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene_dir")
    ap.add_argument("--actions", default="0", help="comma-separated indices into the exported actions")
    ap.add_argument("--drop-steps", type=int, default=100, help="drop steps of 10 ms (reference: 100)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    scene = common.load_scene(args.scene_dir)
    results = []
    for i in [int(s) for s in args.actions.split(",") if s]:
        r = run_action(scene, args.scene_dir, scene["actions"][i], args.drop_steps)
        r["index"] = i
        results.append(r)
        if not args.json:
            print(
                f"action {i} {r['action']}: scene {r['scene_cpu_s']:.1f} CPU-s, rollout {r['rollout_cpu_s']:.1f} CPU-s "
                f"({sum(r['steps'].values())} steps), covered {r['covered_after_drop']} -> {r['covered_final']}, "
                f"counts {r['counts']}",
                flush=True,
            )
    out = {
        "engine": "pybullet",
        "version": p.getAPIVersion(),
        "substeps": SUBSTEPS,
        "solver_iterations": SOLVER_ITERATIONS,
        "soft_body": SOFT_BODY,
        "drop_steps": args.drop_steps,
        "results": results,
    }
    if args.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
