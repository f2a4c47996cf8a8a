"""OpenSim / Pose2Sim TRC export: the 24 joints and the 12 keypoints as markers, in OpenSim's axes.

The header is the one OpenSim's TRC reader needs (``PathFileType``, the ``DataRate ... OrigNumFrames`` line, the
marker names over their ``X1 Y1 Z1`` columns), tab separated, metres. Axes: OpenSim's ground frame is y up, so
positions go through `Z_UP_TO_Y_UP` (x stays forward, y up, z right). Frames the observations did not steer
(coasted or failed) are written with empty marker fields, which OpenSim reads as missing markers, unless the
caller asks to keep them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from embodied_pose.atomic_io import write_text_atomic
from embodied_pose.body.keypoints import KEYPOINT_NAMES
from embodied_pose.body.skeleton import JOINT_NAMES
from embodied_pose.export.axes import Z_UP_TO_Y_UP

__all__ = ["TRC_MARKERS", "trc_text", "write_trc"]

#: marker names: the SMPL joints, then the keypoints (prefixed, as several share a joint's name)
TRC_MARKERS: tuple[str, ...] = JOINT_NAMES + tuple(f"kp_{name}" for name in KEYPOINT_NAMES)


def trc_text(joints: np.ndarray, keypoints3d: np.ndarray, fps: float, *, missing: np.ndarray | None = None,
             name: str = "result.trc") -> str:
    """The TRC file of joints (T, 24, 3) and keypoints3d (T, 12, 3), z-up metres, at fps frames per second.
    missing: (T,) bool frames written with empty marker fields; name: the file name the header gives.
    -> the file's text"""
    markers = np.concatenate([joints, keypoints3d], axis=1) @ Z_UP_TO_Y_UP.T  # (T, 36, 3), y up
    T, n = markers.shape[:2]
    missing = np.zeros(T, bool) if missing is None else np.asarray(missing, bool)
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{fps:g}\t{fps:g}\t{T}\t{n}\tm\t{fps:g}\t1\t{T}",
        "Frame#\tTime\t" + "\t\t\t".join(TRC_MARKERS) + "\t\t",
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, n + 1)),
        "",
    ]
    empty = "\t".join([""] * (3 * n))
    for t in range(T):
        values = empty if missing[t] else "\t".join(f"{v:.6f}" for v in markers[t].ravel())
        lines.append(f"{t + 1}\t{t / fps:.6f}\t{values}")
    return "\n".join(lines) + "\n"


def write_trc(path: str | Path, joints: np.ndarray, keypoints3d: np.ndarray, fps: float, *,
              missing: np.ndarray | None = None) -> Path:
    """Write `trc_text` to path (whole or not at all). -> path"""
    path = Path(path)
    return write_text_atomic(path, trc_text(joints, keypoints3d, fps, missing=missing, name=path.name))
