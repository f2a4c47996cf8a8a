"""Swing clearance: a simulated foot far from its target gets a lifted target ankle, one that arrived does not."""

import numpy as np

from embodied_pose.body import Body
from embodied_pose.body.kinematics import forward_kinematics
from embodied_pose.body.skeleton import neutral_pose
from embodied_pose.policy.swing_clearance import SwingClearanceConfig, swing_clearance


def _floor(points):
    return np.zeros(np.asarray(points).shape[:-1])


def test_a_travelling_foot_is_lifted_by_the_distance_it_still_has_to_go():
    body = Body(1.75)
    pose = neutral_pose(body, 0.0)
    fk = forward_kinematics(body, pose)
    rest = body.rest_joints[7, 2]
    simulated = fk.joints[[7, 8]].copy()
    simulated[0, 0] -= 0.15  # the simulated left ankle 15 cm behind the target's, the right one on it
    cfg = SwingClearanceConfig(gain=0.5, min_distance=0.05, max_lift=0.1)
    out, joints, _ = swing_clearance(body, pose, fk.joints, fk.rotations, simulated, _floor, None, cfg)
    again = forward_kinematics(body, out).joints
    np.testing.assert_allclose(again[7], joints[7], atol=1e-9)  # the pose says what the joints say
    np.testing.assert_allclose(joints[7, :2], fk.joints[7, :2], atol=1e-9)  # straight above the target's
    assert abs(joints[7, 2] - rest - 0.5 * (0.15 - 0.05)) < 1e-9  # 5 cm: gain x (distance - min_distance)
    np.testing.assert_allclose(joints[8], fk.joints[8])  # the arrived right foot: untouched
    far = simulated.copy()
    far[0, 0] -= 1.0
    _, joints, _ = swing_clearance(body, pose, fk.joints, fk.rotations, far, _floor, None, cfg)
    assert abs(joints[7, 2] - rest - 0.1) < 1e-9  # capped at max_lift
    out, joints, _ = swing_clearance(body, pose, fk.joints, fk.rotations, simulated, _floor,
                                     np.array([True, False]), cfg)
    np.testing.assert_array_equal(out, pose)  # a foot still in the image stands: no lift


def test_no_lift_while_the_other_simulated_foot_is_in_the_air():
    body = Body(1.75)
    pose = neutral_pose(body, 0.0)
    fk = forward_kinematics(body, pose)
    simulated = fk.joints[[7, 8]].copy()
    simulated[0, 0] -= 0.3  # the left foot has far to go
    simulated[1, 2] += 0.1  # but the simulated right foot is off the floor: the left one carries the body
    out, _, _ = swing_clearance(body, pose, fk.joints, fk.rotations, simulated, _floor)
    np.testing.assert_array_equal(out, pose)
    simulated[0, 0] += 0.3
    simulated[1, 0] -= 0.3  # both far: the one with further to go is lifted, the other stays
    simulated[1, 2] -= 0.1
    simulated[0, 0] -= 0.2
    _, joints, _ = swing_clearance(body, pose, fk.joints, fk.rotations, simulated, _floor)
    assert joints[8, 2] > fk.joints[8, 2] + 0.05 and np.allclose(joints[7], fk.joints[7])
