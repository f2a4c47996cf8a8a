"""Exports of an estimate to the formats other tools read: BVH, glTF 2.0 binary, OpenSim TRC, SMPL-style npz.

`export_result` is the one entry point (``embodied-pose export`` and ``run --export``). Frames the observations
did not steer (coasted or failed, `axes.unobserved_frames`) are marked where the format can carry a mark (glTF
animation extras, TRC empty markers, the npz's ``observed``); BVH cannot, so it refuses such a result unless
``allow_unobserved`` (then those frames are written as estimated, and the notes say which).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from embodied_pose.camera import Camera
from embodied_pose.export.axes import frame_ranges, unobserved_frames
from embodied_pose.result import SequenceResult
from embodied_pose.scene import Scene

__all__ = ["EXPORT_FORMATS", "ExportError", "ExportOptions", "export_result"]

#: format -> the file suffix it writes
EXPORT_FORMATS: dict[str, str] = {"bvh": ".bvh", "gltf": ".glb", "trc": ".trc", "smpl": ".npz"}


class ExportError(ValueError):
    """A result cannot be exported as asked; the message names the file, the format and the frames."""


@dataclass(frozen=True)
class ExportOptions:
    """up: the BVH file's up axis ('y' for Blender and Unity, 'z' the project's); unit: BVH length unit ('m' or
    'cm'); allow_unobserved: write coasted / failed frames as estimated where the format cannot mark them (BVH)
    or would mark them as missing (TRC)."""

    up: str = "y"
    unit: str = "m"
    allow_unobserved: bool = False

    def __post_init__(self) -> None:
        if self.up not in ("y", "z"):
            raise ExportError(f"--up must be y or z, got {self.up!r}")
        if self.unit not in ("m", "cm"):
            raise ExportError(f"--unit must be m or cm, got {self.unit!r}")


def check_format(fmt: str, path: str | Path | None = None) -> str:
    """The format name, checked (and the suffix of `path` against it). -> fmt"""
    if fmt not in EXPORT_FORMATS:
        raise ExportError(f"unknown export format {fmt!r}; choose from {', '.join(EXPORT_FORMATS)}")
    if path is not None and Path(path).suffix.lower() != EXPORT_FORMATS[fmt]:
        raise ExportError(f"{path}: a {fmt} export must be named *{EXPORT_FORMATS[fmt]}")
    return fmt


def export_result(result: SequenceResult, fmt: str, path: str | Path, options: ExportOptions | None = None, *,
                  scene: Scene | None = None, camera: Camera | None = None, source: str = "result") -> list[str]:
    """Write `result` as `fmt` ('bvh', 'gltf', 'trc' or 'smpl') to path, whole or not at all.

    scene, camera: the furniture and the camera the glTF file shows (other formats ignore them); source: the
    result's name for messages. -> notes (one line each: unobserved frames, what was left out)
    """
    from embodied_pose.body.kinematics import PoseError
    from embodied_pose.motion.motion import MotionError

    opts = options or ExportOptions()
    check_format(fmt, path)
    if len(result) == 0:
        raise ExportError(f"{source}: the result has no frames; nothing to export")
    unobserved = unobserved_frames(result.coasted, result.failed)
    notes: list[str] = []
    n = int(unobserved.sum())
    frames = frame_ranges(unobserved)
    try:
        if fmt == "bvh":
            if n and not opts.allow_unobserved:
                raise ExportError(f"{source}: {n} of {len(result)} frames were not observed (coasted or failed: "
                                  f"frames {frames}) and BVH cannot mark them; pass --allow-unobserved to write "
                                  "them as estimated, or export gltf, trc or smpl, which mark them")
            if n:
                notes.append(f"{path}: frames {frames} were not observed (coasted or failed); written as estimated")
            from embodied_pose.export.bvh import write_bvh

            write_bvh(path, result.pose, result.body, result.fps_input, up=opts.up, unit=opts.unit)
        elif fmt == "trc":
            from embodied_pose.export.trc import write_trc

            missing = None if opts.allow_unobserved else unobserved
            if n:
                how = "written as estimated" if opts.allow_unobserved else "left empty (missing markers)"
                notes.append(f"{path}: frames {frames} were not observed (coasted or failed); {how}")
            write_trc(path, result.joints, result.keypoints3d, result.fps_input, missing=missing)
        elif fmt == "smpl":
            from embodied_pose.export.smpl import write_smpl_npz

            if n:
                notes.append(f"{path}: frames {frames} were not observed; marked in 'observed', 'coasted', 'failed'")
            write_smpl_npz(path, result.pose, result.joints, result.body, result.fps_input, result.coasted,
                           result.failed)
        else:
            from embodied_pose.export.gltf import write_glb

            notes += write_glb(result, path, scene=scene, camera=camera)
    except (MotionError, PoseError) as exc:
        raise ExportError(f"{source}: {exc}") from exc
    return notes
