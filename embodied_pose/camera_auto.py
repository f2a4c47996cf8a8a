"""`--camera auto`: a camera estimated from the person in the video, for videos without calibration.

Single-view metrology with the person as the ruler. The user gives the person's stature ``height``; the
person is taken to be an upright adult standing or walking on a flat floor. Each usable frame gives up to
four image points on the person's vertical axis, at the heights above the floor that the rest pose of
``Body(height)`` (the body model the estimator uses) gives them:

==========  ==============================================================  ========================
point       image point                                                     height (default Body)
==========  ==============================================================  ========================
mid-ankle   mean of the two ankles (both must be seen)                      0.039 H (ankle joints)
mid-knee    mean of the two knees (used when both are seen)                 0.285 H
mid-hip     the ep12 mid-hip                                                0.540 H (0.525 H, the
                                                                            hip joints, for COCO-17,
                                                                            BlazePose-33, BODY_25)
neck        mean of the shoulders                                           0.810 H
==========  ==============================================================  ========================

World frame of the result: floor z = 0, z up, camera centre ``(0, 0, h)``, camera heading (the optical
axis projected on the floor) +x, so the person stands at x > 0. The camera is a pinhole with square
pixels, the principal point at the image centre and no distortion. Its world -> camera rotation is

    R = Rz(-roll) @ Rx(pitch) @ R0,   R0 = rows (0, -1, 0), (0, 0, -1), (1, 0, 0)

(R0: a level camera looking along +x). Pitch > 0 looks down; roll > 0 turns the camera clockwise about its
optical axis as seen from behind it (the image x axis dips towards the floor, so the horizon appears
rotated counter-clockwise in the image). :func:`camera_attitude` reads height, pitch and roll back from
any z-up camera.

Model. In frame t the person's axis stands on the floor at ``P_t = (X_t, Y_t, 0)``; point m is at
``P_t + z_m e_z + d_m u_t``, where u_t is the walking direction on the floor and d_m a forward offset
shared by all frames. A walking body is not a vertical line: over the CMU walks the hips are on average
6-12 cm ahead of the mid-ankle and the knees about 8 cm ahead of the hips, in the walking direction (the
same in every clip, so a rigid vertical line biases pitch and height for a person walking across the
image). The offsets are *estimated* (prior: zero mean, sigma `AutoCameraConfig.offset_sigma`), with
d_hip = 0 as the reference. The unknowns (camera height h, pitch, roll, optionally log focal, the three
offsets; per frame log X_t and Y_t) minimise

    sum_t,m rho(|pi(point_tm) - u_tm| / s_tm) + priors,   s_tm^2 = (sigma_px / c_tm)^2 + (eps L_t)^2

with rho the Cauchy loss (on each pixel coordinate), c_tm the keypoint confidence and L_t the person's
apparent size in pixels (neck to mid-ankle): the rest of the body model's error (lean, knee flexion, a
lifted swing foot, body proportions) grows with the person's size in the image, eps = 5 % of it. The
robust loss keeps frames where the person leans or bends from wrecking the fit, and frames that are
clearly not an upright person in the image are rejected before it (`AutoCameraConfig`).

Solver: Levenberg-Marquardt on the robust cost by iteratively reweighted least squares, each frame's two
unknowns eliminated by the Schur complement (each frame's residuals depend on the globals and its own
position only), started from the best cells of a coarse (pitch, camera height) grid. A first fit without
gait offsets gives the trajectory, hence u_t (speed below 0.3 m/s: no offset); the second fit adds them.

What the data determine. The camera height relative to the person follows from the person's apparent
size against where the feet are in the image; pitch comes from the horizon, i.e. from how the apparent
size changes as the person walks towards or away from the camera, and from how the body's vertical
converges across the image. A person who stays at one distance (walking across the image) constrains
pitch and height only weakly. `AutoCamera.std` gives the 1-sigma uncertainties of the fit (statistical
only: the body model's bias is not in it; on the synthetic 3-5 s clips of the bench the true height lies
within 2 std in about 80 % of the runs). Two weak priors keep weakly constrained fits plausible:

* camera height: log-normal, median 1.5 m, sigma 0.5 in log (about 0.9-2.5 m at one sigma), typical of
  hand-held, tripod and shelf-mounted cameras;
* intrinsics: ``focal_px`` if given, else from ``fov_deg`` (horizontal field of view), else the prior
  `DEFAULT_FOV_DEG` = 60 degrees horizontal, typical of phone and consumer cameras in landscape (main
  phone cameras are 65-75 deg on the sensor's long side and video modes crop it; webcams 60-78 deg).
  With that prior the focal is also fitted (log-normal prior around it, sigma 0.25 in log), because the
  data constrain it when the camera looks down and it costs nothing measurable for near-level cameras
  (bench/bench_camera_auto.py, sampled fields of view 40-90 deg: cameras 2.5-4 m high, median focal
  error 36 % -> 11 % and camera height error 0.60 -> 0.32 m; cameras 0.5-2.5 m high, 36 % -> 34 % and
  0.155 -> 0.148 m).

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

DEFAULT_FOV_DEG = 60.0
"""Horizontal field of view (degrees) assumed when neither a focal length nor a field of view is given."""

#: model points, in this order
POINT_NAMES: tuple[str, ...] = ("mid_ankle", "mid_knee", "mid_hip", "neck")
_NECK, _MID_HIP, _KNEES, _ANKLES = 0, 7, (8, 9), (10, 11)  # ep12 indices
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
    max_iter: Levenberg-Marquardt iterations per fit.
    """

    sigma_px: float = 2.0
    eps: float = 0.05
    loss_scale: float = 1.0
    min_frames: int = 10
    min_size_px: float = 20.0
    max_bend_deg: float = 45.0
    ratio_range: tuple[float, float] = (0.4, 2.5)
    use_knees: bool = True
    estimate_focal: bool = True
    focal_prior_sigma: float = 0.25
    height_prior: tuple[float, float] | None = (1.5, 0.5)
    gait_offsets: bool = True
    offset_sigma: float = 0.1
    min_speed: float = 0.3
    smooth_s: float = 0.3
    max_iter: int = 100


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
    inlier_fraction: share of fitted points whose normalised residual is below 3.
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
            "inlier_fraction": float(self.inlier_fraction),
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
    """obs (N, 4, 2) px (0 where missing), valid (N, 4), sigma (N, 4) px, frames (N,) source frame indices."""

    obs: np.ndarray
    valid: np.ndarray
    sigma: np.ndarray
    frames: np.ndarray

    def subset(self, idx: np.ndarray) -> _Observations:
        return _Observations(self.obs[idx], self.valid[idx], self.sigma[idx], self.frames[idx])


