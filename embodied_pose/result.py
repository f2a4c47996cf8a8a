"""The estimator's per-sequence result and its npz file.

Result npz fields (T frames):
- ``joints`` (T, 24, 3) world metres (simulated body), ``keypoints3d`` (T, 12, 3),
- ``pose`` (T, 75) simulated pose, ``target_pose`` (T, 75) the kinematic policy's target,
- ``qpos`` (T, nq) MuJoCo state (humanoid part; empty (T, 0) for the kinematic-only baseline),
- ``failed`` (T,) bool: balance lost at that frame (the simulation was reset to the target),
- ``coasted`` (T,) bool: too few visible keypoints, the body coasted (MPG increment zero),
- ``residual_force`` (T,) root residual force as a fraction of body weight (mean over the substeps),
- ``visible`` (T,) keypoints used, ``reprojection_px`` (T,) mean reprojection error after the MPG,
- ``fps`` estimate frames per second of compute (detector excluded), ``fps_input`` the video rate,
- ``init_frame`` first estimated frame (earlier frames repeat the initial pose and count as coasted),
- ``timings_ms`` JSON of the mean milliseconds per stage, ``config`` JSON of the configuration used,
- ``height``, ``mass`` (+ optional ``segment_scale``, ``joint_offsets``): the body,
- ``restarted`` (T,) bool (optional): frames where the estimate started afresh from that frame's own fit after
  a long coast (`EstimatorConfig.reinit_after_coast_s`),
- ``partial``: True when the estimate was interrupted (the frames are the first ones of the input, up to the
  last one estimated),
- ``format`` = "embodied-pose-result", ``version`` = 1.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from embodied_pose.body.skeleton import Body
from embodied_pose.motion.motion import MotionError, body_from_npz, read_npz, scalar_field

RESULT_FORMAT = "embodied-pose-result"
RESULT_VERSION = 1


@dataclass(eq=False)
class SequenceResult:
    """Arrays of one estimated sequence (see the module docstring for shapes)."""

    joints: np.ndarray
    keypoints3d: np.ndarray
    pose: np.ndarray
    target_pose: np.ndarray
    qpos: np.ndarray
    failed: np.ndarray
    coasted: np.ndarray
    residual_force: np.ndarray
    visible: np.ndarray
    reprojection_px: np.ndarray
    fps: float
    fps_input: float
    body: Body
    init_frame: int = 0
    timings_ms: dict = field(default_factory=dict)
    config: dict = field(default_factory=dict)
    partial: bool = False
    restarted: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.pose)

    def estimated(self) -> SequenceResult:
        """The frames the estimator estimated, from `init_frame` on (the frames before repeat the first
        pose and would dilute every mean). -> SequenceResult of len(self) - init_frame frames"""
        s = self.init_frame
        if s == 0:
            return self
        arrays = {f.name: getattr(self, f.name)[s:] for f in fields(self)
                  if isinstance(getattr(self, f.name), np.ndarray)}
        return replace(self, **arrays, init_frame=0)

    def summary(self) -> dict[str, float]:
        """Counts and rates for display."""
        return {
            "frames": len(self), "partial": self.partial, "failed_frames": int(self.failed.sum()),
            "restarts": 0 if self.restarted is None else int(np.sum(self.restarted)),
            "coasted_frames": int(self.coasted.sum()),
            "estimate_fps": self.fps, "residual_force_mean": _finite_mean(self.residual_force),
            "reprojection_px": _finite_mean(self.reprojection_px),
        }

    def save(self, path: str | Path) -> None:
        """Write the result npz."""
        fields = {
            "format": np.array(RESULT_FORMAT), "version": np.array(RESULT_VERSION),
            "joints": self.joints, "keypoints3d": self.keypoints3d, "pose": self.pose,
            "target_pose": self.target_pose, "qpos": self.qpos, "failed": self.failed, "coasted": self.coasted,
            "residual_force": self.residual_force, "visible": self.visible, "reprojection_px": self.reprojection_px,
            "fps": np.array(self.fps), "fps_input": np.array(self.fps_input), "init_frame": np.array(self.init_frame),
            "timings_ms": np.array(json.dumps(self.timings_ms)), "config": np.array(json.dumps(self.config)),
            "height": np.array(self.body.height), "mass": np.array(self.body.mass),
            "partial": np.array(self.partial),
        }
        if self.restarted is not None:
            fields["restarted"] = np.asarray(self.restarted, bool)
        if self.body.segment_scale is not None:
            fields["segment_scale"] = self.body.segment_scale
        if self.body.joint_offsets is not None:
            fields["joint_offsets"] = self.body.joint_offsets
        from embodied_pose.atomic_io import write_npz_atomic

        write_npz_atomic(path, fields)  # whole or not at all: an interrupt never leaves half a result


def _finite_mean(values: np.ndarray) -> float:
    """Mean of the finite values, NaN (and no warning) when there is none."""
    finite = np.asarray(values, float)[np.isfinite(values)]
    return float(finite.mean()) if finite.size else float("nan")


def load_result(path: str | Path) -> SequenceResult:
    """Read a result npz written by `SequenceResult.save`. Raises MotionError naming file and field."""
    d = read_npz(path, "result npz", written_by="`embodied-pose estimate` or `run`")
    if str(d.get("format", "")) != RESULT_FORMAT:
        found = str(d.get("format", "missing"))
        raise MotionError(f"{path}: not an embodied-pose result (field 'format' is {found!r})")
    version = (int(d["version"]) if "version" in d and d["version"].size == 1 and d["version"].dtype.kind in "iuf"
               else RESULT_VERSION)
    if version > RESULT_VERSION:
        raise MotionError(f"{path}: result version {version} was written by a newer embodied-pose (this one reads "
                          f"version {RESULT_VERSION}); update embodied-pose")
    names = ("joints", "keypoints3d", "pose", "target_pose", "qpos", "failed", "coasted", "residual_force",
             "visible", "reprojection_px", "fps", "fps_input")
    for key in names:
        if key not in d:
            raise MotionError(f"{path}: field {key!r} is missing (a result of another embodied-pose version, or "
                              "not a whole result)")
    T = len(d["pose"]) if d["pose"].ndim else -1
    shapes = {"joints": (T, 24, 3), "keypoints3d": (T, 12, 3), "pose": (T, 75), "target_pose": (T, 75),
              "failed": (T,), "coasted": (T,), "residual_force": (T,), "visible": (T,), "reprojection_px": (T,)}
    for key, shape in shapes.items():
        if d[key].shape != shape:
            raise MotionError(f"{path}: field {key!r} has shape {d[key].shape}, expected {shape}")
    for key in ("joints", "keypoints3d", "pose", "target_pose", "residual_force", "reprojection_px"):
        if d[key].dtype.kind not in "iuf":
            raise MotionError(f"{path}: field {key!r} must be numbers, got dtype {d[key].dtype}")
    if d["qpos"].ndim != 2 or len(d["qpos"]) != T:
        raise MotionError(f"{path}: field 'qpos' has shape {d['qpos'].shape}, expected ({T}, nq)")
    fps = float(d["fps"]) if d["fps"].shape == () and d["fps"].dtype.kind in "iuf" else float("nan")
    fps_input = scalar_field(d, "fps_input", path)
    if not fps_input > 0:
        raise MotionError(f"{path}: field 'fps_input' must be positive, got {fps_input:g}")
    init_frame = int(scalar_field(d, "init_frame", path)) if "init_frame" in d else 0
    if not 0 <= init_frame < max(T, 1):
        raise MotionError(f"{path}: field 'init_frame' is {init_frame}, outside the {T} frames")
    return SequenceResult(
        **{k: d[k] for k in names[:10]}, fps=fps, fps_input=fps_input,
        body=body_from_npz(d, path), init_frame=init_frame,
        timings_ms=_json_field(d, "timings_ms", path), config=_json_field(d, "config", path),
        partial=bool(d["partial"].any()) if "partial" in d else False,
        restarted=d["restarted"].astype(bool) if "restarted" in d and d["restarted"].shape == (T,) else None,
    )


def _json_field(d: dict, key: str, path: str | Path) -> dict:
    """A JSON object stored as a 0-d string array (empty when absent). Raises MotionError naming the field."""
    if key not in d:
        return {}
    try:
        value = json.loads(str(d[key].item() if d[key].shape == () else d[key]))
    except (ValueError, TypeError):
        raise MotionError(f"{path}: field {key!r} is not JSON") from None
    if not isinstance(value, dict):
        raise MotionError(f"{path}: field {key!r} must be a JSON object, got {type(value).__name__}")
    return value
