"""Physical success: lost balance, success rate, residual forces.

Success (the paper's SR): the humanoid *loses balance* at a frame when the mean distance between
the simulated joints and the kinematic target exceeds 0.3 m (`lost_balance`); the estimator then
recovers. A sequence succeeds when no frame failed. The paper's SR is the fraction of successful
sequences, i.e. the mean of the per-sequence flag over a data set; the per-frame fraction of
non-failed frames is reported alongside.
"""

from __future__ import annotations

import numpy as np

from embodied_pose.metrics.common import check_pair

LOST_BALANCE_DISTANCE = 0.3  #: metres, mean joint distance sim <-> target that counts as a fall


def lost_balance(
    sim_joints: np.ndarray, target_joints: np.ndarray, threshold: float = LOST_BALANCE_DISTANCE
) -> np.ndarray:
    """Frames where the simulated body has lost balance: mean joint distance > threshold.

    sim_joints, target_joints: (T, J, 3) metres -> (T,) bool (a non-finite frame counts as failed)
    """
    s, t = check_pair(sim_joints, target_joints)
    dist = np.linalg.norm(s - t, axis=-1).mean(axis=-1)
    return ~(dist <= threshold)


def success_rate(failed: np.ndarray) -> dict[str, float]:
    """Frame-level and sequence-level success of one sequence.

    failed: (T,) bool, True where the estimate lost balance.
    -> dict: frame_success (fraction of non-failed frames), sequence_success (1.0 if no frame
    failed else 0.0), failures (number of separate failure episodes, i.e. rising edges),
    frames (T); NaN successes for T = 0
    """
    f = np.asarray(failed, dtype=bool).reshape(-1)
    if f.size == 0:
        return {"frame_success": float("nan"), "sequence_success": float("nan"), "failures": 0.0, "frames": 0.0}
    episodes = int(f[0]) + int(np.count_nonzero(f[1:] & ~f[:-1]))
    return {
        "frame_success": float(1.0 - f.mean()),
        "sequence_success": float(not f.any()),
        "failures": float(episodes),
        "frames": float(f.size),
    }


def residual_force_stats(residual_force: np.ndarray, body_weight: float | None = None) -> dict[str, float]:
    """Size of the residual (non-physical) root force over a sequence, as a fraction of body weight.

    residual_force: (T,) magnitudes or (T, 3) force vectors (norm taken), already as fractions of
    the body weight, or in newtons when body_weight (m g, newtons) is given. Non-finite frames are
    left out. -> dict: mean, max (fractions of body weight; NaN when no finite frame)
    """
    f = np.asarray(residual_force, dtype=float)
    if f.ndim == 2 and f.shape[1] == 3:
        f = np.linalg.norm(f, axis=-1)
    elif f.ndim != 1:
        raise ValueError(f"residual_force must be (T,) or (T, 3), got {f.shape}")
    if body_weight is not None:
        if not body_weight > 0:
            raise ValueError(f"body_weight must be positive, got {body_weight}")
        f = f / float(body_weight)
    f = np.abs(f[np.isfinite(f)])
    if f.size == 0:
        return {"mean": float("nan"), "max": float("nan")}
    return {"mean": float(f.mean()), "max": float(f.max())}
