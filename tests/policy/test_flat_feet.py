"""Flat feet: the unobserved ankle and toe rotations level each foot, whatever the shank does."""

import numpy as np

from embodied_pose.body import Body
from embodied_pose.body.kinematics import forward_kinematics
from embodied_pose.body.rotations import axis_angle_to_matrix, heading_angle
from embodied_pose.body.skeleton import neutral_pose
from embodied_pose.policy.flat_feet import FEET, flat_feet


def test_feet_lie_level_facing_the_shank_heading_and_the_joints_match_the_pose():
    body = Body(1.75)
    rng = np.random.default_rng(3)
    pose = neutral_pose(body, 0.7)
    pose[6:] += rng.normal(0.0, 0.2, 69)  # knees, hips, ankles, toes all over the place
    pose[3 + 3 * 4 + 1] = 0.9  # left knee flexed: the shank leans back
    fk = forward_kinematics(body, pose)
    flat, joints = flat_feet(body, pose, fk.joints, fk.rotations)
    again = forward_kinematics(body, flat)
    np.testing.assert_allclose(joints, again.joints, atol=1e-9)
    changed = {3 + 3 * j + k for a, _, t in FEET for j in (a, t) for k in range(3)}
    keep = [i for i in range(75) if i not in changed]
    np.testing.assert_array_equal(flat[keep], pose[keep])
    for ankle, knee, toes in FEET:
        foot = again.rotations[toes]
        np.testing.assert_allclose(foot[:, 2], [0.0, 0.0, 1.0], atol=1e-9)  # level: its up axis is vertical
        assert abs(np.angle(np.exp(1j * (heading_angle(foot) - heading_angle(fk.rotations[knee]))))) < 1e-9
        # the toe joint sits at its rest height below the ankle
        assert np.isclose(again.joints[toes, 2] - again.joints[ankle, 2], body.offsets[toes, 2])
        np.testing.assert_allclose(axis_angle_to_matrix(flat[3 + 3 * toes : 6 + 3 * toes]), np.eye(3))
