"""Tests for the terrain under a motion's raised stances (boxes under the stepping stones of CMU subject 03)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from embodied_pose.demo import demo_clip_path
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.motion.support_terrain import on_support_terrain, sole_heights, stance_intervals, support_terrain
from embodied_pose.scene import builtin_scene, compile_scene, scene_sdf

CMU = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "mocap" / "cmu"
needs_cmu = pytest.mark.skipif(not CMU.is_dir(), reason="shared CMU data not available")
FOOT_JOINTS = [7, 8, 10, 11]


def _foot_clearance(motion: Motion, scene) -> np.ndarray:
    """Height of ankles and toes above the support minus their rest heights, per frame. -> (T, 4)"""
    joints = motion.joints()[:, FOOT_JOINTS]
    d = scene_sdf(compile_scene(scene), joints.reshape(-1, 3)).reshape(len(joints), 4)
    return d - motion.body.rest_joints[FOOT_JOINTS, 2]


def _raised(motion: Motion, dz: float) -> Motion:
    pose = motion.pose.copy()
    pose[:, 2] += dz
    return Motion(pose, motion.fps, motion.body, motion.name)


def test_stance_intervals_keep_long_slow_runs() -> None:
    speed = np.array([1, 0.1, 0.1, 0.1, 1, 0.1, 0.1, 1, 0.1, 0.1, 0.1, 0.1])
    assert stance_intervals(speed, 0.3, 3) == [(1, 4), (8, 12)]
    assert stance_intervals(speed, 0.3, 2) == [(1, 4), (5, 7), (8, 12)]
    assert stance_intervals(np.ones(5), 0.3, 1) == []


def test_a_walk_on_the_floor_gets_no_terrain() -> None:
    walk = retarget_file(demo_clip_path())
    scene = builtin_scene("empty")
    moved, same = on_support_terrain(walk, scene)
    assert support_terrain(walk) == ()
    assert same is scene
    np.testing.assert_array_equal(moved.pose, walk.pose)


def test_a_raised_walk_stands_on_its_boxes() -> None:
    walk = _raised(retarget_file(demo_clip_path()), 0.2)
    boxes = support_terrain(walk)
    assert len(boxes) >= 4  # both feet, several steps
    for box in boxes:  # top at the sole: 0.2 m up, within the floor fit of the retarget
        assert 2 * box.half_size[2] == pytest.approx(0.2, abs=0.02)
    moved, scene = on_support_terrain(walk, builtin_scene("empty"))
    assert scene.name == "empty+terrain" and len(scene.primitives) == len(boxes)
    clearance = _foot_clearance(moved, scene)
    stance = clearance.min(axis=1)
    assert clearance.min() > -0.02  # no foot sinks into a box
    assert np.median(stance) < 0.02  # and the lowest foot stands on one most of the time


def test_a_walk_below_the_floor_is_raised_onto_it() -> None:
    walk = retarget_file(demo_clip_path())
    sunk = _raised(walk, -0.1)
    moved, scene = on_support_terrain(sunk, builtin_scene("empty"))
    assert moved.meta["terrain_raise"] == pytest.approx(0.1 - sole_heights(walk).min(), abs=1e-9)
    assert sole_heights(moved).min() == pytest.approx(0.0, abs=1e-9)
    assert scene.primitives == ()  # on the floor again: no boxes


@needs_cmu
@pytest.mark.parametrize("clip", ["03_01", "03_02"])
def test_subject_03_walks_on_its_stones(clip: str) -> None:
    walk = retarget_file(CMU / f"{clip}.bvh")
    flat = _foot_clearance(walk, builtin_scene("empty"))
    moved, scene = on_support_terrain(walk, builtin_scene("office"))
    stones = [p for p in scene.primitives if p.name and p.name.startswith("support_")]
    assert len(stones) >= 3
    assert max(2 * s.half_size[2] for s in stones) > 0.15  # stones 15-30 cm high
    clearance = _foot_clearance(moved, scene)
    assert clearance.min() > -0.02  # never inside the floor or a stone
    # on a flat floor the lowest foot floats (or sinks); on the stones it stands
    assert np.median(np.abs(clearance.min(axis=1))) < 0.5 * np.median(np.abs(flat.min(axis=1)))
