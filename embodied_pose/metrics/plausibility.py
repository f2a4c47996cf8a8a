"""Physical plausibility of an estimate without ground truth: per-frame series and their sequence metrics.

What a video run can measure about its own estimate (no motion capture to compare with): floor and
scene penetration, limbs passing through each other, joint acceleration, foot contact and foot skating,
the residual root force and the lost-balance flags (SR). Every quantity is the one `evaluate` computes,
with the same definitions, the same names (`METRIC_UNITS`) and the same surface sampling, so a run's
``metrics.json`` and an evaluation against ground truth agree on them.

`plausibility_series` gives one (T,) array per quantity (names and units in `SERIES_UNITS`):

- ``time_s``: frame time, t / fps_input;
- ``ground_pen_mm``, ``scene_pen_mm``: the deepest penetration of any body surface point into the floor
  (z < 0) or into the scene's primitives (floor excluded) at that frame, 0 without penetration;
- ``limb_overlap_mm``: the deepest overlap of a left and a right limb capsule at that frame
  (`embodied_pose.metrics.self_penetration.limb_overlap`), 0 where no pair overlaps;
- ``left_foot_contact``, ``right_foot_contact``: the foot touches the floor, i.e. its ankle or foot joint
  is below that joint's contact height (the rest height + 3 cm, `contact_heights`), the test
  `foot_skating` uses; a foot on top of furniture does not count;
- ``foot_skate_mm``: the mean horizontal motion from frame t - 1 to t of the foot joints in contact at
  both frames (`foot_skating`, its pair (t - 1, t) placed at frame t; NaN at frame 0 and where no foot
  joint is in contact);
- ``accel``: the mean joint acceleration ||x_{t+1} - 2 x_t + x_{t-1}|| (`acceleration`; NaN at the first
  and last frame);
- ``residual_force``: the residual root force as a fraction of body weight (NaN for a result estimated
  without physics, which has none);
- ``failed``: balance lost (the simulation restarted); ``coasted``: too few keypoints, the body coasted.

Frames whose joints or pose are not finite are NaN (False for the flags) in the body series and count in
``frames_skipped``.

`plausibility_metrics` gives the sequence figures: the ground-truth-free subset of `evaluate`
(`GROUND_TRUTH_FREE`) plus the few that only a run reports (`PLAUSIBILITY_UNITS` has every name's unit).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from embodied_pose.metrics.common import MM_PER_M, finite_mean
from embodied_pose.metrics.evaluate import METRIC_DESCRIPTIONS, METRIC_UNITS, evaluate
from embodied_pose.metrics.penetration import PENETRATION_THRESHOLD, scene_penetration_sdf
from embodied_pose.metrics.physics import success_rate
from embodied_pose.metrics.self_penetration import LIMB_OVERLAP_TOLERANCE
from embodied_pose.metrics.smoothness import FOOT_JOINTS, acceleration, contact_heights, foot_skating
from embodied_pose.metrics.surface_frames import surface_frames
from embodied_pose.result import SequenceResult
from embodied_pose.scene.primitives import Scene

__all__ = [
    "GROUND_TRUTH_FREE", "PLAUSIBILITY_DESCRIPTIONS", "PLAUSIBILITY_UNITS", "SERIES_UNITS", "PlausibilityError",
    "plausibility_metrics", "plausibility_series",
]

#: the metrics of `evaluate` that need no ground truth, in table order
GROUND_TRUTH_FREE: tuple[str, ...] = (
    "SR", "SR_frames", "accel", "ground_pen_freq", "ground_pen_mm", "ground_pen_mm_penetrating", "scene_pen_freq",
    "scene_pen_mm", "scene_pen_mm_penetrating", "limb_overlap_freq", "limb_overlap_mm", "foot_skate_mm",
    "residual_force", "residual_force_max", "frames", "frames_skipped",
)

#: metrics only a run reports (not in METRIC_UNITS) -> unit
_EXTRA_UNITS: dict[str, str] = {
    "failures": "count",
    "ground_pen_max_mm": "mm",
    "scene_pen_max_mm": "mm",
    "limb_overlap_max_mm": "mm",
    "foot_contact_frac": "fraction",
    "coasted_frames": "count",
}

_ORDER: tuple[str, ...] = (
    "SR", "SR_frames", "failures", "accel", "ground_pen_freq", "ground_pen_mm", "ground_pen_mm_penetrating",
    "ground_pen_max_mm", "scene_pen_freq", "scene_pen_mm", "scene_pen_mm_penetrating", "scene_pen_max_mm",
    "limb_overlap_freq", "limb_overlap_mm", "limb_overlap_max_mm", "foot_contact_frac", "foot_skate_mm",
    "residual_force", "residual_force_max", "frames", "frames_skipped", "coasted_frames",
)

#: every name `plausibility_metrics` returns -> unit, in table order
PLAUSIBILITY_UNITS: dict[str, str] = {name: METRIC_UNITS.get(name) or _EXTRA_UNITS[name] for name in _ORDER}

#: every name `plausibility_metrics` returns -> one-line definition
PLAUSIBILITY_DESCRIPTIONS: dict[str, str] = {
    **{name: METRIC_DESCRIPTIONS[name] for name in GROUND_TRUTH_FREE},
    "failures": "separate lost-balance episodes (runs of failed frames)",
    "ground_pen_max_mm": "deepest floor penetration of any frame",
    "scene_pen_max_mm": "deepest scene penetration (floor excluded) of any frame",
    "limb_overlap_max_mm": "deepest overlap of a left and a right limb capsule of any frame",
    "foot_contact_frac": "fraction of evaluated frames with at least one foot on the floor",
    "coasted_frames": "frames with too few keypoints (the body coasted), initialisation frames included",
}

#: every key of `plausibility_series` -> unit ("bool" for flags)
SERIES_UNITS: dict[str, str] = {
    "time_s": "s",
    "ground_pen_mm": "mm",
    "scene_pen_mm": "mm",
    "limb_overlap_mm": "mm",
    "left_foot_contact": "bool",
    "right_foot_contact": "bool",
    "foot_skate_mm": "mm/frame",
    "accel": "mm/frame^2",
    "residual_force": "body weight",
    "failed": "bool",
    "coasted": "bool",
}

#: FOOT_JOINTS columns of each foot: (ankle, foot)
_LEFT_COLUMNS = (FOOT_JOINTS.index(7), FOOT_JOINTS.index(10))
_RIGHT_COLUMNS = (FOOT_JOINTS.index(8), FOOT_JOINTS.index(11))


class PlausibilityError(ValueError):
    """A SequenceResult whose arrays do not fit together (the message names the field and its shape)."""


def _checked(result: SequenceResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate the arrays used here. -> joints (T, 24, 3), pose (T, 75), valid (T,) bool"""
    joints = np.asarray(result.joints, dtype=float)
    if joints.ndim != 3 or joints.shape[1:] != (24, 3):
        raise PlausibilityError(f"result field 'joints' must be (T, 24, 3), got {joints.shape}")
    T = len(joints)
    if T == 0:
        raise PlausibilityError("result has no frames (field 'joints' is empty)")
    pose = np.asarray(result.pose, dtype=float)
    if pose.shape != (T, 75):
        raise PlausibilityError(f"result field 'pose' must be (T, 75) = ({T}, 75), got {pose.shape}")
    for name in ("failed", "coasted", "residual_force"):
        shape = np.shape(getattr(result, name))
        if shape != (T,):
            raise PlausibilityError(f"result field {name!r} must be (T,) = ({T},), got {shape}")
    fps = float(result.fps_input)
    if not (np.isfinite(fps) and fps > 0):
        raise PlausibilityError(f"result field 'fps_input' must be a positive number, got {result.fps_input}")
    valid = np.all(np.isfinite(joints), axis=(1, 2)) & np.all(np.isfinite(pose), axis=1)
    return joints, pose, valid


