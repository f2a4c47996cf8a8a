"""Forward kinematics of the 24-joint skeleton and its analytic Jacobian (batched numpy).

Pose vector (75): ``pose[..., 0:3]`` world position of the pelvis joint, ``pose[..., 3:6]`` global
axis-angle of the pelvis, ``pose[..., 6 + 3 (j - 1): 9 + 3 (j - 1)]`` local axis-angle of joint
j = 1..23 relative to its parent. Global rotation G_j = G_parent R(r_j); joint position
p_j = p_parent + G_parent offset_j. This is the only forward kinematics in the package: MuJoCo's
model, the metrics, retargeting and the estimator all use it.

Jacobian: the world angular velocity of body i produced by d r_i is A_i d r_i with
A_i = G_parent(i) J_l(r_i) (J_l the left Jacobian of SO(3)); a point p attached below joint i moves by
(A_i d r_i) x (p - p_i). Translation moves every point by the identity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from embodied_pose.body.keypoints import KEYPOINT_WEIGHTS
from embodied_pose.body.rotations import axis_angle_to_matrix, left_jacobian
from embodied_pose.body.skeleton import NUM_JOINTS, PARENTS, POSE_DIM, Body, ancestor_mask

_ANCESTOR = ancestor_mask(PARENTS)  # (24, 24): [d, i] joint i moves joint d


def _tree_levels(parents: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """Joints grouped by depth below the root (1, 2, ...), each with its parents' indices."""
    depth = np.zeros(len(parents), dtype=int)
    for j in range(1, len(parents)):
        depth[j] = depth[parents[j]] + 1
    levels = []
    for d in range(1, depth.max() + 1):
        joints = np.flatnonzero(depth == d)
        levels.append((joints, parents[joints]))
    return tuple(levels)


_LEVELS = _tree_levels(PARENTS)


class PoseError(ValueError):
    """A pose array has the wrong shape or non-finite values."""


@dataclass(frozen=True)
class Kinematics:
    """Result of forward kinematics. joints (..., 24, 3) world metres; rotations (..., 24, 3, 3)
    global rotation of each body; local (..., 24, 3, 3) rotation of each joint relative to its parent
    (the root's is global)."""

    joints: np.ndarray
    rotations: np.ndarray
    local: np.ndarray


def check_pose(pose: np.ndarray, what: str = "pose") -> np.ndarray:
    """Validate a pose array. pose: (..., 75) -> the same as float64; raises PoseError."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape[-1:] != (POSE_DIM,):
        raise PoseError(f"{what} must have last dimension {POSE_DIM}, got shape {pose.shape}")
    if not np.all(np.isfinite(pose)):
        bad = np.argwhere(~np.isfinite(pose))[0]
        raise PoseError(f"{what} has a non-finite value at index {tuple(int(i) for i in bad)}")
    return pose


def forward_kinematics(body: Body, pose: np.ndarray) -> Kinematics:
    """Joint positions and rotations for poses.

    pose: (..., 75) -> Kinematics with joints (..., 24, 3), rotations (..., 24, 3, 3)
    """
    pose = check_pose(pose)
    batch = pose.shape[:-1]
    local = axis_angle_to_matrix(pose[..., 3:].reshape(batch + (NUM_JOINTS, 3)))
    offsets = body.offsets
    G = np.empty(batch + (NUM_JOINTS, 3, 3))
    P = np.empty(batch + (NUM_JOINTS, 3))
    G[..., 0, :, :] = local[..., 0, :, :]
    P[..., 0, :] = pose[..., :3]
    for joints, parents in _LEVELS:  # all joints of one tree depth at once
        Gp = G[..., parents, :, :]
        G[..., joints, :, :] = Gp @ local[..., joints, :, :]
        P[..., joints, :] = P[..., parents, :] + (Gp @ offsets[joints][..., None])[..., 0]
    return Kinematics(joints=P, rotations=G, local=local)


def joint_positions(body: Body, pose: np.ndarray) -> np.ndarray:
    """pose (..., 75) -> joints (..., 24, 3)"""
    return forward_kinematics(body, pose).joints


def keypoints_from_joints(joints: np.ndarray) -> np.ndarray:
    """The 12 observation keypoints as fixed linear combinations of the joints.

    joints: (..., 24, 3) -> (..., 12, 3)
    """
    return np.einsum("kj,...jc->...kc", KEYPOINT_WEIGHTS, joints)


def keypoint_positions(body: Body, pose: np.ndarray) -> np.ndarray:
    """pose (..., 75) -> the 12 keypoints (..., 12, 3)"""
    return keypoints_from_joints(joint_positions(body, pose))


def _angular_axes(pose: np.ndarray, kin: Kinematics) -> np.ndarray:
    """A_i = G_parent(i) J_l(r_i): world angular velocity per unit axis-angle rate.
    pose (..., 75), kin -> (..., 24, 3, 3)"""
    batch = pose.shape[:-1]
    Jl = left_jacobian(pose[..., 3:].reshape(batch + (NUM_JOINTS, 3)))
    parent_rot = np.empty(batch + (NUM_JOINTS, 3, 3))
    parent_rot[..., 0, :, :] = np.eye(3)
    parent_rot[..., 1:, :, :] = kin.rotations[..., PARENTS[1:], :, :]
    return parent_rot @ Jl


def _lever_matrix(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For point m = sum_d w[m, d] p_d: lever[m, i] = L[m, i, :] @ p - influence[m, i] p_i, with
    L[m, i, d] = w[m, d] mask[d, i]. weights (M, 24) -> (L (M, 24, 24), influence (M, 24))"""
    weighted_mask = weights[:, :, None] * _ANCESTOR[None, :, :]  # (M, d, i)
    return np.ascontiguousarray(np.swapaxes(weighted_mask, 1, 2)), weighted_mask.sum(axis=1)


