"""Common skeletal-animation container produced by every mocap reader.

Every reader in :mod:`embodied_pose.motion` (BVH, ASF/AMC, ...) turns its file into a
:class:`SkeletalMotion`: a joint tree plus WORLD joint positions per frame, already converted to
the project's conventions (right-handed, z up, metres; see ``docs/DESIGN.md``). Rotations are not
kept: the retargeting step works from positions, which are the one thing every format agrees on.

This module also holds the shared pieces the readers use: :class:`MotionFileError`, the
Y-up -> Z-up rotation, unit detection from body height and a few skeleton heuristics.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from embodied_pose.motion.rig_map import name_side

__all__ = [
    "MotionFileError",
    "SkeletalMotion",
    "DETECTABLE_UNITS",
    "UNIT_SCALES",
    "Y_UP_TO_Z_UP",
    "body_joints",
    "detect_unit",
    "looks_like_tpose",
    "standing_height",
    "resolve_unit",
]

#: Metres per file unit for the unit names readers accept. ``cmu`` is the CMU ASF length unit
#: (``:units length 0.45`` = lengths in 1/0.45 inch), also used by the cgspeed CMU BVH release.
#: ``daz_scaled`` is the unit of the "scaled" cgspeed DAZ-friendly files (webxr demos): their
#: skeleton is the fixed DAZ template whose OFFSETs are exactly 1/128 of the same template in
#: MocapNET's centimetre files, so one unit is 1.28 m (inferred, not measured).
UNIT_SCALES: dict[str, float] = {
    "m": 1.0,
    "cm": 0.01,
    "mm": 0.001,
    "inch": 0.0254,
    "cmu": 0.0254 / 0.45,
    "daz_scaled": 1.28,
}

#: Units that :func:`detect_unit` chooses between (``daz_scaled`` is only chosen by family rules).
DETECTABLE_UNITS: tuple[str, ...] = ("m", "cm", "mm", "inch", "cmu")

#: Proper rotation taking Y-up coordinates to Z-up ones: x -> x, y -> z, z -> -y (det = +1).
Y_UP_TO_Z_UP: np.ndarray = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

#: Height (metres) a detected unit should bring an adult closest to.
_TYPICAL_HEIGHT_M = 1.7


class MotionFileError(ValueError):
    """A mocap file could not be read; the message names the file and the line or frame.

    Attributes:
        path: the file.
        line: 1-based line number of the offending line, or ``None``.
        frame: 0-based frame index of the offending frame, or ``None``.
        frame_label: how the message names the frame when the file numbers its frames itself
            (e.g. ``"AMC frame 1"`` for index 0), printed instead of ``frame <index>``; or ``None``.
    """

    def __init__(
        self,
        path: str | Path,
        message: str,
        *,
        line: int | None = None,
        frame: int | None = None,
        frame_label: str | None = None,
    ) -> None:
        self.path = str(path)
        self.line = line
        self.frame = frame
        self.frame_label = frame_label
        where = self.path
        if line is not None:
            where += f", line {line}"
        if frame_label is not None:
            where += f", {frame_label}"
        elif frame is not None:
            where += f", frame {frame}"
        super().__init__(f"{where}: {message}")


@dataclass
class SkeletalMotion:
    """A skeletal animation as world joint positions.

    Attributes:
        names: (J,) joint names, unique. End sites of BVH files appear as ``<parent>_end``.
        parents: (J,) int array, index of each joint's parent, -1 for the root(s). A parent
            always comes before its children.
        positions: (T, J, 3) world joint positions, metres, right-handed, z up.
        fps: frames per second.
        source: the file the motion was read from (or a description).
        meta: what the reader detected or decided: ``unit``, ``unit_scale`` (metres per file unit),
            ``up`` (the file's up axis), ``family`` (skeleton family guess), ``notes`` (list of
            human-readable remarks such as "first frame looks like a T-pose"), and reader-specific
            entries.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    positions: np.ndarray
    fps: float
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.names = tuple(self.names)
        self.parents = np.asarray(self.parents, dtype=np.int64)
        self.positions = np.asarray(self.positions, dtype=np.float64)
        J = len(self.names)
        if self.parents.shape != (J,):
            raise ValueError(f"parents has shape {self.parents.shape}, expected ({J},)")
        if self.positions.ndim != 3 or self.positions.shape[1:] != (J, 3):
            raise ValueError(f"positions has shape {self.positions.shape}, expected (T, {J}, 3)")
        if len(set(self.names)) != J:
            raise ValueError("joint names must be unique")
        for j, p in enumerate(self.parents):
            if p >= j or p < -1:
                raise ValueError(f"joint {self.names[j]!r} has parent {p}; parents must precede children")
        if not self.fps > 0:
            raise ValueError(f"fps must be positive, got {self.fps}")

    @property
    def num_frames(self) -> int:
        """Number of frames T."""
        return int(self.positions.shape[0])

    @property
    def num_joints(self) -> int:
        """Number of joints J."""
        return len(self.names)

    @property
    def duration(self) -> float:
        """Length of the clip in seconds, ``T / fps``."""
        return self.num_frames / self.fps

    def index(self, name: str) -> int:
        """Index of the joint called ``name`` (case-insensitive).

        Raises:
            KeyError: no such joint; the message lists the closest names.
        """
        lowered = [n.lower() for n in self.names]
        key = name.lower()
        if key in lowered:
            return lowered.index(key)
        close = difflib.get_close_matches(key, lowered, n=5, cutoff=0.5)
        close_names = [self.names[lowered.index(c)] for c in close]
        hint = f"; close names: {', '.join(close_names)}" if close_names else ""
        raise KeyError(f"no joint named {name!r} in {self.source or 'motion'}{hint}")

    def has(self, name: str) -> bool:
        """Whether a joint called ``name`` exists (case-insensitive)."""
        return name.lower() in (n.lower() for n in self.names)

    def joint(self, name: str) -> np.ndarray:
        """(T, 3) world trajectory of one joint, found by :meth:`index`."""
        return self.positions[:, self.index(name)]

    def subset(self, frames: slice | Sequence[int] | np.ndarray) -> SkeletalMotion:
        """A copy holding only the given frames (a slice, indices or a boolean mask).

        The fps is kept as is (a strided slice does not change it; resample elsewhere).
        """
        positions = self.positions[frames]
        if positions.ndim == 2:  # a single integer index
            positions = positions[None]
        return SkeletalMotion(
            names=self.names,
            parents=self.parents.copy(),
            positions=positions.copy(),
            fps=self.fps,
            source=self.source,
            meta=dict(self.meta),
        )

    def height(self, frame: int = 0) -> float:
        """Vertical extent (max z - min z) of all joints in one frame, metres."""
        z = self.positions[frame, :, 2]
        return float(z.max() - z.min())


