"""BVH export: read back by the project's reader and by bvhio, the joints are the result's."""

from __future__ import annotations

import numpy as np
import pytest

from embodied_pose.body.skeleton import JOINT_NAMES
from embodied_pose.export.axes import Z_UP_TO_Y_UP
from embodied_pose.export.bvh import bvh_text, write_bvh
from embodied_pose.motion.bvh import parse_bvh, read_bvh


@pytest.mark.parametrize("up, unit", [("y", "m"), ("z", "cm")])
def test_the_project_reader_gets_the_result_joints_back(office_result, tmp_path, up, unit):
    _, _, result = office_result
    path = write_bvh(tmp_path / "walk.bvh", result.pose, result.body, result.fps_input, up=up, unit=unit)
    motion = read_bvh(path, unit=unit, up=up, end_sites=False)
    order = [motion.names.index(name) for name in JOINT_NAMES]
    assert np.abs(motion.positions[:, order] - result.joints).max() < 1e-4
    assert motion.fps == pytest.approx(result.fps_input, rel=1e-8)


def test_detected_axes_and_units_agree_with_what_was_written(office_result, tmp_path):
    """A reader that guesses (as Blender users' files are read) finds y up and centimetres."""
    _, _, result = office_result
    path = write_bvh(tmp_path / "walk.bvh", result.pose, result.body, result.fps_input, up="y", unit="cm")
    motion = read_bvh(path)
    assert motion.meta["up"] == "y" and motion.meta["unit_scale"] == pytest.approx(0.01)


def test_bvhio_an_independent_reader_gets_the_same_joints(office_result, tmp_path):
    bvhio = pytest.importorskip("bvhio")
    _, _, result = office_result
    path = write_bvh(tmp_path / "walk.bvh", result.pose, result.body, result.fps_input, up="y", unit="m")
    root = bvhio.readAsHierarchy(str(path))
    worst = 0.0
    for t in (0, len(result) // 2, len(result) - 1):
        root.loadPose(t)
        world = {joint.Name: np.array(joint.PositionWorld) for joint, _, _ in root.layout()}
        got = np.array([world[name] for name in JOINT_NAMES])
        worst = max(worst, float(np.abs(got - result.joints[t] @ Z_UP_TO_Y_UP.T).max()))
    assert worst < 1e-3  # the bar is 1 mm; the file's 6 decimals give about 1e-6 m


def test_the_hierarchy_is_the_smpl_skeleton_with_end_sites_at_the_leaves(office_result):
    _, _, result = office_result
    skel = parse_bvh("walk.bvh", text=bvh_text(result.pose[:3], result.body, 30.0))
    names = [j.name for j in skel.joints if not j.is_end_site]
    assert sorted(names) == sorted(JOINT_NAMES)
    ends = [skel.joints[j.parent].name for j in skel.joints if j.is_end_site]
    assert sorted(ends) == sorted(["L_foot", "R_foot", "head", "L_hand", "R_hand"])
    assert skel.values.shape == (3, 6 + 23 * 3) and skel.frame_time == pytest.approx(1 / 30)


def test_a_non_finite_pose_is_refused_with_its_frame(office_result):
    from embodied_pose.body.kinematics import PoseError

    _, _, result = office_result
    pose = result.pose.copy()
    pose[5, 20] = np.nan
    with pytest.raises(PoseError, match=r"\(5, 20\)"):
        bvh_text(pose, result.body, 30.0)
