"""BVH export: the estimated skeleton (offsets from the body), the pelvis translation and every joint's rotation.

Layout: ROOT ``pelvis`` with 6 channels (``Xposition Yposition Zposition Xrotation Yrotation Zrotation``), the
other 23 SMPL joints with 3 rotation channels in the same order (``R_local = Rx Ry Rz``, degrees), End Sites at
the tips of the leaf bodies' capsules (feet, head, hands). The root's OFFSET is zero: its position channels are
the pelvis's world position. ``up='y'`` writes Y-up axes (Blender's and Unity's importers expect them),
``up='z'`` the project's own; ``unit`` is metres or centimetres. Reading the file back with any BVH reader gives
the result's joint positions (the tests check the project's reader and bvhio's to 1e-4 m).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from embodied_pose.atomic_io import write_text_atomic
from embodied_pose.body.kinematics import check_pose
from embodied_pose.body.rotations import axis_angle_to_matrix, matrix_to_euler_xyz
from embodied_pose.body.skeleton import CHILDREN, JOINT_NAMES, NUM_JOINTS, Body
from embodied_pose.export.axes import Z_UP_TO_Y_UP

__all__ = ["BVH_UNITS", "bvh_text", "write_bvh"]

#: file units per metre
BVH_UNITS: dict[str, float] = {"m": 1.0, "cm": 100.0}


def _axes(up: str) -> np.ndarray:
    if up not in ("y", "z"):
        raise ValueError(f"BVH up axis must be 'y' or 'z', got {up!r}")
    return np.eye(3) if up == "z" else np.asarray(Z_UP_TO_Y_UP)


def _hierarchy(body: Body, M: np.ndarray, scale: float) -> list[str]:
    """The HIERARCHY section's lines, joints depth-first in SMPL order of children."""
    offsets = body.offsets @ M.T * scale
    tips = body.capsules[1] @ M.T * scale  # capsule end of each body in its own frame: the leaves' End Sites
    lines: list[str] = ["HIERARCHY"]

    def write(j: int, depth: int) -> None:
        pad = "  " * depth
        if j == 0:
            lines.append("ROOT pelvis")
            off = np.zeros(3)
            channels = "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation"
        else:
            lines.append(f"{pad}JOINT {JOINT_NAMES[j]}")
            off = offsets[j]
            channels = "CHANNELS 3 Xrotation Yrotation Zrotation"
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}")
        lines.append(f"{pad}  {channels}")
        for child in CHILDREN[j]:
            write(child, depth + 1)
        if not CHILDREN[j]:
            tip = tips[j]
            lines.extend([f"{pad}  End Site", f"{pad}  {{",
                          f"{pad}    OFFSET {tip[0]:.6f} {tip[1]:.6f} {tip[2]:.6f}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    write(0, 0)
    return lines


def _depth_first(j: int = 0) -> list[int]:
    order = [j]
    for child in CHILDREN[j]:
        order += _depth_first(child)
    return order


def bvh_text(pose: np.ndarray, body: Body, fps: float, *, up: str = "y", unit: str = "m") -> str:
    """The BVH file of a pose sequence. pose: (T, 75) (the result's simulated pose); fps: frames per second.
    -> the file's text"""
    pose = np.asarray(pose, dtype=float)
    if unit not in BVH_UNITS:
        raise ValueError(f"BVH unit must be one of {', '.join(BVH_UNITS)}, got {unit!r}")
    M, scale = _axes(up), BVH_UNITS[unit]
    T = len(pose)
    local = axis_angle_to_matrix(check_pose(pose)[:, 3:].reshape(T, NUM_JOINTS, 3))  # the root's is global
    local_out = M @ local @ M.T  # the same rotations expressed in the file's axes, (T, 24, 3, 3)
    euler = np.rad2deg(matrix_to_euler_xyz(local_out))  # (T, 24, 3), R = Rx Ry Rz
    root = pose[:, :3] @ M.T * scale
    order = _depth_first()
    columns = [root] + [euler[:, j] for j in order]
    table = np.concatenate(columns, axis=1)  # (T, 3 + 72)
    lines = _hierarchy(body, M, scale)
    lines += ["MOTION", f"Frames: {T}", f"Frame Time: {1.0 / fps:.10g}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in table]
    return "\n".join(lines) + "\n"


def write_bvh(path: str | Path, pose: np.ndarray, body: Body, fps: float, *, up: str = "y",
              unit: str = "m") -> Path:
    """Write `bvh_text` to path (whole or not at all). -> path"""
    return write_text_atomic(path, bvh_text(pose, body, fps, up=up, unit=unit))
