"""Augmentation of mocap clips for training: mirroring, speed change and other body proportions.

All functions are pure: they take a :class:`~embodied_pose.motion.motion.Motion` and return a new one
(the input is never modified). Why: one clip of mocap becomes many plausible, different clips, as
the paper's synthetic training data needs (Luo et al. 2022, appendix).

* :func:`mirror_motion` reflects the world across the xz-plane (y -> -y) and swaps left and right;
  the mirrored clip is exactly what a mirror-image person would do on the mirrored body.
* :func:`change_speed` plays the clip faster or slower and keeps its frame rate.
* :func:`reshape_body` puts the same joint rotations on another body (height, segment scales) and
  stands it on the floor again; :func:`sample_body` draws such a body within the span of real ones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from embodied_pose.body import Body
from embodied_pose.body.skeleton import LEFT_RIGHT_PAIRS, MIRROR_PERMUTATION, NUM_JOINTS, REFERENCE_BMI
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.resample import resample_axis_angle, resample_linear
from embodied_pose.motion.retarget import floor_shift

__all__ = [
    "LEFT_RIGHT_PAIRS",
    "MIRROR_PERMUTATION",
    "change_speed",
    "mirror_body",
    "mirror_motion",
    "reshape_body",
    "retime_window",
    "sample_body",
]

_FLIP_Y = np.array([1.0, -1.0, 1.0])  # the reflection M = diag(1, -1, 1) acting on points
_FLIP_AXIS = np.array([-1.0, 1.0, -1.0])  # its action on axis-angles: M R M has axis (-x, y, -z)


def mirror_body(body: Body) -> Body:
    """The mirror image of a body: left and right segment scales (and joint offsets) swapped.

    joint_offsets (24, 3) are reflected (y -> -y) as well, so the mirrored skeleton's rest pose is
    the reflection of the original's. A body with neither is its own mirror image.
    """
    scale = None if body.segment_scale is None else body.segment_scale[MIRROR_PERMUTATION]
    offsets = None if body.joint_offsets is None else body.joint_offsets[MIRROR_PERMUTATION] * _FLIP_Y
    return Body(body.height, body.mass, segment_scale=scale, joint_offsets=offsets)


def mirror_motion(motion: Motion) -> Motion:
    """Reflect a clip across the world xz-plane (y -> -y) with left and right swapped.

    For the reflection M = diag(1, -1, 1) every rotation R becomes M R M, i.e. the axis-angle
    (x, y, z) becomes (-x, y, -z); the root translation becomes (x, -y, z); the local rotation of
    a left joint goes to its right partner's slot and vice versa, on :func:`mirror_body`.
    Then ``mirror_motion(m).joints() == (m.joints() * (1, -1, 1))[:, MIRROR_PERMUTATION]`` and
    mirroring twice gives the original clip back. pose (T, 75) -> (T, 75)
    """
    T = len(motion)
    trans = motion.pose[:, :3] * _FLIP_Y
    rot = motion.pose[:, 3:].reshape(T, NUM_JOINTS, 3) * _FLIP_AXIS
    rot = rot[:, MIRROR_PERMUTATION]
    pose = np.concatenate([trans, rot.reshape(T, -1)], axis=1)
    meta = dict(motion.meta)
    meta["mirrored"] = not bool(meta.get("mirrored", False))
    return Motion(pose, motion.fps, mirror_body(motion.body), motion.name, meta)


def retime_window(motion: Motion, start: float, frames: int, factor: float = 1.0,
                  fps_out: float | None = None) -> Motion:
    """`frames` frames at `fps_out` (default: the clip's rate) of the clip played `factor` times
    as fast, beginning `start` seconds into it; fewer where the clip ends first (at least one).

    Output frame k shows the clip at ``start + k * factor / fps_out`` seconds: positions linearly
    interpolated, rotations slerped. Only the source frames in the window are touched, so a window
    of a long clip costs what the window costs. pose (T, 75) -> (K, 75), K <= frames
    """
    if not (math.isfinite(factor) and factor > 0):
        raise ValueError(f"speed factor must be a finite positive number, got {factor!r}")
    if frames < 1:
        raise ValueError(f"frames must be at least 1, got {frames!r}")
    fps_in = motion.fps
    fps_out = fps_in if fps_out is None else float(fps_out)
    last = (len(motion) - 1) / fps_in
    start = float(min(max(start, 0.0), last))
    step = factor / fps_out
    count = int(min(frames, math.floor((last - start) / step + 1e-9) + 1))
    times = start + np.arange(count) * step
    first = int(math.floor(start * fps_in + 1e-9))
    stop = min(len(motion), int(math.ceil(times[-1] * fps_in - 1e-9)) + 1)
    src = motion.pose[first:max(stop, first + 1)]
    local = times - first / fps_in
    trans = resample_linear(src[:, :3], fps_in, local)
    rot = resample_axis_angle(src[:, 3:].reshape(len(src), NUM_JOINTS, 3), fps_in, local)
    pose = np.concatenate([trans, rot.reshape(count, -1)], axis=1)
    meta = dict(motion.meta)
    meta["speed"] = float(meta.get("speed", 1.0)) * float(factor)
    return Motion(pose, fps_out, motion.body, motion.name, meta)


def change_speed(motion: Motion, factor: float) -> Motion:
    """The whole clip played `factor` times as fast (factor > 1: faster, fewer frames) at the same
    frame rate. Why: people walk, reach and turn at many speeds; e.g. factor in [0.8, 1.25].
    pose (T, 75) -> (about (T - 1) / factor + 1, 75)"""
    if not (math.isfinite(factor) and factor > 0):
        raise ValueError(f"speed factor must be a finite positive number, got {factor!r}")
    count = int(math.floor((len(motion) - 1) / factor + 1e-9)) + 1
    return retime_window(motion, 0.0, count, factor)


def reshape_body(motion: Motion, height: float, segment_scale: np.ndarray | None = None,
                 mass: float | None = None) -> Motion:
    """The same joint rotations on another body, standing on the floor.

    The new body is ``Body(height, mass, segment_scale)`` (mass None: the source's body-mass index
    at the new height; the source's ``joint_offsets``, if any, are not carried over). The root's
    horizontal path is scaled about its first frame, and its height about the floor, by the ratio
    of the rest pelvis heights (longer legs take longer steps), then the clip is shifted vertically
    by :func:`~embodied_pose.motion.retarget.floor_shift` so the standing feet touch z = 0.
    pose (T, 75) -> (T, 75); meta gets 'reshaped_from' (the source's height).
    """
    old = motion.body
    if mass is None:
        mass = old.mass / (old.height**2) * float(height) ** 2
    body = Body(float(height), float(mass), segment_scale=segment_scale)
    ratio = body.offsets[0, 2] / old.offsets[0, 2]
    pose = motion.pose.copy()
    xy0 = pose[0, :2].copy()
    pose[:, :2] = xy0 + ratio * (pose[:, :2] - xy0)
    pose[:, 2] *= ratio
    pose[:, 2] += floor_shift(body, pose, motion.fps)
    meta = dict(motion.meta)
    meta["reshaped_from"] = float(old.height)
    return Motion(pose, motion.fps, body, motion.name, meta)


def sample_body(rng: np.random.Generator, bodies: Sequence[Body] = (),
                height_range: tuple[float, float] = (1.45, 2.0)) -> Body:
    """A random body: height uniform in `height_range` (m); per-segment scales each uniform within
    the min..max span of the given bodies' ``segment_scale`` (left and right of a pair share one
    draw, so the body stays symmetric); body-mass index uniform within their span.

    Bodies without segment scales do not count for the scales; when none has any, the sampled
    body has none. Why: real fitted bodies bound what proportions are plausible.
    -> Body(height, mass, segment_scale (24,) or None)
    """
    height = float(rng.uniform(*height_range))
    scales = np.array([b.segment_scale for b in bodies if b.segment_scale is not None])
    bmi = np.array([b.mass / b.height**2 for b in bodies]) if len(bodies) else np.array([REFERENCE_BMI])
    u = rng.random(NUM_JOINTS)
    for left, right in LEFT_RIGHT_PAIRS:
        u[right] = u[left]
    segment_scale = None
    if len(scales):
        lo, hi = scales.min(axis=0), scales.max(axis=0)
        segment_scale = lo + u * (hi - lo)
        segment_scale[0] = 1.0
    b = float(bmi.min() + rng.random() * (bmi.max() - bmi.min()))
    return Body(height, b * height * height, segment_scale=segment_scale)