def _point(kp: np.ndarray, idx: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ep12 points where all are present. kp (T, 12, 3) -> xy (T, 2) (NaN), confidence (T,) (0)"""
    sel = kp[:, list(idx)]
    ok = np.all(keypoints_present(sel), axis=1)
    xy = np.where(ok[:, None], np.where(ok[:, None, None], sel[..., :2], 0.0).mean(axis=1), np.nan)
    return xy, np.where(ok, sel[..., 2].min(axis=1), 0.0)


def _observations(ep12: np.ndarray, z: np.ndarray, cfg: AutoCameraConfig) -> tuple[_Observations, dict[str, int]]:
    """Model points of the usable frames, and the number of frames rejected for each reason.

    ep12 (T, 12, 3) pixels + confidence; z (4,) model point heights.
    """
    pts = [_point(ep12, _ANKLES), _point(ep12, _KNEES), _point(ep12, (_MID_HIP,)), _point(ep12, (_NECK,))]
    xy = np.stack([p[0] for p in pts], axis=1)  # (T, 4, 2)
    conf = np.stack([p[1] for p in pts], axis=1)  # (T, 4)
    valid = conf > 0
    if not cfg.use_knees:
        valid[:, 1] = False
    essential = valid[:, [0, 2, 3]].all(axis=1)
    with np.errstate(invalid="ignore"):
        lower = xy[:, 2] - xy[:, 0]  # mid-ankle -> mid-hip
        upper = xy[:, 3] - xy[:, 2]  # mid-hip -> neck
        size = np.linalg.norm(xy[:, 3] - xy[:, 0], axis=-1)
        n_low, n_up = np.linalg.norm(lower, axis=-1), np.linalg.norm(upper, axis=-1)
        cos_bend = np.sum(lower * upper, axis=-1) / np.maximum(n_low * n_up, 1e-9)
        ratio = n_up / np.maximum(n_low, 1e-9) / ((z[3] - z[2]) / (z[2] - z[0]))
        head_up = (xy[:, 0, 1] - xy[:, 3, 1]) > 0.5 * size  # image v grows downwards
        small = essential & ~(size >= cfg.min_size_px)
        upright = ((cos_bend >= math.cos(math.radians(cfg.max_bend_deg))) & (ratio >= cfg.ratio_range[0])
                   & (ratio <= cfg.ratio_range[1]) & head_up)
    bent = essential & ~small & ~upright
    frames = np.flatnonzero(essential & ~small & ~bent)
    c = np.maximum(conf[frames], MISSING_CONFIDENCE)
    sigma = np.sqrt((cfg.sigma_px / c) ** 2 + (cfg.eps * size[frames, None]) ** 2)
    v = valid[frames]
    data = _Observations(obs=np.where(v[..., None], xy[frames], 0.0), valid=v, sigma=sigma, frames=frames)
    return data, {"missing_keypoints": int((~essential).sum()), "too_small": int(small.sum()),
                  "not_upright": int(bent.sum())}


# ---------------------------------------------------------------------------------------------- model


@dataclass(frozen=True)
class _Problem:
    """The robust least-squares problem.

    Globals g = (h, pitch, roll[, log f][, 3 gait offsets]); per frame a_t = (log X_t, Y_t).
    """

    data: _Observations
    z: np.ndarray  # (4,) model point heights
    centre: np.ndarray  # (2,) principal point
    log_f0: float
    fit_focal: bool
    focal_prior_sigma: float
    height_prior: tuple[float, float] | None
    loss_scale: float
    direction: np.ndarray | None = None  # (N, 2) unit walking direction on the floor (0 when slow)
    offset_sigma: float = 0.1

    @property
    def n_camera(self) -> int:
        return 4 if self.fit_focal else 3

    @property
    def n_global(self) -> int:
        return self.n_camera + (_N_OFFSETS if self.direction is not None else 0)

    def subset(self, idx: np.ndarray) -> _Problem:
        """The same problem on some of its frames (indices into data.frames)."""
        return replace(self, data=self.data.subset(idx),
                       direction=None if self.direction is None else self.direction[idx])

    def focal(self, g: np.ndarray) -> float:
        return math.exp(g[3]) if self.fit_focal else math.exp(self.log_f0)

    def offsets(self, g: np.ndarray) -> np.ndarray:
        """Forward offsets (m) of the model points from the mid-hip along the walking direction. -> (4,)"""
        if self.direction is None:
            return np.zeros(4)
        k = self.n_camera
        return np.array([g[k], g[k + 1], 0.0, g[k + 2]])

    def project(self, g: np.ndarray, a: np.ndarray, R: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Model pixels (N, 4, 2) and depths (N, 4). g (n_global,), a (N, 2); R: `camera_rotation(g[1], g[2])`
        when already known."""
        if R is None:
            R = camera_rotation(g[1], g[2])
        # x_cam = R (p - C) with C = (0, 0, h) and p = (X, Y, z_m) + d_m (u, 0)
        base = np.exp(a[:, 0:1]) * R[:, 0] + a[:, 1:2] * R[:, 1]  # (N, 3)
        cam = base[:, None, :] + ((self.z - g[0])[:, None] * R[:, 2])[None]  # (N, 4, 3)
        if self.direction is not None:
            cam = cam + self.offsets(g)[None, :, None] * (self.direction @ R[:, :2].T)[:, None, :]
        depth = cam[..., 2]
        px = self.focal(g) * cam[..., :2] / np.maximum(depth, 1e-3)[..., None] + self.centre
        return px, depth

    def residuals(self, g: np.ndarray, a: np.ndarray, R: np.ndarray | None = None) -> np.ndarray:
        """Normalised reprojection residuals, zero for missing points. -> (N, 8)"""
        px, _ = self.project(g, a, R)
        r = (px - self.data.obs) / self.data.sigma[..., None]
        return np.where(self.data.valid[..., None], r, 0.0).reshape(len(a), 8)

    def prior(self, g: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """Priors on the globals as residuals r_p(g) (log camera height, log focal when fitted, gait offsets).
        -> cost 0.5 |r_p|^2, gradient J_p^T r_p (n_global,), Gauss-Newton Hessian J_p^T J_p"""
        n = self.n_global
        rows, jac = [], []
        eye = np.eye(n)
        if self.height_prior is not None:
            median, sigma = self.height_prior
            h = float(g[0])
            # below 1 cm (the camera on or under the floor, which the fit may reach and which is then refused)
            # the prior holds its value at 1 cm
            rows.append(math.log(max(h, 0.01) / median) / sigma)
            jac.append(eye[0] / (sigma * h) if h > 0.01 else 0.0 * eye[0])
        if self.fit_focal:
            rows.append((g[3] - self.log_f0) / self.focal_prior_sigma)
            jac.append(eye[3] / self.focal_prior_sigma)
        for k in range(self.n_camera, n):
            rows.append(g[k] / self.offset_sigma)
            jac.append(eye[k] / self.offset_sigma)
        if not rows:
            return 0.0, np.zeros(n), np.zeros((n, n))
        r, J = np.array(rows), np.array(jac)
        return 0.5 * float(r @ r), J.T @ r, J.T @ J

    def cost(self, g: np.ndarray, a: np.ndarray) -> float:
        """Robust (Cauchy) cost plus the priors."""
        return float(np.sum(_cauchy(self.residuals(g, a), self.loss_scale)[0])) + self.prior(g)[0]

    def bounded(self, g: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clip to the parameter box: h in [-10, 100] m, |pitch| <= 89 deg, |roll| <= 60 deg, focal within 4x
        of the prior, offsets within 0.5 m, X in [0.05, 1e4] m."""
        g, a = g.copy(), a.copy()
        g[0] = np.clip(g[0], -10.0, 100.0)
        g[1] = np.clip(g[1], -math.radians(89.0), math.radians(89.0))
        g[2] = np.clip(g[2], -math.radians(60.0), math.radians(60.0))
        if self.fit_focal:
            g[3] = np.clip(g[3], self.log_f0 - math.log(4.0), self.log_f0 + math.log(4.0))
        g[self.n_camera:] = np.clip(g[self.n_camera:], -0.5, 0.5)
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
    Ja = np.empty(r0.shape + (2,))
    R = camera_rotation(g[1], g[2])
    for k in range(2):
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
    reduced_hessian: np.ndarray  # (n_global, n_global), per-frame unknowns eliminated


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
    eye2 = np.eye(2)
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
        S = C - np.einsum("nji,njk->ik", B, np.linalg.solve(A + 1e-12 * eye2, B))
    return _Solution(g=g, a=a, cost=cost, iterations=it, reduced_hessian=S)


def _init_positions(prob: _Problem, g: np.ndarray) -> np.ndarray:
    """Per-frame floor positions from the apparent size (neck to mid-ankle) along the mid-hip ray.
    -> a (N, 2) = (log X, Y)"""
    d = prob.data
    f = prob.focal(g)
    size = np.linalg.norm(d.obs[:, 3] - d.obs[:, 0], axis=-1)
    depth = f * (prob.z[3] - prob.z[0]) / np.maximum(size, 1.0)
    ray_cam = np.concatenate([(d.obs[:, 2] - prob.centre) / f, np.ones((len(size), 1))], axis=1)
    world = (depth[:, None] * ray_cam) @ camera_rotation(g[1], g[2])
    return np.stack([np.log(np.maximum(world[:, 0], 0.05)), world[:, 1]], axis=1)


def _grid_starts(prob: _Problem, keep: int = 3, max_frames: int = 120) -> list[np.ndarray]:
    """The `keep` best cells of a coarse (pitch, camera height) grid, roll 0, each scored with the per-frame
    positions fitted to at most `max_frames` evenly spread frames while the camera is held. -> [g0]"""
    n = len(prob.data.frames)
    sub = prob.subset(np.unique(np.linspace(0, n - 1, min(n, max_frames)).round().astype(int)))
    scored = []
    for pitch_deg in range(-30, 71, 10):
        for h in np.geomspace(0.25, 10.0, 9):
            g = np.array([h, math.radians(pitch_deg), 0.0] + ([prob.log_f0] if prob.fit_focal else []))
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


# ---------------------------------------------------------------------------------------------- public


def estimate_camera(
    keypoints: KeypointSequence,
    height: float,
    *,
    focal_px: float | None = None,
    fov_deg: float | None = None,
    config: AutoCameraConfig | None = None,
) -> AutoCamera:
    """Estimate the camera (intrinsics, height, pitch, roll) from an upright person on a flat floor.

    keypoints: the detected person, any keypoint format, T frames (`.ep12()` gives (T, 12, 3) pixels +
    confidence; points with confidence < 0.1 or NaN coordinates are missing); the image size comes from it.
    height: the person's stature (m). focal_px: known focal (px); fov_deg: known horizontal field of view
    (deg) instead; with neither, the `DEFAULT_FOV_DEG` prior (and the focal is fitted around it).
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
    W, H = keypoints.width, keypoints.height
    if focal_px is not None:
        if not (isinstance(focal_px, int | float) and math.isfinite(focal_px) and focal_px > 0):
            raise AutoCameraError(f"focal_px: must be a positive number of pixels, got {focal_px!r}")
        f0, source = float(focal_px), "given"
    else:
        fov = DEFAULT_FOV_DEG if fov_deg is None else fov_deg
        if not (isinstance(fov, int | float) and math.isfinite(fov) and 1.0 <= fov < 179.0):
            raise AutoCameraError(f"fov_deg: the horizontal field of view must be in [1, 179) degrees, got {fov!r}")
        f0 = 0.5 * W / math.tan(math.radians(fov) / 2.0)
        source = "prior" if fov_deg is None else "fov"
    fit_focal = source == "prior" and cfg.estimate_focal

    z = point_heights(float(height), keypoints.format)
    data, rejected = _observations(keypoints.ep12(), z, cfg)
    n = len(data.frames)
    if n < cfg.min_frames:
        why = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in rejected.items())
        raise AutoCameraError(
            f"camera auto: {n} usable frame(s) of {len(keypoints)}, need at least {cfg.min_frames} showing an "
            f"upright person with the neck (shoulders), mid-hip and both ankles seen (confidence >= "
            f"{MISSING_CONFIDENCE}); frames rejected: {why}"
        )
    prob = _Problem(data=data, z=z, centre=np.array([0.5 * W, 0.5 * H]), log_f0=math.log(f0), fit_focal=fit_focal,
                    focal_prior_sigma=cfg.focal_prior_sigma, height_prior=cfg.height_prior,
                    loss_scale=cfg.loss_scale, offset_sigma=cfg.offset_sigma)
    starts = _grid_starts(prob)
    sol = min((_solve(prob, g0, _init_positions(prob, g0), max_iter=cfg.max_iter) for g0 in starts),
              key=lambda s: s.cost)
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
    try:
        var = np.diag(np.linalg.inv(sol.reduced_hessian))
    except np.linalg.LinAlgError:
        var = np.full(prob.n_global, np.inf)
    std = np.sqrt(np.where(var >= 0, var, np.inf))
    f = prob.focal(sol.g)
    offsets = prob.offsets(sol.g)
    return AutoCamera(
        camera=auto_camera(h, math.degrees(pitch), math.degrees(roll), f, W, H), camera_height=h,
        pitch_deg=math.degrees(pitch), roll_deg=math.degrees(roll), focal_px=f, frames_used=n,
        residual_px=float(np.sqrt(np.mean(err[data.valid] ** 2))),
        focal_source="estimated" if fit_focal else source,
        std={"camera_height": float(std[0]), "pitch_deg": math.degrees(std[1]), "roll_deg": math.degrees(std[2]),
             "focal_px": float(std[3] * f) if fit_focal else 0.0},
        rejected=rejected,
        gait_offsets={"mid_ankle": float(offsets[0]), "mid_knee": float(offsets[1]), "neck": float(offsets[3])},
        inlier_fraction=float(np.mean((err / data.sigma)[data.valid] < 3.0)),
    )
