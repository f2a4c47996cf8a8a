"""Body proportions from the observations: bone ratios recovered from clean views, the height kept."""

from __future__ import annotations

import numpy as np
import pytest

from embodied_pose.body import keypoints_from_joints
from embodied_pose.body.kinematics import joint_positions
from embodied_pose.body.skeleton import Body
from embodied_pose.body_proportions import BONES, estimate_proportions, standing_height_scale


def _bone_lengths(body: Body) -> dict[str, float]:
    return {b: float(np.linalg.norm(body.offsets[list(j)], axis=-1).mean()) for b, (_, j) in BONES.items()}


def test_longer_thighs_and_shorter_forearms_are_read_from_the_keypoints(office_walk):
    _, motion, camera, _ = office_walk
    scale = np.ones(24)
    scale[[4, 5]] = 1.12  # thighs
    scale[[20, 21, 22, 23]] = 0.88  # forearms and hands
    true = Body(1.75, segment_scale=scale)
    default = Body(1.75)
    poses = motion.pose[::2]
    observed = []
    first_estimate = []
    for q in poses:
        kp = keypoints_from_joints(joint_positions(true, q))
        uv, _ = camera.project(kp)
        observed.append(np.concatenate([uv, np.ones((12, 1))], axis=1))
        first_estimate.append(keypoints_from_joints(joint_positions(default, q)))
    est = estimate_proportions(np.array(observed), camera, np.array(first_estimate), 1.75)
    got, want, base = _bone_lengths(est.body(1.75)), _bone_lengths(true), _bone_lengths(default)
    for bone in ("thigh", "forearm"):
        assert abs(got[bone] / want[bone] - 1) < 0.5 * abs(base[bone] / want[bone] - 1), bone
    assert est.bones["thigh"][1] >= 10
    assert standing_height_scale(default, est.segment_scale) == pytest.approx(1.0, abs=1e-6)


def test_nothing_seen_leaves_the_anthropometric_body_and_bad_shapes_are_refused(office_walk):
    _, motion, camera, _ = office_walk
    est3d = np.array([keypoints_from_joints(joint_positions(Body(1.7), q)) for q in motion.pose[:12]])
    est = estimate_proportions(np.full((12, 12, 3), np.nan), camera, est3d, 1.7)
    assert np.all(est.segment_scale == 1.0) and all(n == 0 for _, n in est.bones.values())
    with pytest.raises(ValueError, match=r"must both be \(T, 12, 3\)"):
        estimate_proportions(np.zeros((3, 12, 3)), camera, est3d, 1.7)
