"""Body proportions from the observations: the segment scales of a person of known height, read from the 2D
keypoints of the first seconds against a first estimate made with the anthropometric body.

For each bone the keypoints see (upper arm, forearm, thigh as mid-hip to knee, shank, shoulder width, trunk
as mid-hip to neck) and each frame where both ends are seen, the observed image length is compared with the
image length of the same bone in the first estimate (its 3D keypoints projected by the known camera): their
ratio is that bone's scale if the estimate's bone direction and depth are right. A depth error scales every
bone alike, so only the ratios between bones are kept; the given height fixes the size (the scales are
normalised so the standing height is the given one). Per bone: the median ratio over the frames, weighted
by the predicted image length (a bone seen end-on says little), both sides pooled, clipped to `max_change`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from embodied_pose.body.keypoints import keypoints_present
from embodied_pose.body.skeleton import NUM_JOINTS, Body
from embodied_pose.camera import Camera

#: bone -> (keypoint pairs (ep12 indices), joints whose offsets it scales)
BONES: dict[str, tuple[tuple[tuple[int, int], ...], tuple[int, ...]]] = {
    "upper_arm": (((1, 3), (2, 4)), (18, 19)),
    "forearm": (((3, 5), (4, 6)), (20, 21, 22, 23)),
    "thigh": (((7, 8), (7, 9)), (4, 5)),
    "shank": (((8, 10), (9, 11)), (7, 8)),
    "shoulders": (((1, 2),), (13, 14, 16, 17)),
    "trunk": (((7, 0),), (3, 6, 9, 12)),
}


@dataclass(frozen=True)
class ProportionConfig:
    """min_frames: frames with a bone seen before its scale is trusted (else 1); max_change: largest relative
    change from the anthropometric length; min_length_px: shorter predicted projections are not used."""

    min_frames: int = 10
    max_change: float = 0.2
    min_length_px: float = 8.0


@dataclass(frozen=True)
class ProportionEstimate:
    """segment_scale (24,) for `Body`; bones: bone -> (scale before normalisation, frames used)."""

    segment_scale: np.ndarray
    bones: dict[str, tuple[float, int]]

    def body(self, height: float, mass: float | None = None) -> Body:
        """The body of the given height with these proportions, its standing height kept at `height`."""
        return Body(height, mass, segment_scale=self.segment_scale)


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    c = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(c, 0.5 * c[-1])])


def standing_height_scale(body: Body, scale: np.ndarray) -> float:
    """Height of the head joint over the ankles of `body` with `scale`, relative to the body without it."""
    scaled = Body(body.height, body.mass, segment_scale=scale)
    return float((scaled.rest_joints[15, 2] - scaled.rest_joints[[7, 8], 2].mean())
                 / (body.rest_joints[15, 2] - body.rest_joints[[7, 8], 2].mean()))


def estimate_proportions(keypoints: np.ndarray, camera: Camera, estimated_keypoints3d: np.ndarray, height: float,
                         config: ProportionConfig | None = None) -> ProportionEstimate:
    """Segment scales from observed keypoints (T, 12, 3) and a first estimate's 3D keypoints (T, 12, 3) made with
    the anthropometric body of `height`, seen by `camera`. -> ProportionEstimate"""
    cfg = config or ProportionConfig()
    kp = np.asarray(keypoints, dtype=float)
    est = np.asarray(estimated_keypoints3d, dtype=float)
    if kp.shape != est.shape or kp.ndim != 3 or kp.shape[1:] != (12, 3):
        raise ValueError(f"keypoints {kp.shape} and estimated keypoints {est.shape} must both be (T, 12, 3)")
    seen = keypoints_present(kp) & np.isfinite(est).all(axis=-1)
    predicted, _ = camera.project(est)
    scale = np.ones(NUM_JOINTS)
    bones: dict[str, tuple[float, int]] = {}
    for name, (pairs, _joints) in BONES.items():
        ratios, weights = [], []
        for a, b in pairs:
            ok = seen[:, a] & seen[:, b]
            obs = np.linalg.norm(kp[ok, a, :2] - kp[ok, b, :2], axis=-1)
            pred = np.linalg.norm(predicted[ok, a] - predicted[ok, b], axis=-1)
            use = np.isfinite(pred) & (pred >= cfg.min_length_px)
            ratios.append(obs[use] / pred[use])
            weights.append(pred[use])
        r, w = np.concatenate(ratios), np.concatenate(weights)
        value = _weighted_median(r, w) if len(r) >= cfg.min_frames else float("nan")
        bones[name] = (value, int(len(r)))
    measured = np.array([v for v, _ in bones.values()])
    known = np.isfinite(measured)
    if not known.any():
        return ProportionEstimate(scale, bones)
    common = float(np.exp(np.mean(np.log(measured[known]))))  # a depth error scales every bone alike
    for (_pairs, joints), value in zip(BONES.values(), measured, strict=True):
        if np.isfinite(value):
            scale[list(joints)] = np.clip(value / common, 1.0 - cfg.max_change, 1.0 + cfg.max_change)
    body = Body(height)
    scale[1:] /= standing_height_scale(body, scale)  # the given height stays the standing height
    return ProportionEstimate(scale, bones)
