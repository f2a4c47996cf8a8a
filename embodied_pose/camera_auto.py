"""`--camera auto`: a camera estimated from the person in the video, for videos without calibration.

Single-view metrology with the person as the ruler. The user gives the person's stature ``height``; the
person is taken to be an upright adult standing or walking on a flat floor. Each usable frame gives up to
four image points on the person's vertical axis, at the heights above the floor that the rest pose of
``Body(height)`` (the body model the estimator uses) gives them:

==========  ==============================================================  ========================
point       image point                                                     height (default Body)
==========  ==============================================================  ========================
floor       mean of the two ankles while both feet stand; the lower ankle   0.039 H (ankle joints)
            when one foot is lifted (whichever foot stands carries it)
knee        mean of the two knees (the standing leg's knee on one foot)     0.285 H
mid-hip     the ep12 mid-hip                                                0.540 H (0.525 H, the
                                                                            hip joints, for COCO-17,
                                                                            BlazePose-33, BODY_25)
neck        mean of the shoulders                                           0.810 H
==========  ==============================================================  ========================

A frame needs the neck, the mid-hip and the knees or the feet (a video whose feet leave the frame still
works, more weakly), and must look upright: trunk and standing leg nearly straight in the image, the arms
below the shoulders (raised arms lift the shoulder points), the trunk / leg and thigh / shank image ratios
within `ratio_range` of the body model's and within `self_ratio_tol` of the sequence's own upright frames
(a bend or squat seen from the front foreshortens them). Frames the fit then cannot explain are trimmed.

World frame of the result: floor z = 0, z up, camera centre ``(0, 0, h)``, camera heading (the optical
axis projected on the floor) +x, so the person stands at x > 0. The camera is a pinhole with square
pixels, the principal point at the image centre and no distortion. Its world -> camera rotation is

    R = Rz(-roll) @ Rx(pitch) @ R0,   R0 = rows (0, -1, 0), (0, 0, -1), (1, 0, 0)

(R0: a level camera looking along +x). Pitch > 0 looks down; roll > 0 turns the camera clockwise about its
optical axis as seen from behind it (the image x axis dips towards the floor, so the horizon appears
rotated counter-clockwise in the image). :func:`camera_attitude` reads height, pitch and roll back from
any z-up camera.

Model. In frame t the person's axis stands on the floor at ``P_t = (X_t, Y_t, 0)``; point m is at
``P_t + (z_m (1 + s) + e_m) e_z + l_m + d_m u_t``. The body is never known exactly, so its unknowns are
fitted with priors and marginalised in the reported uncertainty: s, the stature's relative error (2 % for a
height the user gave, 6 % for a default); e_m, each point's height error (the spread of body proportions
over the motion library's fitted bodies and a detector's keypoint definitions, `AutoCameraConfig.point_sigma`);
l_m, a posture's constant horizontal lean of each point from the mid-hip (5 cm); d_m, the walking offsets
along the walking direction u_t (over the CMU walks the hips are 6-12 cm ahead of the mid-ankle and the
knees 8 cm ahead of the hips; estimated in a second pass when the person walks). The two shoulders are a
horizontal segment of `SHOULDER_HALF_WIDTH` x 2 H (width unknown within 13 %) through the neck point, turned
with the body's facing direction psi_t: a person not squarely facing the camera shows it tilted and
shortened by the camera's pitch (`AutoCameraConfig.shoulder_line`, off by default: on the benchmark it
sharpened the pitch with a measured camera height but made the uncertainty too small without one; figures
in bench/RESULTS.md). The unknowns
(camera height h, pitch, roll, optionally log focal, the body unknowns; per frame log X_t, Y_t and, with
the shoulder line, psi_t) minimise

    sum_t,m rho(|pi(point_tm) - u_tm| / s_tm) + priors,   s_tm^2 = (sigma_px / c_tm)^2 + (eps L_t)^2

with rho the Cauchy loss (on each pixel coordinate), c_tm the keypoint confidence and L_t the person's
apparent size in pixels: the rest of the body model's error grows with the person's size in the image.

Solver: Levenberg-Marquardt on the robust cost by iteratively reweighted least squares, each frame's two
unknowns eliminated by the Schur complement, started from the best cells of a coarse (pitch, camera height)
grid with the roll of the body's image axis.

What the data determine. The camera height relative to the person follows from the person's apparent
size against where the feet are in the image; pitch comes from how the apparent size changes as the person
walks towards or away from the camera and from how the body's vertical converges across the image. A
person who stays at one distance (standing, idle, on one leg, walking across the image) leaves a family of
(height, pitch) pairs that fit equally well: a camera 1 m higher and 15-20 degrees more pitched looks the
same. Then the priors decide, and the result says so. A measured camera height (``camera_height``) removes
that family: the pitch follows. Priors:

* camera height: log-normal, median 1.5 m, sigma 0.5 in log (about 0.9-2.5 m at one sigma), typical of
  hand-held, tripod and shelf-mounted cameras; or the measured height within 5 cm;
* pitch: normal, 10 +- 20 degrees (level tripods to surveillance views);
* intrinsics: ``focal_px`` if given, else from ``fov_deg`` (horizontal field of view), else the prior
  `DEFAULT_FOV_DEG` = 60 degrees on the image's long side (cameras are specified on the sensor's long side;
  a portrait video's horizontal is its short side), fitted around it (log-normal, sigma 0.25 in log).

Uncertainty (`AutoCamera.std`): the Laplace approximation of the posterior with the body unknowns
marginalised, the data's information divided by the residuals' integrated autocorrelation time (a person
who holds one posture repeats the same error in every frame: N frames are worth N / tau) and by their excess
scatter, never below a delete-one-block jackknife over five stretches of the video (how much the answer
depends on which part it saw), and then scaled by `AutoCameraConfig.std_scale`, fitted on the motion
library's training clips so that the truth lies within 2 sigma in 90 % of them (what the model still leaves
out). bench/bench_camera_auto.py measures that coverage on held-out clips.
`AutoCamera.warnings` says, in one line each, when the estimate is weakly determined (1 sigma above 0.15 m
or 3 degrees: with why, such as the person staying at one distance or the feet out of view, and what to pass)
or the fit is poor.

Every refusal is an :class:`AutoCameraError` (a ``ValueError``) that says how many frames were usable and
why the others were rejected, or why the solution is degenerate (camera on or below the floor, person
behind the camera).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from embodied_pose.body.keypoints import KEYPOINT_WEIGHTS, MISSING_CONFIDENCE, keypoints_present
from embodied_pose.body.rotations import elementary_rotation
from embodied_pose.body.skeleton import Body
from embodied_pose.camera import Camera
from embodied_pose.json_output import json_ready
from embodied_pose.motion.resample import gaussian_smooth
from embodied_pose.observe.keypoint_file import KeypointSequence

ASSUMED_STATURE_SIGMA = 0.06
"""Relative uncertainty of a stature that is a default, not the person's own (adults: about 1.70 m +- 6 %)."""

DEFAULT_FOV_DEG = 60.0
"""Horizontal field of view (degrees) assumed when neither a focal length nor a field of view is given."""

#: model points, in this order
POINT_NAMES: tuple[str, ...] = ("mid_ankle", "mid_knee", "mid_hip", "neck")
_NECK, _MID_HIP, _KNEES, _ANKLES, _WRISTS, _SHOULDERS = 0, 7, (8, 9), (10, 11), (5, 6), (1, 2)  # ep12 (R, L)
#: formats whose mid-hip is the mean of the two hip joints only (no pelvis point)
_HIPS_ONLY_FORMATS = frozenset({"coco17", "blazepose33", "body25"})
#: world -> camera rotation of a level camera looking along +x (camera x = world -y, y = -z, z = +x)
_R_LEVEL = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
_N_OFFSETS = 3  # gait offsets of mid-ankle, mid-knee, neck (the mid-hip is the reference)


class AutoCameraError(ValueError):
    """The camera cannot be estimated from these keypoints; the message says why."""


