"""Evaluation metrics of the paper's tables (positions in metres in, millimetres out).

Modules, one concept each: `joints` (MPJPE, PA-MPJPE, A-MPJPE), `smoothness` (acceleration,
acceleration error, foot skating), `distance` (exact capsule distances, one-way chamfer/ACD),
`penetration` (floor and scene penetration), `self_penetration` (a left and a right limb capsule
overlapping), `physics` (lost balance, success rate, residual forces), `evaluate` (one flat dict per
sequence, units, text table), `surface_frames` (the per-frame surface figures, a block of frames at a time).
"""

from embodied_pose.metrics.common import MM_PER_M, PerFrame
from embodied_pose.metrics.distance import capsule_distance, chamfer_one_way, point_segment_distance, surface_distance
from embodied_pose.metrics.evaluate import (
    METRIC_DESCRIPTIONS,
    METRIC_UNITS,
    EvaluationError,
    evaluate,
    format_table,
)
from embodied_pose.metrics.joints import ROOT_JOINT, ROOT_KEYPOINT, a_mpjpe, mpjpe, pa_mpjpe, procrustes_align
from embodied_pose.metrics.penetration import (
    PENETRATION_THRESHOLD,
    floor_distance,
    penetration,
    penetration_depth,
    penetration_summary,
    scene_penetration_sdf,
)
from embodied_pose.metrics.physics import (
    LOST_BALANCE_DISTANCE,
    lost_balance,
    residual_force_stats,
    success_rate,
)
from embodied_pose.metrics.self_penetration import (
    LIMB_OVERLAP_TOLERANCE,
    limb_overlap,
    limb_pair_overlap,
    overlap_summary,
    segment_distance,
    self_penetration,
)
from embodied_pose.metrics.smoothness import (
    CONTACT_MARGIN,
    FOOT_JOINTS,
    FootSkate,
    acceleration,
    acceleration_error,
    contact_heights,
    foot_skating,
    second_difference,
)

__all__ = [
    "CONTACT_MARGIN", "FOOT_JOINTS", "LIMB_OVERLAP_TOLERANCE", "LOST_BALANCE_DISTANCE", "METRIC_DESCRIPTIONS",
    "METRIC_UNITS", "MM_PER_M", "PENETRATION_THRESHOLD", "ROOT_JOINT", "ROOT_KEYPOINT", "EvaluationError",
    "FootSkate", "PerFrame", "a_mpjpe", "acceleration", "acceleration_error", "capsule_distance", "chamfer_one_way",
    "contact_heights", "evaluate", "floor_distance", "foot_skating", "format_table", "limb_overlap",
    "limb_pair_overlap", "lost_balance", "mpjpe", "overlap_summary", "pa_mpjpe", "penetration", "penetration_depth",
    "penetration_summary", "point_segment_distance", "procrustes_align", "residual_force_stats",
    "scene_penetration_sdf", "second_difference", "segment_distance", "self_penetration", "success_rate",
    "surface_distance",
]
