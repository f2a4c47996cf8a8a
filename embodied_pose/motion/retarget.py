"""Retargeting mocap (world joint positions of any skeleton) onto our 24-joint skeleton.

Pipeline of :func:`retarget` for a :class:`~embodied_pose.motion.skeletal.SkeletalMotion`:

1. **Landmarks.** A table of :mod:`embodied_pose.motion.landmarks` names the source joints that
   stand for 19 of our joints (hips, knees, ankles, toe bases, neck, head, shoulders, elbows,
   wrists, hands and the pelvis). The pelvis target is derived (see below).
2. **Dropped frames.** A prepended rest pose (:func:`leading_rest_frames`: a T-pose frame 0
   followed by a jump; the iClone CC_Base exports 07_03..07_12 and the cgspeed 01_01 BVH have one
   such frame, the MocapNET 05_01 and scaled DAZ 60_10/61_10 files a T-pose plus a 4-5 frame
   blend out of it) is dropped; a T-pose frame 0 that moves on smoothly (05_06) is kept.
3. **Resampling** of the source positions to ``fps_out`` (linear in time), *before* the IK.
4. **Body.** Unless a `Body` is given, the subject's height is estimated from the median source
   segment lengths (thigh, shank, upper arm, forearm, torso, neck + head; each divided by its
   fraction of stature in our anthropometric skeleton, log-averaged, legs counting double), and the
   per-segment scales (`Body.segment_scale`) are fitted so that our rest skeleton has the source's
   median hip width, thigh, shank, foot, torso, shoulder width, upper arm, forearm, hand, neck and
   head lengths (each 1-D fit is solved exactly on the rest skeleton, in that order).
5. **Pelvis target.** SMPL's pelvis joint lies midway between the hips and ~0.045 H above them.
   Most rigs have no such joint (the CMU root is ~10 cm above the hip centres, the DAZ one 2-3 cm
   below them), so the target is the midpoint of the two hip landmarks moved by our body's own
   hip-to-pelvis height along the source's lower-spine direction (mid-hip to the table's
   ``pelvis_up`` joint, made perpendicular to the hip axis). Weight 0.5.
6. **Toe bases.** A rig's toe-base joint is not our ball of foot: standing, it lies 2-11 cm below
   the ankle depending on the subject's foot calibration (subject 02 of the cgspeed BVH release
   stands with it 29-35 degrees below the ankle, ours is 13.7), and matching it would stand our
   feet on tiptoe. :func:`calibrate_toe_targets` keeps only its direction, turned up per foot by
   the source's median standing pitch minus ours, and kept consistent with the ankle's height
   while the foot stands; the target is our own ankle -> ball length along it.
7. **IK**, frame by frame: Gauss-Newton on the weighted landmark residuals with the analytic
   Jacobian of `embodied_pose.body.kinematics`, warm-started from the previous frame (the root
   translation moved by the pelvis target's displacement), a few iterations per frame; small
   quadratic regularisers pull towards the previous frame and towards zero, per axis
   (:func:`default_zero_weight`: strongly for the dofs no landmark sees (head, toes, hand tips)
   and for the knee's and elbow's non-hinge axes, moderately for limb twists, the spine, neck and
   collars so that bends are shared). Every step is projected into the joint limits with a small
   active set (clipped joints held, the others re-solved) and kept only if it lowers the cost. The
   first frame starts from a Kabsch (Procrustes) fit of our rest pelvis/hips/shoulders/neck to the
   targets and runs damped (Levenberg-Marquardt) steps three ways (within the limits; without
   limits, then within; within wide boxes, then within the limits), keeping the best; a frame whose
   worst landmark suddenly ends farther than 8 cm from its target is solved again that way.
8. **Floor.** A small tilt of the source's floor, seen in the standing ankles, is removed first
   (:func:`level_floor`, a rigid rotation of the whole clip by at most 3 degrees; several CMU
   sessions are tilted by ~1 degree), then one vertical shift for the whole clip
   (:func:`floor_shift`) puts the median lowest foot-capsule point of the standing feet near the
   bottom of the clip at z = 0. Nothing moves per frame, but :func:`settle_feet` then turns a foot
   that dips into the floor (heel strike, roll-off) about its ankle and bends its toes up, the
   ankle joints staying where the IK put them.

Joint limits (:func:`clamp_to_limits`): by default the simulated humanoid's own hinge ranges
(``embodied_pose.humanoid.mjcf.JOINT_RANGES_DEG``, each joint's rotation decomposed in its hinge
order, xyz for the arms and yxz for trunk and legs, as ``humanoid.qpos`` does), so that a retargeted
motion converts to an in-range qpos. These anatomical ranges cut a little of the most extreme
source poses (05_06's cartwheel, ankles in ballet relevé). The alternative ``limits='axis_angle'``
boxes the components of each joint's axis-angle vector (:data:`JOINT_LIMITS_DEG`, Euler-free, well
conditioned beyond 90 degrees of knee or elbow flexion, wide on purpose: they only remove
impossible solutions such as knees or elbows bending backwards; hips and shoulders unlimited).

AMASS files (:func:`amass_to_motion`) need no IK: their SMPL rotations are converted to our axes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from embodied_pose.body.kinematics import forward_kinematics, points_jacobian
from embodied_pose.body.rotations import axis_angle_to_matrix, elementary_rotation, matrix_to_axis_angle
from embodied_pose.body.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS, POSE_DIM, Body, ancestor_mask
from embodied_pose.body.smpl import SMPL_TO_BODY
from embodied_pose.body.surface import capsules_world
from embodied_pose.motion.landmarks import LANDMARK_JOINTS, LANDMARK_TABLES, LandmarkTable, find_table
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.resample import check_fps_out, resample_axis_angle, resample_linear, sample_times
from embodied_pose.motion.rig_map import landmark_sources, table_from_sources
from embodied_pose.motion.skeletal import SkeletalMotion

if TYPE_CHECKING:
    from embodied_pose.motion.amass import AmassMotion

__all__ = [
    "FOOT_BODIES",
    "IKConfig",
    "JOINT_LIMITS_DEG",
    "LIMIT_MODES",
    "RetargetError",
    "TOE_PITCH_OFFSET_MAX_DEG",
    "amass_to_motion",
    "calibrate_toe_targets",
    "clamp_to_limits",
    "default_zero_weight",
    "derive_pelvis",
    "estimate_body",
    "fit_segment_scales",
    "foot_pitch",
    "floor_shift",
    "foot_floor_distance",
    "joint_limits",
    "leading_rest_frames",
    "level_floor",
    "limit_violation",
    "lowest_foot_points",
    "measure_segments",
    "retarget",
    "retarget_error",
    "retarget_file",
    "settle_feet",
    "solve_ik",
    "source_contacts",
    "source_landmarks",
    "stance_ankle_height",
    "standing_feet",
]


class RetargetError(ValueError):
    """A motion cannot be retargeted (no landmark table fits, too few frames, ...)."""


# ----------------------------------------------------------------------------- joint limits

#: Per-joint limits of the local rotation's axis-angle components (degrees), our axes (x forward,
#: y left, z up): ((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi)); None: unlimited. Left and centre
#: joints; the right joints mirror them (y -> -y turns (x, y, z) into (-x, y, -z)). Signs: knee
#: flexion +y, ankle dorsiflexion (toes up) -y, spine forward bend +y, left elbow flexion -z
#: (forearm forwards from the T-pose), left-hip abduction +x.
#: Used only by ``limits='axis_angle'``. This is a different parameterisation from the humanoid's
#: ``embodied_pose.humanoid.mjcf.JOINT_RANGES_DEG`` (hinge angles, composed in each joint's hinge
#: order), which the default ``limits='humanoid'`` uses: the two tables are not interchangeable,
#: and the mirror rule is the same one (x and z ranges negated and swapped, y kept).
JOINT_LIMITS_DEG: dict[int, tuple[tuple[float, float], tuple[float, float], tuple[float, float]] | None] = {
    1: None,  # L_hip: a ball joint; dance and cartwheels need more than a box would allow
    3: ((-60.0, 60.0), (-60.0, 75.0), (-60.0, 60.0)),  # spine1
    4: ((-25.0, 25.0), (-8.0, 165.0), (-45.0, 45.0)),  # L_knee
    6: ((-60.0, 60.0), (-60.0, 75.0), (-60.0, 60.0)),  # spine2
    7: ((-50.0, 50.0), (-65.0, 80.0), (-55.0, 55.0)),  # L_ankle
    9: ((-60.0, 60.0), (-60.0, 75.0), (-60.0, 60.0)),  # spine3
    10: ((-20.0, 20.0), (-45.0, 45.0), (-20.0, 20.0)),  # L_foot (toes)
    12: ((-60.0, 60.0), (-60.0, 80.0), (-80.0, 80.0)),  # neck
    13: ((-40.0, 40.0), (-40.0, 40.0), (-50.0, 50.0)),  # L_collar
    15: ((-45.0, 45.0), (-50.0, 50.0), (-60.0, 60.0)),  # head
    16: None,  # L_shoulder: a ball joint, unlimited
    18: ((-50.0, 50.0), (-135.0, 135.0), (-165.0, 10.0)),  # L_elbow
    20: ((-95.0, 95.0), (-90.0, 90.0), (-80.0, 80.0)),  # L_wrist
    22: ((-35.0, 35.0), (-35.0, 35.0), (-35.0, 35.0)),  # L_hand
}

_RIGHT_OF = {1: 2, 4: 5, 7: 8, 10: 11, 13: 14, 16: 17, 18: 19, 20: 21, 22: 23}


def joint_limits() -> tuple[np.ndarray, np.ndarray]:
    """Limits of :data:`JOINT_LIMITS_DEG` as arrays over the pose vector.

    -> (lo (75,), hi (75,)) radians; the root translation and orientation and the unlimited joints
    get -inf / inf
    """
    lo = np.full((NUM_JOINTS, 3), -np.inf)
    hi = np.full((NUM_JOINTS, 3), np.inf)
    for j, lim in JOINT_LIMITS_DEG.items():
        if lim is None:
            continue
        box = np.deg2rad(np.array(lim, dtype=float))
        lo[j], hi[j] = box[:, 0], box[:, 1]
        if j in _RIGHT_OF:  # mirror y -> -y: (a, b, c) -> (-a, b, -c)
            r = _RIGHT_OF[j]
            lo[r] = [-box[0, 1], box[1, 0], -box[2, 1]]
            hi[r] = [-box[0, 0], box[1, 1], -box[2, 0]]
    inf = np.full(3, np.inf)
    return np.concatenate([-inf, lo.ravel()]), np.concatenate([inf, hi.ravel()])


_LIM_LO, _LIM_HI = joint_limits()


#: Joint-limit modes of :func:`clamp_to_limits` and :class:`IKConfig`: the humanoid's hinge ranges
#: (``embodied_pose.humanoid.mjcf.JOINT_RANGES_DEG``, in each joint's hinge order), the wider
#: axis-angle boxes of :data:`JOINT_LIMITS_DEG`, or none.
LIMIT_MODES = ("humanoid", "axis_angle", "none")
#: Largest |middle hinge angle| a clamp produces (radians): 0.5 deg short of the gimbal lock, where
#: the Euler decomposition would throw the clamped angles away.
_MIDDLE_MAX = np.deg2rad(89.5)


class _HingeLimits:
    """The humanoid's hinge ranges as Euler boxes, one group per hinge order."""

    def __init__(self) -> None:
        from embodied_pose.body.rotations import euler_to_matrix
        from embodied_pose.humanoid.mjcf import HINGE_ORDER, joint_ranges_deg
        from embodied_pose.humanoid.qpos import hinge_order_groups, matrix_to_euler

        self._to_euler = matrix_to_euler
        self._from_euler = euler_to_matrix
        groups = []
        for order, idx in hinge_order_groups([HINGE_ORDER[name] for name in JOINT_NAMES[1:]]).items():
            perm = ["xyz".index(c) for c in order]
            box = np.deg2rad(np.array([joint_ranges_deg(JOINT_NAMES[j + 1]) for j in idx]))  # (n, 3 axes, 2)
            lo, hi = box[:, perm, 0], box[:, perm, 1]  # in order position
            lo[:, 1] = np.maximum(lo[:, 1], -_MIDDLE_MAX)
            hi[:, 1] = np.minimum(hi[:, 1], _MIDDLE_MAX)
            groups.append((order, idx, lo, hi))  # idx: joint - 1, the slot in the 23 local rotations
        self.groups = tuple(groups)

    def _angles(self, aa: np.ndarray) -> list[np.ndarray]:
        R = axis_angle_to_matrix(aa)
        return [self._to_euler(R[..., idx, :, :], order) for order, idx, _, _ in self.groups]

    def clamp(self, pose: np.ndarray) -> np.ndarray:
        pose = np.array(pose, dtype=float, copy=True)
        batch = pose.shape[:-1]
        aa = pose[..., 6:].reshape(batch + (NUM_JOINTS - 1, 3))
        for (order, idx, lo, hi), e in zip(self.groups, self._angles(aa), strict=True):
            c = np.clip(e, lo, hi)
            out = np.any(np.abs(c - e) > 1e-9, axis=-1)  # not the round-off of an earlier clamp
            if np.any(out):
                fixed = matrix_to_axis_angle(self._from_euler(c, order))
                aa[..., idx, :] = np.where(out[..., None], fixed, aa[..., idx, :])
        pose[..., 6:] = aa.reshape(batch + (69,))
        return pose

    def violation(self, pose: np.ndarray) -> np.ndarray:
        pose = np.asarray(pose, dtype=float)
        batch = pose.shape[:-1]
        out = np.zeros(batch + (NUM_JOINTS - 1,))
        for (_, idx, lo, hi), e in zip(self.groups, self._angles(pose[..., 6:].reshape(batch + (23, 3))), strict=True):
            out[..., idx] = np.abs(np.clip(e, lo, hi) - e).max(axis=-1)
        return out


