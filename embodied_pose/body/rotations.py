"""Batched rotation maths on numpy arrays: axis-angle, matrices, quaternions, intrinsic Euler angles.

Every function broadcasts over leading dimensions ``...``. Quaternions are (w, x, y, z), the MuJoCo
order. Axis-angle vectors are the rotation axis times the angle in radians. This is the only place
in the package where these conversions are written.
"""

from __future__ import annotations

import math

import numpy as np

_SMALL_ANGLE = 1e-6


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(v) @ w == cross(v, w)``.

    v: (..., 3) -> (..., 3, 3)
    """
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def _rodrigues_coefficients(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a = sin(t)/t and b = (1 - cos t)/t^2 with Taylor series near zero. theta: (...) -> (...), (...)"""
    small = theta < 1e-4
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(t) / t)
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(t)) / (t * t))
    return a, b


def axis_angle_to_matrix(aa: np.ndarray) -> np.ndarray:
    """Rodrigues' formula R = I + a [r]x + b [r]x^2, stable at zero angle.

    aa: (..., 3) axis-angle -> (..., 3, 3) rotation matrices
    """
    aa = np.asarray(aa, dtype=float)
    theta = np.linalg.norm(aa, axis=-1)
    a, b = _rodrigues_coefficients(theta)
    K = skew(aa)
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + a[..., None, None] * K + b[..., None, None] * (K @ K)


def left_jacobian(aa: np.ndarray) -> np.ndarray:
    """Left Jacobian of SO(3): d R(r) = skew(J_l(r) dr) R(r), so J_l maps d(axis-angle) to the
    angular velocity expressed in the frame R is applied from (the parent frame).

    aa: (..., 3) -> (..., 3, 3)
    """
    aa = np.asarray(aa, dtype=float)
    theta = np.linalg.norm(aa, axis=-1)
    small = theta < 1e-4
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(t)) / (t * t))
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (t - np.sin(t)) / (t * t * t))
    K = skew(aa)
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + b[..., None, None] * K + c[..., None, None] * (K @ K)


