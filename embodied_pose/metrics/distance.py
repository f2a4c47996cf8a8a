"""Exact distances to the capsule body, and the one-way chamfer distance from a point cloud to it.

A capsule is an axis segment [a, b] with radius r; the signed distance of a point p is
``dist(p, [a, b]) - r`` (negative inside). The body surface is the union of the 24 capsules' surfaces;
the distance of a point to it is taken as ``min_c |dist(p, [a_c, b_c]) - r_c|`` (exact for the
capsule surfaces; a point inside one capsule measures to the nearest capsule wall). World capsules
come from `embodied_pose.body.surface.capsules_world(body, kin)`.
"""

from __future__ import annotations

import numpy as np

from embodied_pose.geometry import point_segment_distance
from embodied_pose.metrics.common import MM_PER_M, PerFrame, per_frame

__all__ = ["capsule_distance", "chamfer_one_way", "point_segment_distance", "surface_distance"]

#: points x capsules handled per block in `chamfer_one_way` (bounds the temporary memory)
_BLOCK = 1 << 17


def capsule_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Signed distance of every point to every capsule (negative inside), world frame.

    points: (..., 3); a, b: (..., C, 3) capsule axis ends; r: (C,) or (..., C) radii. The leading
    dimensions of points and capsules broadcast against each other, e.g. points (T, P, 3) with
    capsules a[:, None] of shape (T, 1, C, 3). -> (..., C) metres
    """
    p = np.asarray(points, dtype=float)[..., None, :]
    return point_segment_distance(p, a, b) - np.asarray(r, dtype=float)


def surface_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Unsigned distance to the nearest capsule surface, min_c |capsule_distance|.

    Shapes as `capsule_distance`. -> (...) metres
    """
    return np.abs(capsule_distance(points, a, b, r)).min(axis=-1)


def _surface_distance_blocks(points: np.ndarray, a: np.ndarray, b: np.ndarray, r: np.ndarray) -> np.ndarray:
    """`surface_distance` for blocks of frames through matrix products (same result, much faster).

    points (F, P, 3), a, b (F, C, 3), r (C,) -> (F, P) metres
    """
    centre = a.mean(axis=-2, keepdims=True)  # work near the body to keep the expansion accurate
    p, a = points - centre, a - centre
    ab = b - centre - a
    ab_ab = np.einsum("fck,fck->fc", ab, ab)
    a_ab = np.einsum("fck,fck->fc", a, ab)
    a_a = np.einsum("fck,fck->fc", a, a)
    p_p = np.einsum("fpk,fpk->fp", p, p)
    num = p @ np.swapaxes(ab, -1, -2)  # (F, P, C): (p - a) . ab
    num -= a_ab[:, None, :]
    t = np.divide(num, ab_ab[:, None, :], out=np.zeros_like(num), where=ab_ab[:, None, :] > 0.0)
    np.clip(t, 0.0, 1.0, out=t)
    # |p - a - t ab|^2 = |p|^2 - 2 p.a + |a|^2 - 2 t (p - a).ab + t^2 |ab|^2
    d2 = p @ np.swapaxes(a, -1, -2)
    d2 *= -2.0
    d2 += p_p[:, :, None]
    d2 += a_a[:, None, :]
    num *= t
    num *= 2.0
    d2 -= num
    t *= t
    t *= ab_ab[:, None, :]
    d2 += t
    np.maximum(d2, 0.0, out=d2)
    np.sqrt(d2, out=d2)
    d2 -= r
    np.abs(d2, out=d2)
    return d2.min(axis=-1)


def chamfer_one_way(
    points: np.ndarray, capsules: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> PerFrame:
    """Average distance from a point cloud to the body surface (exact, analytic), in mm.

    points: (P, 3) or (T, P, 3) metres, NaN rows ignored; capsules: (a, b, r) with a, b (C, 3) or
    (T, C, 3) and r (C,), e.g. `capsules_world(body, kin)`. A static cloud against a moving body
    (or the reverse) broadcasts over T. -> PerFrame with per_frame () or (T,) mm (NaN for a frame
    with no finite point)
    """
    a, b, r = (np.asarray(c, dtype=float) for c in capsules)
    pts = np.asarray(points, dtype=float)
    if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
        raise ValueError(f"points must be (P, 3) or (T, P, 3), got {pts.shape}")
    if a.ndim not in (2, 3) or a.shape != b.shape or a.shape[-1] != 3 or r.shape != a.shape[-2:-1]:
        raise ValueError(f"capsules must be a, b (C, 3) or (T, C, 3) and r (C,), got {a.shape}, {b.shape}, {r.shape}")
    lead = np.broadcast_shapes(pts.shape[:-2], a.shape[:-2])
    n_frames = int(np.prod(lead)) if lead else 1
    P, C = pts.shape[-2], a.shape[-2]
    pts_f = np.broadcast_to(pts, lead + pts.shape[-2:]).reshape(n_frames, P, 3)
    a_f = np.broadcast_to(a, lead + a.shape[-2:]).reshape(n_frames, C, 3)
    b_f = np.broadcast_to(b, lead + b.shape[-2:]).reshape(n_frames, C, 3)
    out = np.full(n_frames, np.nan)
    valid = np.all(np.isfinite(pts_f), axis=-1)  # (F, P)
    pts_f = np.where(valid[..., None], pts_f, 0.0)
    chunk_frames = max(1, _BLOCK // max(P * C, 1))
    chunk_points = max(1, _BLOCK // max(C, 1))
    for f0 in range(0, n_frames, chunk_frames):
        f1 = min(n_frames, f0 + chunk_frames)
        total = np.zeros(f1 - f0)
        for p0 in range(0, P, chunk_points):
            p1 = min(P, p0 + chunk_points)
            d = _surface_distance_blocks(pts_f[f0:f1, p0:p1], a_f[f0:f1], b_f[f0:f1], r)
            total += np.where(valid[f0:f1, p0:p1], d, 0.0).sum(axis=-1)
        count = valid[f0:f1].sum(axis=-1)
        out[f0:f1] = np.divide(total, count, out=np.full(f1 - f0, np.nan), where=count > 0)
    return per_frame((out * MM_PER_M).reshape(lead))