_HINGES: list[_HingeLimits] = []


def _hinge_limits() -> _HingeLimits:
    if not _HINGES:
        _HINGES.append(_HingeLimits())
    return _HINGES[0]


def _mode(limits: str | bool) -> str:
    mode = {True: "humanoid", False: "none"}.get(limits, limits) if isinstance(limits, bool) else limits
    if mode not in LIMIT_MODES:
        raise ValueError(f"limits must be one of {LIMIT_MODES} (or a bool), got {limits!r}")
    return mode


def clamp_to_limits(pose: np.ndarray, limits: str | bool = "humanoid") -> np.ndarray:
    """Project every joint's local rotation into its limits.

    limits: 'humanoid' (default): the simulated humanoid's hinge ranges
    (``embodied_pose.humanoid.mjcf.JOINT_RANGES_DEG``): the rotation's hinge angles in the joint's
    hinge order (xyz for the arms, yxz for trunk and legs) are clipped, the middle one to at most
    89.5 degrees; 'axis_angle': the axis-angle boxes of :data:`JOINT_LIMITS_DEG`; 'none'.
    pose: (..., 75) -> (..., 75) (a copy; joints inside their limits are unchanged)
    """
    mode = _mode(limits)
    if mode == "humanoid":
        return _hinge_limits().clamp(pose)
    if mode == "axis_angle":
        return np.clip(np.asarray(pose, dtype=float), _LIM_LO, _LIM_HI)
    return np.array(pose, dtype=float, copy=True)


def limit_violation(pose: np.ndarray, limits: str | bool = "humanoid") -> np.ndarray:
    """How far (radians, largest hinge angle or axis-angle component) each joint is outside its
    limits (see :func:`clamp_to_limits`). pose: (..., 75) -> (..., 23), zero inside the limits"""
    mode = _mode(limits)
    pose = np.asarray(pose, dtype=float)
    if mode == "humanoid":
        return _hinge_limits().violation(pose)
    if mode == "axis_angle":
        excess = np.abs(pose - np.clip(pose, _LIM_LO, _LIM_HI))[..., 6:]
        return excess.reshape(pose.shape[:-1] + (NUM_JOINTS - 1, 3)).max(axis=-1)
    return np.zeros(pose.shape[:-1] + (NUM_JOINTS - 1,))


# ----------------------------------------------------------------------------- landmarks


def source_landmarks(skeletal: SkeletalMotion, table: LandmarkTable) -> tuple[np.ndarray, np.ndarray | None]:
    """Landmark positions of a source motion (NaN rows: the derived pelvis, missing optional ones).

    -> (landmarks (T, L, 3) metres in :data:`LANDMARK_JOINTS` order, pelvis_up (T, 3) or None)
    """
    sources, pelvis_up = table.resolve(skeletal.names)
    T = skeletal.num_frames
    out = np.full((T, len(LANDMARK_JOINTS), 3), np.nan)
    for k, j in enumerate(LANDMARK_JOINTS):
        names = sources.get(j)
        if names:
            out[:, k] = np.mean([skeletal.joint(n) for n in names], axis=0)
    up = np.mean([skeletal.joint(n) for n in pelvis_up], axis=0) if pelvis_up else None
    return out, up


_K = {j: k for k, j in enumerate(LANDMARK_JOINTS)}


def derive_pelvis(landmarks: np.ndarray, pelvis_up: np.ndarray, body: Body) -> np.ndarray:
    """The pelvis target: hip midpoint + our hip-to-pelvis height along the source's lower spine.

    landmarks: (T, L, 3) (hips used); pelvis_up: (T, 3) a lower-spine point; body: gives the height
    of our pelvis joint above the hip centres. -> (T, 3)
    """
    lh, rh = landmarks[:, _K[1]], landmarks[:, _K[2]]
    mid = 0.5 * (lh + rh)
    axis = lh - rh
    axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-9)
    up = pelvis_up - mid
    up -= np.sum(up * axis, axis=-1, keepdims=True) * axis
    up /= np.maximum(np.linalg.norm(up, axis=-1, keepdims=True), 1e-9)
    rise = float(np.linalg.norm(-0.5 * (body.offsets[1] + body.offsets[2])))
    return mid + rise * up


# ----------------------------------------------------------------------------- body fit

#: Segments measured on the landmarks: name -> (point A, point B), each a tuple of our joints
#: whose mean is the point; two-sided segments are listed for the left side (j) and the right
#: side (j + 1 in SMPL order) separately by :func:`measure_segments`.
_SEGMENTS: dict[str, tuple[tuple[tuple[int, ...], tuple[int, ...]], ...]] = {
    "hip_width": (((1,), (2,)),),
    "thigh": (((1,), (4,)), ((2,), (5,))),
    "shank": (((4,), (7,)), ((5,), (8,))),
    "foot": (((7,), (10,)), ((8,), (11,))),
    "torso": (((1, 2), (16, 17)),),
    "shoulder_width": (((16,), (17,)),),
    "upper_arm": (((16,), (18,)), ((17,), (19,))),
    "forearm": (((18,), (20,)), ((19,), (21,))),
    "hand": (((20,), (22,)), ((21,), (23,))),
    "neck": (((16, 17), (12,)),),
    "head": (((12,), (15,)),),
}
#: Joints whose rest offsets each segment's scale multiplies, in fitting order.
_SCALE_GROUPS: dict[str, tuple[int, ...]] = {
    "hip_width": (1, 2),
    "thigh": (4, 5),
    "shank": (7, 8),
    "foot": (10, 11),
    "torso": (3, 6, 9, 13, 14),
    "shoulder_width": (16, 17),
    "upper_arm": (18, 19),
    "forearm": (20, 21),
    "hand": (22, 23),
    "neck": (12,),
    "head": (15,),
}
#: Weights of the segments in the height estimate.
_HEIGHT_WEIGHTS = {"thigh": 2.0, "shank": 2.0, "upper_arm": 1.0, "forearm": 1.0, "torso": 1.0, "neck_head": 1.0}
SCALE_RANGE = (0.6, 1.7)
HEIGHT_RANGE = (1.3, 2.2)

_ANCESTOR = ancestor_mask(PARENTS)


def measure_segments(landmarks: np.ndarray) -> dict[str, float]:
    """Median (over frames, both sides pooled) segment lengths of landmark positions.

    landmarks: (T, L, 3) in :data:`LANDMARK_JOINTS` order -> segment name -> metres (NaN if unseen)
    """
    out: dict[str, float] = {}
    for name, pairs in _SEGMENTS.items():
        values = []
        for a, b in pairs:
            pa = landmarks[:, [_K[j] for j in a]].mean(axis=1)
            pb = landmarks[:, [_K[j] for j in b]].mean(axis=1)
            values.append(np.linalg.norm(pb - pa, axis=-1))
        d = np.concatenate(values)
        d = d[np.isfinite(d)]
        out[name] = float(np.median(d)) if d.size else float("nan")
    return out


