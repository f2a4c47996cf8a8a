"""Self-penetration of the limbs: how deep a left and a right limb capsule overlap.

The simulated humanoid's limb capsules (thighs, shanks, feet, toes, forearms, hands: the bodies of
`embodied_pose.humanoid.mjcf.LIMB_BODIES`) collide with the world and the trunk but not with each other
(except the thighs and shanks of the two legs, `LEG_CROSSING_BODIES`), because the capsules are fatter than
real limbs where limbs meet. An estimate can therefore pass a foot through the other leg, or one arm
through the other, and a kinematic estimate anything; this metric shows it.

Per frame, the overlap of two capsules (axis segments [a_i, b_i], [a_j, b_j], radii r_i, r_j) is
``r_i + r_j - d_ij`` with d_ij the exact closest distance of their axis segments (`segment_distance`).
`limb_overlap` is the deepest overlap over the 7 x 7 pairs of a left and a right limb capsule, 0 where
no pair overlaps. The capsules are the simulation's own (`Body.capsules`, posed as
`embodied_pose.body.surface.capsules_world` poses them), so they need the pose, not only the joints: the
ankle capsule runs from the heel, the toe and hand capsules point along their body's axes.

Over a sequence (`self_penetration`), as `embodied_pose.metrics.penetration` does for the floor:
``frequency`` is the fraction of frames whose overlap exceeds `LIMB_OVERLAP_TOLERANCE`, ``mean_depth_mm``
the mean overlap over all frames (0 counted for a frame without overlap), ``max_depth_mm`` the deepest.
A frame with a non-finite pose is NaN per frame and left out of the sequence figures.
"""

from __future__ import annotations

import numpy as np

from embodied_pose.body.kinematics import Kinematics, forward_kinematics
from embodied_pose.body.skeleton import JOINT_NAMES, POSE_DIM, Body
from embodied_pose.body.surface import capsules_world
from embodied_pose.geometry import point_segment_distance
from embodied_pose.metrics.common import MM_PER_M

__all__ = [
    "LEFT_LIMBS", "LIMB_OVERLAP_TOLERANCE", "RIGHT_LIMBS", "limb_overlap", "limb_pair_overlap", "overlap_summary",
    "segment_distance", "self_penetration",
]

#: metres. The truth's own limbs overlap in these capsules: posed with the real CMU walks of
#: ../shared/data/mocap/cmu, a left and a right limb capsule overlap by up to 47 mm (a foot against the other
#: shank; the two shanks overlap in 5 % of the frames, by 17 mm on average where they do), so only overlaps
#: beyond 50 mm are the estimate's and count in ``limb_overlap_freq``.
LIMB_OVERLAP_TOLERANCE = 0.05

#: the limb bodies (thigh, shank, ankle/foot, toes, forearm... see `LIMB_BODIES`), one side each, same order
_LIMB_PARTS = ("hip", "knee", "ankle", "foot", "elbow", "wrist", "hand")
#: joint indices of the left limb bodies: L_hip (thigh), L_knee (shank), L_ankle (foot), L_foot (toes),
#: L_elbow (forearm), L_wrist (hand), L_hand (fingers)
LEFT_LIMBS: tuple[int, ...] = tuple(JOINT_NAMES.index(f"L_{p}") for p in _LIMB_PARTS)
#: joint indices of the right limb bodies, the mirror of LEFT_LIMBS
RIGHT_LIMBS: tuple[int, ...] = tuple(JOINT_NAMES.index(f"R_{p}") for p in _LIMB_PARTS)

