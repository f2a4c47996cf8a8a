"""Small geometric distances shared by the scene SDFs and the evaluation metrics.

World frame: right-handed, z up, metres; the floor is the half-space z <= 0.
"""

from __future__ import annotations

import numpy as np

__all__ = ["floor_distance", "point_segment_distance"]


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points to segments [a, b], broadcasting. points, a, b: (..., 3) -> (...) metres

    A degenerate segment (a == b) measures the distance to a.
    """
    p = np.asarray(points, dtype=float)
    a = np.asarray(a, dtype=float)
    ab = np.asarray(b, dtype=float) - a
    ap = p - a
    denom = np.einsum("...c,...c->...", ab, ab)
    num = np.einsum("...c,...c->...", ap, ab)
    t = np.clip(np.divide(num, denom, out=np.zeros(np.broadcast_shapes(num.shape, denom.shape)),
                          where=denom > 0.0), 0.0, 1.0)
    return np.linalg.norm(ap - t[..., None] * ab, axis=-1)


def floor_distance(points: np.ndarray) -> np.ndarray:
    """Signed distance to the floor half-space z <= 0 (negative below the floor): the z coordinate.

    points: (..., 3) -> (...) metres, a new float64 array. Raises ValueError for another last axis.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3), got {p.shape}")
    return p[..., 2].copy()