def matrix_to_axis_angle(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`axis_angle_to_matrix`, angle in [0, pi], robust near 0 and pi.

    R: (..., 3, 3) -> (..., 3)
    """
    return quaternion_to_axis_angle(matrix_to_quaternion(R))


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Rotation matrix to unit quaternion (w, x, y, z) with w >= 0 (Shepperd's method).

    R: (..., 3, 3) -> (..., 4)
    """
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    trace = m00 + m11 + m22
    cands = np.stack(
        [
            np.stack([1 + trace, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                      R[..., 1, 0] - R[..., 0, 1]], -1),
            np.stack([R[..., 2, 1] - R[..., 1, 2], 1 + m00 - m11 - m22, R[..., 0, 1] + R[..., 1, 0],
                      R[..., 0, 2] + R[..., 2, 0]], -1),
            np.stack([R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 - m00 + m11 - m22,
                      R[..., 1, 2] + R[..., 2, 1]], -1),
            np.stack([R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1],
                      1 - m00 - m11 + m22], -1),
        ],
        axis=-2,
    )
    diag = np.stack([trace, m00, m11, m22], -1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cands, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quaternion_to_axis_angle(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) to axis-angle with angle in [0, pi].

    q: (..., 4) -> (..., 3)
    """
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0, -q, q)
    w = np.clip(q[..., 0], -1.0, 1.0)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, w)
    small = s < _SMALL_ANGLE
    scale = np.where(small, 2.0 / np.maximum(w, _SMALL_ANGLE), angle / np.where(small, 1.0, s))
    return v * scale[..., None]


def axis_angle_to_quaternion(aa: np.ndarray) -> np.ndarray:
    """Axis-angle to unit quaternion (w, x, y, z).

    aa: (..., 3) -> (..., 4)
    """
    aa = np.asarray(aa, dtype=float)
    theta = np.linalg.norm(aa, axis=-1)
    half = 0.5 * theta
    small = theta < _SMALL_ANGLE
    k = np.where(small, 0.5 - theta * theta / 48.0, np.sin(half) / np.where(small, 1.0, theta))
    return np.concatenate([np.cos(half)[..., None], aa * k[..., None]], axis=-1)


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) to rotation matrix. q: (..., 4) -> (..., 3, 3)"""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def elementary_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation about a coordinate axis 'x', 'y' or 'z'. angle: (...) radians -> (..., 3, 3)"""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(angle), np.zeros_like(angle)
    if axis == "x":
        rows = [[o, z, z], [z, c, -s], [z, s, c]]
    elif axis == "y":
        rows = [[c, z, s], [z, o, z], [-s, z, c]]
    elif axis == "z":
        rows = [[c, -s, z], [s, c, z], [z, z, o]]
    else:
        raise ValueError(f"axis must be 'x', 'y' or 'z', got {axis!r}")
    return np.stack([np.stack(r, -1) for r in rows], -2)


def frame_with_z_axis(axis: np.ndarray) -> np.ndarray:
    """Right-handed orthonormal frames whose third column is the unit ``axis``.

    axis: (..., 3) non-zero finite directions -> (..., 3, 3) rotations R with
    ``R[..., :, 2] = axis / |axis|``. The first column is ``u x e_k`` normalised, e_k the coordinate
    axis along which |u| is smallest (the first one on ties), and the second ``u x`` the first.
    Raises ValueError for a zero or non-finite axis.
    """
    v = np.asarray(axis, dtype=float)
    if v.shape[-1:] != (3,):
        raise ValueError(f"axis must have shape (..., 3), got {v.shape}")
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if not np.all(np.isfinite(norm) & (norm > 0.0)):
        raise ValueError("axis must be a finite non-zero direction")
    u = v / norm
    helper = np.eye(3)[np.argmin(np.abs(u), axis=-1)]
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    return np.stack([e1, np.cross(u, e1), u], axis=-1)


def euler_to_matrix(angles: np.ndarray, order: str = "xyz") -> np.ndarray:
    """Intrinsic Euler angles: R = R_{order[0]}(a0) @ R_{order[1]}(a1) @ R_{order[2]}(a2).

    This is how MuJoCo composes three hinges in one body and how BVH channels compose.
    angles: (..., 3) radians -> (..., 3, 3)
    """
    angles = np.asarray(angles, dtype=float)
    R = elementary_rotation(order[0], angles[..., 0])
    for i in (1, 2):
        R = R @ elementary_rotation(order[i], angles[..., i])
    return R


def matrix_to_euler_xyz(R: np.ndarray) -> np.ndarray:
    """Inverse of ``euler_to_matrix(., 'xyz')``; middle angle in [-pi/2, pi/2].

    At gimbal lock (|middle| = pi/2) the third angle is set to zero.
    R: (..., 3, 3) -> (..., 3)
    """
    R = np.asarray(R, dtype=float)
    # R = Rx(a) Ry(b) Rz(c): R[0,2] = sin b, R[1,2] = -sin a cos b, R[2,2] = cos a cos b,
    # R[0,0] = cos b cos c, R[0,1] = -cos b sin c.
    sb = np.clip(R[..., 0, 2], -1.0, 1.0)
    b = np.arcsin(sb)
    cb = np.sqrt(np.maximum(1.0 - sb * sb, 0.0))
    locked = cb < 1e-9
    a = np.where(locked, np.arctan2(R[..., 2, 1], R[..., 1, 1]), np.arctan2(-R[..., 1, 2], R[..., 2, 2]))
    c = np.where(locked, 0.0, np.arctan2(-R[..., 0, 1], R[..., 0, 0]))
    return np.stack([a, b, c], -1)


def heading_angle(R: np.ndarray, forward_axis: int = 0) -> np.ndarray:
    """Yaw about world z of a body frame's forward axis (body x by default), in radians.

    R: (..., 3, 3) -> (...)
    """
    f = np.asarray(R, dtype=float)[..., :, forward_axis]
    return np.arctan2(f[..., 1], f[..., 0])


def rotation_of(aa: np.ndarray) -> np.ndarray:
    """`axis_angle_to_matrix` of one axis-angle (3,) -> (3, 3), ~20x cheaper per call than the batched one
    (the learned networks' per-frame features run several)."""
    x, y, z = float(aa[0]), float(aa[1]), float(aa[2])
    theta = math.sqrt(x * x + y * y + z * z)
    if theta < 1e-8:
        return np.array([[1.0, -z, y], [z, 1.0, -x], [-y, x, 1.0]])
    s, c = math.sin(theta) / theta, (1.0 - math.cos(theta)) / (theta * theta)
    return np.array([
        [1.0 - c * (y * y + z * z), c * x * y - s * z, c * x * z + s * y],
        [c * x * y + s * z, 1.0 - c * (x * x + z * z), c * y * z - s * x],
        [c * x * z - s * y, c * y * z + s * x, 1.0 - c * (x * x + y * y)],
    ])


def rotvec_of(R: np.ndarray) -> np.ndarray:
    """Axis-angle (3,) of one rotation (3, 3), angle in [0, pi] (`matrix_to_axis_angle` for one matrix)."""
    cos = max(-1.0, min(1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    theta = math.acos(cos)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-6:
        return 0.5 * v
    if theta > math.pi - 1e-3:  # near pi the skew part vanishes: take the axis from the symmetric part
        return matrix_to_axis_angle(R)
    return v * (theta / (2.0 * math.sin(theta)))


def z_rotation_of(angle: float) -> np.ndarray:
    """`elementary_rotation("z", angle)` of one angle -> (3, 3), ~17x cheaper per call."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