def resolve_unit(unit: str | float | None) -> tuple[str, float] | None:
    """Turn a ``unit`` argument into ``(name, metres per unit)``; ``None`` stays ``None``.

    Accepts a name from :data:`UNIT_SCALES` (also ``"in"``, ``"meter"``...) or a positive float
    scale (metres per file unit).
    """
    if unit is None:
        return None
    if isinstance(unit, int | float) and not isinstance(unit, bool):
        if not unit > 0:
            raise ValueError(f"unit scale must be positive, got {unit}")
        return ("custom", float(unit))
    aliases = {"meter": "m", "meters": "m", "metre": "m", "metres": "m", "in": "inch", "inches": "inch"}
    key = str(unit).lower()
    key = aliases.get(key, key)
    if key not in UNIT_SCALES:
        raise ValueError(f"unknown unit {unit!r}; use one of {sorted(UNIT_SCALES)} or a float scale")
    return (key, UNIT_SCALES[key])


def detect_unit(raw_height: float) -> tuple[str, float]:
    """Pick the unit that makes a person ``raw_height`` file units tall closest to 1.7 m.

    Closeness is measured in log scale, so the decision boundaries sit at geometric means of
    neighbouring units (e.g. cm vs. inch at ~ 1.7 / sqrt(0.01 * 0.0254) = 106 units).

    Returns:
        ``(unit name, metres per unit)``.
    """
    if not raw_height > 0 or not math.isfinite(raw_height):
        return ("m", 1.0)
    name = min(
        DETECTABLE_UNITS,
        key=lambda u: abs(math.log(raw_height * UNIT_SCALES[u] / _TYPICAL_HEIGHT_M)),
    )
    return (name, UNIT_SCALES[name])