def _rest_point_coefficients(offsets: np.ndarray, group: tuple[int, ...], point: tuple[int, ...]) -> tuple:
    """Rest position of the mean of joints ``point`` as c0 + s c1, s the group's scale."""
    in_group = np.zeros(NUM_JOINTS, dtype=bool)
    in_group[list(group)] = True
    anc = _ANCESTOR[list(point)].mean(axis=0)  # (24,) share of each offset in the point
    c1 = (anc * in_group) @ offsets
    c0 = (anc * ~in_group) @ offsets
    return c0, c1


def _reference_lengths(height: float) -> dict[str, float]:
    """The segment lengths of our unscaled rest skeleton of stature ``height``."""
    rest = Body(height).rest_joints
    out = {}
    for name, pairs in _SEGMENTS.items():
        a, b = pairs[0]
        out[name] = float(np.linalg.norm(rest[list(b)].mean(axis=0) - rest[list(a)].mean(axis=0)))
    return out


def estimate_height(lengths: dict[str, float]) -> float:
    """Stature (m) whose anthropometric proportions best fit the segment lengths (weighted
    log-mean of length / reference fraction over thigh, shank, upper arm, forearm, torso and
    neck + head), clipped to 1.3-2.2 m."""
    ref = _reference_lengths(1.0)
    ref["neck_head"] = ref["neck"] + ref["head"]
    have = dict(lengths)
    have["neck_head"] = lengths.get("neck", np.nan) + lengths.get("head", np.nan)
    logs, weights = [], []
    for name, w in _HEIGHT_WEIGHTS.items():
        v = have.get(name, np.nan)
        if np.isfinite(v) and v > 0:
            logs.append(np.log(v / ref[name]))
            weights.append(w)
    if not logs:
        raise RetargetError("no segment length to estimate the height from")
    h = float(np.exp(np.average(logs, weights=weights)))
    return float(np.clip(h, *HEIGHT_RANGE))


def fit_segment_scales(lengths: dict[str, float], height: float) -> np.ndarray:
    """Per-joint offset scales making our rest skeleton of ``height`` match ``lengths``.

    Each group of :data:`_SCALE_GROUPS` is fitted in turn: the rest distance between the segment's
    end points is affine in the group scale s, |c0 + s c1|, so |c0 + s c1| = L is a quadratic
    solved exactly (largest root; the closest approach if none), then clipped to 0.6-1.7.
    lengths: segment -> metres (NaN: scale 1) -> (24,) segment_scale (index 0 unused, 1.0)
    """
    scale = np.ones(NUM_JOINTS)
    base = Body(height).offsets.copy()
    base[0] = 0.0  # the pelvis' floor height plays no part in distances
    for name, group in _SCALE_GROUPS.items():
        target = lengths.get(name, np.nan)
        if not (np.isfinite(target) and target > 0):
            continue
        offsets = base * scale[:, None]
        a, b = _SEGMENTS[name][0]
        a0, a1 = _rest_point_coefficients(offsets, group, a)
        b0, b1 = _rest_point_coefficients(offsets, group, b)
        c0, c1 = b0 - a0, b1 - a1
        qa, qb, qc = c1 @ c1, 2.0 * (c0 @ c1), c0 @ c0 - target * target
        if qa < 1e-12:
            continue
        disc = qb * qb - 4.0 * qa * qc
        s = (-qb + np.sqrt(disc)) / (2.0 * qa) if disc >= 0 else -qb / (2.0 * qa)
        # s multiplies the current (already scaled) offsets of the group
        scale[list(group)] *= float(np.clip(s, *SCALE_RANGE))
    scale[list(_SCALE_GROUPS["torso"])] = np.clip(scale[list(_SCALE_GROUPS["torso"])], *SCALE_RANGE)
    scale[0] = 1.0
    return scale


def estimate_body(landmarks: np.ndarray, *, mass: float | None = None, scale_segments: bool = True) -> Body:
    """A `Body` for the subject of source landmark positions.

    landmarks: (T, L, 3) in :data:`LANDMARK_JOINTS` order (the pelvis row is not used); mass: kg
    (None: BMI 22.5); scale_segments: fit `segment_scale` to the source's segment lengths.
    -> Body(height, mass, segment_scale)
    """
    lengths = measure_segments(landmarks)
    height = estimate_height(lengths)
    scale = fit_segment_scales(lengths, height) if scale_segments else None
    return Body(height, mass, segment_scale=scale)


def body_stature(body: Body) -> float:
    """Standing height of a (possibly segment-scaled) body: head capsule top minus the lowest foot
    capsule point, in the rest pose. -> metres"""
    zero = np.zeros(POSE_DIM)
    low = float(lowest_foot_points(body, zero[None])[0].min())
    a, b, r = capsules_world(body, zero)
    top = float(max(a[15, 2], b[15, 2]) + r[15])
    return top - low


# ----------------------------------------------------------------------------- IK


@dataclass
class IKConfig:
    """Hyper-parameters of the frame-by-frame IK (costs in m^2, angles in radians).

    iterations: Gauss-Newton steps per frame (warm-started); first_iterations: damped steps for the
    first frame (from the Kabsch start); tolerance: stop a frame when the largest step is smaller;
    prev_weight: pull of every joint rotation towards the previous frame's; zero_weight: (24, 3)
    pull of each axis-angle component of joint j towards zero (row 0 unused), see
    :func:`default_zero_weight`; damping: added to the normal equations' diagonal; limits: the
    limits every step is projected into (:data:`LIMIT_MODES`, see :func:`clamp_to_limits`);
    restart_error: when a landmark of weight >= 0.5
    is farther than this (m) from its target after a frame's steps, and this is 1.5 times worse
    than in the previous frame (or every 10th frame while it lasts), the frame is solved again
    (damped steps from there, and a cold start from the Kabsch pose) and the best result kept;
    when that does not help, no retry for the next 10 frames.
    """

    iterations: int = 3
    first_iterations: int = 40
    tolerance: float = 1e-5
    prev_weight: float = 1e-4
    zero_weight: np.ndarray = field(default_factory=lambda: default_zero_weight())
    damping: float = 1e-7
    limits: str | bool = "humanoid"
    restart_error: float = 0.08


def default_zero_weight() -> np.ndarray:
    """Per-axis pull towards zero of each joint's axis-angle (our axes: x forward, y left, z up).

    Landmarks see a limb joint's bend but not always how it is shared with its neighbours: a knee
    can move the ankle sideways by abduction (x) or the hip by a twist, so the knee's x and z and
    the elbow's x are held firmly (hinge-like), the twists (hip z, shoulder/elbow/wrist y, ankle x
    and z) moderately; the spine, neck and collars so that bends are shared; nothing below the
    head, toes and hand tips is a landmark, so their rotations stay at zero. -> (24, 3) m^2/rad^2
    """
    w = np.full((NUM_JOINTS, 3), 1e-5)
    w[[10, 11, 15, 22, 23]] = 1e-2  # unobservable
    w[[3, 6, 9, 12]] = 1e-3  # spine, neck
    w[[13, 14]] = 3e-3  # collars
    w[[1, 2], 2] = 1e-3  # hip twist
    w[[4, 5], 0] = 1e-2  # knee ab/adduction
    w[[4, 5], 2] = 3e-3  # knee twist
    w[[7, 8], 0] = 1e-3  # ankle inversion
    w[[7, 8], 2] = 1e-3  # ankle (toe-in/out)
    w[[16, 17], 1] = 1e-3  # shoulder twist
    w[[18, 19], 0] = 1e-2  # elbow ab/adduction
    w[[18, 19], 1] = 1e-3  # forearm twist
    w[[20, 21], 1] = 1e-3  # wrist twist
    w[0] = 0.0
    return w


def _regulariser(config: IKConfig) -> tuple[np.ndarray, np.ndarray]:
    """Constant quadratic terms: (R_zero (75, 75) towards zero, R_prev (75, 75) towards the
    previous frame)."""
    zw = np.asarray(config.zero_weight, dtype=float).reshape(NUM_JOINTS, 3).copy()
    zw[0] = 0.0
    Rz = np.diag(np.concatenate([np.zeros(3), zw.ravel()]))
    Rp = np.zeros((POSE_DIM, POSE_DIM))
    Rp[6:, 6:] = config.prev_weight * np.eye(POSE_DIM - 6)
    return Rz, Rp


