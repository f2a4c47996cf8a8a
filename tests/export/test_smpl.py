"""SMPL-style npz: the AMASS fields, and SMPL's own forward kinematics in its canonical frame gives the joints."""

from __future__ import annotations

import numpy as np

from embodied_pose.body.rotations import axis_angle_to_matrix
from embodied_pose.body.skeleton import PARENTS
from embodied_pose.export.smpl import smpl_arrays, write_smpl_npz


def _smpl_forward_kinematics(poses: np.ndarray, trans: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """SMPL's chain: G_j = G_parent R_j, p_j = p_parent + G_parent offset_j, p_0 = trans. -> (T, 24, 3)"""
    T = len(poses)
    R = axis_angle_to_matrix(poses.reshape(T, 24, 3))
    G = np.zeros((T, 24, 3, 3))
    P = np.zeros((T, 24, 3))
    G[:, 0], P[:, 0] = R[:, 0], trans
    for j in range(1, 24):
        p = PARENTS[j]
        G[:, j] = G[:, p] @ R[:, j]
        P[:, j] = P[:, p] + G[:, p] @ offsets[j]
    return P


def test_amass_layout_and_joints_from_smpl_kinematics(office_result, tmp_path):
    _, _, result = office_result
    coasted = result.coasted.copy()
    coasted[:2] = True
    path = write_smpl_npz(tmp_path / "walk.npz", result.pose, result.joints, result.body, result.fps_input, coasted,
                          result.failed)
    with np.load(path) as data:
        a = {k: data[k] for k in data.files}
    T = len(result)
    assert a["trans"].shape == (T, 3) and a["root_orient"].shape == (T, 3) and a["pose_body"].shape == (T, 63)
    assert a["poses"].shape == (T, 72) and float(a["mocap_framerate"]) == result.fps_input
    np.testing.assert_array_equal(a["poses"][:, :3], a["root_orient"])
    np.testing.assert_array_equal(a["poses"][:, 3:66], a["pose_body"])
    assert "betas" not in a and "not SMPL shape" in str(a["surface_model"])
    got = _smpl_forward_kinematics(a["poses"], a["trans"], a["joint_offsets"])
    np.testing.assert_allclose(got, result.joints, atol=1e-5)
    np.testing.assert_array_equal(a["observed"], ~(coasted | result.failed))


def test_canonical_frame_is_smpls_y_up_z_forward():
    """The rest pose facing +x in the world: SMPL's canonical y (up) is the world's z, its z (forward) the x."""
    from embodied_pose.body.skeleton import Body, neutral_pose

    body = Body(1.75)
    pose = neutral_pose(body)[None]
    a = smpl_arrays(pose, np.zeros((1, 24, 3)), body, 30.0, np.zeros(1, bool), np.zeros(1, bool))
    G = axis_angle_to_matrix(a["root_orient"][0])
    np.testing.assert_allclose(G @ [0, 1, 0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(G @ [0, 0, 1], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(G @ [1, 0, 0], [0, 1, 0], atol=1e-12)  # SMPL's x is the body's left
    assert a["joint_offsets"][1, 0] > 0  # the left hip lies at SMPL's +x
