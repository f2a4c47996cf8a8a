"""Foot locking: a target's stance ankle stays where it touched down, the leg bent to reach it.

The MPG's targets slide their stance foot: on the CMU walks the lower ankle moves 4 cm per frame while
on the floor (the mocap's moves under 1 cm), because the leg's depth is ambiguous in the image while
the root is fitted (and filtered) on its own. The simulated foot does not slide (friction), so a leg
that tracks such a target's joint angles from a planted foot carries the pelvis less far than the
target's root moves: the body trails the target by 4-12 cm along the walk, against the bounded residual.
Locking makes the target consistent with its root: when an ankle of the target comes within
`contact_height` of its rest height over the support, its position is locked (on the support); while
the ankle stays down, the hip and knee are turned by an analytic two-bone inverse kinematics so that the
ankle reaches the lock from wherever the pelvis now is. An ankle the contact cue calls still in the
image is down up to `still_height` (the MPG's stance ankle often stands 2-4 cm high: with
`contact_height` alone the CMU walks' stance feet were locked in fewer frames). A lock is released when
the target lifts that ankle, when the contact cue sees it move, when the target's own ankle is more
than `release_distance` from the lock (the MPG sees the foot elsewhere) or when the leg cannot reach it.

Ray fusion (with a camera): a lock starts where the target's ankle touched down, which the MPG places
10-30 cm off in depth (monocular depth), but a still foot stands on a known surface: the viewing ray
through its observed ankle meets the horizontal plane of a standing ankle over the lock's surface
(z = that surface's height + the rest ankle height) near the true ankle; a point over another surface
(beside a stone, on the next one) is left out, and the lock keeps its height. While the ankle stays
still in the image, every frame's floor point is fused into the lock's horizontal position by
information: the touchdown position counts with an isotropic
`touchdown_sigma`, a floor point with ``ray_pixel_sigma * range / f`` across the ray and that divided
by the sine of the ray's downward angle along its horizontal direction (a grazing ray says little about
depth); a point further than `ray_gate` standard deviations (of both) from the current lock is an
outlier (a misdetection) and is left out. The lock moves to the fused position; the leg bends to it.
A correction beyond `release_distance` from the target's own ankle still releases the lock (the next
touchdown starts over), so the fusion corrects errors up to ~10 cm. It needs the contact cue: without
it no ankle is known to stand still and nothing is fused. On the accuracy bench (bench/RESULTS.md) the
still height and the fusion take the MPJPE from 81.6 to 79.9 mm (physics), 73.9 to 72.1 (kinematic).

Two-bone IK (hip H, knee K, ankle A, lock L; thigh l1 = |K - H|, shank l2 = |A - K|): the knee is
turned about the normal of the leg plane until |A - H| = |L - H| (law of cosines; about the knee's
flexion axis when the leg is straight), then the whole leg is swung about the hip by the smallest
rotation that takes A onto L. The knee's swivel plane is the current one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from embodied_pose.body.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from embodied_pose.body.skeleton import Body
from embodied_pose.camera import Camera

# (hip, knee, ankle) for the left and the right leg, SMPL joint indices; the hips' parent is the pelvis
LEGS = ((1, 4, 7), (2, 5, 8))


@dataclass(frozen=True)
class FootLockConfig:
    """contact_height (m): an ankle within this of its rest height over the support is down;
    still_height (m): the same for an ankle the contact cue calls still (0: contact_height for it too);
    release_distance (m): a lock further than this from the target's own ankle is released.
    Ray fusion (module docstring; needs a camera): ray_pixel_sigma (px), the 2D error of one observed
    ankle; touchdown_sigma (m), the horizontal error of the touchdown position the lock starts from;
    ray_gate: a floor point further than this many standard deviations from the lock is an outlier."""

    enabled: bool = True
    contact_height: float = 0.015
    release_distance: float = 0.1
    still_height: float = 0.05
    ray_fusion: bool = True
    ray_pixel_sigma: float = 3.0
    touchdown_sigma: float = 0.1
    ray_gate: float = 3.0


def rotation_taking(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation (3, 3) that turns the direction of a (3,) into that of b (3,)."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if not (na > 0 and nb > 0 and np.isfinite(na) and np.isfinite(nb)):
        raise ValueError(f"rotation_taking needs two finite non-zero vectors, got {a} and {b}")
    a, b = a / na, b / nb
    axis = np.cross(a, b)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        if np.dot(a, b) > 0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return axis_angle_to_matrix(np.pi * perp / np.linalg.norm(perp))
    return axis_angle_to_matrix(axis / s * np.arctan2(s, np.dot(a, b)))


def two_bone_ik(pose: np.ndarray, joints: np.ndarray, rotations: np.ndarray, leg: tuple[int, int, int],
                goal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Hip and knee rotations that put the leg's ankle on goal (module docstring).

    pose (75,); joints (24, 3) and rotations (24, 3, 3) global, of that pose; leg (hip, knee, ankle);
    goal (3,). -> (pose (75,), joints (24, 3), rotations (24, 3, 3)) with the hip, knee and ankle
    entries changed (the joints below the ankle are not moved: recompute them), or None when the goal
    is out of the leg's reach.
    """
    if not np.all(np.isfinite(goal)):
        raise ValueError(f"two_bone_ik: the goal must be finite, got {goal}")
    hip, knee, ankle = leg
    H, K, A = joints[hip], joints[knee], joints[ankle]
    l1, l2 = np.linalg.norm(K - H), np.linalg.norm(A - K)
    d = np.linalg.norm(goal - H)
    if d > l1 + l2 - 1e-4 or d < abs(l1 - l2) + 1e-4:
        return None
    u, v = H - K, A - K
    theta = np.arccos(np.clip(np.dot(u, v) / (l1 * l2), -1.0, 1.0))  # interior knee angle (pi: straight)
    theta_goal = np.arccos(np.clip((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2), -1.0, 1.0))
    normal = np.cross(u, v)
    flexion = rotations[knee][:, 1]  # the knee's local y axis in the world: a positive turn about it flexes
    if np.linalg.norm(normal) > 1e-6 * l1 * l2:
        n = normal / np.linalg.norm(normal)
        # a flexed knee has u x v against its flexion axis; a hyperextended one along it, and is brought
        # to the flexed solution of the same interior angle instead of bending further backwards
        angle = theta_goal - theta if np.dot(n, flexion) <= 0 else -(theta + theta_goal)
        bend = axis_angle_to_matrix(n * angle)
    else:  # straight leg: flex about the knee's own axis (local y > 0 flexes)
        bend = axis_angle_to_matrix(flexion * (theta - theta_goal))
    A_bent = K + bend @ v
    swing = rotation_taking(A_bent - H, goal - H)
    out_pose, out_joints, out_rot = np.array(pose, dtype=float), joints.copy(), rotations.copy()
    out_rot[hip] = swing @ rotations[hip]
    out_rot[knee] = swing @ bend @ rotations[knee]
    out_rot[ankle] = swing @ bend @ rotations[ankle]
    out_joints[knee] = H + swing @ (K - H)
    out_joints[ankle] = H + swing @ (A_bent - H)
    out_pose[3 + 3 * hip : 6 + 3 * hip] = matrix_to_axis_angle(rotations[0].T @ out_rot[hip])
    out_pose[3 + 3 * knee : 6 + 3 * knee] = matrix_to_axis_angle(out_rot[hip].T @ out_rot[knee])
    return out_pose, out_joints, out_rot


