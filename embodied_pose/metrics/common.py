"""Shared pieces of the metrics: units, the per-frame result type, finite-only means."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: metres -> millimetres
MM_PER_M = 1000.0


class PerFrame(NamedTuple):
    """A metric evaluated per frame and its mean over the frames where it is finite.

    per_frame: (T,) (or the input's leading shape), NaN where the frame could not be evaluated;
    mean: float, NaN when no frame is finite.
    """

    per_frame: np.ndarray
    mean: float


def finite_mean(values: np.ndarray) -> float:
    """Mean of the finite entries of `values` (any shape); NaN when there are none."""
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v)
    return float(v[ok].mean()) if ok.any() else float("nan")


def per_frame(values: np.ndarray) -> PerFrame:
    """Wrap per-frame values (...) with their finite mean."""
    v = np.asarray(values, dtype=float)
    return PerFrame(v, finite_mean(v))


def as_joint_sequence(x: np.ndarray, name: str) -> np.ndarray:
    """Validate a (..., J, 3) array of points and return it as float64."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim < 2 or arr.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., J, 3), got {arr.shape}")
    return arr


def check_pair(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate prediction and ground truth of identical shape (..., J, 3)."""
    p = as_joint_sequence(pred, "pred")
    g = as_joint_sequence(gt, "gt")
    if p.shape != g.shape:
        raise ValueError(f"pred and gt must have the same shape, got {p.shape} and {g.shape}")
    return p, g


def frame_is_finite(x: np.ndarray) -> np.ndarray:
    """True for frames whose points are all finite. x (..., J, 3) -> (...) bool"""
    return np.all(np.isfinite(x), axis=(-2, -1))
