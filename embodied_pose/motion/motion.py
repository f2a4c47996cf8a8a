"""`Motion`: a pose sequence on our skeleton for one body, and its npz file format.

Motion npz fields: ``pose`` (T, 75) float with T >= 1, ``fps`` scalar, ``height`` scalar (m), ``mass``
scalar (kg), optional ``segment_scale`` (24,), optional ``joint_offsets`` (24, 3), optional ``name``
(str), ``format`` = "embodied-pose-motion", ``version`` = 1. The scalars must be 0-d finite numbers.
Written files also carry ``joints`` (T, 24, 3): the world positions of the 24 joints (SMPL order, metres,
z up), so a user can plot or compare a motion without this package; readers recompute them from the pose.
"""

from __future__ import annotations

import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from embodied_pose.body import Body, check_pose, joint_positions, keypoints_from_joints

MOTION_FORMAT = "embodied-pose-motion"


class MotionError(ValueError):
    """A motion file or array is malformed."""


@dataclass(frozen=True, eq=False)
class Motion:
    """pose (T, 75), T >= 1 frames, on `body`, sampled at `fps` (finite, > 0) frames per second."""

    pose: np.ndarray
    fps: float
    body: Body
    name: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        pose = np.asarray(self.pose, dtype=float)
        if pose.ndim != 2:
            raise MotionError(f"Motion.pose must be (T, 75), got shape {pose.shape}")
        if len(pose) < 1:
            raise MotionError(f"Motion.pose must hold at least one frame, got shape {pose.shape}")
        object.__setattr__(self, "pose", check_pose(pose, "Motion.pose"))
        if not np.isfinite(self.fps) or self.fps <= 0:
            raise MotionError(f"Motion.fps must be positive, got {self.fps}")
        object.__setattr__(self, "fps", float(self.fps))

    def __len__(self) -> int:
        return len(self.pose)

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return len(self.pose) / self.fps

    def joints(self) -> np.ndarray:
        """World joint positions. -> (T, 24, 3)"""
        return joint_positions(self.body, self.pose)

    def keypoints(self) -> np.ndarray:
        """The 12 observation keypoints in 3D. -> (T, 12, 3)"""
        return keypoints_from_joints(self.joints())

    def slice(self, start: int, stop: int | None = None) -> Motion:
        """Frames start..stop as a new Motion (MotionError when that leaves no frame)."""
        return Motion(self.pose[start:stop], self.fps, self.body, self.name, dict(self.meta))

    def npz_fields(self) -> dict[str, np.ndarray]:
        """The arrays of the motion npz described in the module docstring (joints included)."""
        fields = {
            "format": np.array(MOTION_FORMAT), "version": np.array(1), "pose": self.pose,
            "fps": np.array(self.fps), "height": np.array(self.body.height),
            "mass": np.array(self.body.mass), "name": np.array(self.name),
        }
        if self.body.segment_scale is not None:
            fields["segment_scale"] = self.body.segment_scale
        if self.body.joint_offsets is not None:
            fields["joint_offsets"] = self.body.joint_offsets
        fields["joints"] = self.joints()
        return fields

    def save(self, path: str | Path) -> None:
        """Write the motion npz described in the module docstring (whole or not at all)."""
        from embodied_pose.atomic_io import write_npz_atomic

        write_npz_atomic(path, self.npz_fields())


def scalar_field(data: dict | np.lib.npyio.NpzFile, key: str, path: str | Path) -> float:
    """The finite number stored as the 0-d array ``data[key]``; MotionError naming file and field."""
    if key not in data:
        raise MotionError(f"{path}: field {key!r} is missing")
    value = np.asarray(data[key])
    if value.ndim != 0:
        raise MotionError(f"{path}: field {key!r} must be a scalar, got an array of shape {value.shape}")
    if value.dtype.kind not in "iuf":
        raise MotionError(f"{path}: field {key!r} must be a number, got {value.dtype} value {value.item()!r}")
    number = float(value)
    if not np.isfinite(number):
        raise MotionError(f"{path}: field {key!r} must be finite, got {number}")
    return number


def body_from_npz(data: dict | np.lib.npyio.NpzFile, path: str | Path) -> Body:
    """Rebuild the Body stored in a motion or result npz (height, mass, optional scales).

    height, mass: 0-d finite numbers; segment_scale (24,), joint_offsets (24, 3) optional.
    Raises MotionError naming ``path`` (once) and the field.
    """
    height = scalar_field(data, "height", path)
    mass = scalar_field(data, "mass", path)
    try:
        return Body(
            height, mass,
            segment_scale=data["segment_scale"] if "segment_scale" in data else None,
            joint_offsets=data["joint_offsets"] if "joint_offsets" in data else None,
        )
    except ValueError as exc:
        raise MotionError(f"{path}: {exc}") from exc


def require_npz(path: str | Path, what: str = "npz file", written_by: str = "`embodied-pose retarget`") -> None:
    """Raise MotionError unless `path` exists and starts like an npz (zip) archive (the message names
    what was expected and what writes it)."""
    path = Path(path)
    if not path.is_file():
        raise MotionError(f"{path}: no such {what}")
    with path.open("rb") as fh:
        magic = fh.read(4)
    if magic != b"PK\x03\x04":
        article = "an" if what[:1].lower() in "aeiou" else "a"
        raise MotionError(f"{path}: not an npz archive (expected {article} {what}, e.g. written by {written_by})")


def read_npz(path: str | Path, what: str = "npz file", written_by: str = "`embodied-pose retarget`"
             ) -> dict[str, np.ndarray]:
    """Every array of an npz archive, read now. A missing, foreign, truncated or pickled file is one MotionError
    naming the file (a cut-off archive fails while its members are read, not when it is opened). -> {name: array}"""
    require_npz(path, what, written_by)
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        reason = "it holds pickled objects" if "allow_pickle" in str(exc) else str(exc)
        raise MotionError(f"{path}: not a readable {what} ({reason}; truncated or not written whole?)") from None


def load_motion(path: str | Path) -> Motion:
    """Read a motion npz written by `Motion.save`. Raises MotionError naming the file and field."""
    path = Path(path)
    data = read_npz(path, "motion npz")
    if str(data.get("format", "")) == "embodied-pose-result":
        raise MotionError(f"{path}: an estimator result, not a motion npz (a result's frame rate is its "
                          "'fps_input', its pose the simulated one): give the motion (e.g. the ground truth) here")
    if "pose" not in data:
        raise MotionError(f"{path}: field 'pose' is missing (fields: {', '.join(data)})")
    fps = scalar_field(data, "fps", path)
    body = body_from_npz(data, path)  # its errors name the file already
    try:
        name = str(data["name"]) if "name" in data else path.stem
        return Motion(pose=data["pose"], fps=fps, body=body, name=name)
    except ValueError as exc:
        raise MotionError(f"{path}: {exc}") from exc
