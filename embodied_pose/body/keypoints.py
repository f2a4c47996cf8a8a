"""The 12 observation keypoints (the paper's set) and mappings from common 2D keypoint formats.

Order of the 12 ("ep12"): 0 neck, 1 R_shoulder, 2 L_shoulder, 3 R_elbow, 4 L_elbow, 5 R_wrist,
6 L_wrist, 7 mid_hip, 8 R_knee, 9 L_knee, 10 R_ankle, 11 L_ankle.
On our skeleton: neck = mean of the two SMPL shoulders, mid-hip = mean of pelvis and both hips.

Detector formats map onto the same 12 by averaging source points; a target is missing (confidence 0,
coordinates NaN) when any of its sources is missing, otherwise its confidence is the smallest of its
sources'. Note that COCO-17, BlazePose-33 and OpenPose "MidHip" have no pelvis point: their mid-hip is
the mean of the two hips, which lies a few centimetres below ours; Human3.6M-17 has the pelvis and
matches exactly.
"""

from __future__ import annotations

import numpy as np

KEYPOINT_NAMES: tuple[str, ...] = (
    "neck", "R_shoulder", "L_shoulder", "R_elbow", "L_elbow", "R_wrist", "L_wrist",
    "mid_hip", "R_knee", "L_knee", "R_ankle", "L_ankle",
)
NUM_KEYPOINTS = 12
MISSING_CONFIDENCE = 0.1  # below this a keypoint counts as missing

# Sources (SMPL joint indices) of each keypoint on our skeleton.
_SMPL_SOURCES: tuple[tuple[int, ...], ...] = (
    (16, 17), (17,), (16,), (19,), (18,), (21,), (20,), (0, 1, 2), (5,), (4,), (8,), (7,),
)


def _weights(sources: tuple[tuple[int, ...], ...], n_in: int) -> np.ndarray:
    W = np.zeros((len(sources), n_in))
    for k, src in enumerate(sources):
        W[k, list(src)] = 1.0 / len(src)
    return W


#: (12, 24) keypoints = KEYPOINT_WEIGHTS @ joints
KEYPOINT_WEIGHTS: np.ndarray = _weights(_SMPL_SOURCES, 24)
# formats whose mid-hip is the mean of the two hips (no pelvis point)
_HIPS_ONLY_FORMATS = ("coco17", "body25", "blazepose33")
_HIP_SOURCES = _SMPL_SOURCES[:7] + ((1, 2),) + _SMPL_SOURCES[8:]

#: source indices in each format for the 12 keypoints, in ep12 order
FORMAT_SOURCES: dict[str, tuple[tuple[int, ...], ...]] = {
    "ep12": tuple((k,) for k in range(NUM_KEYPOINTS)),
    # COCO-17: 5 L_shoulder 6 R_shoulder 7 L_elbow 8 R_elbow 9 L_wrist 10 R_wrist 11 L_hip 12 R_hip
    # 13 L_knee 14 R_knee 15 L_ankle 16 R_ankle
    "coco17": ((5, 6), (6,), (5,), (8,), (7,), (10,), (9,), (11, 12), (14,), (13,), (16,), (15,)),
    # OpenPose BODY_25: 2 RShoulder 3 RElbow 4 RWrist 5 LShoulder 6 LElbow 7 LWrist 8 MidHip
    # 10 RKnee 11 RAnkle 13 LKnee 14 LAnkle (its Neck, 1, is not used: we define neck from shoulders)
    "body25": ((2, 5), (2,), (5,), (3,), (6,), (4,), (7,), (8,), (10,), (13,), (11,), (14,)),
    # BlazePose-33: 11 left_shoulder 12 right_shoulder 13/14 elbows 15/16 wrists 23/24 hips
    # 25/26 knees 27/28 ankles
    "blazepose33": ((11, 12), (12,), (11,), (14,), (13,), (16,), (15,), (23, 24), (26,), (25,), (28,), (27,)),
    # Human3.6M-17: 0 pelvis 1 RHip 2 RKnee 3 RAnkle 4 LHip 5 LKnee 6 LAnkle 11 LShoulder 12 LElbow
    # 13 LWrist 14 RShoulder 15 RElbow 16 RWrist
    "h36m17": ((11, 14), (14,), (11,), (15,), (12,), (16,), (13,), (0, 1, 4), (2,), (5,), (3,), (6,)),
}
FORMAT_SIZES: dict[str, int] = {"ep12": 12, "coco17": 17, "body25": 25, "blazepose33": 33, "h36m17": 17}
FORMAT_ALIASES: dict[str, str] = {
    "coco": "coco17", "openpose": "body25", "body_25": "body25", "blazepose": "blazepose33",
    "mediapipe": "blazepose33", "h36m": "h36m17", "human36m": "h36m17",
}