def _has_physics(result: SequenceResult) -> bool:
    """Whether the result comes from the simulated body (the kinematic-only baseline has no residual force)."""
    physics = result.config.get("physics") if isinstance(result.config, dict) else None
    if physics is not None:
        return bool(physics)
    return np.ndim(result.qpos) == 2 and np.shape(result.qpos)[1] > 0


def _residual_force(result: SequenceResult) -> np.ndarray | None:
    """(T,) fractions of body weight, or None without physics."""
    return np.asarray(result.residual_force, dtype=float) if _has_physics(result) else None


def plausibility_series(
    result: SequenceResult,
    scene: Scene,
    *,
    n_surface_per_capsule: int = 64,
) -> dict[str, np.ndarray]:
    """Per-frame plausibility series of one estimate (module docstring; keys and units in SERIES_UNITS).

    result: the estimate, T frames; scene: the room it was estimated in (its SDF without the floor gives
    the scene penetration); n_surface_per_capsule: surface sampling density (as `evaluate`).
    -> {name: (T,) array}: float series (NaN where undefined) and bool flags
    Raises PlausibilityError when the result's arrays do not fit together.
    """
    joints, pose, valid = _checked(result)
    T = len(joints)
    joints_nan = np.where(valid[:, None, None], joints, np.nan)

    ground = np.full(T, np.nan)
    scene_depth = np.full(T, np.nan)
    limbs = np.full(T, np.nan)
    if valid.any():  # a block of frames at a time, as `evaluate`
        frames = surface_frames(result.body, pose[valid], scene_sdf=scene_penetration_sdf(scene),
                                n_surface_per_capsule=n_surface_per_capsule)
        ground[valid] = frames.ground * MM_PER_M
        scene_depth[valid] = frames.scene * MM_PER_M
        limbs[valid] = frames.limbs * MM_PER_M

    heights = contact_heights(result.body)
    with np.errstate(invalid="ignore"):
        down = joints_nan[:, list(FOOT_JOINTS), 2] < heights  # (T, 4), the contact test of foot_skating
    skate = np.full(T, np.nan)
    accel = np.full(T, np.nan)
    if T > 1:
        skate[1:] = foot_skating(joints_nan, result.fps_input, heights).per_frame
    if T > 2:
        accel[1:-1] = acceleration(joints_nan).per_frame
    force = _residual_force(result)
    return {
        "time_s": np.arange(T) / float(result.fps_input),
        "ground_pen_mm": ground,
        "scene_pen_mm": scene_depth,
        "limb_overlap_mm": limbs,
        "left_foot_contact": down[:, list(_LEFT_COLUMNS)].any(axis=1),
        "right_foot_contact": down[:, list(_RIGHT_COLUMNS)].any(axis=1),
        "foot_skate_mm": skate,
        "accel": accel,
        "residual_force": np.full(T, np.nan) if force is None else force.copy(),
        "failed": np.asarray(result.failed, dtype=bool).copy(),
        "coasted": np.asarray(result.coasted, dtype=bool).copy(),
    }


