"""Input that loads but cannot be right: flagged in one line each, with the frames it concerns.

Keypoints far outside the image (a detector's or a converter's garbage, or pixels of another resolution) and
non-finite coordinates with a confidence become missing points, and say so; a start pose inside the furniture
or under the floor is reported. Each function returns the warnings (a list of lines), which the commands print
and write to their JSON.
"""

from __future__ import annotations

import numpy as np

from embodied_pose.body.kinematics import forward_kinematics
from embodied_pose.body.skeleton import JOINT_NAMES, Body
from embodied_pose.export.axes import frame_ranges
from embodied_pose.observe.keypoint_file import KeypointSequence
from embodied_pose.scene import Scene

__all__ = ["MAX_REPROJECTION_FRACTION", "MAX_ROOT_SPEED", "OUTSIDE_MARGIN", "START_PENETRATION_M", "fit_warnings",
           "keypoint_warnings", "motion_warnings", "start_pose_penetration"]

#: an estimate whose median reprojection error exceeds this fraction of the image diagonal does not fit its
#: keypoints: the camera is wrong (looks away, another room's calibration) or the keypoints are another image's
MAX_REPROJECTION_FRACTION = 0.04
#: faster than a sprinter (m/s): a root moving so fast between frames is a unit, axis or file error
MAX_ROOT_SPEED = 12.0
#: a clip whose root travels further than this (m) is not a capture in one room
MAX_ROOT_TRAVEL = 200.0

#: a keypoint further outside the image than this fraction of the image's size is not an observation
OUTSIDE_MARGIN = 0.5
#: a start pose whose joints are deeper than this inside furniture or under the floor is reported (m)
START_PENETRATION_M = 0.05


def keypoint_warnings(seq: KeypointSequence, width: int, height: int, source: str) -> tuple[np.ndarray, list[str]]:
    """The sequence's 12 keypoints with the unusable ones made missing, and what they were.

    Points read with NaN or infinite pixels but a confidence are missing already (`KeypointSequence`
    records them); finite points more than OUTSIDE_MARGIN of the image size outside it become missing here.
    -> (keypoints (T, 12, 3), warnings: one line per kind of problem, naming the file, the count and the frames)
    """
    kp = seq.ep12()
    warnings = []
    if seq.non_finite_points:
        frames = np.zeros(len(seq), bool)
        frames[[t for t, _ in seq.non_finite_points]] = True
        warnings.append(f"{source}: {len(seq.non_finite_points)} keypoints in {int(frames.sum())} frames have NaN or "
                        f"infinite pixels but a confidence; left out as missing (frames {frame_ranges(frames)})")
    xy = kp[..., :2]
    mx, my = OUTSIDE_MARGIN * width, OUTSIDE_MARGIN * height
    with np.errstate(invalid="ignore"):  # missing points are NaN: never far
        far = (xy[..., 0] < -mx) | (xy[..., 0] > width + mx) | (xy[..., 1] < -my) | (xy[..., 1] > height + my)
    if far.any():
        frames = far.any(axis=1)
        warnings.append(f"{source}: {int(far.sum())} keypoints in {int(frames.sum())} frames lie far outside the "
                        f"{width}x{height} image (beyond {OUTSIDE_MARGIN:.0%} of its size); left out as missing "
                        f"(frames {frame_ranges(frames)})")
        kp[far] = [np.nan, np.nan, 0.0]
    return kp, warnings


def start_pose_penetration(body: Body, pose: np.ndarray, scene: Scene) -> str | None:
    """How deep the start pose's body (its capsules, sampled along their axes) is inside furniture or under the
    floor, when deeper than START_PENETRATION_M. pose: (75,) -> e.g. "12 cm inside box 'desk' (L_knee's
    segment)", or None."""
    from embodied_pose.scene.sdf import primitive_sdf

    kin = forward_kinematics(body, np.asarray(pose, float))
    a, b, radius = body.capsules  # (24, 3), (24, 3), (24,) in each body's frame
    s = np.linspace(0.0, 1.0, 5)[:, None, None]
    local = a[None] + s * (b - a)[None]  # (5, 24, 3)
    points = kin.joints[None] + np.einsum("jab,sjb->sja", kin.rotations, local)  # (5, 24, 3) world
    worst = None
    if scene.floor:
        depth = radius[None] - points[..., 2]  # (5, 24)
        j = int(np.argmax(depth.max(axis=0)))
        if depth[:, j].max() > START_PENETRATION_M:
            worst = (float(depth[:, j].max()), f"under the floor ({JOINT_NAMES[j]}'s segment)")
    for k, prim in enumerate(scene.primitives):
        depth = radius[None] - primitive_sdf(prim, points)
        j = int(np.argmax(depth.max(axis=0)))
        d = float(depth[:, j].max())
        if d > START_PENETRATION_M and (worst is None or d > worst[0]):
            name = f"{prim.kind} {prim.name!r}" if prim.name else f"{prim.kind} {k}"
            worst = (d, f"inside {name} ({JOINT_NAMES[j]}'s segment)")
    if worst is None:
        return None
    return f"{100 * worst[0]:.0f} cm {worst[1]}; the simulation will push the body out"


def motion_warnings(joints: np.ndarray, fps: float, source: str) -> list[str]:
    """A retargeted motion that cannot be a person in a room: a root faster than MAX_ROOT_SPEED between frames,
    or travelling further than MAX_ROOT_TRAVEL in all. joints: (T, 24, 3) metres -> warnings (lines)"""
    root = np.asarray(joints, float)[:, 0]
    warnings = []
    if len(root) > 1:
        speed = np.linalg.norm(np.diff(root, axis=0), axis=1) * fps  # (T-1,) m/s
        fast = speed > MAX_ROOT_SPEED
        if fast.any():
            warnings.append(f"{source}: the root moves faster than {MAX_ROOT_SPEED:g} m/s in {int(fast.sum())} frames "
                            f"(up to {speed.max():.3g} m/s; frames {frame_ranges(np.r_[False, fast])}): a wrong unit, "
                            "axis or jump in the file?")
        travel = float(np.sum(speed) / fps)
        if travel > MAX_ROOT_TRAVEL:
            warnings.append(f"{source}: the root travels {travel / 1000:.3g} km in {len(root) / fps:.1f} s, not a "
                            "capture in one room (check --unit)")
    return warnings


def fit_warnings(reprojection_px: np.ndarray, coasted: np.ndarray, width: int, height: int) -> list[str]:
    """An estimate that does not fit its keypoints: median reprojection error (over the steered frames) above
    MAX_REPROJECTION_FRACTION of the image diagonal. reprojection_px, coasted: (T,) -> warnings (lines)"""
    err = np.asarray(reprojection_px, float)[~np.asarray(coasted, bool)]
    err = err[np.isfinite(err)]
    if err.size == 0:
        return []
    median, diagonal = float(np.median(err)), float(np.hypot(width, height))
    if median <= MAX_REPROJECTION_FRACTION * diagonal:
        return []
    return [f"the estimate does not fit the keypoints (median reprojection error {median:.0f} px, "
            f"{median / diagonal:.0%} of the image diagonal): check the camera (one that looks away from the "
            "person, or another room's calibration) and that the keypoints are for its image size"]
