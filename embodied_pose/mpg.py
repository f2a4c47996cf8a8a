"""Multi-step projection gradient (MPG): how the pose should move to explain the next 2D keypoints.

From the current (simulated) pose q_t, K damped Gauss-Newton descent steps on

    L(q) = sum_k w_k rho(||pi(kp_k(q)) - u_k||) / f^2                       (reprojection, pixels / focal)
         + sum_d lambda_d (q_d - q_t,d)^2                                    (stay near the current state)
         + sum_d nu_d (q_d - q_rest,d)^2                   (joints drift to the neutral standing pose, arms down)
         + (|u_xy(q)| / sigma_up)^2 / f^2                                   (pelvis up axis u near vertical)
         + floor / stance-ankle rows                                         (see MPGConfig)
         + mu ||r_root(q) - r_cue||^2   (optional root-orientation cue: learned, or the travel direction)

over all 75 dofs, using the analytic keypoint Jacobian (body.kinematics) chained with the
camera's projection Jacobian. The step size is adapted: it starts at 1, is halved while the loss
rises, and regrows after an accepted step. After each step the root translation is re-solved by
linear least squares over the visible keypoints (at least `min_visible`), with the change from q_t
capped at `max_root_speed / fps`; its tie to the start is a weak isotropic prior, or a root filter's
prediction and information (`root_prior`, embodied_pose.root_kalman), and the least squares' own normal
equations at the final pose are returned as that filter's measurement. Keypoints with confidence < 0.1
are ignored; w_k is the confidence,
rho a Huber function. With too few visible keypoints phi is zero and the body coasts.

Output: phi = q_K - q_t (75), the increment the kinematic policy turns into a target pose.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from embodied_pose.body.keypoints import KEYPOINT_WEIGHTS, MISSING_CONFIDENCE, keypoint_weights, keypoints_present
from embodied_pose.body.kinematics import check_pose, keypoints_jacobian
from embodied_pose.body.rotations import axis_angle_to_matrix, left_jacobian, skew
from embodied_pose.body.skeleton import NUM_JOINTS, PARENTS, POSE_DIM, Body, ancestor_mask, neutral_pose
from embodied_pose.camera import Camera
from embodied_pose.pose_prior import PosePrior

_ANKLES = np.array([10, 11])  # R_ankle, L_ankle in the 12 keypoints


def unobserved_joints() -> np.ndarray:
    """Joints whose rotation moves none of the 12 keypoints (e.g. wrists, ankles, neck, head).
    -> (24,) bool"""
    moves = ancestor_mask(PARENTS)  # [d, i]: rotating joint i moves joint d (i ancestor-or-self of d)
    strict = moves & ~np.eye(NUM_JOINTS, dtype=bool)
    sources = np.abs(KEYPOINT_WEIGHTS).sum(axis=0) > 0  # joints that enter some keypoint
    observed = (strict & sources[:, None]).any(axis=0)
    observed[0] = True  # the root orientation moves everything
    return ~observed


@dataclass(frozen=True)
class MPGConfig:
    """Every number of the MPG (see the module docstring)."""

    steps: int = 5
    min_confidence: float = MISSING_CONFIDENCE
    min_visible: int = 3
    huber_px: float = 15.0
    stay_weight: float = 5e-4  # lambda for observed joint dofs (per rad^2, relative to a (1 px / f)^2 residual)
    stay_weight_root: float = 1e-3
    neutral_weight: float = 1e-2  # nu: pulls joints no keypoint observes towards the neutral standing pose
    posture_weight: float = 1e-3  # the same pull on the observed joints (depth ambiguities resolve towards standing)
    # weight of a learned pose prior's Mahalanobis penalty (embodied_pose.pose_prior; used when the MPG is
    # given a prior, and then replaces the posture pull on the observed joints)
    pose_prior_weight: float = 3.5e-5
    unobserved_stay_weight: float = 1e-2
    damping: float = 1e-6  # Levenberg-Marquardt diagonal
    max_rotation_step: float = 0.5  # rad, largest change of one dof in one descent step
    max_root_speed: float = 4.0  # m/s, cap on the change of the root translation per frame
    translation_prior: float = 1e-4  # ties the translation least squares to the current one (1/m^2)
    translation_stay_weight: float = 1e-6  # per m^2 in the descent step (the least squares re-solves it)
    cue_weight: float = 1e-2
    floor_sigma: float = 0.02  # m: a lowest-ankle height error of floor_sigma costs as much as 1 px
    stance_sigma: float = 0.05  # m: a stance-ankle slide of stance_sigma costs as much as 1 px (0: off)
    stance_height: float = 0.03  # m: the lower ankle stands when within this of its support height
    upright_sigma: float = 0.025  # rad: a pelvis tilt from vertical of upright_sigma costs as much as 1 px (0: off)
    min_step_size: float = 1.0 / 64
    tolerance: float = 1e-2  # stop early when a step lowers the loss by less than this fraction


@dataclass
class MPGResult:
    """phi (75) the pose increment; pose (75) = q_t + phi; loss before/after; visible count;
    steps accepted; coasted when too few keypoints were visible."""

    phi: np.ndarray
    pose: np.ndarray
    loss_start: float
    loss_end: float
    visible: int
    accepted_steps: int
    coasted: bool
    reprojection_px: float = field(default=float("nan"))
    # the root least squares at the final pose, without its prior: normal equations (A^T A (3, 3), A^T b (3,))
    # in pixels^2 (residuals of 1 px cost 1), the measurement a root filter fuses (None when coasting)
    root_normal_equations: tuple[np.ndarray, np.ndarray] | None = None


def root_translation_normal_equations(
    camera: Camera, keypoints_rel: np.ndarray, normalised: np.ndarray, weights: np.ndarray,
    depth_guess: np.ndarray, height_row: tuple[float, float] | None = None,
    xy_row: tuple[np.ndarray, float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Normal equations (A^T A (3, 3), A^T b (3,)) of the root translation's least squares ||A t - b||^2.

    For keypoint k at world position t + y_k, the camera point is x = R (t + y_k) + t_cam and the
    observation (a, b) = (x1 / x3, x2 / x3) gives two linear equations (R1 - a R3)(t + y_k) + t1 - a t3 = 0
    (and the same with b, R2, t2). Rows are weighted by sqrt(w_k) / depth_k (depths at t = depth_guess)
    so the residual is close to the geometric one, in normalised image coordinates; height_row =
    (z_target, scale) adds the row scale * (t_z - z_target) (e.g. the lowest ankle standing on its
    support); xy_row = (xy_target (2,), scale) the rows scale * (t_xy - xy_target) (e.g. the stance
    ankle staying where it stood). keypoints_rel (K, 3) = keypoints minus the current translation;
    normalised (K, 2); weights (K,); depth_guess (3,).
    """
    R, tc = camera.R, camera.t
    depth = np.maximum((keypoints_rel + depth_guess) @ R[2] + tc[2], 0.1)
    scale = np.sqrt(weights) / depth
    rows, rhs = [], []
    for c in (0, 1):
        a = normalised[:, c : c + 1]
        A = R[c][None, :] - a * R[2][None, :]  # (K, 3)
        b = -(np.einsum("kj,kj->k", A, keypoints_rel) + tc[c] - a[:, 0] * tc[2])
        rows.append(A * scale[:, None])
        rhs.append(b * scale)
    if height_row is not None:
        z_target, k = height_row
        rows.append(np.array([[0.0, 0.0, k]]))
        rhs.append(np.array([k * z_target]))
    if xy_row is not None:
        xy_target, k = xy_row
        rows.append(np.array([[k, 0.0, 0.0], [0.0, k, 0.0]]))
        rhs.append(k * np.asarray(xy_target, dtype=float))
    A = np.concatenate(rows)
    b = np.concatenate(rhs)
    return A.T @ A, A.T @ b