def plausibility_metrics(
    result: SequenceResult,
    scene: Scene,
    *,
    series: dict[str, np.ndarray] | None = None,
    penetration_threshold: float = PENETRATION_THRESHOLD,
    n_surface_per_capsule: int = 64,
    limb_overlap_tolerance: float = LIMB_OVERLAP_TOLERANCE,
) -> dict[str, float]:
    """Sequence metrics that need no ground truth (names and units in PLAUSIBILITY_UNITS).

    result: the estimate; scene: its room; series: `plausibility_series(result, scene)` when already
    computed (the max depths and contact fraction come from it); penetration_threshold: metres, for the
    penetration frequencies; n_surface_per_capsule: surface sampling density; limb_overlap_tolerance:
    metres, for limb_overlap_freq.
    The GROUND_TRUTH_FREE entries are `evaluate`'s own values; residual forces are NaN without physics.
    -> dict[str, float] in PLAUSIBILITY_UNITS order
    Raises PlausibilityError when the result's arrays do not fit together or no frame is finite.
    """
    joints, pose, valid = _checked(result)
    if not valid.any():
        n_joints = int(np.all(np.isfinite(joints), axis=(1, 2)).sum())
        n_pose = int(np.all(np.isfinite(pose), axis=1).sum())
        raise PlausibilityError(f"result has no frame to evaluate: field 'joints' is finite in {n_joints} of "
                                f"{len(joints)} frames, 'pose' in {n_pose}, both in 0")
    if series is None:
        series = plausibility_series(result, scene, n_surface_per_capsule=n_surface_per_capsule)
    full = evaluate(joints, None, fps=float(result.fps_input), body=result.body, pred_pose=pose, scene_sdf=scene,
                    failed=np.asarray(result.failed, dtype=bool), residual_force=_residual_force(result),
                    penetration_threshold=penetration_threshold, n_surface_per_capsule=n_surface_per_capsule,
                    limb_overlap_tolerance=limb_overlap_tolerance)
    contact = (series["left_foot_contact"] | series["right_foot_contact"])[valid]
    extra: dict[str, Any] = {
        "failures": success_rate(result.failed)["failures"],
        "ground_pen_max_mm": _finite_max(series["ground_pen_mm"]),
        "scene_pen_max_mm": _finite_max(series["scene_pen_mm"]),
        "limb_overlap_max_mm": _finite_max(series["limb_overlap_mm"]),
        "foot_contact_frac": finite_mean(contact) if contact.size else float("nan"),
        "coasted_frames": float(np.count_nonzero(result.coasted)),
    }
    return {name: float(full[name]) if name in full else float(extra[name]) for name in PLAUSIBILITY_UNITS}


def _finite_max(values: np.ndarray) -> float:
    """Largest finite entry; NaN when there is none. values (T,) -> float"""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else float("nan")
