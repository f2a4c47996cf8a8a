"""Motion smoothness and foot contact: acceleration, acceleration error, foot skating.

Acceleration is in the paper's unit, millimetres per frame^2: the second difference
``x_{t+1} - 2 x_t + x_{t-1}`` needs no frame rate. ``per_second=True`` multiplies by fps^2 to give
mm/s^2. A second difference touching a non-finite frame is NaN and left out of the mean (gaps are
never bridged).

Foot skating (definition used here): the foot joints are L/R ankle (7, 8) and L/R foot (10, 11).
Joint j is *in contact* at frame t when its height z is below its contact height h_j. For every
pair of consecutive frames (t, t+1) in which joint j is in contact at both, the skate is the
horizontal (xy) displacement ``||xy_j(t+1) - xy_j(t)||``. `foot_skating` reports the mean skate over
all such (joint, frame pair) contacts in mm per frame (NaN when there is no contact: the skate is
then undefined, not zero; the count of contacts comes with it). Default contact heights are each
joint's height when standing flat in the rest pose plus a 3 cm margin (`contact_heights`); for the
default 1.75 m body that is 9.8 cm for the ankles and 6.9 cm for the feet.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from embodied_pose.body.skeleton import Body
from embodied_pose.metrics.common import MM_PER_M, PerFrame, as_joint_sequence, check_pair, per_frame

FOOT_JOINTS: tuple[int, ...] = (7, 8, 10, 11)  #: L_ankle, R_ankle, L_foot, R_foot
CONTACT_MARGIN = 0.03  #: metres above the rest height that still count as contact


def second_difference(x: np.ndarray) -> np.ndarray:
    """x_{t+1} - 2 x_t + x_{t-1} along axis 0. x (T, ...) -> (T - 2, ...)"""
    x = np.asarray(x, dtype=float)
    return x[2:] - 2.0 * x[1:-1] + x[:-2]


def _rate_scale(fps: float | None, per_second: bool, power: int) -> float:
    if not per_second:
        return 1.0
    if fps is None or not np.isfinite(fps) or fps <= 0:
        raise ValueError(f"per_second needs a positive fps, got {fps}")
    return float(fps) ** power


def acceleration(joints: np.ndarray, fps: float | None = None, *, per_second: bool = False) -> PerFrame:
    """Mean joint acceleration magnitude ||x_{t+1} - 2 x_t + x_{t-1}||, averaged over joints.

    joints: (T, J, 3) metres; fps only for per_second. -> PerFrame with per_frame (T - 2,) (entry i
    belongs to frame i + 1), in mm/frame^2 (mm/s^2 when per_second).
    """
    x = as_joint_sequence(joints, "joints")
    acc = np.linalg.norm(second_difference(x), axis=-1).mean(axis=-1)
    return per_frame(acc * MM_PER_M * _rate_scale(fps, per_second, 2))


def acceleration_error(
    pred: np.ndarray, gt: np.ndarray, fps: float | None = None, *, per_second: bool = False
) -> PerFrame:
    """Mean norm of the difference of the second differences of pred and gt, averaged over joints.

    pred, gt: (T, J, 3) metres -> PerFrame (T - 2,), mm/frame^2 (mm/s^2 when per_second)
    """
    p, g = check_pair(pred, gt)
    err = np.linalg.norm(second_difference(p) - second_difference(g), axis=-1).mean(axis=-1)
    return per_frame(err * MM_PER_M * _rate_scale(fps, per_second, 2))


def contact_heights(body: Body | None = None, margin: float = CONTACT_MARGIN) -> np.ndarray:
    """Contact height of each foot joint: its rest height above the floor plus `margin`.

    body: the shape (default Body(), 1.75 m). -> (4,) metres for FOOT_JOINTS
    """
    body = Body() if body is None else body
    return body.rest_joints[list(FOOT_JOINTS), 2] + float(margin)


class FootSkate(NamedTuple):
    """per_frame (T - 1,): mean skate over the joints in contact across (t, t+1), NaN where none;
    mean: mean over all (joint, frame pair) contacts (NaN when none); contacts: their number."""

    per_frame: np.ndarray
    mean: float
    contacts: int


def foot_skating(
    joints: np.ndarray,
    fps: float | None = None,
    contact_height: float | np.ndarray | None = None,
    *,
    per_second: bool = False,
) -> FootSkate:
    """Horizontal sliding of the foot joints while they touch the floor (module docstring).

    joints: (T, 24, 3) metres, z up, floor z = 0; contact_height: scalar or (4,) per FOOT_JOINTS
    (default `contact_heights()`); fps only for per_second (mm/s instead of mm/frame).
    -> FootSkate, mm per frame (mean NaN and contacts 0 when no foot joint is in contact)
    """
    x = as_joint_sequence(joints, "joints")
    if x.ndim != 3:
        raise ValueError(f"joints must be (T, 24, 3), got {x.shape}")
    h = contact_heights() if contact_height is None else np.broadcast_to(np.asarray(contact_height, float), (4,))
    feet = x[:, list(FOOT_JOINTS), :]  # (T, 4, 3)
    with np.errstate(invalid="ignore"):
        down = feet[..., 2] < h  # NaN compares False
    both = down[1:] & down[:-1]  # (T - 1, 4)
    slide = np.linalg.norm(feet[1:, :, :2] - feet[:-1, :, :2], axis=-1)
    both &= np.isfinite(slide)
    slide = np.where(both, slide, 0.0) * MM_PER_M * _rate_scale(fps, per_second, 1)
    n = both.sum(axis=-1)
    frame = np.divide(slide.sum(axis=-1), n, out=np.full(n.shape, np.nan), where=n > 0)
    total = int(both.sum())
    mean = float(slide.sum() / total) if total else float("nan")  # no contact: undefined, not zero
    return FootSkate(frame, mean, total)