_PARALLEL = 1e-12  # relative |sin|^2 of the angle below which two segments count as parallel


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...c,...c->...", u, v)


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Exact closest distance between the segments [p0, p1] and [q0, q1], broadcasting.

    p0, p1, q0, q1: (..., 3) metres (leading dimensions broadcast against each other). -> (...) metres

    The squared distance of the points p(s) = p0 + s (p1 - p0) and q(t) = q0 + t (q1 - q0) is a convex
    quadratic on the square (s, t) in [0, 1]^2, so its minimum lies either on an edge of the square (an
    endpoint of one segment against the other segment: 4 point-segment distances) or at the interior
    stationary point, the unconstrained solution of the 2 x 2 normal equations, where they are regular
    and it falls inside the square. The answer is the smallest of these 5 candidates. Parallel segments
    (singular equations) and zero-length ones need no special case: their minimum is on an edge, and the
    interior candidate is then left out. Every candidate is the distance of two actual points of the
    segments, so it is never below the true minimum (up to rounding). Non-finite input -> NaN.
    """
    p0, p1, q0, q1 = (np.asarray(x, dtype=float) for x in (p0, p1, q0, q1))
    shape = np.broadcast_shapes(p0.shape, p1.shape, q0.shape, q1.shape)
    if shape[-1:] != (3,):
        raise ValueError(f"segment ends must have shape (..., 3), got {[x.shape for x in (p0, p1, q0, q1)]}")
    with np.errstate(invalid="ignore", over="ignore"):  # inf - inf of a non-finite end: NaN, masked below
        u = p1 - p0
        v = q1 - q0
        w = p0 - q0
        a, b, c = _dot(u, u), _dot(u, v), _dot(v, v)
        d, e = _dot(u, w), _dot(v, w)
        det = a * c - b * b  # = |u|^2 |v|^2 sin^2(angle) >= 0
        regular = det > _PARALLEL * a * c
        safe = np.where(regular, det, 1.0)
        s = (b * e - c * d) / safe
        t = (a * e - b * d) / safe
        inside = regular & (s >= 0.0) & (s <= 1.0) & (t >= 0.0) & (t <= 1.0)
        s = np.clip(np.where(inside, s, 0.0), 0.0, 1.0)
        t = np.clip(np.where(inside, t, 0.0), 0.0, 1.0)
        interior = np.linalg.norm(w + s[..., None] * u - t[..., None] * v, axis=-1)
        edges = np.minimum(
            np.minimum(point_segment_distance(p0, q0, q1), point_segment_distance(p1, q0, q1)),
            np.minimum(point_segment_distance(q0, p0, p1), point_segment_distance(q1, p0, p1)),
        )
        out = np.where(inside, np.minimum(interior, edges), edges)
        finite = np.isfinite(a) & np.isfinite(c) & np.isfinite(d) & np.isfinite(e)
    return np.broadcast_to(np.where(finite, out, np.nan), shape[:-1]).copy()


def _capsule_axes(pose: Kinematics | np.ndarray, body: Body) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`capsules_world` of every frame, NaN ends where the pose is not finite (only finite frames go
    through the forward kinematics). -> (from (..., 24, 3), to (..., 24, 3), radius (24,))"""
    if isinstance(pose, Kinematics):
        return capsules_world(body, pose)  # non-finite joints or rotations give NaN ends
    pose = np.asarray(pose, dtype=float)
    if pose.shape[-1:] != (POSE_DIM,):
        raise ValueError(f"pose must be (..., {POSE_DIM}) or Kinematics, got shape {pose.shape}")
    ok = np.all(np.isfinite(pose), axis=-1)
    a = np.full(pose.shape[:-1] + (len(JOINT_NAMES), 3), np.nan)
    b = a.copy()
    r = body.capsules[2].copy()
    if ok.any():
        a[ok], b[ok], r = capsules_world(body, forward_kinematics(body, pose[ok]))
    return a, b, r


def limb_pair_overlap(pose: Kinematics | np.ndarray, body: Body) -> np.ndarray:
    """Signed overlap of every pair of a left and a right limb capsule, r_i + r_j - d_ij.

    pose: (..., 75) poses (the capsules need the body rotations, not only the joints), or their
    `forward_kinematics` (joints (..., 24, 3), rotations (..., 24, 3, 3)); body: the shape whose capsules
    (`Body.capsules`) are posed. -> (..., 7, 7) metres, [..., i, j] for LEFT_LIMBS[i] against
    RIGHT_LIMBS[j]; positive where they overlap, negative the gap; NaN for a non-finite frame
    (`segment_distance` of NaN ends)
    """
    a, b, r = _capsule_axes(pose, body)
    left, right = list(LEFT_LIMBS), list(RIGHT_LIMBS)
    d = segment_distance(a[..., left, None, :], b[..., left, None, :], a[..., None, right, :], b[..., None, right, :])
    return r[left][:, None] + r[right][None, :] - d


def limb_overlap(pose: Kinematics | np.ndarray, body: Body) -> np.ndarray:
    """Deepest overlap of a left and a right limb capsule per frame (module docstring).

    pose: (T, 75) poses, or any (..., 75), or their `forward_kinematics`; body: the shape.
    -> (T,) (or (...)) metres, >= 0 (0 where no pair overlaps), NaN for a frame with a non-finite pose
    """
    pairs = limb_pair_overlap(pose, body)
    deepest = pairs.max(axis=(-2, -1))  # NaN stays NaN
    return np.where(np.isnan(deepest), np.nan, np.maximum(deepest, 0.0))


def self_penetration(
    pose: Kinematics | np.ndarray, body: Body, tolerance: float = LIMB_OVERLAP_TOLERANCE
) -> dict[str, float]:
    """Limb overlap over a sequence (definitions in the module docstring).

    pose: (T, 75) poses or their `forward_kinematics`; body: the shape; tolerance: metres, deeper frames
    count towards the frequency. -> dict with frequency (fraction), mean_depth_mm, max_depth_mm, frames
    (count); NaN entries (0 frames) when no frame is finite
    """
    return overlap_summary(limb_overlap(pose, body), tolerance)


def overlap_summary(depth: np.ndarray, tolerance: float = LIMB_OVERLAP_TOLERANCE) -> dict[str, float]:
    """The sequence figures of per-frame overlaps (as `self_penetration`).

    depth: (T,) metres, e.g. `limb_overlap`, NaN frames left out; tolerance: metres. -> dict with frequency
    (fraction), mean_depth_mm, max_depth_mm, frames (count); NaN entries (0 frames) when no frame is finite
    """
    depth = np.asarray(depth, dtype=float).reshape(-1)
    depth = depth[np.isfinite(depth)]
    if depth.size == 0:
        nan = float("nan")
        return {"frequency": nan, "mean_depth_mm": nan, "max_depth_mm": nan, "frames": 0.0}
    return {
        "frequency": float((depth > tolerance).mean()),
        "mean_depth_mm": float(depth.mean() * MM_PER_M),
        "max_depth_mm": float(depth.max() * MM_PER_M),
        "frames": float(depth.size),
    }
