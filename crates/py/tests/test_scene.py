"""The lower-level API: scenes from seeds, rollouts of one action and of a batch, the arrays."""

from __future__ import annotations

import numpy as np
import pytest

import bedding


@pytest.fixture(scope="module")
def scene() -> bedding.Scene:
    return bedding.Scene.build(bedding.Config.default().with_overrides(target="right-arm"), 5)


def test_scene_arrays_have_the_documented_shapes_and_types(scene):
    v = scene.blanket_vertices
    assert v.dtype == np.float32 and v.ndim == 2 and v.shape[1] == 3
    assert scene.triangles.dtype == np.uint32 and int(scene.triangles.max()) < v.shape[0]
    p = scene.body_points
    assert p.dtype == np.float32 and p.shape == (len(scene.point_classes), 3)
    assert set(np.unique(scene.point_classes)) <= {0, 1, 2}
    assert scene.covered.dtype == np.bool_ and scene.covered.shape == (p.shape[0],)
    assert scene.capsules.shape[1] == 7 and np.all(scene.capsules[:, 6] > 0)
    assert scene.observation.shape == (bedding.OBSERVATION_LEN,)
    assert 0 < scene.counts["target_total"] <= int(np.sum(scene.point_classes == 0))
    assert (scene.seed, scene.target, scene.pose) == (5, "right-arm", "random")


def test_the_same_seed_builds_the_same_scene():
    config = bedding.Config.default()
    a, b = bedding.Scene.build(config, 9), bedding.Scene.build(config, 9)
    np.testing.assert_array_equal(a.blanket_vertices, b.blanket_vertices)
    np.testing.assert_array_equal(a.observation, b.observation)


def test_a_batch_equals_one_rollout_at_a_time_whatever_the_thread_count(scene):
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, size=(4, 4)).astype(np.float32)
    one_by_one = [scene.rollout(a) for a in actions]
    for threads in (1, 2):
        batch = scene.rollout_batch(actions, pool=bedding.ThreadPool(threads))
        assert [r.reward for r in batch] == [r.reward for r in one_by_one]
        for r, s in zip(batch, one_by_one):
            np.testing.assert_array_equal(r.blanket_vertices, s.blanket_vertices)
            np.testing.assert_array_equal(r.covered, s.covered)


def test_a_rollout_moves_the_blanket_and_reports_in_metres(scene):
    r = scene.rollout([0.0, 0.5, 0.0, -0.5])
    assert r.blanket_vertices.shape == scene.blanket_vertices.shape
    assert not np.array_equal(r.blanket_vertices, scene.blanket_vertices)
    info = r.info()
    np.testing.assert_allclose(info["release_m"], [0.0, -0.5 * 1.05], atol=1e-6)
    assert r.info() is not info
    assert r.scene.seed == scene.seed


def test_build_scenes_and_rollout_pairs_keep_the_order():
    config = bedding.Config.default()
    pool = bedding.ThreadPool(2)
    scenes = bedding.build_scenes(config, [3, 1, 2], pool=pool)
    assert [s.seed for s in scenes] == [3, 1, 2]
    actions = np.zeros((3, 4), dtype=np.float32)
    results = bedding.rollout_pairs(scenes, actions, pool=pool)
    assert [r.scene.seed for r in results] == [3, 1, 2]
    assert results[1].reward == scenes[1].rollout(actions[1]).reward
