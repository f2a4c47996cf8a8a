"""Automatic initialisation: the first pose from the 2D keypoints, the camera and the body.

Search over the heading (the body's yaw about z): for each of `n_headings` headings a neutral standing
pose (arms hanging) is placed and turned by MPG descent steps with its joints held, on the torso and leg
keypoints only (the depth then comes from the apparent size of an upright body, and from the lowest ankle
standing on its support; arms swinging or held out for balance would buy their spread with depth), then
its joints are refined with the root held near that place, on the first usable frame (at least
`min_visible` keypoints). Holding the root keeps detector noise from buying a wrong depth with limbs
folded towards or away from the camera.
The candidate with the lowest reprojection loss whose body stays out of the furniture wins.
Because the 2D keypoints carry left/right labels, front and back views are told apart.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from embodied_pose.body.keypoints import KEYPOINT_NAMES, MISSING_CONFIDENCE, keypoints_present
from embodied_pose.body.rotations import axis_angle_to_matrix, heading_angle
from embodied_pose.body.skeleton import Body, neutral_pose
from embodied_pose.camera import Camera
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.placement import scene_clearance
from embodied_pose.mpg import MPGConfig, MultiStepProjectionGradient
from embodied_pose.pose_prior import PosePrior
from embodied_pose.scene.primitives import Scene

#: the elbows and wrists (ep12 indices): a walker's arms swing, or spread out for balance, where the neutral
#: body's hang, so a placement that fitted them would buy their spread with a wrong depth
ARM_KEYPOINTS = tuple(KEYPOINT_NAMES.index(f"{side}_{joint}") for side in "RL" for joint in ("elbow", "wrist"))


class InitialisationError(ValueError):
    """No frame has enough visible keypoints to initialise from."""


@dataclass(frozen=True)
class InitConfig:
    """Numbers of the automatic initialisation."""

    n_headings: int = 12
    refine_steps: int = 40
    stay_weight: float = 3e-3  # MPG stay prior of the joints around the placed neutral pose (stage 2)
    place_stay_weight: float = 1.0  # joints all but frozen while the neutral body is placed (stage 1)
    refine_shift: float = 0.15  # m: how far stage 2 may move the root from where stage 1 placed it
    min_visible: int = 8
    clearance: float = -0.02  # m: candidates deeper than this in furniture are rejected
    place_without_arms: bool = True  # stage 1 ignores elbows and wrists (the neutral body's arms hang)


@dataclass
class InitResult:
    """pose (75) at frame `frame`; loss and mean reprojection error (px) of the chosen candidate;
    its final heading (rad); losses of every heading tried; clearance from furniture (m)."""

    pose: np.ndarray
    frame: int
    loss: float
    reprojection_px: float
    heading: float
    losses: np.ndarray
    clearance: float


def first_usable_frame(keypoints: np.ndarray, min_visible: int, min_confidence: float = MISSING_CONFIDENCE) -> int:
    """Index of the first frame with at least `min_visible` visible keypoints. keypoints (T, 12, 3)"""
    vis = keypoints_present(keypoints, min_confidence)
    good = np.flatnonzero(vis.sum(axis=-1) >= min_visible)
    if not len(good):
        raise InitialisationError(f"no frame has {min_visible} or more visible keypoints to initialise from")
    return int(good[0])


def auto_initialise(
    keypoints: np.ndarray, camera: Camera, body: Body, scene: Scene | None = None, *, fps: float = 30.0,
    config: InitConfig | None = None, mpg_config: MPGConfig | None = None, support_height=None,
    pose_prior: PosePrior | None = None, keypoint_format: str = "ep12",
) -> InitResult:
    """Fit the first pose. keypoints (T, 12, 3) of the sequence (only the first usable frame is
    fitted); pose_prior: a learned joint-rotation prior for the refinement (stage 2); keypoint_format: the
    detector format the keypoints came from. -> InitResult (the
    estimator starts at `frame`)"""
    cfg = config or InitConfig()
    kp = np.asarray(keypoints, dtype=float)
    # the first frame where the person is seen well enough (a video may start before they enter)
    frame = first_usable_frame(kp, cfg.min_visible)
    # stage 1: the neutral standing body (joints held) is placed and turned: depth from its apparent size;
    # stage 2: the joints are refined with the root translation held within `refine_shift` of stage 1, so
    # that folding limbs in depth cannot buy a wrong depth from detector noise
    base = mpg_config or MPGConfig()
    place = MultiStepProjectionGradient(
        body, camera, replace(base, steps=cfg.refine_steps, stay_weight=cfg.place_stay_weight, stance_sigma=0.0,
                              unobserved_stay_weight=cfg.place_stay_weight, stay_weight_root=1e-6,
                              max_root_speed=1e4, translation_prior=1e-8, tolerance=1e-5),
        support_height=support_height, keypoint_format=keypoint_format,
    )
    refine = MultiStepProjectionGradient(
        body, camera, replace(base, steps=cfg.refine_steps, stay_weight=cfg.stay_weight, stance_sigma=0.0,
                              stay_weight_root=1e-6,
                              max_root_speed=cfg.refine_shift * fps, translation_prior=1e-8, tolerance=1e-5),
        support_height=support_height, pose_prior=pose_prior, keypoint_format=keypoint_format,
    )
    headings = np.linspace(-np.pi, np.pi, cfg.n_headings, endpoint=False)
    placing = kp[frame].copy()
    if cfg.place_without_arms:
        placing[list(ARM_KEYPOINTS), 2] = 0.0
    candidates = []
    for heading in headings:
        placed = place.increment(neutral_pose(body, heading), placing, fps)
        candidates.append(refine.increment(placed.pose, kp[frame], fps))
    losses = np.array([c.loss_end for c in candidates])
    clearances = np.array([scene_clearance(Motion(c.pose[None], fps, body), scene) if scene is not None
                           else np.inf for c in candidates])
    order = np.argsort(losses)
    clear = order[clearances[order] >= cfg.clearance]  # the best fit that stays out of the furniture
    i = int(clear[0] if len(clear) else order[0])
    c = candidates[i]
    return InitResult(pose=c.pose, frame=frame, loss=float(c.loss_end), reprojection_px=c.reprojection_px,
                      heading=float(heading_angle(axis_angle_to_matrix(c.pose[3:6]))), losses=losses,
                      clearance=float(clearances[i]))
