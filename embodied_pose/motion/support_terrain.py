"""The terrain a motion stands on: a box under every stance of a foot that stands above the floor.

Some mocap is recorded on uneven ground (CMU subject 03 steps from stone to stone 15-30 cm up). Placed
in a room with a flat floor such a clip floats; the room's known geometry must then include what the
feet stand on. `support_terrain` finds each foot's stances (ankle and toe slower than `speed` for at
least `min_frames` frames), takes the stance's sole height (the lowest of ankle and toe above their
rest heights, i.e. above a flat-footed stance) and puts a box from the floor up to it, oriented along
the foot, covering heel to toe with a margin. Stances within `min_height` of the floor get none.
The margin (10 cm) makes a stone a block a foot can land on a little off the recorded footprint (with
3 cm the simulated feet of the estimates missed the stones and stood beside them); more would reach
under the other foot's swing on CMU 03_01 (15 cm: 4 cm into a box).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from embodied_pose.motion.motion import Motion
from embodied_pose.scene.primitives import Box, Scene

#: (ankle, toe) joint index per foot (SMPL order)
FEET: dict[str, tuple[int, int]] = {"L": (7, 10), "R": (8, 11)}

#: heel behind the ankle and toe tip beyond the toe joint, and the foot's half width (m)
HEEL_LENGTH, TOE_LENGTH, FOOT_HALF_WIDTH = 0.08, 0.06, 0.06


def stance_intervals(speed: np.ndarray, threshold: float, min_frames: int) -> list[tuple[int, int]]:
    """Runs of frames with `speed` (T,) below `threshold` lasting at least `min_frames`.
    -> [(start, stop)] half-open frame intervals"""
    slow = np.concatenate([[False], np.asarray(speed) < threshold, [False]])
    edges = np.flatnonzero(np.diff(slow.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= min_frames]


def support_terrain(motion: Motion, *, speed: float = 0.3, min_frames: int = 4, min_height: float = 0.03,
                    margin: float = 0.1) -> tuple[Box, ...]:
    """Boxes under the motion's raised stances (see the module docstring).

    Args:
        motion: the clip, in world coordinates (placed where it will be observed).
        speed: horizontal speed (m/s) under which both the ankle and the toe of a foot count as standing.
        min_frames: shortest stance (frames).
        min_height: a stance whose sole is lower than this (m) stands on the floor: no box.
        margin: added to the foot's outline on every side (m).

    Returns:
        One Box per raised stance, named "support_<foot>_<frame>", top at the sole's lowest height over
        the stance, bottom on the floor.
    """
    joints = motion.joints()  # (T, 24, 3)
    if len(joints) < 2:
        return ()
    soles = sole_heights(motion)
    boxes = []
    for foot, (side, (ankle, toe)) in enumerate(FEET.items()):
        velocity = np.diff(joints[:, [ankle, toe], :2], axis=0) * motion.fps  # (T-1, 2, 2)
        foot_speed = np.linalg.norm(velocity, axis=-1).max(axis=1)
        foot_speed = np.concatenate([foot_speed[:1], foot_speed])  # (T,)
        for start, stop in stance_intervals(foot_speed, speed, min_frames):
            a, t = joints[start:stop, ankle], joints[start:stop, toe]
            height = float(soles[start:stop, foot].min())
            if height < min_height:
                continue
            heel_xy, toe_xy = a[:, :2].mean(axis=0), t[:, :2].mean(axis=0)
            along = toe_xy - heel_xy
            length = float(np.linalg.norm(along))
            direction = along / length if length > 1e-6 else np.array([1.0, 0.0])
            back = heel_xy - (HEEL_LENGTH + margin) * direction
            front = toe_xy + (TOE_LENGTH + margin) * direction
            centre = 0.5 * (back + front)
            half_length = 0.5 * float(np.linalg.norm(front - back))
            half_size = (half_length, FOOT_HALF_WIDTH + margin, 0.5 * height)
            boxes.append(Box((centre[0], centre[1], 0.5 * height), half_size,
                             yaw=float(np.arctan2(direction[1], direction[0])), name=f"support_{side}_{start}"))
    return tuple(boxes)


def sole_heights(motion: Motion) -> np.ndarray:
    """Height of each foot's sole above a flat-footed stance on the floor: the lower of ankle and toe,
    each above its rest height. -> (T, 2) metres, feet in the order of `FEET`"""
    joints = motion.joints()
    rest = motion.body.rest_joints[:, 2]
    soles = [np.minimum(joints[:, a, 2] - rest[a], joints[:, t, 2] - rest[t]) for a, t in FEET.values()]
    return np.stack(soles, axis=1)


def on_support_terrain(motion: Motion, scene: Scene, *, max_depth: float = 0.05, min_height: float = 0.03,
                       **kwargs: float) -> tuple[Motion, Scene]:
    """The motion and the scene it stands in. A clip whose feet go deeper than `max_depth` below the floor
    (recorded on ground lower than the level its floor was put at) is raised until its lowest sole is on
    the floor; then `support_terrain` boxes are added under its raised stances. A clip that walks on the
    floor comes back unchanged, with the same scene.
    -> (the motion, raised or not; the scene with the boxes, named "<scene>+terrain")"""
    lowest = float(sole_heights(motion).min()) if len(motion) else 0.0
    if lowest < -max_depth:
        pose = motion.pose.copy()
        pose[:, 2] -= lowest
        motion = Motion(pose, motion.fps, motion.body, motion.name, {**motion.meta, "terrain_raise": -lowest})
    boxes = support_terrain(motion, min_height=min_height, **kwargs)
    if not boxes:
        return motion, scene
    name = f"{scene.name}+terrain" if scene.name else "terrain"
    return motion, replace(scene, primitives=tuple(scene.primitives) + boxes, name=name)
