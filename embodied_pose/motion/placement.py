"""Moving a motion rigidly on the floor (yaw about z + horizontal shift) and placing it in a scene.

A rigid move of the whole clip keeps it physically the same motion: the root translation and the
root rotation are transformed, the local joint rotations are untouched.
"""

from __future__ import annotations

import numpy as np

from embodied_pose.body.rotations import axis_angle_to_matrix, elementary_rotation, matrix_to_axis_angle
from embodied_pose.motion.motion import Motion
from embodied_pose.scene.primitives import Scene
from embodied_pose.scene.sdf import scene_sdf_without_floor


def move_motion(motion: Motion, yaw: float, shift: np.ndarray) -> Motion:
    """Rotate the whole clip by `yaw` about the world z axis through the origin, then shift it
    horizontally by `shift` (2,) metres. -> a new Motion"""
    Rz = elementary_rotation("z", np.asarray(yaw, dtype=float))
    pose = motion.pose.copy()
    pose[:, :3] = pose[:, :3] @ Rz.T
    pose[:, :2] += np.asarray(shift, dtype=float)
    pose[:, 3:6] = matrix_to_axis_angle(Rz @ axis_angle_to_matrix(pose[:, 3:6]))
    return Motion(pose, motion.fps, motion.body, motion.name, dict(motion.meta))


def scene_clearance(motion: Motion, scene: Scene, stride: int = 2) -> float:
    """Smallest distance over the clip between a body capsule's axis point (joints) and the
    furniture, minus that body's capsule radius: negative when the body enters furniture (m)."""
    if not len(scene.primitives):
        return float("inf")
    joints = motion.joints()[::stride]
    radius = motion.body.capsules[2]
    d = scene_sdf_without_floor(scene, joints) - radius
    return float(d.min())


def place_in_scene(motion: Motion, scene: Scene, *, clearance: float = 0.1, n_yaw: int = 16,
                   grid: float = 2.0, step: float = 0.25) -> Motion:
    """Centre the clip's trajectory near the origin and choose a yaw and a horizontal shift so that
    the body stays at least `clearance` metres (beyond its capsule radii) away from the furniture,
    preferring the smallest shift. If nothing is clear, the placement with the largest clearance.
    -> the moved Motion (meta gets 'placement': yaw, shift, clearance)"""
    pelvis = motion.pose[:, :2]
    centre = 0.5 * (pelvis.min(axis=0) + pelvis.max(axis=0))
    centred = move_motion(motion, 0.0, -centre)
    offsets = np.arange(-grid, grid + 1e-9, step)
    shifts = np.array([(x, y) for x in offsets for y in offsets])
    shifts = shifts[np.argsort(np.linalg.norm(shifts, axis=1), kind="stable")]
    best = (-np.inf, 0.0, np.zeros(2))
    for shift in shifts:
        for yaw in np.linspace(0.0, 2 * np.pi, n_yaw, endpoint=False):
            candidate = move_motion(centred, yaw, shift)
            c = scene_clearance(candidate, scene, stride=4)
            if c > best[0]:
                best = (c, yaw, shift)
            if c >= clearance:
                placed = move_motion(centred, yaw, shift)
                placed.meta["placement"] = {"yaw": float(yaw), "shift": shift.tolist(), "clearance": c}
                return placed
    _, yaw, shift = best
    placed = move_motion(centred, yaw, shift)
    placed.meta["placement"] = {"yaw": float(yaw), "shift": shift.tolist(), "clearance": float(best[0])}
    return placed