_ARM_WORDS = (
    "arm",
    "hand",
    "wrist",
    "elbow",
    "shoulder",
    "shldr",
    "collar",
    "clavicle",
    "humerus",
    "radius",
    "finger",
    "thumb",
    "index",
    "mid",
    "ring",
    "pinky",
    "metacarpal",
    "carpal",
)


#: Names of helper joints that are not part of the body (e.g. Reallusion's floor-level root bone).
_NON_BODY_JOINTS = ("rl_boneroot", "reference")


def body_joints(names: Sequence[str]) -> list[int]:
    """Indices of the joints that belong to the body, leaving out helper joints such as iClone's
    ``RL_BoneRoot`` (which stays on the floor under the body)."""
    keep = [j for j, n in enumerate(names) if n.lower() not in _NON_BODY_JOINTS]
    return keep or list(range(len(names)))


def standing_height(names: Sequence[str], points: np.ndarray, up_axis: int = 2) -> float:
    """Standing height estimate from joint positions, in the positions' units.

    The vertical extent of the joints that are not part of the arms (names with arm, hand,
    shoulder, clavicle, finger... words are left out, so raised arms do not count), per frame;
    the 90th percentile over frames, so crouching, sitting or lying frames do not count either.

    Args:
        names: (J,) joint names.
        points: (S, J, 3) positions of some sampled frames.
        up_axis: index of the up axis in the last dimension.
    """
    body = body_joints(names)
    keep = [j for j in body if not any(w in names[j].lower() for w in _ARM_WORDS)]
    if len(keep) < 2:
        keep = body
    extents = np.ptp(points[:, keep, up_axis], axis=1)
    return float(np.percentile(extents, 90))


def looks_like_tpose(motion: SkeletalMotion, frame: int = 0) -> bool:
    """Heuristic: are the arms stretched out horizontally in ``frame``?

    Looks for left/right hand (or wrist) joints by name; true if both hands are at about the
    same height, in the upper part of the body, and farther apart than 70 % of the body height.
    """
    left = _find_by_keywords(motion.names, side="l", keywords=("hand", "wrist"))
    right = _find_by_keywords(motion.names, side="r", keywords=("hand", "wrist"))
    p = motion.positions[frame]
    body = body_joints(motion.names)
    z_min, height = p[body, 2].min(), float(np.ptp(p[body, 2]))
    if left is None or right is None or height <= 0:
        return False
    lh, rh = p[left], p[right]
    span = float(np.linalg.norm(lh[:2] - rh[:2]))
    same_level = abs(lh[2] - rh[2]) < 0.1 * height
    upper = min(lh[2], rh[2]) - z_min > 0.6 * height
    return bool(same_level and upper and span > 0.7 * height)


def _find_by_keywords(names: Sequence[str], side: str, keywords: Sequence[str]) -> int | None:
    """First joint on ``side`` whose name contains one of ``keywords`` (in keyword priority order).

    The side is :func:`embodied_pose.motion.rig_map.name_side`'s (every naming convention the retargeter
    reads). Names containing finger words are skipped so that e.g. 'LeftHandThumb' does not win over
    'LeftHand'; among several matches the shortest name wins.
    """
    skip = ("thumb", "index", "mid", "ring", "pinky", "finger", "twist", "share", "end", "metacarpal")
    for kw in keywords:
        hits = [
            (len(n), j)
            for j, n in enumerate(names)
            if kw in n.lower() and name_side(n)[0] == side and not any(s in n.lower() for s in skip)
        ]
        if hits:
            return min(hits)[1]
    return None
