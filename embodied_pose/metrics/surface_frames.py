"""The per-frame surface figures of a pose sequence (floor and scene penetration, limb overlap, world capsules),
computed a block of frames at a time so that memory stays flat however long the sequence.

`evaluate` and `embodied_pose.metrics.plausibility.plausibility_series` both take their surface metrics from
`surface_frames`. One block (`BLOCK_FRAMES` frames) holds its forward kinematics and its body surface points
(N = 24 x n_surface_per_capsule per frame, 1536 by default: 2.4 MB for 64 frames); only the (T,) depths and the
(T, 24, 3) capsule ends are kept for the whole sequence. Every frame's values are those of one pass over all
frames (the computations are per frame).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from embodied_pose.body.kinematics import forward_kinematics
from embodied_pose.body.skeleton import NUM_JOINTS, Body
from embodied_pose.body.surface import capsules_world, surface_points_local, surface_points_world
from embodied_pose.metrics.penetration import SDF, floor_distance, penetration_depth
from embodied_pose.metrics.self_penetration import limb_overlap

__all__ = ["BLOCK_FRAMES", "SurfaceFrames", "surface_frames"]

#: frames per block of `surface_frames`
BLOCK_FRAMES = 64


class SurfaceFrames(NamedTuple):
    """Per-frame surface figures of T poses (metres).

    ground: (T,) deepest floor penetration (`penetration_depth` with `floor_distance`);
    scene: (T,) deepest scene penetration, None without a scene SDF;
    limbs: (T,) deepest left-right limb capsule overlap (`limb_overlap`);
    capsules: (from (T, 24, 3), to (T, 24, 3), radius (24,)), `capsules_world` of every frame.
    """

    ground: np.ndarray
    scene: np.ndarray | None
    limbs: np.ndarray
    capsules: tuple[np.ndarray, np.ndarray, np.ndarray]


def surface_frames(
    body: Body,
    pose: np.ndarray,
    *,
    scene_sdf: SDF | None = None,
    n_surface_per_capsule: int = 64,
    block_frames: int = BLOCK_FRAMES,
) -> SurfaceFrames:
    """Floor and scene penetration, limb overlap and world capsules of every frame, a block of frames at a time.

    body: the shape; pose: (T, 75) finite poses (select the finite frames first); scene_sdf: the scene's SDF
    without the floor, points (..., 3) -> (...) metres (e.g. `scene_penetration_sdf`), or None;
    n_surface_per_capsule: surface sampling density (`surface_points_local`); block_frames: frames per block.
    -> SurfaceFrames
    """
    pose = np.asarray(pose, dtype=float)
    if pose.ndim != 2:
        raise ValueError(f"pose must be (T, 75), got {pose.shape}")
    T = len(pose)
    step = max(1, int(block_frames))
    local, index = surface_points_local(body, n_surface_per_capsule)
    ground = np.full(T, np.nan)
    scene = np.full(T, np.nan) if scene_sdf is not None else None
    limbs = np.full(T, np.nan)
    cap_from = np.full((T, NUM_JOINTS, 3), np.nan)
    cap_to = np.full((T, NUM_JOINTS, 3), np.nan)
    radius = body.capsules[2].copy()
    for f0 in range(0, T, step):
        rows = slice(f0, min(T, f0 + step))
        kin = forward_kinematics(body, pose[rows])
        surface = surface_points_world(body, kin, local, index)
        ground[rows] = penetration_depth(surface, floor_distance)
        if scene is not None:
            scene[rows] = penetration_depth(surface, scene_sdf)
        limbs[rows] = limb_overlap(kin, body)
        cap_from[rows], cap_to[rows], radius = capsules_world(body, kin)
    return SurfaceFrames(ground, scene, limbs, (cap_from, cap_to, radius))
