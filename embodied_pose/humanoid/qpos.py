"""The one place where the 75-number pose vector and MuJoCo's qpos / qvel are converted.

qpos of the humanoid: the free joint ``root`` (position of the pelvis joint = the root body origin,
quaternion w x y z of the pelvis' global rotation), then 3 hinge angles per joint. A joint's local
rotation is R = R_a(q_a) R_b(q_b) R_c(q_c) with (a, b, c) its hinge order (`HumanoidIndices.hinge_order`,
"xyz" for the arms, "yxz" for trunk and legs); the angles are the intrinsic Euler angles of the pose's
local rotation matrix in that order, middle angle in [-pi/2, pi/2] (the only branch that can lie inside
the joint ranges, whose middle hinges stay within (-90, 90) degrees).

Euler angles in an order other than xyz come from `matrix_to_euler_xyz` by a change of basis: with Q the
signed axis permutation that maps the order's axes onto x, y, +-z, Q R_a(t) Q^T = R_x(t) etc., so the xyz
angles of Q R Q^T are the order's angles (the last one times the sign).

All functions broadcast over leading dimensions ``...``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import numpy as np

from embodied_pose.body.kinematics import check_pose
from embodied_pose.body.rotations import (
    axis_angle_to_matrix,
    axis_angle_to_quaternion,
    euler_to_matrix,
    matrix_to_axis_angle,
    matrix_to_euler_xyz,
    quaternion_to_axis_angle,
)
from embodied_pose.body.skeleton import NUM_JOINTS, POSE_DIM
from embodied_pose.humanoid.mjcf import AXES, HumanoidIndices


@cache
def _order_basis(order: str) -> tuple[np.ndarray, float, tuple[int, int, int]]:
    """For an Euler order (a permutation of "xyz"): Q (3, 3) with Q e_order[0] = e_x, Q e_order[1] = e_y,
    Q e_order[2] = s e_z, det Q = +1; the sign s; and the axis index (0 x, 1 y, 2 z) of each position."""
    if sorted(order) != list(AXES):
        raise ValueError(f"Euler order must be a permutation of 'xyz', got {order!r}")
    perm = tuple(AXES.index(c) for c in order)
    Q = np.zeros((3, 3))
    for k, axis in enumerate(perm):
        Q[k, axis] = 1.0
    sign = float(np.sign(np.linalg.det(Q)))
    Q[2] *= sign
    return Q, sign, perm  # type: ignore[return-value]


def matrix_to_euler(R: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic Euler angles in `order` (inverse of ``euler_to_matrix(., order)``), middle angle in
    [-pi/2, pi/2]. R: (..., 3, 3) -> (..., 3) angles in order position."""
    Q, sign, _ = _order_basis(order)
    angles = matrix_to_euler_xyz(Q @ np.asarray(R, dtype=float) @ Q.T)
    angles[..., 2] *= sign
    return angles


def hinge_order_groups(orders: Sequence[str]) -> dict[str, np.ndarray]:
    """Joints grouped by hinge order. orders: (n,) one order per joint -> {order: (k,) int indices
    into ``orders``}, orders and indices in first-seen order."""
    groups: dict[str, list[int]] = {}
    for j, order in enumerate(orders):
        groups.setdefault(order, []).append(j)
    return {o: np.array(js) for o, js in groups.items()}


def _order_groups(indices: HumanoidIndices) -> dict[str, np.ndarray]:
    return hinge_order_groups(indices.hinge_order)


def local_rotations_to_hinges(R: np.ndarray, indices: HumanoidIndices) -> np.ndarray:
    """Hinge angles of the 23 joints from their local rotations.

    R: (..., 23, 3, 3) -> (..., 23, 3) angles in axis order (column 0 the x hinge, 1 y, 2 z)
    """
    R = np.asarray(R, dtype=float)
    out = np.empty(R.shape[:-2] + (3,))
    for order, joints in _order_groups(indices).items():
        _, _, perm = _order_basis(order)
        e = matrix_to_euler(R[..., joints, :, :], order)
        out[..., joints[:, None], np.array(perm)[None, :]] = e
    return out


