"""Axis conventions of the export formats, and the frames a result did not observe.

The project is z up (x forward of the rest pose, y left). Y-up tools (Blender's and Unity's BVH importers,
glTF 2.0, OpenSim) get the proper rotation ``x -> x, y -> -z, z -> y``: the rest pose then faces +x with
+y up, which is OpenSim's ground frame (x forward, y up, z right) for a person facing +x.
"""

from __future__ import annotations

import numpy as np

from embodied_pose.motion.skeletal import Y_UP_TO_Z_UP

__all__ = ["Z_UP_TO_Y_UP", "frame_ranges", "unobserved_frames"]

#: (3, 3) rotation taking z-up project coordinates to y-up ones (the inverse of the BVH reader's Y_UP_TO_Z_UP)
Z_UP_TO_Y_UP: np.ndarray = Y_UP_TO_Z_UP.T.copy()
Z_UP_TO_Y_UP.setflags(write=False)


def unobserved_frames(coasted: np.ndarray, failed: np.ndarray) -> np.ndarray:
    """Frames whose pose the observations did not steer: coasted (too few keypoints, or before the start)
    or failed (balance lost, the simulation reset). coasted, failed: (T,) bool -> (T,) bool"""
    return np.asarray(coasted, dtype=bool) | np.asarray(failed, dtype=bool)


def frame_ranges(mask: np.ndarray, limit: int = 8) -> str:
    """The True frames of a (T,) mask as '3-7, 12, 40-41' (at most `limit` ranges, then '...'). -> str"""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return "none"
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    parts = [f"{s}" if s == e else f"{s}-{e}" for s, e in zip(starts, ends, strict=True)]
    return ", ".join(parts[:limit]) + (", ..." if len(parts) > limit else "")
