"""One sequence's evaluation as a flat dict of the paper's metrics, their units, and a text table.

`evaluate` computes every metric of the paper's tables for one sequence (names in `METRIC_UNITS`,
units there too). Unavailable metrics (no pose for the surface, no scene, no failure flags, no
residual forces, no scene point cloud) are NaN, so every dict has the same keys. Frames where the
prediction or the ground truth (or pred_pose) is not finite are skipped everywhere and counted in
``frames_skipped``; second differences and frame pairs that touch a skipped frame are dropped.
Errors are computed on every evaluated frame, including frames flagged as failed. A sequence with no
frame to evaluate is an `EvaluationError` (its figures would cover nothing, and SR would read 1).
The surface metrics (penetration, limb overlap, ACD) are computed a block of frames at a time
(`embodied_pose.metrics.surface_frames`), so memory stays flat in the number of frames and in the scene's size.

To aggregate over a data set, average the per-sequence dicts (weighted by ``frames`` for the
per-frame metrics); the mean of ``SR`` over sequences is the paper's success rate.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from embodied_pose.body.kinematics import keypoints_from_joints
from embodied_pose.body.skeleton import Body
from embodied_pose.metrics.distance import chamfer_one_way
from embodied_pose.metrics.joints import ROOT_JOINT, ROOT_KEYPOINT, a_mpjpe, mpjpe, pa_mpjpe
from embodied_pose.metrics.penetration import PENETRATION_THRESHOLD, penetration_summary, scene_penetration_sdf
from embodied_pose.metrics.physics import residual_force_stats, success_rate
from embodied_pose.metrics.self_penetration import LIMB_OVERLAP_TOLERANCE, overlap_summary
from embodied_pose.metrics.smoothness import acceleration, acceleration_error, contact_heights, foot_skating
from embodied_pose.metrics.surface_frames import surface_frames

#: metric name -> unit, in table order
METRIC_UNITS: dict[str, str] = {
    "SR": "fraction",
    "SR_frames": "fraction",
    "MPJPE": "mm",
    "PA-MPJPE": "mm",
    "A-MPJPE": "mm",
    "MPJPE-24": "mm",
    "PA-MPJPE-24": "mm",
    "A-MPJPE-24": "mm",
    "accel": "mm/frame^2",
    "accel_err": "mm/frame^2",
    "ground_pen_freq": "fraction",
    "ground_pen_mm": "mm",
    "ground_pen_mm_penetrating": "mm",
    "scene_pen_freq": "fraction",
    "scene_pen_mm": "mm",
    "scene_pen_mm_penetrating": "mm",
    "limb_overlap_freq": "fraction",
    "limb_overlap_mm": "mm",
    "ACD": "mm",
    "foot_skate_mm": "mm/frame",
    "residual_force": "body weight",
    "residual_force_max": "body weight",
    "frames": "count",
    "frames_skipped": "count",
}

#: metric name -> one-line definition
METRIC_DESCRIPTIONS: dict[str, str] = {
    "SR": "1 if the estimate never lost balance in the sequence, else 0 (mean over sequences = paper's SR)",
    "SR_frames": "fraction of frames that did not fail",
    "MPJPE": "12 keypoints, mid-hip aligned",
    "PA-MPJPE": "12 keypoints, per-frame similarity Procrustes",
    "A-MPJPE": "12 keypoints, global (no alignment)",
    "MPJPE-24": "24 joints, pelvis aligned",
    "PA-MPJPE-24": "24 joints, per-frame similarity Procrustes",
    "A-MPJPE-24": "24 joints, global (no alignment)",
    "accel": "mean ||x[t+1] - 2 x[t] + x[t-1]|| of the predicted 24 joints",
    "accel_err": "mean norm of the difference of second differences, pred vs gt, 24 joints",
    "ground_pen_freq": "fraction of frames whose deepest floor penetration exceeds the threshold (100 mm)",
    "ground_pen_mm": "mean over frames of the deepest floor penetration (0 without)",
    "ground_pen_mm_penetrating": "mean deepest floor penetration over the frames counted in ground_pen_freq",
    "scene_pen_freq": "fraction of frames whose deepest scene penetration (floor excluded) exceeds the threshold",
    "scene_pen_mm": "mean over frames of the deepest scene penetration (0 without)",
    "scene_pen_mm_penetrating": "mean deepest scene penetration over the frames counted in scene_pen_freq",
    "limb_overlap_freq": "fraction of frames whose deepest overlap of a left and a right limb capsule exceeds the "
                         "tolerance (LIMB_OVERLAP_TOLERANCE, 50 mm: the truth's own reaches 47 mm)",
    "limb_overlap_mm": "mean over frames of the deepest overlap of a left and a right limb capsule (0 without; the "
                       "thighs' capsules (nearly) touch at rest, so the truth's is a few mm too)",
    "ACD": "one-way average distance from the scene point cloud to the predicted body surface",
    "foot_skate_mm": "mean horizontal motion of ankle/foot joints in contact at t and t+1",
    "residual_force": "mean residual root force, fraction of body weight",
    "residual_force_max": "largest residual root force, fraction of body weight",
    "frames": "frames evaluated",
    "frames_skipped": "frames left out (non-finite prediction or ground truth)",
}

_NAN = float("nan")


class EvaluationError(ValueError):
    """Nothing to evaluate: no frame where the prediction (and the ground truth, and pred_pose) is finite. The
    message is one line naming the array(s) and how many of their frames are finite."""


def _nothing_to_evaluate(pred: np.ndarray, gt: np.ndarray | None, pose: np.ndarray | None) -> str:
    """The one-line message of an EvaluationError for arrays that have no finite frame in common."""
    T = len(pred)
    if T == 0:
        return "nothing to evaluate: pred_joints has no frames"
    finite = {"pred_joints": int(np.all(np.isfinite(pred), axis=(1, 2)).sum())}
    if gt is not None:
        finite["gt_joints"] = int(np.all(np.isfinite(gt), axis=(1, 2)).sum())
    if pose is not None:
        finite["pred_pose"] = int(np.all(np.isfinite(pose), axis=1).sum())
    empty = [name for name, n in finite.items() if n == 0]
    if empty:
        names = " and ".join(empty)
        return f"nothing to evaluate: {names} {'is' if len(empty) == 1 else 'are'} finite in 0 of {T} frames"
    counts = ", ".join(f"{name} in {n}" for name, n in finite.items())
    return f"nothing to evaluate: no frame where {' and '.join(finite)} are all finite ({counts} of {T} frames)"


def _resolve_scene_sdf(scene_sdf: Any) -> Callable[[np.ndarray], np.ndarray] | None:
    """A callable SDF without the floor for the penetration depths: the callable itself, or a Scene through the
    scene package (`scene_penetration_sdf`: clipped at 0, which changes no depth and skips far primitives)."""
    if scene_sdf is None or callable(scene_sdf):
        return scene_sdf
    return scene_penetration_sdf(scene_sdf)


def evaluate(
    pred_joints: np.ndarray,
    gt_joints: np.ndarray | None,
    *,
    fps: float,
    body: Body,
    pred_pose: np.ndarray | None = None,
    scene_sdf: Any = None,
    failed: np.ndarray | None = None,
    residual_force: np.ndarray | None = None,
    scene_points: np.ndarray | None = None,
    penetration_threshold: float = PENETRATION_THRESHOLD,
    contact_height: float | np.ndarray | None = None,
    n_surface_per_capsule: int = 64,
    limb_overlap_tolerance: float = LIMB_OVERLAP_TOLERANCE,
) -> dict[str, float]:
    """All metrics of one sequence as one flat dict (names and units in METRIC_UNITS).

    pred_joints, gt_joints: (T, 24, 3) metres, world frame, z up, floor z = 0 (gt_joints None: only the
    metrics that need no ground truth, the others NaN); fps: frames per
    second (kept for per-second variants; the reported units are per frame); body: the predicted
    body (surface capsules, contact heights); pred_pose: (T, 75) the predicted poses, needed for the
    surface metrics (penetration, limb overlap, ACD); scene_sdf: the scene's SDF *without* the floor, a callable
    points (..., 3) -> (...) metres, or a `Scene` (evaluated with `scene_sdf_without_floor`);
    failed: (T,) bool lost-balance flags; residual_force: (T,) (or (T, 3)) residual root force as a
    fraction of body weight; scene_points: (P, 3) or (T, P, 3) scene point cloud for ACD;
    penetration_threshold: metres; contact_height: foot contact heights (default: the body's rest
    foot heights + 3 cm); n_surface_per_capsule: surface sampling density; limb_overlap_tolerance:
    metres, deeper left-right limb capsule overlaps count in limb_overlap_freq (`self_penetration`).
    -> dict[str, float]
    Raises ValueError for arrays of the wrong shape, and EvaluationError (a ValueError) when no frame is finite
    in all of pred_joints, gt_joints and pred_pose (the metrics would cover 0 frames: SR 1 of nothing).
    """
    pred = np.asarray(pred_joints, dtype=float)
    has_gt = gt_joints is not None
    gt = np.asarray(gt_joints, dtype=float) if has_gt else pred
    wrong = [name for name, a in (("pred_joints", pred), ("gt_joints", gt)) if a.ndim != 3 or a.shape[1:] != (24, 3)]
    if wrong or pred.shape != gt.shape:
        if wrong:
            why = " and ".join(wrong) + (" is" if len(wrong) == 1 else " are") + " not (T, 24, 3)"
        else:
            why = f"different numbers of frames, {pred.shape[0]} and {gt.shape[0]}"
        raise ValueError(
            f"pred_joints and gt_joints must both be (T, 24, 3), got pred_joints {pred.shape} and gt_joints "
            f"{gt.shape}: {why}"
        )
    T = pred.shape[0]
    valid = np.all(np.isfinite(pred), axis=(1, 2)) & np.all(np.isfinite(gt), axis=(1, 2))
    pose = None
    if pred_pose is not None:
        pose = np.asarray(pred_pose, dtype=float)
        if pose.shape != (T, 75):
            raise ValueError(f"pred_pose must be (T, 75) = ({T}, 75), got {pose.shape}")
        valid &= np.all(np.isfinite(pose), axis=1)
    if not valid.any():
        raise EvaluationError(_nothing_to_evaluate(pred, gt if has_gt else None, pose))
    out: dict[str, float] = dict.fromkeys(METRIC_UNITS, _NAN)
    out["frames"] = float(valid.sum())
    out["frames_skipped"] = float(T - valid.sum())

    if has_gt:  # joint errors on the evaluated frames
        p, g = pred[valid], gt[valid]
        kp_p, kp_g = keypoints_from_joints(p), keypoints_from_joints(g)
        out["MPJPE"] = mpjpe(kp_p, kp_g, root=ROOT_KEYPOINT).mean
        out["PA-MPJPE"] = pa_mpjpe(kp_p, kp_g).mean
        out["A-MPJPE"] = a_mpjpe(kp_p, kp_g).mean
        out["MPJPE-24"] = mpjpe(p, g, root=ROOT_JOINT).mean
        out["PA-MPJPE-24"] = pa_mpjpe(p, g).mean
        out["A-MPJPE-24"] = a_mpjpe(p, g).mean

    # smoothness and contact on the full timeline with skipped frames as NaN (no bridging)
    pred_nan = np.where(valid[:, None, None], pred, np.nan)
    gt_nan = np.where(valid[:, None, None], gt, np.nan)
    out["accel"] = acceleration(pred_nan).mean
    if has_gt:
        out["accel_err"] = acceleration_error(pred_nan, gt_nan).mean
    if contact_height is None:
        contact_height = contact_heights(body)
    skate = foot_skating(pred_nan, fps, contact_height)
    out["foot_skate_mm"] = skate.mean if T > 1 else _NAN

    # surface metrics need the pose; computed a block of frames at a time (`surface_frames`)
    if pose is not None:
        cloud = None
        if scene_points is not None:
            cloud = np.asarray(scene_points, dtype=float)
            if cloud.ndim not in (2, 3) or cloud.shape[-1] != 3:
                raise ValueError(f"scene_points must be (P, 3) or (T, P, 3), got {cloud.shape}")
            if cloud.ndim == 3:
                if cloud.shape[0] != T:
                    raise ValueError(f"scene_points (T, P, 3) must have T = {T}, got {cloud.shape}")
                cloud = cloud[valid]
        frames = surface_frames(body, pose[valid], scene_sdf=_resolve_scene_sdf(scene_sdf),
                                n_surface_per_capsule=n_surface_per_capsule)
        ground = penetration_summary(frames.ground, penetration_threshold)
        out["ground_pen_freq"] = ground["frequency"]
        out["ground_pen_mm"] = ground["mean_depth_mm"]
        out["ground_pen_mm_penetrating"] = ground["mean_depth_penetrating_mm"]
        limbs = overlap_summary(frames.limbs, limb_overlap_tolerance)
        out["limb_overlap_freq"] = limbs["frequency"]
        out["limb_overlap_mm"] = limbs["mean_depth_mm"]
        if frames.scene is not None:
            scene = penetration_summary(frames.scene, penetration_threshold)
            out["scene_pen_freq"] = scene["frequency"]
            out["scene_pen_mm"] = scene["mean_depth_mm"]
            out["scene_pen_mm_penetrating"] = scene["mean_depth_penetrating_mm"]
        if cloud is not None:
            out["ACD"] = chamfer_one_way(cloud, frames.capsules).mean

    if failed is not None:
        f = np.asarray(failed, dtype=bool)
        if f.shape != (T,):
            raise ValueError(f"failed must be (T,) = ({T},), got {f.shape}")
        sr = success_rate(f)
        out["SR"] = sr["sequence_success"]
        out["SR_frames"] = sr["frame_success"]
    if residual_force is not None:
        rf = residual_force_stats(residual_force)
        out["residual_force"] = rf["mean"]
        out["residual_force_max"] = rf["max"]
    return out


def format_metric_value(value: Any, unit: str) -> str:
    """A metric as text: counts whole, fractions and body weights to 3 decimals, other values below 1
    to 2 decimals, the rest to 1; NaN or None as "-"; non-numbers as str(). -> str"""
    if value is None:
        return "-"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(v):
        return "-"
    if unit == "count":
        return f"{v:.0f}"
    if unit in ("fraction", "body weight"):
        return f"{v:.3f}"
    if v != 0.0 and abs(v) < 1.0:
        return f"{v:.2f}"
    return f"{v:.1f}"


def _format_value(name: str, value: Any) -> str:
    return format_metric_value(value, METRIC_UNITS.get(name, ""))


def format_table(
    metrics: Mapping[str, Any],
    columns: Sequence[str] | None = None,
    *,
    transpose: bool = False,
) -> str:
    """Plain-text table of one metrics dict, or of several side by side.

    metrics: one `evaluate` dict, or {row label (e.g. method): dict}; columns: the metrics to show
    (default: every metric present, in METRIC_UNITS order, then any others); transpose: metrics as
    rows and methods as columns. Headers carry the unit; NaN shows as "-". -> str (no trailing newline)
    """
    nested = bool(metrics) and all(isinstance(v, Mapping) for v in metrics.values())
    rows: dict[str, Mapping[str, Any]] = dict(metrics) if nested else {"": metrics}
    if columns is None:
        present: list[str] = []
        for row in rows.values():
            present.extend(k for k in row if k not in present)
        columns = [k for k in METRIC_UNITS if k in present] + [k for k in present if k not in METRIC_UNITS]
    columns = list(columns)
    labels = list(rows)
    cells = [[_format_value(c, rows[label].get(c)) for c in columns] for label in labels]

    def header(name: str) -> str:
        unit = METRIC_UNITS.get(name)
        return f"{name} [{unit}]" if unit and unit != "count" else name

    if transpose:
        head = ["metric"] + [label or "value" for label in labels]
        body = [[header(c)] + [cells[i][j] for i in range(len(labels))] for j, c in enumerate(columns)]
    else:
        head = ["method"] + [header(c) for c in columns]
        body = [[label] + cells[i] for i, label in enumerate(labels)]
    widths = [max(len(r[k]) for r in [head, *body]) for k in range(len(head))]

    def line(r: list[str]) -> str:
        return "  ".join([r[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(r[1:], widths[1:], strict=True)])

    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(head), sep] + [line(r) for r in body])
