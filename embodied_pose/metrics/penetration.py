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

Memory: `penetration_depth` checks and queries the points a block of frames at a time (about 2^18 points per SDF
call), and `scene_penetration_sdf` queries a scene in blocks of a few frames' points through its compiled form
(`embodied_pose.scene.sdf`, whose own temporaries stay bounded), so neither holds primitives x frames x points
at once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from embodied_pose.geometry import floor_distance
from embodied_pose.metrics.common import MM_PER_M

__all__ = [
    "PENETRATION_THRESHOLD", "SDF", "floor_distance", "penetration", "penetration_depth", "penetration_summary",
    "scene_penetration_sdf",
]

SDF = Callable[[np.ndarray], np.ndarray]  #: points (..., 3) -> signed distances (...), metres

PENETRATION_THRESHOLD = 0.1  #: metres; deeper frames count towards the penetration frequency
_BLOCK = 1 << 18  # points per SDF call
#: points per scene query of `scene_penetration_sdf`: a few frames of the body surface, so that the query's
#: bounding sphere is small and the primitives beyond it are skipped
_SCENE_QUERY_POINTS = 1 << 13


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
    step = max(1, _BLOCK // max(N, 1))
    for f0 in range(0, T, step):  # a block of frames at a time: the finiteness test and the SDF's temporaries
        block = pts[f0 : f0 + step]
        rows = np.flatnonzero(np.all(np.isfinite(block), axis=(-2, -1)))
        if rows.size == 0:
            continue
        finite = block if rows.size == len(block) else block[rows]
        d = np.asarray(sdf(finite), dtype=float).reshape(len(rows), N)
        depth[f0 + rows] = np.maximum(-d.min(axis=-1), 0.0) + 0.0  # + 0.0: no -0.0
    return depth


def penetration_summary(depth: np.ndarray, threshold: float = PENETRATION_THRESHOLD) -> dict[str, float]:
    """The sequence figures of per-frame depths (definitions in the module docstring).

    depth: (T,) metres, e.g. `penetration_depth`, NaN frames left out; threshold: metres.
    -> dict with frequency (fraction), mean_depth_mm, mean_depth_penetrating_mm, max_depth_mm,
    frames (count); NaN entries (0 frames) when no frame is finite
    """
    depth = np.asarray(depth, dtype=float).reshape(-1)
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


def penetration(
    surface_points: np.ndarray, sdf: SDF, threshold: float = PENETRATION_THRESHOLD
) -> dict[str, float]:
    """Penetration frequency and depth over a sequence (definitions in the module docstring).

    surface_points: (T, N, 3) metres; sdf: points (..., 3) -> (...) metres; threshold: metres.
    -> dict with frequency (fraction), mean_depth_mm, mean_depth_penetrating_mm, max_depth_mm,
    frames (count); NaN entries (0 frames) when no frame is finite
    """
    return penetration_summary(penetration_depth(surface_points, sdf), threshold)


def scene_penetration_sdf(scene: Any) -> SDF:
    """The scene's SDF without the floor as `penetration_depth` needs it: ``min(sdf, 0)``.

    scene: a `embodied_pose.scene.Scene` (or its `compile_scene` form). Only the negative part of the SDF makes
    a penetration depth, so the query clips at 0, which lets the scene skip every primitive whose bounding
    sphere misses the queried points (exact: the depths are those of the full SDF); the points go in blocks of
    a few frames so that this culling is tight. -> points (..., 3) -> (...) metres, <= 0
    """
    from embodied_pose.scene.sdf import compile_scene, scene_sdf_without_floor  # optional dependency

    compiled = compile_scene(scene)

    def sdf(points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        if p.shape[-1:] != (3,):
            raise ValueError(f"points must have shape (..., 3), got {p.shape}")
        flat = p.reshape(-1, 3)
        out = np.empty(len(flat))
        for i in range(0, len(flat), _SCENE_QUERY_POINTS):
            out[i : i + _SCENE_QUERY_POINTS] = scene_sdf_without_floor(compiled, flat[i : i + _SCENE_QUERY_POINTS],
                                                                       clip=0.0)
        return out.reshape(p.shape[:-1])

    return sdf