@dataclass(frozen=True)
class AutoCameraConfig:
    """Every number of the estimate (see the module docstring).

    sigma_px: detector noise (px) at confidence 1; eps: body-model error as a fraction of the person's
    apparent size; loss_scale: scale of the Cauchy loss on the normalised residuals; min_frames: usable
    frames needed; min_size_px: smallest apparent size (neck to mid-ankle, px) of a usable frame;
    max_bend_deg: largest angle between the image directions mid-ankle -> mid-hip and mid-hip -> neck of a
    usable frame; ratio_range: accepted range of the image length ratio (neck - mid-hip) / (mid-hip -
    mid-ankle) relative to the body model's; use_knees: fit the mid-knee too; estimate_focal: fit the focal
    when it comes from the FOV prior; focal_prior_sigma: sigma of log focal around the prior then;
    height_prior: (median m, sigma of log) of the camera height, or None; gait_offsets: estimate the
    walking offsets (second pass); offset_sigma: their prior sigma (m); min_speed: slowest walk (m/s) that
    gets offsets; smooth_s: time scale (s) of the trajectory smoothing for the walking direction;
    max_iter: Levenberg-Marquardt iterations per fit; max_knee_bend_deg: largest image angle between the
    standing leg's shank and thigh of a usable frame; support_drop: an ankle lower than the other by this
    fraction of the person's image size along the body axis, for support_min_s or longer (a walker's swing
    lasts about 0.4 s), is the only foot on the floor; stature_sigma:
    relative uncertainty of a stature the user gave; point_sigma: uncertainty (m, for a 1.75 m person,
    scaled with the stature) of the heights of mid-ankle, mid-knee, mid-hip and neck: the spread of body
    proportions over the motion library's fitted bodies (0.3, 2.0, 2.6, 1.2 cm) combined with a detector's
    keypoint definitions (skin landmarks, not joint centres: 1.5, 2, 3.5, 2.5 cm; mediapipe's hips sit 3-5 cm
    below our hip joints on the Sports2D walker, bench/bench_detector_offsets.py); lean_sigma: uncertainty
    (m) of a posture's horizontal offsets of those points from the mid-hip; camera_height_sigma: uncertainty
    (m) of a measured camera height; poor_fit_scale: residual scale (1 = the noise model) above which the
    fit is called poor; self_ratio_tol: largest relative difference of a frame's trunk / leg and thigh /
    shank image ratios from the sequence's own upright frames (their 75th percentile); uncertain_height_m,
    uncertain_pitch_deg: 1-sigma above which the camera is called weakly determined; jackknife_blocks:
    contiguous stretches of the frames left out one at a time to see how much the answer depends on them
    (the reported uncertainty is the larger of that and the fit's own; 0 switches it off); jackknife_iter:
    iterations of each of those refits; shoulder_line: fit the line through the two shoulders as a
    horizontal segment of the body's shoulder width turned with the body (a per-frame facing direction): a
    person turned from the camera shows it tilted by the camera's pitch; shoulder_eps: its error (one
    shoulder higher than the other: 3.1 cm on average over the shipped CMU walk, 2.5 % of its size) as a
    fraction of the person's size; shoulder_width_sigma: relative
    uncertainty of the shoulder width (proportions, a detector's shoulder points, `SHOULDER_HALF_WIDTH`);
    pitch_prior: (mean, sigma) deg of the camera's pitch, typical of cameras filming a person (level tripods
    to surveillance views), or None; std_scale: factors on the reported uncertainty of the camera height and
    of the angles and focal, fitted on the motion library's training clips so that the truth lies within 2
    sigma in 90 % of them (what the model above leaves out: postures, a detector's other errors); measured
    2.36 and 1.38 with the focal given (`bench/bench_camera_auto.py --conditions LIB --split train`).
    """

    sigma_px: float = 2.0
    eps: float = 0.05
    loss_scale: float = 1.0
    min_frames: int = 10
    min_size_px: float = 20.0
    max_bend_deg: float = 45.0
    ratio_range: tuple[float, float] = (0.6, 1.6)
    use_knees: bool = True
    estimate_focal: bool = True
    focal_prior_sigma: float = 0.25
    height_prior: tuple[float, float] | None = (1.5, 0.5)
    pitch_prior: tuple[float, float] | None = (10.0, 20.0)
    std_scale: tuple[float, float] = (2.4, 1.4)
    gait_offsets: bool = True
    offset_sigma: float = 0.1
    min_speed: float = 0.3
    smooth_s: float = 0.3
    max_iter: int = 100
    max_knee_bend_deg: float = 50.0
    trim_factor: float = 3.0
    self_ratio_tol: float = 0.15
    shoulder_line: bool = False
    shoulder_eps: float = 0.03
    shoulder_width_sigma: float = 0.13
    jackknife_blocks: int = 5
    jackknife_iter: int = 30
    support_drop: float = 0.05
    support_min_s: float = 0.6
    stature_sigma: float = 0.02
    point_sigma: tuple[float, float, float, float] = (0.015, 0.03, 0.045, 0.028)
    lean_sigma: float = 0.05
    camera_height_sigma: float = 0.05
    poor_fit_scale: float = 2.5
    uncertain_height_m: float = 0.15
    uncertain_pitch_deg: float = 3.0


@dataclass(frozen=True)
class AutoCamera:
    """The estimated camera and its attitude over the floor.

    camera: the pinhole camera in the world frame of the module docstring (centre (0, 0, camera_height),
    heading +x); camera_height: metres above the floor; pitch_deg: positive = looking down; roll_deg:
    positive = clockwise about the optical axis seen from behind the camera; focal_px: focal length (px);
    frames_used: frames in the fit; residual_px: rms reprojection error of the fitted points (px);
    focal_source: "given", "fov", "prior" or "estimated"; std: 1-sigma uncertainties of the fit
    (camera_height m, pitch_deg, roll_deg, focal_px; 0 for a focal that was not fitted); rejected: frames
    left out before the fit, by reason (missing_keypoints, too_small, not_upright); gait_offsets: the
    fitted forward offsets (m) of mid_ankle, mid_knee, neck from the mid-hip along the walking direction;
    inlier_fraction: share of fitted points whose normalised residual is below 3; cues: what the fit rested
    on (frames whose floor point was both feet, one foot or no foot, the depth range the person covered,
    the residuals' autocorrelation time and scale, whether the camera height came from the data, the prior
    or a measurement); warnings: one line per reason not to trust it (weakly determined, poor fit).
    """

    camera: Camera
    camera_height: float
    pitch_deg: float
    roll_deg: float
    focal_px: float
    frames_used: int
    residual_px: float
    focal_source: str = "given"
    std: dict = field(default_factory=dict)
    rejected: dict = field(default_factory=dict)
    gait_offsets: dict = field(default_factory=dict)
    inlier_fraction: float = float("nan")
    cues: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """Plain numbers that strict JSON accepts (non-finite values as None); the camera as the project's
        camera JSON fields (K, R, t, width, height)."""
        cam = self.camera
        return json_ready({
            "camera": {"K": cam.K.tolist(), "R": cam.R.tolist(), "t": cam.t.tolist(), "width": cam.width,
                       "height": cam.height},
            "camera_height": float(self.camera_height), "pitch_deg": float(self.pitch_deg),
            "roll_deg": float(self.roll_deg), "focal_px": float(self.focal_px),
            "frames_used": int(self.frames_used), "residual_px": float(self.residual_px),
            "focal_source": self.focal_source, "std": {k: float(v) for k, v in self.std.items()},
            "rejected": {k: int(v) for k, v in self.rejected.items()},
            "gait_offsets": {k: float(v) for k, v in self.gait_offsets.items()},
            "inlier_fraction": float(self.inlier_fraction), "cues": dict(self.cues),
            "warnings": list(self.warnings),
        })

    def summary(self) -> str:
        """One line for the command line."""
        s = self.std
        return (f"camera auto: height {self.camera_height:.2f} m (+-{s.get('camera_height', 0.0):.2f}), pitch "
                f"{self.pitch_deg:.1f} deg (+-{s.get('pitch_deg', 0.0):.1f}), roll {self.roll_deg:.1f} deg, focal "
                f"{self.focal_px:.0f} px ({self.focal_source}), {self.frames_used} frames, residual "
                f"{self.residual_px:.1f} px")