def _inverse2(m: np.ndarray) -> np.ndarray:
    """Inverse of an invertible (2, 2) matrix (closed form; here information and covariance matrices)."""
    det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    return np.array([[m[1, 1], -m[0, 1]], [-m[1, 0], m[0, 0]]]) / det


class FootLock:
    """Causal foot locking of the targets: `reset()`, then `apply(...)` once per target."""

    def __init__(self, body: Body, support: Callable[[np.ndarray], np.ndarray],
                 config: FootLockConfig | None = None, camera: Camera | None = None) -> None:
        """support: points (N, 3) -> height (N,) of the surface under them (floor or furniture); camera:
        the calibrated camera of the observed ankles (None: no ray fusion)."""
        self.body, self.support, self.camera = body, support, camera
        self.config = config or FootLockConfig()
        self._ankle_rest = float(body.rest_joints[7, 2])
        self.locks: list[np.ndarray | None] = [None, None]
        self._information = [np.eye(2), np.eye(2)]  # (2, 2) information of each lock's xy (set when locked)
        self._surface = [0.0, 0.0]  # height of the surface each lock stands on

    def reset(self) -> None:
        """Forget the locks (a new sequence, or the simulation restarted)."""
        self.locks = [None, None]

    def _fuse_ray(self, side: int, pixel: np.ndarray) -> None:
        """Fuse the point where the viewing ray through the observed ankle pixel (2,) meets the lock's
        horizontal plane into the horizontal position of lock `side` (module docstring)."""
        lock = self.locks[side]
        cfg = self.config
        if not np.all(np.isfinite(pixel)):
            return
        origin, direction = self.camera.rays(pixel)
        horizontal = float(np.linalg.norm(direction[:2]))
        if not (np.all(np.isfinite(direction)) and direction[2] < -1e-3 and horizontal > 1e-6):
            return  # not looking down onto the plane
        surface = self._surface[side]
        distance = (surface + self._ankle_rest - origin[2]) / direction[2]  # to a standing ankle's plane
        if distance <= 0:
            return
        point = origin[:2] + distance * direction[:2]
        under = float(np.asarray(self.support(np.array([[point[0], point[1], lock[2]]])), dtype=float)[0])
        if abs(under - surface) > 0.01:
            return  # the ray meets that plane over another surface (beside a stone, on the next one)
        u = direction[:2] / horizontal
        focal = math.sqrt(float(self.camera.K[0, 0]) * float(self.camera.K[1, 1]))
        across = cfg.ray_pixel_sigma * distance / focal  # m, perpendicular to the ray
        along = across / -direction[2]  # m, along the ray's horizontal direction: a grazing ray says little
        uu = np.outer(u, u)
        info = uu / along**2 + (np.eye(2) - uu) / across**2
        information = self._information[side]
        d = point - lock[:2]  # the lock is the fused estimate so far
        covariance = uu * along**2 + (np.eye(2) - uu) * across**2 + _inverse2(information)
        if d @ _inverse2(covariance) @ d > cfg.ray_gate**2:
            return
        self._information[side] = fused = information + info
        lock[:2] = _inverse2(fused) @ (information @ lock[:2] + info @ point)

    def apply(self, pose: np.ndarray, joints: np.ndarray, rotations: np.ndarray,
              moving: np.ndarray | None = None, still: np.ndarray | None = None,
              ankle_pixels: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lock, hold or release each foot of the target (module docstring).

        pose (75,); joints (24, 3), rotations (24, 3, 3) its forward kinematics; moving (2,) bool per leg
        of `LEGS` (left, right): that ankle moves in the image (`embodied_pose.contact_cue`), so it swings
        whatever its height: it is not locked, and a lock it had is released; still (2,) bool: that ankle
        stands still in the image, so it is down up to ``still_height`` and its lock fuses its rays (None:
        not known: locks fuse every ray; the estimator passes the contact cue's, all False without a cue,
        so nothing is fused then); ankle_pixels (2, 2): the observed ankles (left, right), NaN where
        not seen, fused into held locks when the lock has a camera.
        -> (pose (75,), joints (24, 3), rotations (24, 3, 3)) with locked legs bent to their locks (the
        joints below the ankles not moved: recompute them, e.g. with `flat_feet`)
        """
        cfg = self.config
        ankles = joints[[leg[2] for leg in LEGS]]
        floor = np.asarray(self.support(ankles), dtype=float) + self._ankle_rest
        down = ankles[:, 2] - floor < cfg.contact_height
        if still is not None and cfg.still_height > 0:
            down |= np.asarray(still, dtype=bool) & (ankles[:, 2] - floor < cfg.still_height)
        if moving is not None:
            down &= ~np.asarray(moving, dtype=bool)
        for side, leg in enumerate(LEGS):
            lock = self.locks[side]
            strayed = lock is not None and np.linalg.norm(lock[:2] - ankles[side, :2]) > cfg.release_distance
            if not down[side] or strayed:
                self.locks[side] = None
                continue
            if lock is None:
                self.locks[side] = np.array([ankles[side, 0], ankles[side, 1], max(floor[side], ankles[side, 2])])
                self._surface[side] = float(floor[side] - self._ankle_rest)
                self._information[side] = np.eye(2) / cfg.touchdown_sigma**2
                continue
            fuse = cfg.ray_fusion and self.camera is not None and ankle_pixels is not None
            if fuse and (still is None or bool(still[side])):
                self._fuse_ray(side, np.asarray(ankle_pixels, dtype=float)[side])
            solved = two_bone_ik(pose, joints, rotations, leg, lock)
            if solved is None:
                self.locks[side] = None
                continue
            pose, joints, rotations = solved
        return pose, joints, rotations
