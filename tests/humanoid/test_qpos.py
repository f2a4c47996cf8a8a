"""pose <-> qpos: round trips, agreement of MuJoCo's kinematics with our FK, velocities."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from embodied_pose.body import JOINT_NAMES, Body, PoseError, forward_kinematics
from embodied_pose.body.rotations import axis_angle_to_matrix, euler_to_matrix, matrix_to_axis_angle
from embodied_pose.humanoid import (
    hinges_to_local_rotations,
    humanoid_indices,
    joint_ranges_deg,
    make_humanoid,
    matrix_to_euler,
    pose_to_qpos,
    poses_to_qvel,
    qpos_to_pose,
)
from embodied_pose.humanoid.mjcf import build_humanoid_xml


@pytest.fixture(scope="module")
def hum():
    return make_humanoid(Body(1.75))


def random_poses(rng: np.random.Generator, n: int, scale: float = 0.8) -> np.ndarray:
    """(n, 75): translations within 2 m, any root rotation, joint axis-angles of norm up to ~scale*sqrt(3)."""
    pose = rng.normal(size=(n, 75)) * scale
    pose[:, :3] = rng.uniform(-2, 2, (n, 3))
    pose[:, 3:6] = rng.normal(size=(n, 3)) * 1.5
    return pose


def test_matrix_to_euler_inverts_euler_to_matrix():
    rng = np.random.default_rng(0)
    for order in ("xyz", "yxz", "zyx", "xzy", "yzx", "zxy"):
        angles = rng.uniform(-np.pi, np.pi, (200, 3))
        angles[:, 1] = rng.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, 200)
        R = euler_to_matrix(angles, order)
        np.testing.assert_allclose(matrix_to_euler(R, order), angles, atol=1e-9)
    with pytest.raises(ValueError):
        matrix_to_euler(np.eye(3), "xxz")


def test_round_trip_rotations(hum):
    """pose -> qpos -> pose gives the same rotation matrices (axis-angles may differ by 2 pi wraps)."""
    body, idx = hum.body, hum.indices
    rng = np.random.default_rng(1)
    pose = random_poses(rng, 300, scale=1.2)
    pose[:5, 6:] *= 3.0  # angles beyond pi
    back = qpos_to_pose(pose_to_qpos(pose, idx), idx)
    np.testing.assert_allclose(back[:, :3], pose[:, :3], atol=1e-12)
    k0, k1 = forward_kinematics(body, pose), forward_kinematics(body, back)
    np.testing.assert_allclose(k1.local, k0.local, atol=1e-9)
    np.testing.assert_allclose(k1.joints, k0.joints, atol=1e-9)
    assert np.linalg.norm(back[:, 3:].reshape(-1, 3), axis=-1).max() <= np.pi + 1e-9


def test_round_trip_hinges(hum):
    """qpos -> pose -> qpos recovers hinge angles whose middle angles are inside (-pi/2, pi/2)."""
    m, idx = hum.model, hum.indices
    rng = np.random.default_rng(2)
    q = np.tile(m.qpos0, (200, 1))
    q[:, :3] = rng.normal(size=(200, 3))
    quat = rng.normal(size=(200, 4))
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True) * np.sign(quat[:, :1])
    angles = rng.uniform(-np.pi + 1e-3, np.pi - 1e-3, (200, 23, 3))
    for j, order in enumerate(idx.hinge_order):
        angles[:, j, "xyz".index(order[1])] = rng.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, 200)
    q[:, idx.hinge_qpos] = angles
    back = pose_to_qpos(qpos_to_pose(q, idx), idx)
    np.testing.assert_allclose(back[:, idx.hinge_qpos], angles, atol=1e-8)
    np.testing.assert_allclose(back[:, :7], q[:, :7], atol=1e-12)


def test_in_range_hinges_stay_in_range(hum):
    """A rotation built from in-range hinge angles converts back to those angles (sitting hips included)."""
    idx = hum.indices
    rng = np.random.default_rng(3)
    lo = np.deg2rad([[r[0] for r in joint_ranges_deg(n)] for n in JOINT_NAMES[1:]])
    hi = np.deg2rad([[r[1] for r in joint_ranges_deg(n)] for n in JOINT_NAMES[1:]])
    angles = rng.uniform(lo, hi, (500, 23, 3))
    R = hinges_to_local_rotations(angles, idx)
    pose = np.zeros((500, 75))
    pose[:, 6:] = matrix_to_axis_angle(R).reshape(500, 69)
    q = pose_to_qpos(pose, idx)
    np.testing.assert_allclose(q[:, idx.hinge_qpos], angles, atol=1e-7)
    # sitting with the knees 20 deg apart: left hip = R_z(20) R_y(-90) -> (flexion -90, abduction 20, 0)
    pose = np.zeros(75)
    hip = euler_to_matrix(np.deg2rad([20.0, -90.0, 0.0]), "zyx")
    pose[6:9] = matrix_to_axis_angle(hip)
    q = pose_to_qpos(pose, idx)
    np.testing.assert_allclose(np.rad2deg(q[idx.hinge_qpos[0]]), [20.0, -90.0, 0.0], atol=1e-6)


@pytest.mark.parametrize(("height", "mass"), [(1.75, None), (1.52, 48.0), (1.98, 115.0), (1.2, 25.0)])
def test_mujoco_kinematics_equal_forward_kinematics(height, mass):
    body = Body(height, mass)
    hum = make_humanoid(body)
    m, idx = hum.model, hum.indices
    d = mujoco.MjData(m)
    rng = np.random.default_rng(int(height * 100))
    pose = random_poses(rng, 40, scale=1.0)
    kin = forward_kinematics(body, pose)
    q = pose_to_qpos(pose, idx)
    for i in range(len(pose)):
        d.qpos[:] = q[i]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(d.xpos[idx.body_ids], kin.joints[i], atol=1e-9)
        np.testing.assert_allclose(d.xmat[idx.body_ids].reshape(24, 3, 3), kin.rotations[i], atol=1e-9)
        np.testing.assert_allclose(d.xquat[idx.body_ids[0]] * np.sign(d.xquat[idx.body_ids[0], 0]),
                                   q[i, 3:7] * np.sign(q[i, 3]), atol=1e-12)
    # the rest pose is the model's reference configuration
    rest = np.zeros(75)
    rest[:3] = body.offsets[0]
    np.testing.assert_allclose(pose_to_qpos(rest, idx), m.qpos0, atol=1e-12)


def test_batch_shapes_welded_root_and_errors(hum):
    idx = hum.indices
    rng = np.random.default_rng(4)
    pose = random_poses(rng, 6).reshape(2, 3, 75)
    q = pose_to_qpos(pose, idx)
    assert q.shape == (2, 3, 76)
    np.testing.assert_allclose(q[1, 2], pose_to_qpos(pose[1, 2], idx))
    assert qpos_to_pose(q, idx).shape == (2, 3, 75)
    with pytest.raises(PoseError):
        pose_to_qpos(np.zeros(74), idx)
    with pytest.raises(ValueError):
        qpos_to_pose(np.zeros(75), idx)

    body = Body(1.6)
    welded = make_humanoid(body, free_root=False)
    qw = pose_to_qpos(pose[0, 0], welded.indices)
    assert qw.shape == (69,)
    np.testing.assert_allclose(qw, q[0, 0, 7:])
    back = qpos_to_pose(qw, welded.indices)
    np.testing.assert_allclose(back[:3], body.offsets[0])
    np.testing.assert_allclose(back[3:6], 0.0)


def test_merged_model_keeps_other_entries():
    """In a model with another free body first, the humanoid's addresses shift and qpos0 fills the rest."""
    xml = build_humanoid_xml(Body(1.7)).replace(
        "<worldbody>", '<worldbody><body name="ball" pos="1 2 3"><freejoint/><geom size="0.1"/></body>', 1
    )
    m = mujoco.MjModel.from_xml_string(xml)
    idx = humanoid_indices(m)
    pose = random_poses(np.random.default_rng(5), 1)[0]
    q = pose_to_qpos(pose, idx)
    np.testing.assert_allclose(q[:7], [1, 2, 3, 1, 0, 0, 0])
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.xpos[idx.body_ids], forward_kinematics(Body(1.7), pose).joints, atol=1e-9)
    np.testing.assert_allclose(qpos_to_pose(q, idx)[:3], pose[:3])