# ---------------------------------------------------------------------------------------------- geometry


def camera_rotation(pitch: float, roll: float) -> np.ndarray:
    """World -> camera rotation of a camera heading +x. pitch, roll: radians (see the module docstring).

    -> (3, 3) R = Rz(-roll) @ Rx(pitch) @ R0
    """
    return elementary_rotation("z", -roll) @ elementary_rotation("x", pitch) @ _R_LEVEL


def auto_camera(camera_height: float, pitch_deg: float, roll_deg: float, focal_px: float, width: int,
                height: int) -> Camera:
    """The camera of an `AutoCamera`: centre (0, 0, camera_height), heading +x, centred principal point.

    camera_height: m; pitch_deg, roll_deg: degrees; focal_px: px; width, height: image size (px).
    """
    R = camera_rotation(math.radians(pitch_deg), math.radians(roll_deg))
    K = np.array([[focal_px, 0.0, 0.5 * width], [0.0, focal_px, 0.5 * height], [0.0, 0.0, 1.0]])
    return Camera(K=K, R=R, t=-R @ np.array([0.0, 0.0, camera_height]), width=width, height=height)


def camera_attitude(camera: Camera) -> dict[str, float]:
    """Height over the floor z = 0, pitch, roll and heading of any z-up world camera.

    -> {"camera_height": m, "pitch_deg": > 0 looking down, "roll_deg": as `camera_rotation`,
    "heading_deg": azimuth of the optical axis projected on the floor, from +x towards +y}.
    The inverse of `auto_camera` (undefined for a camera looking straight up or down).
    """
    forward, right = camera.R[2], camera.R[0]
    level_right = np.cross(forward, [0.0, 0.0, 1.0])
    level_right /= np.linalg.norm(level_right)
    level_down = np.cross(forward, level_right)
    return {
        "camera_height": float(camera.center[2]),
        "pitch_deg": math.degrees(math.asin(float(np.clip(-forward[2], -1.0, 1.0)))),
        "roll_deg": math.degrees(math.atan2(float(right @ level_down), float(right @ level_right))),
        "heading_deg": math.degrees(math.atan2(float(forward[1]), float(forward[0]))),
    }


#: half the shoulder width over the stature: the motion library's fitted bodies give 0.124 +- 0.011 (their
#: mocap shoulder joints), mediapipe's world landmarks on the Sports2D walker 0.096 (the default Body: 0.095);
#: the prior sits between, its sigma (`AutoCameraConfig.shoulder_width_sigma`) spans both
SHOULDER_HALF_WIDTH = 0.11


def _shoulder_half_width(height: float) -> float:
    """Half the distance between the two shoulder keypoints of a person of this stature (m)."""
    return SHOULDER_HALF_WIDTH * height


def point_heights(height: float, keypoint_format: str = "ep12") -> np.ndarray:
    """Heights above the floor of the model points (`POINT_NAMES`) in the rest pose of Body(height).

    keypoint_format: the source format of the keypoints; formats without a pelvis point get the hip joint
    centres' height for the mid-hip. -> (4,) metres
    """
    joints = Body(height).rest_joints
    kp = KEYPOINT_WEIGHTS @ joints  # (12, 3)
    mid_hip = float(joints[[1, 2], 2].mean()) if keypoint_format in _HIPS_ONLY_FORMATS else float(kp[_MID_HIP, 2])
    return np.array([kp[list(_ANKLES), 2].mean(), kp[list(_KNEES), 2].mean(), mid_hip, kp[_NECK, 2]])


# ---------------------------------------------------------------------------------------------- data


@dataclass(frozen=True)
class _Observations:
    """obs (N, 4, 2) px (0 where missing), valid (N, 4), sigma (N, 4) px, frames (N,) source frame indices,
    support (N,) what carries the floor point: 0 both feet (mid-ankle), 1 one foot (the lower ankle), 2 no
    foot seen (the knees are the lowest point)."""

    obs: np.ndarray
    valid: np.ndarray
    sigma: np.ndarray
    frames: np.ndarray
    support: np.ndarray
    shoulders: np.ndarray  # (N, 2) px, right shoulder minus left shoulder
    shoulder_sigma: np.ndarray  # (N,) px
    shoulders_seen: np.ndarray  # (N,) bool, both shoulders detected

    def subset(self, idx: np.ndarray) -> _Observations:
        return _Observations(self.obs[idx], self.valid[idx], self.sigma[idx], self.frames[idx], self.support[idx],
                             self.shoulders[idx], self.shoulder_sigma[idx], self.shoulders_seen[idx])


def _point(kp: np.ndarray, idx: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ep12 points where all are present. kp (T, 12, 3) -> xy (T, 2) (NaN), confidence (T,) (0)"""
    sel = kp[:, list(idx)]
    ok = np.all(keypoints_present(sel), axis=1)
    xy = np.where(ok[:, None], np.where(ok[:, None, None], sel[..., :2], 0.0).mean(axis=1), np.nan)
    return xy, np.where(ok, sel[..., 2].min(axis=1), 0.0)


def _angle_cos(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cosine of the angle between image vectors u, v (..., 2) (NaN-safe: NaN in, NaN out)."""
    return np.sum(u * v, axis=-1) / np.maximum(np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1), 1e-9)


def _held(flags: np.ndarray, min_frames: int) -> np.ndarray:
    """flags (T,) bool -> the flags that belong to a run of at least min_frames consecutive True."""
    out = np.zeros_like(flags)
    start = None
    for t, f in enumerate(np.append(flags, False)):
        if f and start is None:
            start = t
        elif not f and start is not None:
            if t - start >= min_frames:
                out[start:t] = True
            start = None
    return out


