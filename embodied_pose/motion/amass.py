"""AMASS-style ``.npz`` reader (SMPL / SMPL-H / SMPL-X axis-angle poses).

An AMASS file holds per-frame axis-angle rotations of the body model's joints in the model's
joint order (``poses``, (T, 3 K)), the root translation (``trans``, (T, 3), metres), the shape
(``betas``), ``gender`` and the frame rate (``mocap_framerate``; the SMPL-X release spells it
``mocap_frame_rate`` and may split the poses into ``root_orient``/``pose_body``/``pose_hand``...).

Up axis: AMASS is already Z-up, and we keep it as is. AMASS fits the bodies (MoSh++) in the mocap
systems' own world frame, which for the AMASS releases is z up with the floor near z = 0: ``trans``
z is about the pelvis height (~0.9 m for a standing adult) and the SMPL rest pose, which is Y-up
in the model's own frame, is brought upright by a root orientation of about +90 deg about x.
(Viewers that show AMASS Y-up rotate by -90 deg about x.) The reader records ``up = 'z'`` and adds
a note when ``trans`` does not look like that (e.g. a file exported Y-up by another tool).

What is kept, in SMPL's 24-joint order (see ``docs/DESIGN.md``): ``root_orient`` (joint 0) and
``body_pose`` for joints 1..23. SMPL-H (52 joints) and SMPL-X (55) share SMPL's first 22 joints,
but their joints from 22 on are the jaw/eyes/fingers, not SMPL's ``L_hand``/``R_hand``: for them
(and for 66-number body-only poses) joints 22 and 23 (L_hand, R_hand) get zero rotation.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from embodied_pose.motion.skeletal import MotionFileError

__all__ = ["AmassMotion", "read_amass_npz", "SMPL_JOINT_NAMES"]

#: SMPL 24-joint order (the project's skeleton order).
SMPL_JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "L_hip", "R_hip", "spine1", "L_knee", "R_knee", "spine2", "L_ankle", "R_ankle",
    "spine3", "L_foot", "R_foot", "neck", "L_collar", "R_collar", "head", "L_shoulder",
    "R_shoulder", "L_elbow", "R_elbow", "L_wrist", "R_wrist", "L_hand", "R_hand",
)  # fmt: skip

#: Pose vector width -> body model.
_MODELS = {72: "smpl", 156: "smplh", 165: "smplx", 66: "smpl_body"}


@dataclass
class AmassMotion:
    """An AMASS motion, in SMPL joint order.

    Attributes:
        poses: (T, P) the file's axis-angle poses as stored, P = 72 (SMPL), 156 (SMPL-H), 165
            (SMPL-X) or 66 (body only).
        trans: (T, 3) root (pelvis) translation, metres, z up.
        betas: (B,) shape coefficients as stored (B = 10, 16, ...).
        fps: frame rate.
        gender: ``'male'``, ``'female'`` or ``'neutral'`` (as stored, lower case).
        root_orient: (T, 3) axis-angle of SMPL joint 0 (pelvis) in the world.
        body_pose: (T, 23, 3) local axis-angles of SMPL joints 1..23; joints 22/23 (L_hand,
            R_hand) are zero unless the file is plain SMPL (P = 72).
        model: ``'smpl'``, ``'smplh'``, ``'smplx'`` or ``'smpl_body'``.
        source: the file.
        meta: ``up``, ``fps_source``, ``keys`` (all keys in the file), ``notes``.
    """

    poses: np.ndarray
    trans: np.ndarray
    betas: np.ndarray
    fps: float
    gender: str
    root_orient: np.ndarray
    body_pose: np.ndarray
    model: str
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        """Number of frames T."""
        return int(self.trans.shape[0])

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.num_frames / self.fps

    def subset(self, frames: slice | np.ndarray | list[int]) -> AmassMotion:
        """A copy with only the given frames (fps unchanged)."""
        return AmassMotion(
            poses=self.poses[frames].copy(),
            trans=self.trans[frames].copy(),
            betas=self.betas.copy(),
            fps=self.fps,
            gender=self.gender,
            root_orient=self.root_orient[frames].copy(),
            body_pose=self.body_pose[frames].copy(),
            model=self.model,
            source=self.source,
            meta=dict(self.meta),
        )


def _as_str(value: np.ndarray) -> str:
    """A 0-d (or 1-element) string/bytes array as ``str``."""
    v = value.item() if value.size == 1 else value
    if isinstance(v, bytes):
        v = v.decode("utf-8", errors="replace")
    return str(v)


def read_amass_npz(path: str | Path, *, fps: float | None = None) -> AmassMotion:
    """Read an AMASS ``.npz`` motion.

    Args:
        path: the .npz file.
        fps: frame rate overriding ``mocap_framerate`` / ``mocap_frame_rate`` (required when the
            file has neither).

    Returns:
        :class:`AmassMotion` with ``root_orient`` (T, 3) and ``body_pose`` (T, 23, 3).

    Raises:
        MotionFileError: not an npz, missing keys (the message lists the keys present), shapes
            that disagree, non-finite values.
    """
    path_str = str(path)
    try:
        with np.load(path_str, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise MotionFileError(path_str, f"cannot read as an npz archive: {exc}") from exc
    keys = sorted(data)
    notes: list[str] = []

    def fail(msg: str) -> MotionFileError:
        return MotionFileError(path_str, f"{msg} (keys present: {', '.join(keys) or 'none'})")

    # --- poses ---------------------------------------------------------------------------------
    if "poses" in data:
        poses = np.asarray(data["poses"], dtype=np.float64)
    elif "root_orient" in data and "pose_body" in data:  # split SMPL-X / SMPL+H layout
        parts = [data["root_orient"], data["pose_body"]]
        if "pose_hand" in data:
            parts.append(data["pose_hand"])
        try:
            poses = np.concatenate([np.asarray(p, dtype=np.float64).reshape(len(p), -1) for p in parts], axis=1)
        except ValueError as exc:
            raise fail(f"root_orient/pose_body/pose_hand shapes disagree: {exc}") from None
        notes.append(
            "poses assembled from " + " + ".join(k for k in ("root_orient", "pose_body", "pose_hand") if k in data)
        )
    elif "betas" in data and "trans" not in data:
        raise fail("no 'poses': this looks like an AMASS shape file, not a motion")
    else:
        raise fail("no 'poses' array")
    if poses.ndim != 2 or poses.shape[1] not in _MODELS:
        raise fail(f"'poses' has shape {poses.shape}, expected (T, 72 | 156 | 165 | 66)")
    T = poses.shape[0]
    if T == 0:
        raise fail("'poses' has no frames")
    model = _MODELS[poses.shape[1]]

    # --- trans ---------------------------------------------------------------------------------
    if "trans" not in data:
        raise fail("no 'trans' array")
    trans = np.asarray(data["trans"], dtype=np.float64)
    if trans.shape != (T, 3):
        raise fail(f"'trans' has shape {trans.shape}, expected ({T}, 3) to match 'poses'")

    # --- betas, gender -----------------------------------------------------------------------------
    betas = np.asarray(data.get("betas", np.zeros(10)), dtype=np.float64)
    if "betas" not in data:
        notes.append("no 'betas': using zeros(10)")
    if betas.ndim == 2 and betas.shape[0] in (1, T):
        if betas.shape[0] == T and not np.allclose(betas, betas[:1]):
            notes.append("per-frame betas vary; keeping the first frame's")
        betas = betas[0]
    if betas.ndim != 1:
        raise fail(f"'betas' has shape {betas.shape}, expected (B,)")
    gender = _as_str(data["gender"]).strip().lower() if "gender" in data else "neutral"
    if "gender" not in data:
        notes.append("no 'gender': assuming neutral")

    # --- frame rate -------------------------------------------------------------------------------
    if fps is not None:
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps}")
        rate, fps_source = float(fps), "given"
    else:
        for key in ("mocap_framerate", "mocap_frame_rate"):
            if key in data:
                rate, fps_source = float(np.asarray(data[key]).reshape(-1)[0]), key
                break
        else:
            raise fail("no 'mocap_framerate' or 'mocap_frame_rate'; pass fps")
        if not rate > 0:
            raise fail(f"{fps_source} = {rate} is not positive")

    for name, arr in (("poses", poses), ("trans", trans), ("betas", betas)):
        if not np.isfinite(arr).all():
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise MotionFileError(
                path_str,
                f"non-finite value in '{name}' at index {tuple(int(i) for i in bad)}",
                frame=int(bad[0]) if name != "betas" else None,
            )

    # --- SMPL 24 joints --------------------------------------------------------------------------
    joints = poses.reshape(T, -1, 3)
    root_orient = joints[:, 0].copy()
    body_pose = np.zeros((T, 23, 3))
    body_pose[:, :21] = joints[:, 1:22]
    if model == "smpl":
        body_pose[:, 21:23] = joints[:, 22:24]
    else:
        notes.append(f"{model}: SMPL L_hand/R_hand (joints 22, 23) set to zero rotation")

    z_mean, y_mean = float(trans[:, 2].mean()), float(trans[:, 1].mean())
    if not (0.2 < z_mean < 2.0) and 0.2 < y_mean < 2.0 and trans[:, 1].std() < 0.2:
        notes.append("trans looks Y-up (y is near a pelvis height, z is not); AMASS is normally Z-up")

    meta: dict[str, Any] = {
        "format": "amass_npz",
        "up": "z",
        "up_source": "AMASS convention",
        "unit": "m",
        "fps_source": fps_source,
        "keys": keys,
        "num_betas": int(betas.shape[0]),
        "notes": notes,
    }
    return AmassMotion(
        poses=poses,
        trans=trans,
        betas=betas,
        fps=rate,
        gender=gender,
        root_orient=root_orient,
        body_pose=body_pose,
        model=model,
        source=path_str,
        meta=meta,
    )