class MultiStepProjectionGradient:
    """MPG for one body seen by one camera. `increment(pose, keypoints, fps)` -> MPGResult."""

    def __init__(self, body: Body, camera: Camera, config: MPGConfig | None = None,
                 support_height: Callable[[np.ndarray], np.ndarray] | None = None,
                 pose_prior: PosePrior | None = None, keypoint_format: str = "ep12") -> None:
        """support_height: (N, 3) points -> (N,) height of the surface the point would stand on
        (default: the floor, z = 0); pose_prior: a learned Gaussian over the joint rotations;
        keypoint_format: the detector format the 12 keypoints came from (its mid-hip definition)."""
        self.body = body
        self.support_height = support_height or (lambda p: np.zeros(p.shape[:-1]))
        self._ankle_height = float(body.rest_joints[7, 2])
        self.camera = camera
        self.config = cfg = config or MPGConfig()
        unobs = unobserved_joints()
        dof_joint = np.repeat(np.arange(NUM_JOINTS), 3)  # rotation dof d (0..71) -> joint
        stay = np.where(unobs[dof_joint], cfg.unobserved_stay_weight, cfg.stay_weight)
        stay[:3] = cfg.stay_weight_root
        self.pose_prior = pose_prior
        self._keypoint_weights = keypoint_weights(keypoint_format)
        self._prior_H = None
        if pose_prior is not None and cfg.pose_prior_weight > 0:
            self._prior_H = np.zeros((POSE_DIM, POSE_DIM))
            self._prior_H[6:, 6:] = cfg.pose_prior_weight * pose_prior.precision
            self._prior_mean = np.concatenate([np.zeros(6), pose_prior.mean])
        posture = 0.0 if self._prior_H is not None else cfg.posture_weight
        neutral = np.where(unobs[dof_joint], cfg.neutral_weight, posture)
        neutral[:3] = 0.0
        # per pose dof (75): translation first (metres), then rotations (radians)
        self._stay = np.concatenate([np.full(3, cfg.translation_stay_weight), stay])
        self._neutral = np.concatenate([np.zeros(3), neutral])
        self._rest = neutral_pose(body)  # only its joint rotations are used (the root dofs carry no weight)
        self._focal = float(camera.K[0, 0])

    def _loss(self, px: np.ndarray, obs: np.ndarray, w: np.ndarray, q: np.ndarray, q0: np.ndarray,
              cue: np.ndarray | None, cue_weight: float, prior_residual_px: np.ndarray) -> float:
        r = np.linalg.norm(px - obs, axis=-1)
        huber = self.config.huber_px
        rho = np.where(r <= huber, r * r, 2 * huber * r - huber * huber)
        loss = float(np.sum(w * rho) + np.sum(prior_residual_px**2)) / self._focal**2
        loss += float(np.sum(self._stay * (q - q0) ** 2) + np.sum(self._neutral * (q - self._rest) ** 2))
        if self._prior_H is not None:
            d = q - self._prior_mean
            loss += float(d @ self._prior_H @ d)
        if cue is not None:
            loss += cue_weight * float(np.sum((q[3:6] - cue) ** 2))
        return loss

    def increment(self, pose: np.ndarray, keypoints: np.ndarray, fps: float,
                  root_orientation_cue: np.ndarray | None = None, prediction: np.ndarray | None = None,
                  cue_confidence: float = 1.0,
                  root_prior: tuple[np.ndarray, np.ndarray] | None = None,
                  contact: np.ndarray | None = None) -> MPGResult:
        """pose (75) current state q_t; keypoints (12, 3) observed (x, y, confidence) of frame t+1;
        root_orientation_cue (3,) optional axis-angle of the root (a learned model's or the travel-direction
        cue of embodied_pose.heading_cue), weighted by cue_weight * cue_confidence; prediction (75)
        optional guess of q_{t+1} (e.g. constant velocity) that the descent starts from and the stay
        prior is centred on (default q_t); root_prior = (centre (3,), information (3, 3) in pixels^2 per m^2)
        replaces the weak tie of the root translation to the start (a root filter's prediction). phi is
        always relative to q_t. contact (2,) for (R_ankle, L_ankle): 1 the ankle is still in the image,
        0 it moves, NaN unknown (`embodied_pose.contact_cue`): a moving ankle is not the stance anchor
        (when both move there is none) and not the one the floor row holds on its support (when both
        move, the lower one is). -> MPGResult"""
        cfg = self.config
        cue_weight = cfg.cue_weight * float(cue_confidence)
        q_state = check_pose(pose, "MPG pose").copy()
        q0 = q_state if prediction is None else check_pose(prediction, "MPG prediction").copy()
        kp_obs = np.asarray(keypoints, dtype=float)
        if kp_obs.shape != (12, 3):
            raise ValueError(f"MPG keypoints must be (12, 3), got {kp_obs.shape}")
        visible = keypoints_present(kp_obs, cfg.min_confidence)
        n_vis = int(visible.sum())
        if n_vis < cfg.min_visible:
            return MPGResult(np.zeros(POSE_DIM), q_state, float("nan"), float("nan"), n_vis, 0, True)
        obs = kp_obs[visible, :2]
        w = kp_obs[visible, 2]
        normalised = self.camera.normalized_coordinates(obs)
        cap = cfg.max_root_speed / fps

        floor_scale = 1.0 / (cfg.floor_sigma * self._focal)
        moving = np.zeros(2, dtype=bool) if contact is None else np.asarray(contact, dtype=float) == 0.0

        stance_scale = 1.0 / (max(cfg.stance_sigma, 1e-9) * self._focal)
        upright_scale = 1.0 / (max(cfg.upright_sigma, 1e-9) * self._focal)
        # per frame, from the start pose: support height under each ankle, and the stance ankle (the lower
        # one, standing within stance_height of its support) with its horizontal position as an anchor
        frame_info: dict = {}
        if root_prior is None:
            prior_centre, prior_information = q0[:3], cfg.translation_prior * np.eye(3)
        else:
            prior_centre = np.asarray(root_prior[0], dtype=float)
            prior_information = np.asarray(root_prior[1], dtype=float) / self._focal**2

        def evaluate(q: np.ndarray, solve_translation: bool):
            kp, J = keypoints_jacobian(self.body, q, self._keypoint_weights)
            heights = np.where(moving, np.inf, kp[_ANKLES, 2]) if not moving.all() else kp[_ANKLES, 2]
            if not frame_info:
                frame_info["support"] = np.asarray(self.support_height(kp[_ANKLES]), dtype=float)
                low = int(np.argmin(heights))
                standing = kp[_ANKLES[low], 2] - frame_info["support"][low] - self._ankle_height < cfg.stance_height
                standing = standing and not moving[low]
                frame_info["anchor"] = (_ANKLES[low], kp[_ANKLES[low], :2].copy()) if standing else None
            lower = int(np.argmin(heights))
            ankle = _ANKLES[lower]
            ankle_target = float(frame_info["support"][lower]) + self._ankle_height
            anchor = frame_info["anchor"] if cfg.stance_sigma > 0 else None
            if solve_translation:
                rel = kp[visible] - q[:3]
                z_target = ankle_target - (kp[ankle, 2] - q[2])
                xy_row = None
                if anchor is not None:
                    xy_row = (anchor[1] - (kp[anchor[0], :2] - q[:2]), stance_scale)
                H, g = root_translation_normal_equations(self.camera, rel, normalised, w, prior_centre,
                                                         height_row=(z_target, floor_scale), xy_row=xy_row)
                frame_info["normal"] = (H * self._focal**2, g * self._focal**2)
                t = np.linalg.solve(H + prior_information, g + prior_information @ prior_centre)
                step = t - q0[:3]
                norm = np.linalg.norm(step)
                if norm > cap:
                    t = q0[:3] + step * (cap / norm)
                kp = kp + (t - q[:3])  # the rotation Jacobian does not depend on the translation
                q = q.copy()
                q[:3] = t
            px, Jp = self.camera.project_jacobian(kp[visible])
            # prior residuals in "pixels": lower ankle on its support, stance ankle where it stood
            res = [(kp[ankle, 2] - ankle_target) / cfg.floor_sigma]
            rows = [J[ankle, 2, :] * floor_scale]
            if anchor is not None:
                res.extend((kp[anchor[0], :2] - anchor[1]) / cfg.stance_sigma)
                rows.extend(J[anchor[0], :2, :] * stance_scale)
            if cfg.upright_sigma > 0:
                # the pelvis up axis u = R e_z leans by (u_x, u_y); du = -skew(u) J_l(r) dr
                up = axis_angle_to_matrix(q[3:6])[:, 2]
                d_up = np.zeros((2, POSE_DIM))
                d_up[:, 3:6] = (-skew(up) @ left_jacobian(q[3:6]))[:2] * upright_scale
                res.extend(up[:2] / cfg.upright_sigma)
                rows.extend(d_up)
            res_px = np.asarray(res)
            loss = self._loss(px, obs, w, q, q0, root_orientation_cue, cue_weight, res_px)
            dt = q[:3] - prior_centre
            loss += float(dt @ prior_information @ dt)
            return q, px, J[visible], Jp, loss, (np.asarray(rows), res_px / self._focal)

        q, px, J, Jp, loss, floor_row = evaluate(q0, solve_translation=True)
        normal = frame_info["normal"]
        loss_start = loss
        alpha = 1.0
        accepted = 0
        for _ in range(cfg.steps):
            if not np.all(np.isfinite(px)):
                break
            # IRLS weights of the Huber loss, in units of (pixel / focal)^2
            r = np.linalg.norm(px - obs, axis=-1)
            irls = w * np.where(r <= cfg.huber_px, 1.0, cfg.huber_px / np.maximum(r, 1e-9)) / self._focal**2
            Jpix = np.einsum("kcd,kdp->kcp", Jp, J)  # (K, 2, 75)
            sw = np.sqrt(irls)[:, None, None]
            Jw = np.vstack([(Jpix * sw).reshape(-1, POSE_DIM), floor_row[0]])
            rw = np.append(((px - obs) * sw[:, :, 0]).reshape(-1), floor_row[1])
            diag = self._stay + self._neutral + cfg.damping
            H = Jw.T @ Jw + np.diag(diag)
            g = Jw.T @ rw + self._stay * (q - q0) + self._neutral * (q - self._rest)
            if self._prior_H is not None:
                H += self._prior_H
                g += self._prior_H @ (q - self._prior_mean)
            if root_orientation_cue is not None:
                H[3:6, 3:6] += cue_weight * np.eye(3)
                g[3:6] += cue_weight * (q[3:6] - root_orientation_cue)
            delta = -np.linalg.solve(H, g)
            biggest = np.max(np.abs(delta[3:]))
            if biggest > cfg.max_rotation_step:
                delta *= cfg.max_rotation_step / biggest
            while alpha >= cfg.min_step_size:
                trial = q.copy()
                trial += alpha * delta
                q_new, px_new, J_new, Jp_new, loss_new, floor_new = evaluate(trial, solve_translation=True)
                if loss_new <= loss:
                    converged = loss - loss_new < cfg.tolerance * loss
                    q, px, J, Jp, loss, floor_row = q_new, px_new, J_new, Jp_new, loss_new, floor_new
                    normal = frame_info["normal"]
                    accepted += 1
                    alpha = min(1.0, 2.0 * alpha)
                    break
                alpha *= 0.5
            else:
                break
            if converged:
                break
        reproj = float(np.mean(np.linalg.norm(px - obs, axis=-1)))
        return MPGResult(q - q_state, q, loss_start, loss, n_vis, accepted, False, reproj, normal)