def _observations(ep12: np.ndarray, z: np.ndarray, cfg: AutoCameraConfig, fps: float = 30.0,
                  ) -> tuple[_Observations, dict[str, int]]:
    """Model points of the usable frames, and the number of frames rejected for each reason.

    ep12 (T, 12, 3) pixels + confidence; z (4,) model point heights. The floor point of a frame is the
    mid-ankle while both feet stand, the lower ankle when one foot is lifted (it lies more than
    `cfg.support_drop` of the person's image size below the other along the body's image axis), and
    missing when an ankle is not seen; then the knee (of the standing leg) is the lowest model point.
    """
    T = len(ep12)
    hip, c_hip = _point(ep12, (_MID_HIP,))
    neck, c_neck = _point(ep12, (_NECK,))
    ank = [_point(ep12, (i,)) for i in _ANKLES]
    kne = [_point(ep12, (i,)) for i in _KNEES]
    mid_ank, c_mid_ank = _point(ep12, _ANKLES)
    mid_kne, c_mid_kne = _point(ep12, _KNEES)
    with np.errstate(invalid="ignore"):
        axis = neck - hip
        axis_u = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-9)
        drop = np.stack([np.sum((a[0] - hip) * -axis_u, axis=-1) for a in ank], axis=1)  # (T, 2) px below hip
        size0 = np.linalg.norm(neck - mid_ank, axis=-1)
        lift = np.abs(drop[:, 0] - drop[:, 1]) > cfg.support_drop * size0
    side = np.where(drop[:, 0] >= drop[:, 1], 0, 1)  # the lower (standing) foot
    # a foot held up (balancing), not a walker's swing: the same foot lifted for support_min_s or longer
    min_run = max(1, int(round(cfg.support_min_s * fps)))
    one_foot = np.zeros(len(lift), dtype=bool)
    for k in (0, 1):
        one_foot |= _held((c_mid_ank > 0) & lift & (side == k), min_run)
    rows = np.arange(T)
    ank_xy = np.stack([a[0] for a in ank], axis=1)[rows, side]
    ank_c = np.stack([a[1] for a in ank], axis=1)[rows, side]
    kne_xy = np.stack([k[0] for k in kne], axis=1)[rows, side]
    kne_c = np.stack([k[1] for k in kne], axis=1)[rows, side]
    foot_xy = np.where(one_foot[:, None], ank_xy, mid_ank)
    foot_c = np.where(one_foot, ank_c, c_mid_ank)
    knee_xy = np.where(one_foot[:, None], kne_xy, mid_kne)
    knee_c = np.where(one_foot, kne_c, c_mid_kne)
    xy = np.stack([foot_xy, knee_xy, hip, neck], axis=1)  # (T, 4, 2)
    conf = np.stack([foot_c, knee_c, c_hip, c_neck], axis=1)  # (T, 4)
    valid = conf > 0
    if not cfg.use_knees:
        valid[:, 1] = valid[:, 1] & ~valid[:, 0]  # the knees only stand in for missing feet then
    low = _lowest(valid)
    # the hip and neck alone cannot tell a squat from a stand: a frame needs the knees or the feet too
    essential = valid[:, 2] & valid[:, 3] & (valid[:, 0] | valid[:, 1])
    low_xy = xy[rows, low]
    wrists = np.stack([_point(ep12, (i,))[0] for i in _WRISTS], axis=1)  # (T, 2, 2)
    with np.errstate(invalid="ignore"):
        lower = hip - low_xy  # lowest point -> mid-hip (zero when the hip is the lowest)
        upper = neck - hip  # mid-hip -> neck
        trunk_px = np.linalg.norm(upper, axis=-1)
        size = trunk_px * (z[3] - z[0]) / (z[3] - z[2])
        model_ratio = (z[3] - z[2]) / np.where(low < 2, z[2] - z[low], 1.0)  # low == 2 only in unused frames
        ratio = trunk_px / np.maximum(np.linalg.norm(lower, axis=-1), 1e-9) / model_ratio
        trunk_ok = _angle_cos(lower, upper) >= math.cos(math.radians(cfg.max_bend_deg))
        # the absolute test needs the whole leg (the thigh alone is too short a lever against perspective and a
        # detector's hip point); frames whose feet are cut off get the sequence's own test below
        ratio_ok = (low != 0) | ((ratio >= cfg.ratio_range[0]) & (ratio <= cfg.ratio_range[1]))
        # the standing leg straight: ankle -> knee and knee -> hip within max_knee_bend_deg in the image, and
        # neither segment foreshortened (a squat seen from the front) beyond ratio_range
        both = valid[:, 0] & valid[:, 1]
        leg_ratio = (np.linalg.norm(hip - xy[:, 1], axis=-1) / np.maximum(np.linalg.norm(xy[:, 1] - xy[:, 0], axis=-1),
                                                                         1e-9) / ((z[2] - z[1]) / (z[1] - z[0])))
        leg_ok = ~both | ((_angle_cos(xy[:, 1] - xy[:, 0], hip - xy[:, 1])
                           >= math.cos(math.radians(cfg.max_knee_bend_deg)))
                          & (leg_ratio >= cfg.ratio_range[0]) & (leg_ratio <= cfg.ratio_range[1]))
        # arms raised above the shoulders lift the shoulder points off their standing height
        above = np.sum((wrists - neck[:, None]) * axis_u[:, None], axis=-1)  # px along the body axis
        arms_ok = ~np.any(above > 0.1 * trunk_px[:, None], axis=1)
        # the neck above the lowest point in the image (within 60 degrees of image up; v grows downwards)
        head_up = (hip[:, 1] - neck[:, 1]) > 0.5 * trunk_px
        small = essential & ~(size >= cfg.min_size_px)
        upright = trunk_ok & ratio_ok & leg_ok & arms_ok & head_up
        # against the sequence's own upright frames: a bend or squat seen from the front foreshortens the
        # trunk or the thigh relative to the frames where the person stands (whatever the detector's points)
        for value, present in ((ratio, essential), (leg_ratio, both)):
            ref_frames = essential & ~small & upright & present
            if ref_frames.sum() >= cfg.min_frames:
                ref = float(np.percentile(value[ref_frames], 75))
                upright &= ~present | (np.abs(value / ref - 1.0) <= cfg.self_ratio_tol)
    bent = essential & ~small & ~upright
    frames = np.flatnonzero(essential & ~small & ~bent)
    v = valid[frames]
    c = np.maximum(conf[frames], MISSING_CONFIDENCE)
    support = np.where(~v[:, 0], 2, np.where(one_foot[frames], 1, 0))
    r_sh, c_r = _point(ep12, (_SHOULDERS[0],))
    l_sh, c_l = _point(ep12, (_SHOULDERS[1],))
    shoulders = (r_sh - l_sh)[frames]
    sh_seen = np.isfinite(shoulders).all(axis=1)
    shoulders = np.where(sh_seen[:, None], shoulders, 0.0)
    c_sh = np.maximum(np.minimum(c_r, c_l)[frames], MISSING_CONFIDENCE)
    data = _Observations(obs=np.where(v[..., None], xy[frames], 0.0), valid=v,
                         sigma=np.sqrt((cfg.sigma_px / c) ** 2 + (cfg.eps * size[frames, None]) ** 2),
                         frames=frames, support=support, shoulders=shoulders,
                         shoulder_sigma=np.sqrt(2.0 * (cfg.sigma_px / c_sh) ** 2
                                                + (cfg.shoulder_eps * size[frames]) ** 2),
                         shoulders_seen=sh_seen)
    return data, {"missing_keypoints": int((~essential).sum()), "too_small": int(small.sum()),
                  "not_upright": int(bent.sum())}


def _lowest(valid: np.ndarray) -> np.ndarray:
    """Index of the lowest model point seen in each frame (0 floor point, 1 knee, 2 mid-hip). valid (N, 4)"""
    return np.where(valid[:, 0], 0, np.where(valid[:, 1], 1, 2))


def _roll_start(data: _Observations) -> float:
    """Roll (rad) that makes the median body axis (lowest point -> neck) of the frames vertical in the image."""
    low = _lowest(data.valid)
    axis = data.obs[:, 3] - data.obs[np.arange(len(low)), low]
    # image up is -v; a camera rolled by +r shows world verticals turned by -r (counter-clockwise)
    angle = np.arctan2(axis[:, 0], -axis[:, 1])
    return float(-np.median(angle))


# ---------------------------------------------------------------------------------------------- model


