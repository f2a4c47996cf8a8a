"""Penetration of the body surface into the floor or the scene.

Per frame, the penetration depth is the deepest body surface point below the zero level of an SDF,
``depth_t = max(0, max_i -sdf(x_{t,i}))`` (metres), with surface points from
`embodied_pose.body.surface`. Over a sequence (`penetration`):

- ``frequency``: the fraction of frames whose depth exceeds `threshold` (default 0.1 m = 100 mm);
- ``mean_depth_mm``: the mean depth over all frames (a frame without penetration counts as 0);
- ``mean_depth_penetrating_mm``: the mean depth over the frames counted in ``frequency``
  (0 when there are none);
- ``max_depth_mm``: the deepest frame; ``frames``: the frames evaluated.

Ground penetration uses ``sdf = z`` (`floor_distance`), scene penetration the scene's SDF *without*
the floor (`embodied_pose.scene.sdf.scene_sdf_without_floor`), so the two never mix. A frame with any
non-finite surface point is left out.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from embodied_pose.geometry import floor_distance
from embodied_pose.metrics.common import MM_PER_M

__all__ = ["PENETRATION_THRESHOLD", "SDF", "floor_distance", "penetration", "penetration_depth"]

SDF = Callable[[np.ndarray], np.ndarray]  #: points (..., 3) -> signed distances (...), metres

PENETRATION_THRESHOLD = 0.1  #: metres; deeper frames count towards the penetration frequency
_BLOCK = 1 << 18  # points per SDF call


def penetration_depth(surface_points: np.ndarray, sdf: SDF) -> np.ndarray:
    """Deepest penetration per frame, max(0, max over points of -sdf).

    surface_points: (T, N, 3) metres; sdf: points (..., 3) -> (...). -> (T,) metres, NaN for a
    frame with a non-finite point
    """
    pts = np.asarray(surface_points, dtype=float)
    if pts.ndim != 3 or pts.shape[-1] != 3:
        raise ValueError(f"surface_points must be (T, N, 3), got {pts.shape}")
    T, N = pts.shape[:2]
    depth = np.full(T, np.nan)
    ok = np.all(np.isfinite(pts), axis=(-2, -1))
    idx = np.flatnonzero(ok)
    step = max(1, _BLOCK // max(N, 1))
    for i in range(0, len(idx), step):
        rows = idx[i : i + step]
        d = np.asarray(sdf(pts[rows]), dtype=float).reshape(len(rows), N)
        depth[rows] = np.maximum(-d.min(axis=-1), 0.0)
    return depth


def penetration(
    surface_points: np.ndarray, sdf: SDF, threshold: float = PENETRATION_THRESHOLD
) -> dict[str, float]:
    """Penetration frequency and depth over a sequence (definitions in the module docstring).

    surface_points: (T, N, 3) metres; sdf: points (..., 3) -> (...) metres; threshold: metres.
    -> dict with frequency (fraction), mean_depth_mm, mean_depth_penetrating_mm, max_depth_mm,
    frames (count); NaN entries (0 frames) when no frame is finite
    """
    depth = penetration_depth(surface_points, sdf)
    depth = depth[np.isfinite(depth)]
    if depth.size == 0:
        nan = float("nan")
        return {"frequency": nan, "mean_depth_mm": nan, "mean_depth_penetrating_mm": nan,
                "max_depth_mm": nan, "frames": 0.0}
    deep = depth > threshold
    return {
        "frequency": float(deep.mean()),
        "mean_depth_mm": float(depth.mean() * MM_PER_M),
        "mean_depth_penetrating_mm": float(depth[deep].mean() * MM_PER_M) if deep.any() else 0.0,
        "max_depth_mm": float(depth.max() * MM_PER_M),
        "frames": float(depth.size),
    }