class KeypointFormatError(ValueError):
    """Unknown keypoint format or an array that does not match it."""


def canonical_format(name: str) -> str:
    """Resolve a format name or alias to one of FORMAT_SOURCES' keys."""
    key = name.lower().strip()
    key = FORMAT_ALIASES.get(key, key)
    if key not in FORMAT_SOURCES:
        known = ", ".join(sorted(FORMAT_SOURCES) + sorted(FORMAT_ALIASES))
        raise KeypointFormatError(f"unknown keypoint format {name!r}; known formats: {known}")
    return key


def keypoints_present(keypoints: np.ndarray, min_confidence: float = MISSING_CONFIDENCE) -> np.ndarray:
    """Which keypoints are there: finite x, y and a confidence of at least `min_confidence` (a NaN
    confidence counts as missing). keypoints (..., 3) -> (...) bool"""
    kp = np.asarray(keypoints, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.isfinite(kp[..., 0]) & np.isfinite(kp[..., 1]) & (kp[..., 2] >= min_confidence)


def keypoint_weights(fmt: str = "ep12") -> np.ndarray:
    """The (12, 24) joint weights of the 12 keypoints as a detector of format `fmt` places them: the
    mid-hip of COCO-17, BODY_25 and BlazePose-33 is the mean of the two hips (a few cm below ours), the
    others use KEYPOINT_WEIGHTS. -> (12, 24)"""
    return _weights(_HIP_SOURCES, 24) if canonical_format(fmt) in _HIPS_ONLY_FORMATS else KEYPOINT_WEIGHTS


def to_ep12(keypoints: np.ndarray, fmt: str) -> np.ndarray:
    """Map detector keypoints with confidences onto the 12 observation keypoints.

    keypoints: (..., K, 3) as (x, y, confidence), or (..., K, 2) (confidence 1); NaN coordinates
    or confidence < 0.1 mean missing. -> (..., 12, 3); missing targets have NaN x, y and confidence 0.
    """
    fmt = canonical_format(fmt)
    kp = np.asarray(keypoints, dtype=float)
    n = FORMAT_SIZES[fmt]
    if kp.ndim < 2 or kp.shape[-2] != n or kp.shape[-1] not in (2, 3):
        raise KeypointFormatError(f"format {fmt} expects (..., {n}, 2 or 3) keypoints, got shape {kp.shape}")
    xy = kp[..., :2]
    conf = kp[..., 2] if kp.shape[-1] == 3 else np.ones(kp.shape[:-1])
    conf = np.where(np.isfinite(conf), conf, 0.0)
    present = np.all(np.isfinite(xy), axis=-1) & (conf >= MISSING_CONFIDENCE)
    out = np.empty(kp.shape[:-2] + (NUM_KEYPOINTS, 3))
    for k, src in enumerate(FORMAT_SOURCES[fmt]):
        idx = list(src)
        ok = np.all(present[..., idx], axis=-1)
        with np.errstate(invalid="ignore"):
            mean_xy = np.mean(xy[..., idx, :], axis=-2)
        out[..., k, :2] = np.where(ok[..., None], mean_xy, np.nan)
        out[..., k, 2] = np.where(ok, np.min(conf[..., idx], axis=-1), 0.0)
    return out