@dataclass(frozen=True)
class _Problem:
    """The robust least-squares problem.

    Globals g = (h, pitch, roll[, log f], stature scale s, 4 point-height offsets e_m, 6 lean offsets
    (x, y of mid-ankle, mid-knee, neck from the mid-hip), shoulder-width scale[, 3 gait offsets]); per frame
    a_t = (log X_t, Y_t[, facing direction psi_t with the shoulder line]). Point m sits at height
    z_m (1 + s) + e_m. The body unknowns have Gaussian priors (the `*_sigma` fields, from `AutoCameraConfig`)
    and are marginalised in the reported uncertainty: the fit never knows the person's proportions exactly.
    """

    data: _Observations
    z: np.ndarray  # (4,) model point heights
    centre: np.ndarray  # (2,) principal point
    log_f0: float
    fit_focal: bool
    focal_prior_sigma: float
    height_prior: tuple[float, float] | None
    loss_scale: float
    pitch_prior: tuple[float, float] | None  # (mean rad, sigma rad)
    stature_sigma: float
    point_sigma: tuple[float, ...]  # (4,) m
    lean_sigma: float  # m
    offset_sigma: float  # m
    shoulder_half_width: float  # m, 0: the shoulder line is not used
    shoulder_width_sigma: float  # relative
    known_camera_height: tuple[float, float] | None = None  # (m, sigma m) a measured camera height
    direction: np.ndarray | None = None  # (N, 2) unit walking direction on the floor (0 when slow)

    @property
    def n_camera(self) -> int:
        return 4 if self.fit_focal else 3

    @property
    def n_fixed(self) -> int:
        """Globals before the gait offsets: camera, stature scale, point offsets, lean, shoulder width."""
        return self.n_camera + 1 + 4 + 6 + 1

    @property
    def n_frame(self) -> int:
        """Unknowns per frame: log X, Y and, with the shoulder line, the body's facing direction."""
        return 3 if self.shoulder_half_width > 0 else 2

    @property
    def n_global(self) -> int:
        return self.n_fixed + (_N_OFFSETS if self.direction is not None else 0)

    def subset(self, idx: np.ndarray) -> _Problem:
        """The same problem on some of its frames (indices into data.frames)."""
        return replace(self, data=self.data.subset(idx),
                       direction=None if self.direction is None else self.direction[idx])

    def focal(self, g: np.ndarray) -> float:
        return math.exp(g[3]) if self.fit_focal else math.exp(self.log_f0)

    def heights(self, g: np.ndarray) -> np.ndarray:
        """Model point heights with the body unknowns applied. -> (4,) m"""
        k = self.n_camera
        return self.z * (1.0 + g[k]) + g[k + 1:k + 5]

    def lean(self, g: np.ndarray) -> np.ndarray:
        """Horizontal world offsets (m) of the model points from the mid-hip. -> (4, 2)"""
        k = self.n_camera + 5
        o = g[k:k + 6].reshape(3, 2)
        return np.stack([o[0], o[1], np.zeros(2), o[2]])

    def offsets(self, g: np.ndarray) -> np.ndarray:
        """Forward offsets (m) of the model points from the mid-hip along the walking direction. -> (4,)"""
        if self.direction is None:
            return np.zeros(4)
        k = self.n_fixed
        return np.array([g[k], g[k + 1], 0.0, g[k + 2]])

    def camera_points(self, g: np.ndarray, a: np.ndarray, R: np.ndarray) -> np.ndarray:
        """The model points in camera coordinates. g (n_global,), a (N, n_frame), R: `camera_rotation(g[1],
        g[2])`. -> (N, 4, 3)"""
        # x_cam = R (p - C) with C = (0, 0, h) and p = (X, Y, z_m) + lean_m + d_m (u, 0)
        base = np.exp(a[:, 0:1]) * R[:, 0] + a[:, 1:2] * R[:, 1]  # (N, 3)
        fixed = (self.heights(g) - g[0])[:, None] * R[:, 2] + self.lean(g) @ R[:, :2].T  # (4, 3)
        cam = base[:, None, :] + fixed[None]
        if self.direction is not None:
            cam = cam + self.offsets(g)[None, :, None] * (self.direction @ R[:, :2].T)[:, None, :]
        return cam

    def project(self, g: np.ndarray, a: np.ndarray, R: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Model pixels (N, 4, 2) and depths (N, 4). g (n_global,), a (N, n_frame); R: `camera_rotation(g[1],
        g[2])` when already known."""
        cam = self.camera_points(g, a, camera_rotation(g[1], g[2]) if R is None else R)
        depth = cam[..., 2]
        px = self.focal(g) * cam[..., :2] / np.maximum(depth, 1e-3)[..., None] + self.centre
        return px, depth

    def shoulder_line(self, g: np.ndarray, a: np.ndarray, R: np.ndarray | None = None) -> np.ndarray:
        """Model image vector right shoulder - left shoulder (N, 2) px: the shoulders sit at the neck point,
        half a shoulder width to each side of the body's facing direction a[:, 2] (rad, floor azimuth)."""
        if R is None:
            R = camera_rotation(g[1], g[2])
        f = self.focal(g)
        w = self.shoulder_half_width * (1.0 + g[self.n_camera]) * (1.0 + g[self.n_fixed - 1])
        neck = self.camera_points(g, a, R)[:, 3]
        left = np.stack([-np.sin(a[:, 2]), np.cos(a[:, 2])], axis=1) @ R[:, :2].T * w  # (N, 3) to the left
        ends = np.stack([neck - left, neck + left], axis=1)  # right, left
        px = f * ends[..., :2] / np.maximum(ends[..., 2], 1e-3)[..., None]
        return px[:, 0] - px[:, 1]

    def residuals(self, g: np.ndarray, a: np.ndarray, R: np.ndarray | None = None) -> np.ndarray:
        """Normalised reprojection residuals, zero for missing points. -> (N, 8), (N, 10) with the shoulder
        line"""
        px, _ = self.project(g, a, R)
        r = (px - self.data.obs) / self.data.sigma[..., None]
        r = np.where(self.data.valid[..., None], r, 0.0).reshape(len(a), 8)
        if self.n_frame == 2:
            return r
        sh = (self.shoulder_line(g, a, R) - self.data.shoulders) / self.data.shoulder_sigma[:, None]
        return np.concatenate([r, np.where(self.data.shoulders_seen[:, None], sh, 0.0)], axis=1)

    def residual_valid(self) -> np.ndarray:
        """Which residual columns are observed. -> (N, 8) or (N, 10) bool"""
        v = np.repeat(self.data.valid, 2, axis=1)
        seen = np.repeat(self.data.shoulders_seen[:, None], 2, axis=1)
        return v if self.n_frame == 2 else np.concatenate([v, seen], axis=1)

    def prior(self, g: np.ndarray, with_height_prior: bool = True) -> tuple[float, np.ndarray, np.ndarray]:
        """Priors on the globals as residuals r_p(g) (camera height, log focal when fitted, body unknowns,
        gait offsets). -> cost 0.5 |r_p|^2, gradient J_p^T r_p (n_global,), Gauss-Newton Hessian J_p^T J_p.
        with_height_prior: False leaves the camera-height prior out (to tell what the data alone say)."""
        n = self.n_global
        rows, jac = [], []
        eye = np.eye(n)
        if self.known_camera_height is not None and with_height_prior:
            value, sigma = self.known_camera_height
            rows.append((g[0] - value) / sigma)
            jac.append(eye[0] / sigma)
        elif self.height_prior is not None and with_height_prior:
            median, sigma = self.height_prior
            h = float(g[0])
            # below 1 cm (the camera on or under the floor, which the fit may reach and which is then refused)
            # the prior holds its value at 1 cm
            rows.append(math.log(max(h, 0.01) / median) / sigma)
            jac.append(eye[0] / (sigma * h) if h > 0.01 else 0.0 * eye[0])
        if self.pitch_prior is not None:
            mean, sigma = self.pitch_prior
            rows.append((g[1] - mean) / sigma)
            jac.append(eye[1] / sigma)
        if self.fit_focal:
            rows.append((g[3] - self.log_f0) / self.focal_prior_sigma)
            jac.append(eye[3] / self.focal_prior_sigma)
        k = self.n_camera
        sigmas = [self.stature_sigma, *self.point_sigma, *([self.lean_sigma] * 6), self.shoulder_width_sigma,
                  *([self.offset_sigma] * (n - self.n_fixed))]
        for i, s in enumerate(sigmas):
            rows.append(g[k + i] / s)
            jac.append(eye[k + i] / s)
        r, J = np.array(rows), np.array(jac)
        return 0.5 * float(r @ r), J.T @ r, J.T @ J

    def cost(self, g: np.ndarray, a: np.ndarray) -> float:
        """Robust (Cauchy) cost plus the priors."""
        return float(np.sum(_cauchy(self.residuals(g, a), self.loss_scale)[0])) + self.prior(g)[0]

    def bounded(self, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clip to the parameter box: h in [-10, 100] m, |pitch| <= 89 deg, |roll| <= 60 deg, focal within 4x
        of the prior, stature scale within 30 %, body offsets within 0.5 m, X in [0.05, 1e4] m."""
        g, a = g.copy(), a.copy()
        g[0] = np.clip(g[0], -10.0, 100.0)
        g[1] = np.clip(g[1], -math.radians(89.0), math.radians(89.0))
        g[2] = np.clip(g[2], -math.radians(60.0), math.radians(60.0))
        if self.fit_focal:
            g[3] = np.clip(g[3], self.log_f0 - math.log(4.0), self.log_f0 + math.log(4.0))
        k = self.n_camera
        g[k] = np.clip(g[k], -0.3, 0.3)
        g[k + 1:] = np.clip(g[k + 1:], -0.5, 0.5)
        g[self.n_fixed - 1] = np.clip(g[self.n_fixed - 1], -0.4, 0.4)
        a[:, 0] = np.clip(a[:, 0], math.log(0.05), math.log(1e4))
        return g, a


def _cauchy(r: np.ndarray, c: float) -> tuple[np.ndarray, np.ndarray]:
    """Cauchy loss of residuals r with scale c, rho = c^2 / 2 log(1 + (r/c)^2), and the IRLS weight
    rho'(r) / r = 1 / (1 + (r/c)^2). -> (rho, weight), both shaped like r"""
    q = (r / c) ** 2
    return 0.5 * c * c * np.log1p(q), 1.0 / (1.0 + q)


def _jacobians(prob: _Problem, g: np.ndarray, a: np.ndarray, r0: np.ndarray, with_globals: bool = True,
               ) -> tuple[np.ndarray, np.ndarray]:
    """Forward-difference Jacobians of the residuals r0 = residuals(g, a).
    -> J_g (N, 8, n_global) (zeros without with_globals), J_a (N, 8, 2)

    Each frame's residuals depend only on the globals and its own a_t, so one evaluation with every
    frame's a_t[k] perturbed gives column k of all the per-frame blocks at once.
    """
    Jg = np.zeros(r0.shape + (prob.n_global,))
    if with_globals:
        steps = 1e-7 * np.maximum(1.0, np.abs(g))
        steps[0] = 1e-6 * max(1.0, abs(g[0]))
        for i, step in enumerate(steps):
            gp = g.copy()
            gp[i] += step
            Jg[..., i] = (prob.residuals(gp, a) - r0) / step
    Ja = np.empty(r0.shape + (a.shape[1],))
    R = camera_rotation(g[1], g[2])
    for k in range(a.shape[1]):
        ap = a.copy()
        step = 1e-7 * np.maximum(1.0, np.abs(a[:, k]))
        ap[:, k] += step
        Ja[..., k] = (prob.residuals(g, ap, R) - r0) / step[:, None]
    return Jg, Ja


@dataclass(frozen=True)
class _Solution:
    g: np.ndarray
    a: np.ndarray
    cost: float
    iterations: int
    data_hessian: np.ndarray  # (n_global, n_global) of the data term, per-frame unknowns eliminated, no priors


def _normal_blocks(prob: _Problem, g: np.ndarray, a: np.ndarray, with_globals: bool = True) -> tuple:
    """IRLS normal equations in blocks: A (N, 2, 2), ba (N, 2), B (N, 2, n), C (n, n), bg (n,)."""
    r = prob.residuals(g, a)
    Jg, Ja = _jacobians(prob, g, a, r, with_globals)
    w = _cauchy(r, prob.loss_scale)[1]
    wJa, wJg = w[..., None] * Ja, w[..., None] * Jg
    _, prior_grad, prior_hess = prob.prior(g)
    return (np.einsum("nki,nkj->nij", wJa, Ja), np.einsum("nki,nk->ni", wJa, r),
            np.einsum("nki,nkj->nij", wJa, Jg), np.einsum("nki,nkj->ij", wJg, Jg) + prior_hess,
            np.einsum("nki,nk->i", wJg, r) + prior_grad)


def _solve(prob: _Problem, g: np.ndarray, a: np.ndarray, *, max_iter: int = 100, fix_globals: bool = False,
           tol: float = 1e-10) -> _Solution:
    """Levenberg-Marquardt by iteratively reweighted least squares, the per-frame unknowns eliminated by the
    Schur complement (2x2 blocks). fix_globals: optimise the per-frame positions only."""
    n = prob.n_global
    g, a = prob.bounded(g, a)
    cost = prob.cost(g, a)
    lam, it = 1e-3, 0
    eye2 = np.eye(a.shape[1])
    while it < max_iter:
        it += 1
        A, ba, B, C, bg = _normal_blocks(prob, g, a, with_globals=not fix_globals)
        accepted = False
        while lam < 1e10 and not accepted:
            Ainv = np.linalg.inv(A + lam * (np.einsum("nii->ni", A)[..., None] * eye2 + 1e-9 * eye2))
            dg = np.zeros(n)
            if not fix_globals:
                S = C - np.einsum("nji,njk->ik", B, Ainv @ B)
                rhs = bg - np.einsum("nji,nj->i", B, np.einsum("nij,nj->ni", Ainv, ba))
                try:
                    dg = -np.linalg.solve(S + lam * (np.diag(np.diag(C)) + 1e-9 * np.eye(n)), rhs)
                except np.linalg.LinAlgError:
                    lam *= 10.0
                    continue
            da = -np.einsum("nij,nj->ni", Ainv, ba + B @ dg)
            g_new, a_new = prob.bounded(g + dg, a + da)
            new_cost = prob.cost(g_new, a_new)
            accepted = bool(np.isfinite(new_cost) and new_cost < cost)
            lam = max(lam / 3.0, 1e-9) if accepted else lam * 4.0
        if not accepted:
            break
        converged = cost - new_cost < tol * max(cost, 1e-12)
        g, a, cost = g_new, a_new, new_cost
        if converged:
            break
    S = np.zeros((n, n))
    if not fix_globals:
        A, _, B, C, _ = _normal_blocks(prob, g, a)
        S = C - prob.prior(g)[2] - np.einsum("nji,njk->ik", B, np.linalg.solve(A + 1e-9 * eye2, B))
    return _Solution(g=g, a=a, cost=cost, iterations=it, data_hessian=S)


def _init_positions(prob: _Problem, g: np.ndarray) -> np.ndarray:
    """Per-frame floor positions from the apparent size (neck to mid-ankle) along the mid-hip ray.
    -> a (N, 2) = (log X, Y)"""
    d = prob.data
    f = prob.focal(g)
    low = _lowest(d.valid)
    size = np.linalg.norm(d.obs[:, 3] - d.obs[np.arange(len(low)), low], axis=-1)
    depth = f * (prob.z[3] - prob.z[low]) / np.maximum(size, 1.0)
    ray_cam = np.concatenate([(d.obs[:, 2] - prob.centre) / f, np.ones((len(size), 1))], axis=1)
    world = (depth[:, None] * ray_cam) @ camera_rotation(g[1], g[2])
    a = np.stack([np.log(np.maximum(world[:, 0], 0.05)), world[:, 1]], axis=1)
    if prob.n_frame == 2:
        return a
    # the facing direction of eight around the one towards the camera whose shoulder line fits best
    towards = np.arctan2(-world[:, 1], -world[:, 0])
    best, best_err = towards, np.full(len(a), np.inf)
    for turn in np.arange(8) * (math.pi / 4.0):
        psi = towards + turn
        err = np.linalg.norm(prob.shoulder_line(g, np.concatenate([a, psi[:, None]], axis=1)) - d.shoulders, axis=1)
        better = err < best_err
        best, best_err = np.where(better, psi, best), np.where(better, err, best_err)
    return np.concatenate([a, best[:, None]], axis=1)


def _grid_starts(prob: _Problem, keep: int = 3, max_frames: int = 120) -> list[np.ndarray]:
    """The `keep` best cells of a coarse (pitch, camera height) grid, the roll from the body's image axis
    (`_roll_start`), the body unknowns 0, each scored with the per-frame positions fitted to at most
    `max_frames` evenly spread frames while the camera is held. -> [g0]"""
    n = len(prob.data.frames)
    sub = prob.subset(np.unique(np.linspace(0, n - 1, min(n, max_frames)).round().astype(int)))
    roll = _roll_start(prob.data)
    heights = [prob.known_camera_height[0]] if prob.known_camera_height else np.geomspace(0.25, 10.0, 9)
    body = np.zeros(prob.n_global - prob.n_camera)
    scored = []
    for pitch_deg in range(-30, 71, 10):
        for h in heights:
            g = np.array([h, math.radians(pitch_deg), roll] + ([prob.log_f0] if prob.fit_focal else []) + list(body))
            scored.append((_solve(sub, g, _init_positions(sub, g), max_iter=3, fix_globals=True).cost, g))
    scored.sort(key=lambda item: item[0])
    return [g for _, g in scored[:keep]]


def _walking_direction(frames: np.ndarray, a: np.ndarray, fps: float, smooth_s: float, min_speed: float,
                       ) -> np.ndarray:
    """Unit walking direction on the floor at each fitted frame, from the fitted floor positions smoothed by
    a Gaussian of sigma `smooth_s` seconds (the body sways within a stride); zero where the person moves
    slower than `min_speed` m/s. frames (N,) source frame indices, a (N, 2) = (log X, Y) -> (N, 2)"""
    pos = np.stack([np.exp(a[:, 0]), a[:, 1]], axis=1)
    if len(frames) < 3:
        return np.zeros_like(pos)
    t = np.arange(frames[0], frames[-1] + 1)
    track = np.stack([np.interp(t, frames, pos[:, k]) for k in range(2)], axis=1)
    smooth = gaussian_smooth(track, smooth_s * fps, ends="edge")
    vel = (np.gradient(smooth, axis=0) * fps)[frames - frames[0]]
    speed = np.linalg.norm(vel, axis=1)
    return np.where((speed >= min_speed)[:, None], vel / np.maximum(speed, 1e-9)[:, None], 0.0)


def _autocorrelation_time(r: np.ndarray, valid: np.ndarray) -> float:
    """Integrated autocorrelation time (frames) of the residual series, the mean over the channels.

    r (N, 8) normalised residuals in frame order, valid (N, 8). A person who holds one posture leaves the
    same body-model error in every frame: N such frames carry the information of N / tau independent ones.
    tau = 1 + 2 sum_k rho_k, summed while k < 5 tau (Sokal's window). -> tau >= 1
    """
    taus = []
    for c in range(r.shape[1]):
        x = r[valid[:, c], c]
        if len(x) < 8:
            continue
        x = x - x.mean()
        var = float(x @ x)
        if var <= 0:
            continue
        n = len(x)
        spec = np.fft.rfft(x, 2 * n)
        acf = np.fft.irfft(spec * np.conj(spec))[:n] / var
        tau = 1.0
        for k in range(1, n):
            tau += 2.0 * acf[k]
            if k >= 5.0 * tau:
                break
        taus.append(min(max(tau, 1.0), float(n)))
    return float(np.mean(taus)) if taus else 1.0


def _explained_frames(prob: _Problem, sol: _Solution, factor: float) -> np.ndarray:
    """Frames whose rms normalised residual is within `factor` x the median frame's (and at least 3). -> (N,) bool"""
    r = prob.residuals(sol.g, sol.a)
    counts = np.maximum(prob.residual_valid().sum(axis=1), 1)
    e = np.sqrt(np.sum(r ** 2, axis=1) / counts)
    return e <= max(3.0, factor * float(np.median(e)))


def _jackknife_std(prob: _Problem, sol: _Solution, blocks: int, max_iter: int) -> np.ndarray:
    """Delete-one-block jackknife of the camera (h, pitch, roll[, log f]) over `blocks` contiguous stretches
    of the frames: how much the answer depends on which part of the video it saw (a bend in one stretch, a
    walk towards the camera in another). -> (n_camera,) standard deviations (0 with too few frames)"""
    n = len(prob.data.frames)
    k = prob.n_camera
    if blocks < 2 or n < 2 * blocks:
        return np.zeros(k)
    edges = np.linspace(0, n, blocks + 1).round().astype(int)
    est = []
    for b in range(blocks):
        keep = np.ones(n, dtype=bool)
        keep[edges[b]:edges[b + 1]] = False
        sub = prob.subset(np.flatnonzero(keep))
        est.append(_solve(sub, sol.g, sol.a[keep], max_iter=max_iter).g[:k])
    est = np.array(est)
    return np.sqrt((blocks - 1) / blocks * np.sum((est - est.mean(axis=0)) ** 2, axis=0))


def _robust_scale(r: np.ndarray, valid: np.ndarray) -> float:
    """Scale of the normalised residuals (1 when the noise model holds): 1.4826 x median |r|."""
    x = np.abs(r[valid])
    return float(1.4826 * np.median(x)) if len(x) else 1.0


def _covariance(prob: _Problem, sol: _Solution, inflation: float, with_height_prior: bool = True) -> np.ndarray:
    """Posterior covariance of the globals: the data's information divided by `inflation` (residual
    autocorrelation x excess scatter), plus the priors'. -> (n_global, n_global) (inf where singular)"""
    S = sol.data_hessian / inflation + prob.prior(sol.g, with_height_prior)[2]
    try:
        cov = np.linalg.inv(S)
    except np.linalg.LinAlgError:
        return np.full_like(S, np.inf)
    return cov


# ---------------------------------------------------------------------------------------------- public


def estimate_camera(
    keypoints: KeypointSequence,
    height: float,
    *,
    focal_px: float | None = None,
    fov_deg: float | None = None,
    camera_height: float | None = None,
    stature_sigma: float | None = None,
    config: AutoCameraConfig | None = None,
) -> AutoCamera:
    """Estimate the camera (intrinsics, height, pitch, roll) from an upright person on a flat floor.

    keypoints: the detected person, any keypoint format, T frames (`.ep12()` gives (T, 12, 3) pixels +
    confidence; points with confidence < 0.1 or NaN coordinates are missing); the image size comes from it.
    height: the person's stature (m). focal_px: known focal (px); fov_deg: known horizontal field of view
    (deg) instead; with neither, the `DEFAULT_FOV_DEG` prior on the image's long side (and the focal is
    fitted around it). camera_height: the camera's height above the floor (m) when it was measured (held
    within `config.camera_height_sigma`). stature_sigma: relative uncertainty of `height` (None:
    `config.stature_sigma`, a height the user knows; `ASSUMED_STATURE_SIGMA` for an assumed one).
    config: every number of the method (`AutoCameraConfig`).
    -> AutoCamera in the world frame of the module docstring (camera at (0, 0, h), heading +x).
    Raises AutoCameraError for bad arguments, too few usable frames (saying how many and why the others
    were rejected) or a degenerate solution (camera on or below the floor, person behind the camera).
    """
    cfg = config or AutoCameraConfig()
    if not (isinstance(height, int | float) and math.isfinite(height) and 1.0 <= height <= 2.5):
        raise AutoCameraError(f"height: the person's stature must be 1.0-2.5 m, got {height!r}")
    if focal_px is not None and fov_deg is not None:
        raise AutoCameraError("focal_px, fov_deg: give one of them, not both")
    if camera_height is not None and not (isinstance(camera_height, int | float) and math.isfinite(camera_height)
                                          and 0.05 <= camera_height <= 100.0):
        raise AutoCameraError(f"camera_height: must be 0.05-100 m above the floor, got {camera_height!r}")
    s_sigma = cfg.stature_sigma if stature_sigma is None else stature_sigma
    if not (isinstance(s_sigma, int | float) and math.isfinite(s_sigma) and 0.0 < s_sigma <= 0.3):
        raise AutoCameraError(f"stature_sigma: must be in (0, 0.3], got {s_sigma!r}")
    W, H = keypoints.width, keypoints.height
    if focal_px is not None:
        if not (isinstance(focal_px, int | float) and math.isfinite(focal_px) and focal_px > 0):
            raise AutoCameraError(f"focal_px: must be a positive number of pixels, got {focal_px!r}")
        f0, source = float(focal_px), "given"
    elif fov_deg is not None:
        if not (isinstance(fov_deg, int | float) and math.isfinite(fov_deg) and 1.0 <= fov_deg < 179.0):
            raise AutoCameraError(
                f"fov_deg: the horizontal field of view must be in [1, 179) degrees, got {fov_deg!r}")
        f0, source = 0.5 * W / math.tan(math.radians(fov_deg) / 2.0), "fov"
    else:
        # cameras are specified on the sensor's long side: a portrait video's horizontal is the short side
        f0, source = 0.5 * max(W, H) / math.tan(math.radians(DEFAULT_FOV_DEG) / 2.0), "prior"
    fit_focal = source == "prior" and cfg.estimate_focal

    z = point_heights(float(height), keypoints.format)
    data, rejected = _observations(keypoints.ep12(), z, cfg, keypoints.fps)
    n = len(data.frames)
    if n < cfg.min_frames:
        why = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in rejected.items())
        raise AutoCameraError(
            f"camera auto: {n} usable frame(s) of {len(keypoints)}, need at least {cfg.min_frames} showing an "
            f"upright person with the neck (shoulders), mid-hip and the knees or ankles seen (confidence >= "
            f"{MISSING_CONFIDENCE}), the arms below the shoulders; frames rejected: {why}; for a video without "
            f"such frames give a calibration file (--camera FILE)"
        )
    scale = float(height) / 1.75
    prob = _Problem(data=data, z=z, centre=np.array([0.5 * W, 0.5 * H]), log_f0=math.log(f0), fit_focal=fit_focal,
                    focal_prior_sigma=cfg.focal_prior_sigma, height_prior=cfg.height_prior,
                    pitch_prior=None if cfg.pitch_prior is None else (math.radians(cfg.pitch_prior[0]),
                                                                      math.radians(cfg.pitch_prior[1])),
                    loss_scale=cfg.loss_scale, stature_sigma=float(s_sigma),
                    point_sigma=tuple(scale * s for s in cfg.point_sigma), lean_sigma=scale * cfg.lean_sigma,
                    offset_sigma=cfg.offset_sigma,
                    shoulder_half_width=_shoulder_half_width(float(height)) if cfg.shoulder_line else 0.0,
                    shoulder_width_sigma=cfg.shoulder_width_sigma,
                    known_camera_height=None if camera_height is None else (float(camera_height),
                                                                           cfg.camera_height_sigma))
    starts = _grid_starts(prob)
    sol = min((_solve(prob, g0, _init_positions(prob, g0), max_iter=cfg.max_iter) for g0 in starts),
              key=lambda s: s.cost)
    # frames the upright model does not explain (a squat, a bend the posture tests let through) are left out
    keep = _explained_frames(prob, sol, cfg.trim_factor)
    trimmed = int(len(keep) - keep.sum())
    if trimmed and keep.sum() >= cfg.min_frames:
        prob = prob.subset(np.flatnonzero(keep))
        data = prob.data
        n = len(data.frames)
        sol = _solve(prob, sol.g, sol.a[keep], max_iter=cfg.max_iter)
    else:
        trimmed = 0
    if cfg.gait_offsets:
        direction = _walking_direction(data.frames, sol.a, keypoints.fps, cfg.smooth_s, cfg.min_speed)
        if direction.any():
            prob = replace(prob, direction=direction)
            sol = _solve(prob, np.concatenate([sol.g, np.zeros(_N_OFFSETS)]), sol.a, max_iter=cfg.max_iter)

    h, pitch, roll = (float(v) for v in sol.g[:3])
    if h <= 0.02:
        raise AutoCameraError(
            f"camera auto: degenerate solution, the camera ends on or below the floor (height {h:.3f} m): the "
            f"{n} frames do not look like an upright adult of {height:.2f} m on a flat floor"
        )
    px, depth = prob.project(sol.g, sol.a)
    behind = data.valid & (depth <= 0.05)
    if behind.any():
        first = int(data.frames[np.argwhere(behind)[0][0]])
        raise AutoCameraError(
            f"camera auto: degenerate solution, the person is behind the camera in {int(behind.any(axis=1).sum())} "
            f"frame(s) (first: frame {first})"
        )
    err = np.linalg.norm(px - data.obs, axis=-1)
    r = prob.residuals(sol.g, sol.a)
    r_valid = prob.residual_valid()
    tau = _autocorrelation_time(r, r_valid)
    spread = _robust_scale(r, r_valid)
    inflation = tau * max(1.0, spread ** 2)
    var = np.diag(_covariance(prob, sol, inflation))
    std = np.sqrt(np.where(var >= 0, var, np.inf))
    jack = _jackknife_std(prob, sol, cfg.jackknife_blocks, cfg.jackknife_iter)
    std[:len(jack)] = np.maximum(std[:len(jack)], jack)
    std[0] *= cfg.std_scale[0]
    std[1:len(jack)] *= cfg.std_scale[1]
    var_data = np.diag(_covariance(prob, sol, inflation, with_height_prior=False))
    f = prob.focal(sol.g)
    offsets = prob.offsets(sol.g)
    std_out = {"camera_height": float(std[0]), "pitch_deg": math.degrees(std[1]), "roll_deg": math.degrees(std[2]),
               "focal_px": float(std[3] * f) if fit_focal else 0.0}
    X = np.exp(sol.a[:, 0])
    cues = {
        "frames_both_feet": int(np.sum(data.support == 0)), "frames_one_foot": int(np.sum(data.support == 1)),
        "frames_no_feet": int(np.sum(data.support == 2)),
        "depth_range_m": float(np.percentile(X, 95) - np.percentile(X, 5)),
        "frames_trimmed": trimmed, "residual_autocorrelation_frames": tau, "residual_scale": spread,
        "camera_height_from": ("measured" if camera_height is not None else "data"
                               if math.sqrt(max(var_data[0], 0.0)) < 2.0 * std[0] else "prior"),
    }
    residual_px = float(np.sqrt(np.mean(err[data.valid] ** 2)))
    warnings = _warnings(std_out, cues, cfg, residual_px=residual_px,
                         focal_source="estimated" if fit_focal else source)
    return AutoCamera(
        camera=auto_camera(h, math.degrees(pitch), math.degrees(roll), f, W, H), camera_height=h,
        pitch_deg=math.degrees(pitch), roll_deg=math.degrees(roll), focal_px=f, frames_used=n,
        residual_px=residual_px,
        focal_source="estimated" if fit_focal else source,
        std=std_out,
        rejected=rejected,
        gait_offsets={"mid_ankle": float(offsets[0]), "mid_knee": float(offsets[1]), "neck": float(offsets[3])},
        inlier_fraction=float(np.mean((err / data.sigma)[data.valid] < 3.0)),
        cues=cues, warnings=tuple(warnings),
    )


def _warnings(std: dict, cues: dict, cfg: AutoCameraConfig, *, residual_px: float,
              focal_source: str) -> list[str]:
    """One line for each reason not to trust the estimate (empty when none)."""
    out = []
    if cues["residual_scale"] > cfg.poor_fit_scale:
        out.append(f"camera auto: poor fit (residual {residual_px:.0f} px, {cues['residual_scale']:.1f}x the "
                   "expected scatter): the person does not look like an upright body on a flat floor (bending, "
                   "sitting, stairs, a detector confusing people?); pass a calibration file (--camera FILE)")
    if std["camera_height"] > cfg.uncertain_height_m or std["pitch_deg"] > cfg.uncertain_pitch_deg:
        why = []
        if cues["frames_no_feet"] > 0.5 * (cues["frames_both_feet"] + cues["frames_one_foot"] + cues["frames_no_feet"]):
            why.append("the feet are out of view in most frames")
        if cues["depth_range_m"] < 1.0:
            why.append(f"the person stays within {cues['depth_range_m']:.1f} m of one distance")
        if cues["camera_height_from"] == "prior":
            why.append("the camera height comes mostly from the prior (1.5 m typical)")
        hint = "pass --focal and --camera-height, or a calibration file (--camera FILE)"
        if focal_source == "given":
            hint = "pass --camera-height, or a calibration file (--camera FILE)"
        out.append(f"camera auto: weakly determined (height +-{std['camera_height']:.2f} m, pitch "
                   f"+-{std['pitch_deg']:.1f} deg at 1 sigma){': ' + ', '.join(why) if why else ''}; {hint}")
    return out