def test_poses_to_qvel_matches_mujoco(hum):
    m, idx = hum.model, hum.indices
    rng = np.random.default_rng(6)
    a = random_poses(rng, 20)
    b = a.copy()
    b[:, :3] += rng.normal(size=(20, 3)) * 0.05
    for i in range(20):  # small rotation increments applied in the local frames
        dR = axis_angle_to_matrix(rng.normal(size=(24, 3)) * 0.05)
        R = axis_angle_to_matrix(a[i, 3:].reshape(24, 3)) @ dR
        b[i, 3:] = matrix_to_axis_angle(R).reshape(72)
    dt = 1.0 / 30.0
    qvel = poses_to_qvel(a, b, dt, idx)
    assert qvel.shape == (20, 75)
    qa, qb = pose_to_qpos(a, idx), pose_to_qpos(b, idx)
    ref = np.zeros(m.nv)
    for i in range(20):
        mujoco.mj_differentiatePos(m, ref, dt, qa[i], qb[i])
        hinge = idx.hinge_dofs
        np.testing.assert_allclose(qvel[i, :6], ref[:6], atol=1e-8)
        wrapped = (ref[hinge] * dt + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(qvel[i, hinge] * dt, wrapped, atol=1e-8)
    # integrating the velocity from a reaches b
    d = np.zeros(m.nq)
    for i in range(3):
        d[:] = qa[i]
        mujoco.mj_integratePos(m, d, qvel[i], dt)
        k_int = forward_kinematics(hum.body, qpos_to_pose(d, idx))
        np.testing.assert_allclose(k_int.rotations, forward_kinematics(hum.body, b[i]).rotations, atol=1e-8)
    with pytest.raises(ValueError):
        poses_to_qvel(a, b, 0.0, idx)