def _kabsch(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Rotation R minimising sum |R src_i + t - dst_i|^2. src, dst: (N, 3) -> (3, 3)"""
    a = src - src.mean(axis=0)
    b = dst - dst.mean(axis=0)
    U, _, Vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(U @ Vt))
    return U @ np.diag([1.0, 1.0, d]) @ Vt


def _initial_pose(body: Body, target: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Rest pose rotated and moved onto the torso targets (pelvis, hips, shoulders, neck).
    target: (L, 3) -> (75,)"""
    rest = body.rest_joints
    rows = [_K[j] for j in (0, 1, 2, 16, 17, 12)]
    ok = [k for k in rows if weights[k] > 0 and np.all(np.isfinite(target[k]))]
    pose = np.zeros(POSE_DIM)
    if len(ok) >= 3:
        R = _kabsch(rest[[LANDMARK_JOINTS[k] for k in ok]], target[ok])
        pose[3:6] = matrix_to_axis_angle(R)
        src = rest[[LANDMARK_JOINTS[k] for k in ok]] - rest[0]
        pose[:3] = (target[ok] - src @ R.T).mean(axis=0)
    else:
        pose[:3] = np.nanmean(target, axis=0)
    return pose


class _FrameSolver:
    """Gauss-Newton / Levenberg-Marquardt on one frame's landmark cost (see :func:`solve_ik`)."""

    def __init__(self, body: Body, config: IKConfig, num_landmarks: int) -> None:
        self.body = body
        self.config = config
        self.rows = list(LANDMARK_JOINTS)
        self.W = np.zeros((num_landmarks, NUM_JOINTS))
        self.W[np.arange(num_landmarks), self.rows] = 1.0
        self.Rz, self.Rp = _regulariser(config)
        self.R_const = self.Rz + self.Rp + config.damping * np.eye(POSE_DIM)

    def cost(self, x: np.ndarray, x_ref: np.ndarray, sw: np.ndarray, tgt: np.ndarray) -> float:
        """Weighted squared landmark error plus the regularisers."""
        e = (forward_kinematics(self.body, x).joints[self.rows] - tgt) * sw[:, None]
        d = x - x_ref
        return float(np.sum(e * e) + x @ self.Rz @ x + d @ self.Rp @ d)

    def step(
        self, x: np.ndarray, x_ref: np.ndarray, sw: np.ndarray, tgt: np.ndarray, mu: float, config: IKConfig
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """One (damped) Gauss-Newton step, projected into the joint limits.

        The projection is made consistent with the step (a small active-set method): the joints the
        limits clip are held at their clipped values and the step of the other dofs is solved
        again, twice at most. -> (new x (75,), step (75,), cost at x)
        """
        kin = forward_kinematics(self.body, x)
        J = points_jacobian(x, kin, self.W)  # (L, 3, 75)
        e = (kin.joints[self.rows] - tgt) * sw[:, None]
        Jw = (J * sw[:, None, None]).reshape(-1, POSE_DIM)
        H = Jw.T @ Jw + self.R_const
        d = x - x_ref
        g = Jw.T @ e.ravel() + self.Rz @ x + self.Rp @ d
        if mu > 0:
            H = H + mu * np.diag(np.diag(H))
        cost = float(e.ravel() @ e.ravel() + x @ self.Rz @ x + d @ self.Rp @ d)
        dx = -np.linalg.solve(H, g)
        x_new = _normalise(x + dx, config)
        fixed = np.zeros(POSE_DIM, dtype=bool)
        for _ in range(2):
            clipped = np.abs(x_new - x - dx)[6:].reshape(NUM_JOINTS - 1, 3).max(axis=1) > 1e-12
            add = np.repeat(clipped, 3)
            if not np.any(add & ~fixed[6:]):
                break
            fixed[6:] |= add
            free = ~fixed
            dx = x_new - x  # the clipped joints' steps, kept; the free ones re-solved below
            dx[free] = -np.linalg.solve(H[np.ix_(free, free)], g[free] + H[np.ix_(free, fixed)] @ dx[fixed])
            x_new = _normalise(x + dx, config)
        return x_new, x_new - x, cost

    def gauss_newton(self, x: np.ndarray, x_ref: np.ndarray, sw: np.ndarray, tgt: np.ndarray) -> np.ndarray:
        """A few undamped steps from a warm start, each kept only if it lowers the cost (else the
        step is retried with damping)."""
        mu = 0.0
        for _ in range(self.config.iterations):
            x_new, dx, cost = self.step(x, x_ref, sw, tgt, mu, self.config)
            if self.cost(x_new, x_ref, sw, tgt) <= cost:
                x, mu = x_new, 0.0
                if np.abs(dx).max() < self.config.tolerance:
                    break
            else:
                mu = 1e-3 if mu == 0.0 else 10.0 * mu
        return x

    def levenberg_marquardt(
        self, x: np.ndarray, x_ref: np.ndarray, sw: np.ndarray, tgt: np.ndarray, iterations: int,
        limits: str | None = None,
    ) -> np.ndarray:
        """Damped steps, each accepted only when it lowers the cost (for cold starts); limits: a
        :data:`LIMIT_MODES` entry overriding the config's."""
        config = self.config if limits is None else _LIMIT_CONFIGS[limits]
        mu = 1e-2
        for _ in range(iterations):
            x_new, dx, cost = self.step(x, x_ref, sw, tgt, mu, config)
            if self.cost(x_new, x_ref, sw, tgt) <= cost:
                x, mu = x_new, max(mu * 0.3, 1e-6)
                if np.abs(dx).max() < self.config.tolerance:
                    break
            else:
                mu *= 10.0
                if mu > 1e6:
                    break
        return x

    def cold_start(self, x0: np.ndarray, sw: np.ndarray, tgt: np.ndarray) -> np.ndarray:
        """From a rough start, damped steps three ways, keeping the best: within the limits all
        along; without limits first (no limit blocks the way to the right basin), then within them;
        within the wide axis-angle boxes first, then within the limits."""
        n = self.config.first_iterations
        mode = _mode(self.config.limits)
        if mode == "none":
            return self.levenberg_marquardt(x0, x0, sw, tgt, n)
        cands = [self.levenberg_marquardt(x0, x0, sw, tgt, 2 * n)]
        for first in ("none", "axis_angle"):
            if first == mode:
                continue
            x = self.levenberg_marquardt(x0, x0, sw, tgt, n, limits=first)
            cands.append(self.levenberg_marquardt(_normalise(x, self.config), x0, sw, tgt, n))
        return min(cands, key=lambda c: self.cost(c, x0, sw, tgt))

    def worst_error(self, x: np.ndarray, check: np.ndarray, tgt: np.ndarray) -> float:
        """Largest distance of the ``check`` landmarks from their targets (m)."""
        d = np.linalg.norm(forward_kinematics(self.body, x).joints[self.rows] - tgt, axis=-1)
        return float(d[check].max()) if np.any(check) else 0.0


_LIMIT_CONFIGS = {mode: IKConfig(limits=mode) for mode in LIMIT_MODES}


def solve_ik(
    body: Body,
    targets: np.ndarray,
    weights: np.ndarray,
    config: IKConfig | None = None,
    *,
    initial: np.ndarray | None = None,
    progress: bool = False,
) -> np.ndarray:
    """Fit our skeleton to landmark targets frame by frame.

    body: our body; targets: (T, L, 3) metres in :data:`LANDMARK_JOINTS` order (NaN = unseen);
    weights: (L,) landmark weights; config: IK settings; initial: (75,) start pose of the first
    frame (default: Kabsch fit of the rest torso); progress: show a tqdm bar.
    -> pose (T, 75)
    """
    config = config or IKConfig()
    targets = np.asarray(targets, dtype=float)
    T, L, _ = targets.shape
    seen = np.isfinite(targets).all(axis=-1)  # (T, L)
    sw_all = np.sqrt(np.asarray(weights, dtype=float))[None, :] * seen  # (T, L)
    tgt_all = np.where(seen[..., None], targets, 0.0)
    solver = _FrameSolver(body, config, L)
    out = np.zeros((T, POSE_DIM))
    x_prev = np.zeros(POSE_DIM)
    pelvis_prev: np.ndarray | None = None

    frames = range(T)
    if progress:
        from tqdm import tqdm

        frames = tqdm(frames, desc="IK", unit="frame", leave=False)
    check_all = seen & (np.asarray(weights)[None, :] >= 0.5)
    worst_prev = np.inf
    quiet_until = 0
    for t in frames:
        sw, tgt = sw_all[t], tgt_all[t]
        pelvis_now = targets[t, _K[0]]
        if t == 0:
            x0 = initial.copy() if initial is not None else _initial_pose(body, targets[0], sw**2)
            x = solver.cold_start(x0, sw, tgt)
        else:
            x = x_prev.copy()
            if pelvis_prev is not None and np.all(np.isfinite(pelvis_now)):
                x[:3] += pelvis_now - pelvis_prev
            x = solver.gauss_newton(x, x_prev, sw, tgt)
        worst = solver.worst_error(x, check_all[t], tgt)
        retry = worst > 1.5 * worst_prev or t % 10 == 0
        if worst > config.restart_error and retry and t >= quiet_until:
            # lost, or stuck (retried every 10 frames): damped steps from here and a cold start
            ref = x_prev if t else x
            cands = [x, solver.levenberg_marquardt(x, ref, sw, tgt, config.first_iterations)]
            cands.append(solver.cold_start(_initial_pose(body, targets[t], sw**2), sw, tgt))
            x = min(cands, key=lambda c: solver.cost(c, ref, sw, tgt))
            better = solver.worst_error(x, check_all[t], tgt)
            if better > 0.8 * worst:  # the targets themselves are out of reach: stop trying a while
                quiet_until = t + 10
            worst = better
        worst_prev = worst
        out[t] = x
        x_prev = x
        if np.all(np.isfinite(pelvis_now)):
            pelvis_prev = pelvis_now
    return out


def _normalise(x: np.ndarray, config: IKConfig) -> np.ndarray:
    """Keep every axis-angle within pi (the same rotation) and the joints within their limits.
    x: (75,) -> (75,)"""
    aa = x[3:].reshape(NUM_JOINTS, 3)
    big = np.einsum("jc,jc->j", aa, aa) > np.pi * np.pi
    if np.any(big):
        x = x.copy()
        aa = x[3:].reshape(NUM_JOINTS, 3)
        aa[big] = matrix_to_axis_angle(axis_angle_to_matrix(aa[big]))
    mode = _mode(config.limits)
    if mode == "humanoid":
        x = _hinge_limits().clamp(x)
    elif mode == "axis_angle":
        x = np.clip(x, _LIM_LO, _LIM_HI)
    return x


# ----------------------------------------------------------------------------- floor, metrics

#: Bodies making up each foot: left (ankle, toes), right (ankle, toes).
FOOT_BODIES = ((7, 10), (8, 11))


def lowest_foot_points(body: Body, pose: np.ndarray) -> np.ndarray:
    """Height of the lowest capsule surface point of each foot. pose (T, 75) -> (T, 2) metres"""
    a, b, r = capsules_world(body, np.asarray(pose, dtype=float))
    low = np.minimum(a[..., 2], b[..., 2]) - r  # (T, 24)
    return np.stack([low[..., list(f)].min(axis=-1) for f in FOOT_BODIES], axis=-1)


def standing_feet(
    body: Body, pose: np.ndarray, fps: float, speed: float = 0.2, raised: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """Which feet stand, frame by frame, and how low they reach.

    A foot stands in a frame when the horizontal speed of its centre (mean of its ankle and toe
    joints) is below ``speed`` m/s and it is not clearly raised: its lowest capsule point is at
    most ``raised`` m above the other foot's (a leg held still in the air, as in dance, does not
    stand). pose (T, 75) -> (standing (T, 2) bool, lowest point z (T, 2) m), columns left, right
    """
    pose = np.asarray(pose, dtype=float)
    joints = forward_kinematics(body, pose).joints
    low = lowest_foot_points(body, pose)
    standing = np.zeros(low.shape, dtype=bool)
    for side, (ankle, toe) in enumerate(FOOT_BODIES):
        centre = 0.5 * (joints[:, ankle, :2] + joints[:, toe, :2])
        if len(pose) > 1:
            standing[:, side] = np.linalg.norm(np.gradient(centre, axis=0) * fps, axis=-1) < speed
        else:
            standing[:, side] = True
        standing[:, side] &= low[:, side] <= low[:, 1 - side] + raised
    return standing, low


def foot_floor_distance(body: Body, pose: np.ndarray, fps: float, speed: float = 0.2) -> dict[str, float]:
    """Distance of the standing feet (:func:`standing_feet`) from the floor z = 0.

    pose (T, 75) -> {'mean': mean |z| of the lowest capsule point over the standing samples, m
    (NaN if none), 'signed_mean': the same without the absolute value (negative: below the floor),
    'left', 'right' (mean |z| per foot), 'standing_fraction'}
    """
    standing, low = standing_feet(body, pose, fps, speed)
    out = {}
    for side, name in enumerate(("left", "right")):
        d = np.abs(low[standing[:, side], side])
        out[name] = float(d.mean()) if d.size else float("nan")
    z = low[standing]
    out["mean"] = float(np.abs(z).mean()) if z.size else float("nan")
    out["signed_mean"] = float(z.mean()) if z.size else float("nan")
    out["standing_fraction"] = float(standing.mean()) if standing.size else 0.0
    return out


def stance_ankle_height(body: Body, pose: np.ndarray, fps: float, speed: float = 0.2) -> dict[str, float]:
    """How far the ankle joints of the stance feet are above their rest height (flat feet: ~0).

    A foot is in stance in a frame when the horizontal speed of its centre (mean of its ankle and
    toe joints) is below ``speed`` m/s and it is the lower foot (its lowest capsule point at most
    the other foot's). A foot on tiptoe, or flat but floating, has its ankle above the body's rest
    ankle height (``body.rest_joints[7 / 8, 2]``, the rest pose standing on z = 0).
    pose (T, 75) -> {'mean': mean ankle height minus rest ankle height over the stance samples, m
    (NaN if none), 'left', 'right' (the same per foot), 'samples': number of stance samples}
    """
    pose = np.asarray(pose, dtype=float)
    joints = forward_kinematics(body, pose).joints
    low = lowest_foot_points(body, pose)
    rest = body.rest_joints
    out: dict[str, float] = {}
    both = []
    for side, (ankle, toe) in enumerate(FOOT_BODIES):
        centre = 0.5 * (joints[:, ankle, :2] + joints[:, toe, :2])
        if len(pose) > 1:
            slow = np.linalg.norm(np.gradient(centre, axis=0) * fps, axis=-1) < speed
        else:
            slow = np.ones(len(pose), dtype=bool)
        stance = slow & (low[:, side] <= low[:, 1 - side])
        d = joints[stance, ankle, 2] - rest[ankle, 2]
        out[("left", "right")[side]] = float(d.mean()) if d.size else float("nan")
        both.append(d)
    d = np.concatenate(both)
    out["mean"] = float(d.mean()) if d.size else float("nan")
    out["samples"] = float(d.size)
    return out


def floor_shift(body: Body, pose: np.ndarray, fps: float) -> float:
    """The one vertical shift (m, to add to z) that stands a clip on the floor z = 0.

    Reference: the 5th percentile over frames of the lowest foot-capsule point. The standing feet
    (:func:`standing_feet`) within 15 cm of it are the floor contacts, and their median lowest
    point goes to z = 0 (robust to jumps, to feet resting on a raised bar, and to the occasional
    frame that sinks into the floor); with fewer than 10 such samples the 5th percentile itself
    goes to z = 0. pose (T, 75) -> metres
    """
    standing, low = standing_feet(body, pose, fps)
    p5 = float(np.percentile(low.min(axis=1), 5))
    contacts = low[standing & (low <= p5 + 0.15)]
    if contacts.size >= max(10, int(0.02 * len(low))):
        return -float(np.median(contacts))
    return -p5


def _z_coefficients(G: np.ndarray, R: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) with (G R_y(t) R p)_z = A cos t + B sin t + C. G, R: (T, 3, 3); p: (3,) -> 3 x (T,)"""
    q = R @ p  # (T, 3)
    g = G[:, 2, :]
    return g[:, 0] * q[:, 0] + g[:, 2] * q[:, 2], g[:, 0] * q[:, 2] - g[:, 2] * q[:, 0], g[:, 1] * q[:, 1]


def _foot_clearance(base: np.ndarray, ends: list, angle: np.ndarray) -> np.ndarray:
    """Lowest of the capsule end heights base + A cos t + B sin t + C (ends: (A, B, C) of
    :func:`_z_coefficients`, each (T,)) at angles t: (T,) or (1, G) -> (T,) or (T, G)"""
    if angle.ndim == 2:
        base = base[:, None]
        ends = [(A[:, None], B[:, None], C[:, None]) for A, B, C in ends]
    return base + np.min([A * np.cos(angle) + B * np.sin(angle) + C for A, B, C in ends], axis=0)


def _dilate(x: np.ndarray, n: int) -> np.ndarray:
    """max over k of x[t + k] (1 - |k| / (n + 1)), |k| <= n: each value eased in and out over n
    samples. x (T,) >= 0 -> (T,)"""
    out = np.array(x, dtype=float, copy=True)
    for k in range(1, n + 1):
        w = 1.0 - k / (n + 1.0)
        out[:-k] = np.maximum(out[:-k], w * x[k:])
        out[k:] = np.maximum(out[k:], w * x[:-k])
    return out


def _least_turn(f: np.ndarray, grid: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """Per frame, 0 where the clearance f (T, G) at angle 0 is at least ``floor`` (T,); else the grid
    angle closest to 0 where it is; where none is, the angle of the largest clearance. -> (T,)"""
    ok = f >= floor[:, None]
    need = ~ok[:, int(np.argmin(np.abs(grid)))]
    closest = np.where(ok, np.abs(grid)[None, :], np.inf).argmin(axis=1)
    best = np.where(ok.any(axis=1), closest, f.argmax(axis=1))
    return np.where(need, grid[best], 0.0)


def settle_feet(
    body: Body,
    pose: np.ndarray,
    *,
    limits: str | bool = "humanoid",
    tolerance: float = 0.002,
    max_turn_deg: float = 30.0,
    ramp: int = 3,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Turn the feet that dip into the floor z = 0 about their ankles, and bend their toes up.

    The ankle follows the source's ankle, but our foot is not the source's: at heel strike and
    roll-off a foot turned like the source's can dip its heel, ball or (rigid, the toe joint being
    unobservable) toes 1-3 cm into the floor, which a simulated humanoid feels as scuffing. Per
    frame and foot, with the ankle joint kept where it is:

    1. where the heel-to-ball capsule reaches deeper than ``tolerance`` below z = 0, the ankle's
       hinge about the shank's lateral axis is turned by the least angle (up to ``max_turn_deg``,
       0.25 degree steps) that lifts it out, toes down for a low heel and up for a low ball (a
       foot whose ankle is simply too low ends as little below the floor as it can: flat);
    2. where the toe capsule then reaches below the floor (below the ball, if that is below it),
       the toe joint bends up by the least angle that lifts it (at most 60 degrees, the toe's
       extension range), as a foot rolling off its ball does.

    Each turn and bend eases in and out over ``ramp`` frames on either side (a foot slapped flat at
    heel strike, toes snapping straight at toe-off would jump by 30-40 degrees in one frame),
    except where easing a foot's turn would dip its other end deeper.

    Both are rotations about the joint's own hinge y axis applied before its local rotation, so
    the humanoid's hinge order (yxz for the legs) sees a change of its first angle only; the
    result is projected into ``limits`` (:func:`clamp_to_limits`). pose (T, 75) (floor already at
    z = 0) -> (pose (a copy), {'feet_turned': fraction of foot samples turned in step 1,
    'toes_bent': fraction in step 2, 'depth_before' / 'depth_after': deepest foot point below the
    floor over the clip, m})
    """
    pose = np.array(pose, dtype=float, copy=True)
    T = len(pose)
    info: dict[str, Any] = {"feet_turned": 0.0, "toes_bent": 0.0, "depth_before": 0.0, "depth_after": 0.0}
    if T == 0:
        return pose, info
    depth = -lowest_foot_points(body, pose).min()
    info["depth_before"] = info["depth_after"] = float(max(depth, 0.0))
    if depth <= tolerance:
        return pose, info
    kin = forward_kinematics(body, pose)
    a, b, r = body.capsules
    step = np.deg2rad(0.25)
    foot_grid = np.arange(-np.deg2rad(max_turn_deg), np.deg2rad(max_turn_deg) + step / 2, step)
    toe_grid = np.arange(-np.deg2rad(60.0), step / 2, step)  # toes up: -y
    turned = bent = 0
    for ankle, toe in FOOT_BODIES:
        G = kin.rotations[:, PARENTS[ankle]]  # the shank's world rotation
        R_ankle = kin.local[:, ankle]
        z0 = kin.joints[:, ankle, 2]
        ends = [_z_coefficients(G, R_ankle, p) for p in (a[ankle], b[ankle])]  # heel point, ball joint
        clearance = _foot_clearance(z0 - r[ankle], ends, foot_grid[None, :])  # (T, grid)
        phi = _least_turn(clearance, foot_grid, np.full(T, -tolerance))
        if ramp > 0 and np.any(phi):
            # ease into and out of each turn over ``ramp`` frames, where that dips no end deeper
            eased = _dilate(np.maximum(phi, 0.0), ramp) - _dilate(np.maximum(-phi, 0.0), ramp)
            base = z0 - r[ankle]
            keep = _foot_clearance(base, ends, eased) >= np.minimum(_foot_clearance(base, ends, phi), -tolerance)
            phi = np.where(keep, eased, phi)
        turned += int(np.count_nonzero(phi))
        R_ankle = elementary_rotation("y", phi) @ R_ankle
        G_foot = G @ R_ankle
        ball_z = z0 + (G_foot @ body.offsets[toe])[:, 2]
        R_toe = kin.local[:, toe]
        tip = _foot_clearance(ball_z - r[toe], [_z_coefficients(G_foot, R_toe, b[toe])], toe_grid[None, :])
        floor = np.minimum(ball_z - r[toe], 0.0) - tolerance  # not below the floor, nor below the ball
        psi = _least_turn(tip, toe_grid, floor)
        if ramp > 0 and np.any(psi):  # the toes too straighten out over a few frames after roll-off
            psi = np.maximum(-_dilate(-psi, ramp), toe_grid[0])
        bent += int(np.count_nonzero(psi))
        R_toe = elementary_rotation("y", psi) @ R_toe
        pose[:, 3 + 3 * ankle : 6 + 3 * ankle] = matrix_to_axis_angle(R_ankle)
        pose[:, 3 + 3 * toe : 6 + 3 * toe] = matrix_to_axis_angle(R_toe)
    pose = clamp_to_limits(pose, limits)
    info["feet_turned"] = turned / (2 * T)
    info["toes_bent"] = bent / (2 * T)
    info["depth_after"] = float(max(-lowest_foot_points(body, pose).min(), 0.0))
    return pose, info


def _landmark_errors(body: Body, pose: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Distance of each landmark from its target. -> (T, L) metres (NaN where unseen)"""
    joints = forward_kinematics(body, pose).joints[:, list(LANDMARK_JOINTS)]
    return np.linalg.norm(joints - targets, axis=-1)


def level_floor(
    landmarks: np.ndarray,
    fps: float,
    *,
    max_tilt_deg: float = 3.0,
    max_residual: float = 0.015,
    min_spread: float = 0.3,
    min_tilt_deg: float = 0.2,
) -> tuple[np.ndarray, np.ndarray, float]:
    """A small rotation that makes the source's floor level, when its foot contacts show a tilt.

    Several CMU sessions were captured with the floor tilted by about 1 degree in the capture frame
    (subject 07: -1.0 deg in every clip, 02_01: -0.9 deg): the standing toes climb 4-5 cm over a
    walk across the room, which no single vertical shift can put on the floor. The ankle
    landmarks of standing feet (:func:`source_contacts`: horizontal foot speed < 0.2 m/s, not more
    than 5 cm above the other foot) are fitted with a plane z = c + g . (x, y), its slope fitted
    only along the horizontal directions the contacts spread over by at least ``min_spread`` (m,
    std). The plane is trusted when the tilt is between ``min_tilt_deg`` and ``max_tilt_deg`` and
    the contacts lie within ``max_residual`` (m, std) of it (uneven terrain does not, so it is left
    alone). Ankles, not toe bases: how far a rig's toe base sits below the ankle of a standing foot
    depends on its foot calibration and may change within a clip (05_06 stands with the toe base
    17 degrees below the ankle early on, 55-75 degrees later, the ankle at the same height), which
    a toe-base fit reads as a 0.8 degree tilt.

    landmarks: (T, L, 3) in :data:`LANDMARK_JOINTS` order at ``fps``.
    -> (R (3, 3), centre (3,), tilt in degrees): level points are ``(p - centre) @ R.T + centre``;
       R is the identity (tilt 0) when no trustworthy tilt is found
    """
    eye = (np.eye(3), np.zeros(3), 0.0)
    contact = source_contacts(landmarks, fps)  # all False when a foot landmark is unseen
    pts = landmarks[:, [_K[7], _K[8]]][contact]  # standing ankles (N, 3)
    if len(pts) < 30:
        return eye
    mean_xy = pts[:, :2].mean(axis=0)
    var, axes = np.linalg.eigh(np.cov(pts[:, :2].T))
    use = [k for k in range(2) if np.sqrt(max(var[k], 0.0)) >= min_spread]
    if not use:
        return eye
    proj = (pts[:, :2] - mean_xy) @ axes[:, use]
    A = np.column_stack([np.ones(len(pts)), proj])
    keep = np.ones(len(pts), dtype=bool)
    for _ in range(2):  # least squares, then again without the outliers
        coef, *_ = np.linalg.lstsq(A[keep], pts[keep, 2], rcond=None)
        res = pts[:, 2] - A @ coef
        sigma = max(1.4826 * float(np.median(np.abs(res[keep]))), 0.01)
        keep = np.abs(res) < 3.0 * sigma
    residual = float(res[keep].std())
    grad = axes[:, use] @ coef[1:]
    tilt = float(np.degrees(np.arctan(np.linalg.norm(grad))))
    if not (min_tilt_deg <= tilt <= max_tilt_deg) or residual > max_residual:
        return eye
    normal = np.array([-grad[0], -grad[1], 1.0])
    normal /= np.linalg.norm(normal)
    axis = np.cross(normal, [0.0, 0.0, 1.0])
    angle = float(np.arccos(np.clip(normal[2], -1.0, 1.0)))
    R = axis_angle_to_matrix(axis / np.linalg.norm(axis) * angle)
    centre = np.array([mean_xy[0], mean_xy[1], coef[0]])
    return R, centre, tilt


def source_contacts(landmarks: np.ndarray, fps: float, speed: float = 0.2, raised: float = 0.05) -> np.ndarray:
    """Which feet of a source motion stand, frame by frame.

    A foot stands when the horizontal speed of its centre (mean of its ankle and toe-base
    landmarks) is below ``speed`` m/s and its lower landmark is at most ``raised`` m above the
    other foot's lower one (the rule of :func:`standing_feet`, on the source's landmarks).
    landmarks: (T, L, 3) in :data:`LANDMARK_JOINTS` order at ``fps`` -> (T, 2) bool (left, right);
    all False with fewer than 3 frames or a foot landmark unseen
    """
    toes = landmarks[:, [_K[10], _K[11]]]  # (T, 2, 3)
    ankles = landmarks[:, [_K[7], _K[8]]]
    if len(landmarks) < 3 or not np.all(np.isfinite(toes)) or not np.all(np.isfinite(ankles)):
        return np.zeros((len(landmarks), 2), dtype=bool)
    centre_xy = 0.5 * (toes[..., :2] + ankles[..., :2])
    v = np.linalg.norm(np.gradient(centre_xy, axis=0), axis=-1) * fps
    low = np.minimum(toes[..., 2], ankles[..., 2])  # (T, 2)
    return (v < speed) & (low <= low.min(axis=1, keepdims=True) + raised)


def foot_pitch(v: np.ndarray) -> np.ndarray:
    """Downward pitch (radians) of ankle -> toe vectors below the horizontal. v (..., 3) -> (...)"""
    v = np.asarray(v, dtype=float)
    return np.arctan2(-v[..., 2], np.linalg.norm(v[..., :2], axis=-1))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _rotate(v: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: v (..., 3) about unit axes (..., 3) by angles (...) (right hand) -> (..., 3)"""
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    return v * c + np.cross(axis, v) * s + axis * np.sum(axis * v, axis=-1, keepdims=True) * (1.0 - c)


def _ramp_around(mask: np.ndarray, n: int) -> np.ndarray:
    """1 where ``mask`` is True, falling linearly to 0 over the ``n`` samples on either side of each
    True run (1 - d / (n + 1) at distance d). mask (T,) -> (T,) in [0, 1]"""
    m = np.asarray(mask, dtype=bool)
    T = len(m)
    idx = np.arange(T)
    far = T + n + 1
    before = idx - np.maximum.accumulate(np.where(m, idx, -far))  # distance to the last True at or before
    after = np.minimum.accumulate(np.where(m, idx, T + far)[::-1])[::-1] - idx  # ... at or after
    dist = np.minimum(before, after)
    return np.clip(1.0 - dist / (n + 1.0), 0.0, 1.0)


#: Largest per-side toe-pitch calibration :func:`calibrate_toe_targets` applies (degrees).
TOE_PITCH_OFFSET_MAX_DEG = 45.0


def calibrate_toe_targets(
    targets: np.ndarray,
    body: Body,
    fps: float,
    *,
    min_samples: int = 8,
    heel_tolerance_deg: float = 3.0,
    toe_up_deg: float = 10.0,
    ramp_s: float = 0.1,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Toe-base targets that keep the source's heading and pitch changes but stand our feet flat.

    Why: the source's toe-base landmark is not our ball-of-foot joint. The cgspeed CMU BVH files
    put every subject's angles on one skeleton whose toe base is 2.4 cm below the ankle, so the
    standing foot of subject 02 (02_01) points 29-35 degrees down, subject 01's 15-17, while our
    rest foot (ankle -> ball (0.070 H, 0, -0.017 H)) points 13.7 degrees down. Matching that toe
    makes our stance foot plantar-flexed (heel up, ankle 5-6 cm above its rest height, the floor
    shift then standing the clip on the toes). Subject 05 (05_06) even switches, within one clip,
    between standing toes 17 and 55-75 degrees down with the ankle at the same height.

    What, per foot, on the (levelled) source landmarks at ``fps``:

    1. *Calibration.* Standing frames (:func:`source_contacts`): the median pitch of the source's
       ankle -> toe-base vector, minus our rest pitch, is a constant offset (clipped to
       :data:`TOE_PITCH_OFFSET_MAX_DEG`; 0 with fewer than ``min_samples`` standing frames on both
       sides, the other side's with fewer on this one). Every frame's vector is turned by it (up
       where the source's toe base is the deeper) about the foot's own lateral axis
       (perpendicular to the foot and the shank, knee -> ankle), like a rigid error in the
       source's foot bone, so heel strike, roll-off and swing keep their shape.
    2. *Stance check.* While the foot stands (fading out over ``ramp_s`` before and after each
       standing run), the pitch is kept consistent with the ankle's height: at most the
       pitch of our foot pivoting on the ball to lift the ankle by as much as the source's ankle
       is above its flat-stance height (25th percentile of its standing heights), plus
       ``heel_tolerance_deg``; at least our rest pitch minus ``toe_up_deg``. Consistent sources
       (a walk) are inside this band; a toe base dropping through the floor (05_06) is not.
    3. The target is our ankle -> ball length along that direction from the ankle target: the
       toe base gives only a direction.

    targets: (T, L, 3) in :data:`LANDMARK_JOINTS` order; body: ours (its ankle -> ball offsets).
    -> (targets with the toe-base rows replaced (a copy),
        {'toe_pitch_offset_deg': [left, right], 'stance_clamped_fraction': [left, right]
         (share of the standing frames whose pitch step 2 changed by more than a degree)})
    """
    out = np.array(targets, dtype=float, copy=True)
    T = len(targets)
    contact = source_contacts(targets, fps)
    sides = ((7, 4, 10), (8, 5, 11))
    src_pitch: list[float | None] = []
    for side, (ankle, _, toe) in enumerate(sides):
        st = contact[:, side]
        v = targets[st, _K[toe]] - targets[st, _K[ankle]]
        src_pitch.append(float(np.median(foot_pitch(v))) if st.sum() >= min_samples else None)
    info: dict[str, Any] = {"toe_pitch_offset_deg": [0.0, 0.0], "stance_clamped_fraction": [0.0, 0.0]}
    if all(p is None for p in src_pitch):
        return out, info
    lim = np.deg2rad(TOE_PITCH_OFFSET_MAX_DEG)
    n_ramp = int(round(ramp_s * fps))
    for side, (ankle, knee, toe) in enumerate(sides):
        a, k, t = targets[:, _K[ankle]], targets[:, _K[knee]], targets[:, _K[toe]]
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(k)) and np.all(np.isfinite(t))):
            continue
        off = body.offsets[toe]
        length = float(np.linalg.norm(off))
        rest = float(np.arctan2(-off[2], np.hypot(off[0], off[1])))
        src = src_pitch[side] if src_pitch[side] is not None else src_pitch[1 - side]
        delta = float(np.clip(src - rest, -lim, lim))
        v = t - a
        # 1. calibration about the foot's lateral axis (world horizontal if the foot is along the shank)
        lat = np.cross(v, k - a)
        weak = np.linalg.norm(lat, axis=-1) < 0.2 * np.linalg.norm(v, axis=-1) * np.linalg.norm(k - a, axis=-1)
        lat[weak] = np.cross(v[weak], [0.0, 0.0, 1.0])
        u = _unit(_rotate(_unit(v), _unit(lat), np.full(T, delta)))
        # 2. stance: pitch within what the ankle's height allows
        st = contact[:, side]
        w = _ramp_around(st, n_ramp)
        if st.sum() >= min_samples and np.any(w > 0):
            pitch = foot_pitch(u)
            flat = float(np.percentile(a[st, 2], 25))
            rise = np.maximum(a[:, 2] - flat, 0.0)
            hi = np.arcsin(np.clip(np.sin(rest) + rise / length, -1.0, 1.0)) + np.deg2rad(heel_tolerance_deg)
            lo = rest - np.deg2rad(toe_up_deg)
            want = pitch + w * (np.clip(pitch, lo, hi) - pitch)
            horiz = np.cross(u, [0.0, 0.0, 1.0])  # turning about it by x lowers the pitch by x
            ok = np.linalg.norm(horiz, axis=-1) > 1e-6
            turn = np.where(ok, pitch - want, 0.0)
            u = np.where(ok[:, None], _rotate(u, _unit(horiz), turn), u)
            info["stance_clamped_fraction"][side] = float(np.mean(np.abs(turn[st]) > np.deg2rad(1.0)))
        out[:, _K[toe]] = a + length * u
        info["toe_pitch_offset_deg"][side] = float(np.degrees(delta))
    return out, info


def _apply_level(points: np.ndarray, level: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    """points (..., 3) -> (p - centre) @ R.T + centre for level = (R, centre); None: unchanged"""
    if level is None:
        return points
    R, c = level
    return (points - c) @ R.T + c


# ----------------------------------------------------------------------------- retarget


def leading_rest_frames(skeletal: SkeletalMotion) -> int:
    """How many leading frames are a prepended rest pose (and a blend out of it), not motion.

    Frame 0 must be a T-pose (the reader's ``first_frame_tpose`` / ``first_frame_prepended``, or
    :func:`~embodied_pose.motion.skeletal.looks_like_tpose`). Then the leading frames are dropped
    while the step to the next frame (largest joint displacement) is a jump: more than 5 cm and
    more than 4 times the clip's median step. The iClone CC_Base exports and the cgspeed 01_01 BVH
    jump in one frame (1 dropped); the MocapNET and the scaled DAZ files blend out of the T-pose
    over 4-5 frames at 120 fps, moving joints by 20-30 cm per frame (all of them dropped).
    -> number of frames to drop (0 when frame 0 is not a T-pose or moves on smoothly)
    """
    meta = skeletal.meta
    P = skeletal.positions
    if P.shape[0] < 3:
        return 0
    if "first_frame_tpose" in meta or "first_frame_prepended" in meta:
        tpose = bool(meta.get("first_frame_tpose")) or bool(meta.get("first_frame_prepended"))
    else:
        from embodied_pose.motion.skeletal import looks_like_tpose

        tpose = looks_like_tpose(skeletal, 0)
    if not tpose:
        return 0
    window = P[: min(len(P), 240)]
    step = np.linalg.norm(np.diff(window, axis=0), axis=-1).max(axis=1)  # (W - 1,)
    jump = max(0.05, 4.0 * float(np.median(step)))
    k = 0
    while k < min(len(step), 30) and step[k] > jump:
        k += 1
    return k if k < len(P) - 1 else 0


def _targets_at(
    skeletal: SkeletalMotion,
    table: LandmarkTable,
    body: Body | None,
    times: np.ndarray,
    level: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Source landmarks resampled at ``times`` (s, source clock), levelled by ``level`` (R, centre),
    the pelvis derived when a body is given. -> (K, L, 3)"""
    lm, up = source_landmarks(skeletal, table)
    lm = _apply_level(resample_linear(lm, skeletal.fps, times), level)
    if body is not None and up is not None and not table.sources.get(0):
        up = _apply_level(resample_linear(up, skeletal.fps, times), level)
        lm[:, _K[0]] = derive_pelvis(lm, up, body)
    return lm


def _check_finite_positions(skeletal: SkeletalMotion) -> None:
    """RetargetError naming the source and its first frame with a NaN / inf joint position.

    skeletal.positions: (T, J, 3). The IK would otherwise average such frames away silently.
    """
    bad = ~np.isfinite(skeletal.positions).all(axis=-1)  # (T, J)
    if np.any(bad):
        frame, joint = (int(i) for i in np.argwhere(bad)[0])
        count = int(bad.any(axis=1).sum())
        first = skeletal.meta.get("first_frame_number")
        numbered = f", numbered {int(first) + frame} in the file" if first is not None else ""
        raise RetargetError(
            f"{skeletal.source or 'motion'}: non-finite joint position in frame {frame} (0-based{numbered}) "
            f"at joint {skeletal.names[joint]!r} ({count} of {skeletal.num_frames} frames affected)"
        )


def retarget(
    skeletal: SkeletalMotion,
    *,
    body: Body | None = None,
    fps_out: float = 30.0,
    progress: bool = False,
    height: float | None = None,
    scale_segments: bool = True,
    drop_rest_frame: bool | None = None,
    level: bool = True,
    config: IKConfig | None = None,
    calibrate_toes: bool | None = None,
    settle_feet_on_floor: bool = True,
    landmark_map: LandmarkTable | str | Path | None = None,
) -> Motion:
    """Retarget a source motion onto our skeleton (see the module docstring for the steps).

    skeletal: world joint positions (metres, z up) from a mocap reader; body: our body (None:
    estimated from the source, with fitted segment scales); fps_out: output frame rate, finite and in
    (0, :data:`~embodied_pose.motion.resample.MAX_FPS_OUT`] (ValueError otherwise); progress:
    tqdm bar over the IK frames; height: `Body.height` (m) to use instead of the estimate (the
    segment scales are still fitted to the source); scale_segments: fit `segment_scale` when the
    body is estimated; drop_rest_frame: True drops frame 0, False nothing, None (default) the
    prepended rest frames found by :func:`leading_rest_frames`; level: remove a small tilt of the
    source's floor (:func:`level_floor`); config: IK settings; calibrate_toes: turn the toe-base
    targets so that the standing feet are flat (:func:`calibrate_toe_targets`); None (default):
    the landmark table's ``toe_calibration`` (on for every mocap rig, off for our own skeleton);
    settle_feet_on_floor: after the floor shift, lift feet that dip into the floor by turning
    them about the ankle and bending the toes (:func:`settle_feet`).

    -> Motion (T_out, 75) at ``fps_out``, name = the source file's stem, meta: ``source``,
    ``family``, ``format``, ``fps_in``, ``fps_out``, ``frames_in``, ``frames_dropped`` (list of source
    frames dropped), ``source_start_time`` (s, source clock, of output frame 0), ``height``,
    ``stature`` (of the scaled body), ``segment_lengths`` (source, m), ``floor_tilt_deg`` and
    ``floor_level`` (the levelling rotation and its centre, or None), ``floor_shift`` (m added to
    z after levelling), ``pelvis`` ('derived' or 'source'), ``landmark_error_mean`` and
    ``landmark_error_max`` (m, against the source's landmarks, the toe bases as they are),
    ``toe_pitch_offset_deg`` and ``toe_stance_clamped_fraction`` (left, right; see
    :func:`calibrate_toe_targets`, zeros when not calibrated), ``stance_ankle_height`` (m, mean of
    :func:`stance_ankle_height`), ``feet_settled`` (the fractions of :func:`settle_feet`),
    ``ik_seconds``, ``seconds``, ``notes``, ``landmark_sources`` (our joint name -> the source
    joints used, plus ``pelvis_up``).
    """
    t_start = time.perf_counter()
    fps_out = check_fps_out(fps_out)
    _check_finite_positions(skeletal)
    family = skeletal.meta.get("family")
    try:
        table = find_table(skeletal.names, family, skeletal.parents, skeletal.positions, landmark_map)
    except (KeyError, ValueError) as exc:
        raise RetargetError(f"{skeletal.source or 'motion'}: {exc.args[0]}") from None
    notes: list[str] = []
    n_drop = leading_rest_frames(skeletal) if drop_rest_frame is None else int(bool(drop_rest_frame))
    dropped = list(range(n_drop))
    if dropped:
        notes.append(
            f"dropped {n_drop} leading frame(s): a T-pose followed by a jump (prepended rest frame)"
        )
    start = len(dropped) / skeletal.fps
    times = sample_times(skeletal.num_frames, skeletal.fps, fps_out, start)
    if skeletal.num_frames - len(dropped) < 1:
        raise RetargetError(f"{skeletal.source}: no frames to retarget")

    raw = _targets_at(skeletal, table, None, times)
    R_level, centre, tilt = level_floor(raw, fps_out) if level else (np.eye(3), np.zeros(3), 0.0)
    level_rc = (R_level, centre) if tilt > 0 else None
    if level_rc is not None:
        notes.append(f"floor levelled: the source's foot contacts were tilted by {tilt:.2f} deg")
    lengths = measure_segments(raw)
    if body is None:
        est = estimate_height(lengths)
        h = float(height) if height is not None else est
        scale = fit_segment_scales(lengths, h) if scale_segments else None
        body = Body(h, segment_scale=scale)
    else:
        est = float("nan")
    targets = _targets_at(skeletal, table, body, times, level_rc)
    weights = np.array([table.weight(j) for j in LANDMARK_JOINTS])
    if np.isnan(targets[:, _K[0]]).all():
        weights[_K[0]] = 0.0
    toe_info: dict[str, Any] = {"toe_pitch_offset_deg": [0.0, 0.0], "stance_clamped_fraction": [0.0, 0.0]}
    ik_targets = targets
    if table.toe_calibration if calibrate_toes is None else calibrate_toes:
        ik_targets, toe_info = calibrate_toe_targets(targets, body, fps_out)
        turned = toe_info["toe_pitch_offset_deg"]
        if max(abs(d) for d in turned) >= 2.0:
            notes.append(
                f"toe-base targets turned up by {turned[0]:.1f} / {turned[1]:.1f} deg (left / right): the "
                "source's standing toe base lies lower below the ankle than our ball of foot"
            )
    t_ik = time.perf_counter()
    pose = solve_ik(body, ik_targets, weights, config, progress=progress)
    ik_seconds = time.perf_counter() - t_ik

    shift = floor_shift(body, pose, fps_out)
    pose[:, 2] += shift
    targets[..., 2] += shift
    settle: dict[str, Any] = {"feet_turned": 0.0, "toes_bent": 0.0}
    if settle_feet_on_floor:
        pose, settle = settle_feet(body, pose, limits=(config or IKConfig()).limits)
    err = _landmark_errors(body, pose, targets)  # against the source's own landmarks
    meta: dict[str, Any] = {
        "source": skeletal.source,
        "family": table.family,
        "format": skeletal.meta.get("format", ""),
        "fps_in": float(skeletal.fps),
        "fps_out": float(fps_out),
        "frames_in": int(skeletal.num_frames),
        "frames_dropped": dropped,
        "source_start_time": float(start),
        "height": float(body.height),
        "height_estimate": est,
        "stature": body_stature(body),
        "segment_lengths": lengths,
        "floor_shift": shift,
        "floor_tilt_deg": tilt,
        "floor_level": {"rotation": R_level.tolist(), "centre": centre.tolist()} if level_rc else None,
        "pelvis": "source" if table.sources.get(0) else "derived",
        "landmark_error_mean": float(np.nanmean(err)),
        "landmark_error_max": float(np.nanmax(err)),
        "toe_pitch_offset_deg": [float(d) for d in toe_info["toe_pitch_offset_deg"]],
        "toe_stance_clamped_fraction": [float(f) for f in toe_info["stance_clamped_fraction"]],
        "stance_ankle_height": stance_ankle_height(body, pose, fps_out)["mean"],
        "feet_settled": {k: float(settle[k]) for k in ("feet_turned", "toes_bent")},
        "ik_seconds": ik_seconds,
        "seconds": time.perf_counter() - t_start,
        "notes": notes + list(skeletal.meta.get("notes", [])),
        "landmark_sources": landmark_sources(table, skeletal.names),
    }
    name = Path(skeletal.source).stem if skeletal.source else ""
    return Motion(pose, fps_out, body, name, meta)


def retarget_error(skeletal: SkeletalMotion, motion: Motion) -> dict[str, Any]:
    """How well a retargeted motion follows its source, and how its standing feet meet the floor.

    The source landmarks are resampled at the motion's frame times (``meta['source_start_time']``,
    the motion's fps), levelled by ``meta['floor_level']``, the pelvis derived for the motion's
    body, and moved up by ``meta['floor_shift']``, exactly as :func:`retarget` did.

    -> {'landmark_error_mean': m, 'landmark_error_max': m, 'per_landmark': {our joint name: mean m},
        'foot_floor_distance': m (mean over standing feet), 'foot_floor': the dict of
        :func:`foot_floor_distance`, 'stance_ankle_height': m (mean of :func:`stance_ankle_height`:
        how far the stance ankles are above their rest height), 'stance_ankle': its dict}

    The toe-base errors include the turn of :func:`calibrate_toe_targets` (a few cm where the
    source's standing toe base is far below its ankle, as in 02_01 and 05_06).
    """
    family = motion.meta.get("family", skeletal.meta.get("family"))
    stored = motion.meta.get("landmark_sources")
    if stored and family not in LANDMARK_TABLES:  # auto-mapped or hand-mapped: rebuild what was used
        table = table_from_sources(stored, str(family))
    else:
        table = find_table(skeletal.names, family, skeletal.parents, skeletal.positions)
    start = float(motion.meta.get("source_start_time", 0.0))
    times = start + np.arange(len(motion)) / motion.fps
    lev = motion.meta.get("floor_level")
    level_rc = (np.asarray(lev["rotation"]), np.asarray(lev["centre"])) if lev else None
    targets = _targets_at(skeletal, table, motion.body, times, level_rc)
    targets[..., 2] += float(motion.meta.get("floor_shift", 0.0))
    err = _landmark_errors(motion.body, motion.pose, targets)
    feet = foot_floor_distance(motion.body, motion.pose, motion.fps)
    ankle = stance_ankle_height(motion.body, motion.pose, motion.fps)
    return {
        "landmark_error_mean": float(np.nanmean(err)),
        "landmark_error_max": float(np.nanmax(err)),
        "per_landmark": {
            JOINT_NAMES[j]: float(np.nanmean(err[:, k])) if np.isfinite(err[:, k]).any() else float("nan")
            for k, j in enumerate(LANDMARK_JOINTS)
        },
        "foot_floor_distance": feet["mean"],
        "foot_floor": feet,
        "stance_ankle_height": ankle["mean"],
        "stance_ankle": ankle,
    }


# ----------------------------------------------------------------------------- AMASS

#: Pelvis joint of SMPL's mean shape in the model frame (y up), metres (approximate, for the
#: neutral template). SMPL rotates the body about this point and adds ``trans`` without rotating
#: it, so the pelvis is at ``trans + SMPL_PELVIS_REST`` in the AMASS world frame.
SMPL_PELVIS_REST = np.array([-0.0018, -0.2233, 0.0282])


def amass_to_motion(
    amass: AmassMotion, *, body: Body | None = None, fps_out: float = 30.0, height: float = 1.7
) -> Motion:
    """An AMASS motion (:class:`~embodied_pose.motion.amass.AmassMotion`) as our Motion.

    SMPL's canonical body axes are (x left, y up, z forward); ours (x forward, y left, z up); with
    C = ``SMPL_TO_BODY`` (p_ours = C p_smpl in body coordinates) a global body rotation G_smpl
    (mapping SMPL body coordinates to the world) becomes G = G_smpl C^T, so the root orientation is
    R_root = R_root_smpl C^T and every local joint rotation is conjugated, R_j = C R_j_smpl C^T,
    i.e. the axis-angle vector is rotated: r_j = C r_j_smpl. AMASS' world is already z up, so
    nothing else turns. The root translation is SMPL's pelvis, ``trans + SMPL_PELVIS_REST``; the
    clip is then resampled to ``fps_out`` (finite, in (0, 1000], else ValueError; slerp for
    rotations) and stood on the floor like :func:`retarget` does. body: our body (None:
    ``Body(height)``; SMPL betas are not converted).
    """
    fps_out = check_fps_out(fps_out)
    body = body or Body(height)
    C = SMPL_TO_BODY
    root = matrix_to_axis_angle(axis_angle_to_matrix(amass.root_orient) @ C.T)
    local = amass.body_pose @ C.T  # (T, 23, 3): r = C r_smpl
    pelvis = amass.trans + SMPL_PELVIS_REST
    times = sample_times(amass.num_frames, amass.fps, fps_out)
    pose = np.concatenate(
        [
            resample_linear(pelvis, amass.fps, times),
            resample_axis_angle(root, amass.fps, times),
            resample_axis_angle(local, amass.fps, times).reshape(len(times), 69),
        ],
        axis=1,
    )
    shift = floor_shift(body, pose, fps_out)
    pose[:, 2] += shift
    meta = {
        "source": amass.source,
        "family": "smpl",
        "format": "amass_npz",
        "fps_in": float(amass.fps),
        "fps_out": float(fps_out),
        "frames_in": int(amass.num_frames),
        "frames_dropped": [],
        "source_start_time": 0.0,
        "height": float(body.height),
        "floor_shift": shift,
        "model": amass.model,
        "gender": amass.gender,
        "notes": list(amass.meta.get("notes", [])) + ["SMPL betas not used: our body shape is from `height`"],
    }
    return Motion(pose, fps_out, body, Path(amass.source).stem if amass.source else "", meta)


# ----------------------------------------------------------------------------- files


def retarget_file(
    path: str | Path,
    *,
    amc: str | Path | None = None,
    out: str | Path | None = None,
    height: float | None = None,
    fps_out: float = 30.0,
    unit: str | float | None = None,
    up: str | None = None,
    fps_in: float | None = None,
    progress: bool = False,
    landmark_map: LandmarkTable | str | Path | None = None,
) -> Motion:
    """Read a mocap file and retarget it: ``.bvh``, ``.asf`` (with ``amc``) or AMASS ``.npz``.

    path: the file; amc: the AMC motion for an ASF skeleton; out: write the Motion npz there;
    height: subject stature (m) instead of the estimate; fps_out: output rate; unit, up: BVH reader
    overrides; fps_in: source frame rate override (default: the file's, or the reader's
    ``fps_suggested`` for files known to carry a wrong header, e.g. MocapNET's 25 fps CMU export);
    landmark_map: a table or a map file naming source joints by hand (see :func:`retarget`).
    -> Motion. Raises ValueError for an ``fps_out`` that is not finite and in (0, 1000], before
    reading the file; RetargetError for source positions that are not finite.
    """
    fps_out = check_fps_out(fps_out)
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npz":
        from embodied_pose.motion.amass import read_amass_npz

        amass = read_amass_npz(path, fps=fps_in)
        motion = amass_to_motion(amass, fps_out=fps_out, height=height or 1.7)
    else:
        if suffix == ".bvh":
            from embodied_pose.motion.bvh import read_bvh

            skeletal = read_bvh(path, unit=unit, up=up, fps=fps_in)
            suggested = skeletal.meta.get("fps_suggested")
            if fps_in is None and suggested:
                skeletal.fps = float(suggested)
                skeletal.meta.setdefault("notes", []).append(f"frame rate set to the suggested {suggested} fps")
        elif suffix in (".asf", ".amc"):
            from embodied_pose.motion.asf_amc import read_asf_amc

            asf, amc_path = (path, amc) if suffix == ".asf" else (amc, path)
            if amc_path is None:
                raise RetargetError(f"{path}: an ASF skeleton needs its AMC motion (give --amc FILE.amc)")
            if asf is None:
                raise RetargetError(f"{path}: an AMC motion needs its ASF skeleton (give the .asf as the source "
                                    "and this file as --amc)")
            skeletal = read_asf_amc(asf, amc_path, fps=fps_in or 120.0)
        else:
            raise RetargetError(f"{path}: unknown mocap format {suffix!r} (expected .bvh, .asf + .amc or .npz)")
        motion = retarget(skeletal, fps_out=fps_out, progress=progress, height=height, landmark_map=landmark_map)
    if out is not None:
        motion.save(out)
    return motion
