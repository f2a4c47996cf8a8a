"""Resampling of motion data in time: linear for positions, slerp for rotations; Gaussian smoothing.

A clip with T frames at ``fps_in`` covers the times ``k / fps_in``, k = 0..T-1. Resampling evaluates
it at new times (usually ``start + k / fps_out`` up to the last source time): positions are
interpolated linearly between the two neighbouring source frames, rotations along the shorter great
arc between their quaternions.
"""

from __future__ import annotations

import math

import numpy as np

from embodied_pose.body.rotations import axis_angle_to_quaternion, quaternion_to_axis_angle

__all__ = ["MAX_FPS_OUT", "check_fps_out", "sample_times", "resample_linear", "resample_axis_angle", "slerp",
           "gaussian_smooth"]

MAX_FPS_OUT = 1000.0
"""Highest output frame rate (frames per second) a resampling may produce."""


def check_fps_out(fps_out: float) -> float:
    """``fps_out`` as a float if it is a finite rate in (0, MAX_FPS_OUT], else ValueError."""
    try:
        rate = float(fps_out)
    except (TypeError, ValueError):
        raise ValueError(f"fps_out must be a number of frames per second, got {fps_out!r}") from None
    if not (math.isfinite(rate) and 0.0 < rate <= MAX_FPS_OUT):
        raise ValueError(
            f"fps_out must be a finite frame rate in (0, {MAX_FPS_OUT:g}] frames per second, got {fps_out!r}"
        )
    return rate


def sample_times(num_frames: int, fps_in: float, fps_out: float, start: float = 0.0) -> np.ndarray:
    """Output times ``start + k / fps_out`` that lie within the source clip.

    num_frames: T source frames at ``fps_in`` (finite, > 0; covering 0 .. (T - 1) / fps_in
    seconds); fps_out: finite, in (0, :data:`MAX_FPS_OUT`] (ValueError otherwise).
    -> (K,) seconds, K >= 1 (the single time ``start`` when the clip is shorter than a frame)
    """
    if not (math.isfinite(fps_in) and fps_in > 0):
        raise ValueError(f"fps_in must be a finite positive frame rate, got {fps_in!r}")
    fps_out = check_fps_out(fps_out)
    end = (num_frames - 1) / fps_in
    count = int(np.floor((end - start) * fps_out + 1e-9)) + 1
    return start + np.arange(max(count, 1)) / fps_out


def _bracket(num_frames: int, fps_in: float, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices of the source frames around each time and the blend factor. -> (i0, i1, u) each (K,)"""
    f = np.clip(np.asarray(times, dtype=float) * fps_in, 0.0, num_frames - 1.0)
    i0 = np.minimum(np.floor(f).astype(int), num_frames - 1)
    i1 = np.minimum(i0 + 1, num_frames - 1)
    return i0, i1, f - i0


def resample_linear(values: np.ndarray, fps_in: float, times: np.ndarray) -> np.ndarray:
    """Linear interpolation in time. values: (T, ...) at ``fps_in``; times: (K,) s -> (K, ...)"""
    values = np.asarray(values, dtype=float)
    i0, i1, u = _bracket(values.shape[0], fps_in, times)
    u = u.reshape((-1,) + (1,) * (values.ndim - 1))
    return (1.0 - u) * values[i0] + u * values[i1]


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions along the shorter arc.

    q0, q1: (..., 4); u: (...) in [0, 1] -> (..., 4) unit quaternions
    """
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    u = np.asarray(u, dtype=float)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    near = sin < 1e-6
    safe = np.where(near, 1.0, sin)
    w0 = np.where(near, 1.0 - u, np.sin((1.0 - u) * theta) / safe)
    w1 = np.where(near, u, np.sin(u * theta) / safe)
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def resample_axis_angle(aa: np.ndarray, fps_in: float, times: np.ndarray) -> np.ndarray:
    """Slerp of axis-angle rotations in time. aa: (T, ..., 3) at ``fps_in``; times (K,) -> (K, ..., 3)"""
    aa = np.asarray(aa, dtype=float)
    i0, i1, u = _bracket(aa.shape[0], fps_in, times)
    q = axis_angle_to_quaternion(aa)
    u = u.reshape((-1,) + (1,) * (aa.ndim - 2))
    return quaternion_to_axis_angle(slerp(q[i0], q[i1], np.broadcast_to(u, q[i0].shape[:-1])))


def gaussian_smooth(values: np.ndarray, sigma: float, ends: str = "edge") -> np.ndarray:
    """Values smoothed along time (axis 0) by a normalised Gaussian of `sigma` frames (cut at 3 sigma).

    ends: how the sequence continues beyond its ends, "edge" (the end values repeat) or "odd" (odd
    reflection: a steady motion continues in a straight line, so the ends do not lag).
    values (T, D) -> (T, D); unchanged when the kernel is narrower than one frame or T < 2.
    """
    x = np.asarray(values, dtype=float)
    if ends not in ("edge", "odd"):
        raise ValueError(f"ends must be 'edge' or 'odd', got {ends!r}")
    radius = int(math.ceil(3.0 * sigma)) if sigma > 0 else 0
    if radius < 1 or len(x) < 2:
        return x.copy()
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    kernel /= kernel.sum()
    if ends == "edge":
        padded = np.pad(x, ((radius, radius), (0, 0)), mode="edge")
    else:
        padded = np.pad(x, ((radius, radius), (0, 0)), mode="reflect", reflect_type="odd")
    return np.stack([np.convolve(padded[:, c], kernel, mode="valid") for c in range(x.shape[1])], axis=1)
