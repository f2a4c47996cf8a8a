import numpy as np
import pytest

from embodied_pose.body import (
    KEYPOINT_WEIGHTS,
    Body,
    PoseError,
    forward_kinematics,
    joint_positions,
    joints_jacobian,
    keypoint_positions,
    keypoints_jacobian,
)
from embodied_pose.body.rotations import axis_angle_to_matrix


def _random_poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pose = rng.normal(0.0, 0.5, (n, 75))
    pose[:, :3] = rng.normal(0.0, 1.0, (n, 3))
    return pose


def test_zero_pose_is_rest_pose_with_translation():
    body = Body(1.8)
    pose = np.zeros(75)
    pose[:3] = body.offsets[0]
    np.testing.assert_allclose(joint_positions(body, pose), body.rest_joints, atol=1e-12)


def test_root_rotation_rotates_about_pelvis():
    body = Body(1.7)
    pose = np.zeros(75)
    pose[:3] = [1.0, 2.0, 0.9]
    pose[3:6] = [0.0, 0.0, np.pi / 2]
    joints = joint_positions(body, pose)
    # the left hip (+y in the rest frame) ends up at -x after a 90 degree yaw
    rel = joints[1] - joints[0]
    np.testing.assert_allclose(rel, [-body.offsets[1][1], body.offsets[1][0], body.offsets[1][2]], atol=1e-12)


def test_bending_the_knee_moves_only_the_shank_and_foot():
    body = Body(1.75)
    pose = np.zeros(75)
    knee = 4  # L_knee, local axis-angle at 6 + 3 * (4 - 1)
    pose[6 + 3 * (knee - 1)] = np.pi / 2  # flex about +y... any axis: check lengths and fixed parents
    rest = joint_positions(body, np.zeros(75))
    bent = joint_positions(body, pose)
    moved = np.linalg.norm(bent - rest, axis=1) > 1e-9
    assert set(np.flatnonzero(moved)) == {7, 10}
    np.testing.assert_allclose(np.linalg.norm(bent[7] - bent[4]), np.linalg.norm(rest[7] - rest[4]))


def test_batched_equals_single():
    body = Body(1.6, 55.0)
    poses = _random_poses(6).reshape(2, 3, 75)
    batched = forward_kinematics(body, poses)
    for i in range(2):
        for j in range(3):
            single = forward_kinematics(body, poses[i, j])
            np.testing.assert_allclose(batched.joints[i, j], single.joints, atol=1e-12)
            np.testing.assert_allclose(batched.rotations[i, j], single.rotations, atol=1e-12)


def test_global_rotations_are_rotations_and_root_matches():
    body = Body()
    pose = _random_poses(4)
    kin = forward_kinematics(body, pose)
    RtR = np.einsum("...ji,...jk->...ik", kin.rotations, kin.rotations)
    np.testing.assert_allclose(RtR, np.broadcast_to(np.eye(3), RtR.shape), atol=1e-10)
    np.testing.assert_allclose(kin.rotations[:, 0], axis_angle_to_matrix(pose[:, 3:6]), atol=1e-12)


@pytest.mark.parametrize("which", ["joints", "keypoints"])
def test_analytic_jacobian_matches_finite_differences(which):
    body = Body(1.75)
    pose = _random_poses(3, seed=1)
    pose[0, 3:] = 0.0  # include the zero-angle special case
    jac, fun = (joints_jacobian, joint_positions) if which == "joints" else (keypoints_jacobian, keypoint_positions)
    _, J = jac(body, pose)
    eps = 1e-6
    numeric = np.empty_like(J)
    for i in range(75):
        d = np.zeros(75)
        d[i] = eps
        numeric[..., i] = (fun(body, pose + d) - fun(body, pose - d)) / (2 * eps)
    np.testing.assert_allclose(J, numeric, atol=1e-7)


def test_keypoints_are_the_documented_combinations():
    body = Body()
    pose = _random_poses(1)[0]
    j = joint_positions(body, pose)
    kp = keypoint_positions(body, pose)
    np.testing.assert_allclose(kp[0], 0.5 * (j[16] + j[17]))
    np.testing.assert_allclose(kp[7], (j[0] + j[1] + j[2]) / 3)
    np.testing.assert_allclose(kp[1], j[17])
    np.testing.assert_allclose(kp[11], j[7])
    np.testing.assert_allclose(KEYPOINT_WEIGHTS.sum(axis=1), 1.0)


def test_bad_pose_is_rejected_with_a_clear_message():
    body = Body()
    with pytest.raises(PoseError, match="last dimension 75"):
        joint_positions(body, np.zeros(72))
    bad = np.zeros(75)
    bad[10] = np.nan
    with pytest.raises(PoseError, match="non-finite"):
        joint_positions(body, bad)
