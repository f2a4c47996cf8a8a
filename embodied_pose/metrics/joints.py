"""Joint position errors: MPJPE (root-aligned), PA-MPJPE (similarity Procrustes), A-MPJPE (global).

All inputs are metres, (T, J, 3) (any leading shape works; J joints); results are millimetres as a
`PerFrame` (per-frame errors (T,) and their mean). Each error is the mean over the J joints of the
Euclidean distance, the root joint included (it contributes 0 after root alignment). A frame with
any non-finite value gets NaN and is left out of the mean.

Roots: the pelvis (index 0) for the 24 SMPL joints, mid-hip (index 7) for the 12 observation
keypoints.
"""

from __future__ import annotations

import numpy as np

from embodied_pose.metrics.common import MM_PER_M, PerFrame, check_pair, frame_is_finite, per_frame

ROOT_JOINT = 0  #: pelvis, in the 24 SMPL joints
ROOT_KEYPOINT = 7  #: mid_hip, in the 12 observation keypoints


def _joint_error(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Mean joint distance in mm. (..., J, 3) x2 -> (...)"""
    return np.linalg.norm(pred - gt, axis=-1).mean(axis=-1) * MM_PER_M


def mpjpe(pred: np.ndarray, gt: np.ndarray, root: int | None = ROOT_JOINT) -> PerFrame:
    """Mean per-joint position error after moving both skeletons' `root` joint to the origin.

    pred, gt: (T, J, 3) metres; root: joint index (ROOT_JOINT = 0 for the 24 joints,
    ROOT_KEYPOINT = 7 for the 12 keypoints) or None for no alignment. -> PerFrame (T,), mm
    """
    p, g = check_pair(pred, gt)
    if root is not None:
        p = p - p[..., root : root + 1, :]
        g = g - g[..., root : root + 1, :]
    return per_frame(_joint_error(p, g))


def a_mpjpe(pred: np.ndarray, gt: np.ndarray) -> PerFrame:
    """Absolute (global) MPJPE: no alignment at all, the paper's A-MPJPE.

    pred, gt: (T, J, 3) metres -> PerFrame (T,), mm
    """
    return mpjpe(pred, gt, root=None)


def procrustes_align(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame similarity transform of `pred` onto `gt` (Umeyama 1991): the scale s, proper rotation
    R (det +1: a reflection is never chosen) and translation t minimising sum_j ||s R p_j + t - g_j||^2.

    pred, gt: (T, J, 3) -> aligned pred (T, J, 3); frames with non-finite values come back NaN.
    A frame whose pred points all coincide gets s = 0 (every point on the gt centroid).
    """
    p, g = check_pair(pred, gt)
    out = np.full(p.shape, np.nan)
    ok = frame_is_finite(p) & frame_is_finite(g)
    if not ok.any():
        return out
    X, Y = p[ok], g[ok]  # (F, J, 3)
    mu_x = X.mean(axis=-2, keepdims=True)
    mu_y = Y.mean(axis=-2, keepdims=True)
    Xc, Yc = X - mu_x, Y - mu_y
    n = X.shape[-2]
    var_x = np.einsum("fjc,fjc->f", Xc, Xc) / n
    cov = np.einsum("fji,fjk->fik", Yc, Xc) / n  # Sigma_yx
    U, D, Vt = np.linalg.svd(cov)
    sign = np.where(np.linalg.det(U) * np.linalg.det(Vt) < 0.0, -1.0, 1.0)
    S = np.ones(D.shape)
    S[:, 2] = sign
    R = U @ (S[:, :, None] * Vt)
    scale = np.divide((D * S).sum(axis=-1), var_x, out=np.zeros_like(var_x), where=var_x > 0.0)
    out[ok] = scale[:, None, None] * np.einsum("fjk,fik->fji", Xc, R) + mu_y
    return out


def pa_mpjpe(pred: np.ndarray, gt: np.ndarray) -> PerFrame:
    """MPJPE after per-frame similarity Procrustes alignment of pred onto gt (`procrustes_align`).
    A frame where pred equals gt exactly scores exactly 0 (its alignment is the identity).

    pred, gt: (T, J, 3) metres -> PerFrame (T,), mm
    """
    p, g = check_pair(pred, gt)
    err = _joint_error(procrustes_align(p, g), g)
    identical = np.all(p == g, axis=(-2, -1))
    return per_frame(np.where(identical, 0.0, err))