_LEVER_CACHE: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}


def points_jacobian(pose: np.ndarray, kin: Kinematics, weights: np.ndarray) -> np.ndarray:
    """Jacobian of points that are fixed weighted sums of joint positions, point m = sum_d w[m, d] p_d.

    pose (..., 75), kin = forward_kinematics(body, pose), weights (M, 24) -> J (..., M, 3, 75)
    """
    batch = pose.shape[:-1]
    A = _angular_axes(pose, kin)  # (..., i, 3 (xyz), 3 (k))
    key = weights.tobytes()
    if key not in _LEVER_CACHE:
        _LEVER_CACHE[key] = _lever_matrix(weights)
    L, influence = _LEVER_CACHE[key]
    # lever[..., m, i] = sum_d w[m, d] mask[d, i] (p_d - p_i)
    lever = L @ kin.joints[..., None, :, :] - influence[..., None] * kin.joints[..., None, :, :]
    # d p_m / d r_i[k] = A_i[:, k] x lever[m, i], written out per component
    a = A[..., None, :, :, :]  # (..., 1, i, 3, k)
    lx, ly, lz = (lever[..., c, None] for c in range(3))  # (..., m, i, 1)
    M = weights.shape[0]
    J = np.empty(batch + (M, 3, POSE_DIM))
    J[..., :3] = np.eye(3) * weights.sum(axis=1)[:, None, None]
    rot = J[..., 3:].reshape(batch + (M, 3, NUM_JOINTS, 3))
    rot[..., 0, :, :] = a[..., 1, :] * lz - a[..., 2, :] * ly
    rot[..., 1, :, :] = a[..., 2, :] * lx - a[..., 0, :] * lz
    rot[..., 2, :, :] = a[..., 0, :] * ly - a[..., 1, :] * lx
    J[..., 3:] = rot.reshape(batch + (M, 3, NUM_JOINTS * 3))
    return J


def joints_jacobian(body: Body, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Analytic Jacobian of the 24 joint positions with respect to the pose vector.

    pose: (..., 75) -> (joints (..., 24, 3), J (..., 24, 3, 75))
    """
    pose = check_pose(pose)
    kin = forward_kinematics(body, pose)
    return kin.joints, points_jacobian(pose, kin, np.eye(NUM_JOINTS))


def keypoints_jacobian(body: Body, pose: np.ndarray, weights: np.ndarray = KEYPOINT_WEIGHTS,
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Analytic Jacobian of the 12 observation keypoints with respect to the pose vector.

    pose: (..., 75); weights (12, 24) the keypoints' joint weights (`keypoint_weights(format)`)
    -> (keypoints (..., 12, 3), J (..., 12, 3, 75))
    """
    pose = check_pose(pose)
    kin = forward_kinematics(body, pose)
    kp = np.einsum("kj,...jc->...kc", weights, kin.joints)
    return kp, points_jacobian(pose, kin, weights)