def hinges_to_local_rotations(angles: np.ndarray, indices: HumanoidIndices) -> np.ndarray:
    """Local rotations of the 23 joints from hinge angles.

    angles: (..., 23, 3) in axis order (x, y, z) -> (..., 23, 3, 3)
    """
    angles = np.asarray(angles, dtype=float)
    R = np.empty(angles.shape + (3,))
    for order, joints in _order_groups(indices).items():
        _, _, perm = _order_basis(order)
        R[..., joints, :, :] = euler_to_matrix(angles[..., joints, :][..., list(perm)], order)
    return R


def pose_to_qpos(pose: np.ndarray, indices: HumanoidIndices) -> np.ndarray:
    """MuJoCo qpos of poses.

    pose: (..., 75) root translation, root axis-angle, 23 local axis-angles -> qpos (..., nq); entries
    that do not belong to the humanoid are `indices.qpos0`. With a welded root, pose[..., :6] is ignored.
    """
    pose = check_pose(pose)
    batch = pose.shape[:-1]
    qpos = np.array(np.broadcast_to(indices.qpos0, batch + (indices.nq,)))
    if indices.has_root:
        r = indices.root_qpos
        qpos[..., r:r + 3] = pose[..., 0:3]
        qpos[..., r + 3:r + 7] = axis_angle_to_quaternion(pose[..., 3:6])
    local = axis_angle_to_matrix(pose[..., 6:].reshape(batch + (NUM_JOINTS - 1, 3)))
    qpos[..., indices.hinge_qpos] = local_rotations_to_hinges(local, indices)
    return qpos


def qpos_to_pose(qpos: np.ndarray, indices: HumanoidIndices) -> np.ndarray:
    """Poses of MuJoCo configurations (inverse of `pose_to_qpos` up to 2 pi wraps of axis-angles).

    qpos: (..., nq) -> pose (..., 75). With a welded root the root part is the pelvis body's fixed
    position `indices.pelvis_pos0` and zero rotation.
    """
    qpos = np.asarray(qpos, dtype=float)
    if qpos.shape[-1:] != (indices.nq,):
        raise ValueError(f"qpos must have last dimension {indices.nq}, got shape {qpos.shape}")
    batch = qpos.shape[:-1]
    pose = np.zeros(batch + (POSE_DIM,))
    if indices.has_root:
        r = indices.root_qpos
        pose[..., 0:3] = qpos[..., r:r + 3]
        quat = qpos[..., r + 3:r + 7]
        pose[..., 3:6] = quaternion_to_axis_angle(quat / np.linalg.norm(quat, axis=-1, keepdims=True))
    else:
        pose[..., 0:3] = indices.pelvis_pos0
    local = hinges_to_local_rotations(qpos[..., indices.hinge_qpos], indices)
    pose[..., 6:] = matrix_to_axis_angle(local).reshape(batch + (3 * (NUM_JOINTS - 1),))
    return pose


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi). (...) -> (...)"""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def poses_to_qvel(pose_a: np.ndarray, pose_b: np.ndarray, dt: float, indices: HumanoidIndices) -> np.ndarray:
    """MuJoCo qvel that moves pose_a to pose_b in dt seconds (finite difference, as mj_differentiatePos).

    Root: world linear velocity (p_b - p_a) / dt and body-frame angular velocity log(R_a^T R_b) / dt;
    hinges: angle differences wrapped into [-pi, pi) over dt; other dofs of the model: zero.
    pose_a, pose_b: (..., 75), dt > 0 -> qvel (..., nv)
    """
    pose_a, pose_b = check_pose(pose_a, "pose_a"), check_pose(pose_b, "pose_b")
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")
    qa, qb = pose_to_qpos(pose_a, indices), pose_to_qpos(pose_b, indices)
    batch = np.broadcast_shapes(qa.shape, qb.shape)[:-1]
    qvel = np.zeros(batch + (indices.nv,))
    qvel[..., indices.hinge_dof] = wrap_angle(qb[..., indices.hinge_qpos] - qa[..., indices.hinge_qpos]) / dt
    if indices.has_root:
        d = indices.root_dof
        qvel[..., d:d + 3] = (pose_b[..., 0:3] - pose_a[..., 0:3]) / dt
        Ra, Rb = axis_angle_to_matrix(pose_a[..., 3:6]), axis_angle_to_matrix(pose_b[..., 3:6])
        qvel[..., d + 3:d + 6] = matrix_to_axis_angle(np.swapaxes(Ra, -1, -2) @ Rb) / dt
    return qvel
