"""The streaming, causal estimator: `Estimator.step(keypoints) -> FrameResult`, one video frame at a time.

For frame t -> t+1 (see docs/DESIGN.md): the MPG turns the next frame's 2D keypoints into a pose
increment phi_t from the simulated pose q_t; the occupancy grid o_t describes the furniture around the
pelvis; the kinematic policy proposes the target q~_{t+1}; the controller drives the simulated
humanoid towards it for one frame of physics (floor and scene contacts). Balance is lost when the mean
distance of the 24 joints between simulation and target exceeds `balance_threshold`: the frame counts
as failed and the simulation restarts at the target. With ``physics=False`` the same loop runs
without simulation (the kinematic-only baseline): the state is the target itself.

Around those stages: a Kalman filter of the root translation (`root_kalman`) gives the MPG's root
solve its prior and takes the solve's normal equations as its measurement; the kinematic step's
target gets level feet (`policy.flat_feet`), its stance ankles held where they touched down
(`policy.foot_lock`) and is lifted out of the floor; the first `physics_warmup_s` after `reset` run
kinematically, then the simulation starts at the target with the filter's velocity (as it does after
a balance failure).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from embodied_pose.body.keypoints import keypoints_present
from embodied_pose.body.kinematics import check_pose, forward_kinematics, keypoints_from_joints
from embodied_pose.body.rotations import axis_angle_to_matrix, heading_angle
from embodied_pose.body.skeleton import Body
from embodied_pose.camera import Camera
from embodied_pose.contact_cue import ANKLE_KEYPOINTS, ContactCue, ContactCueConfig
from embodied_pose.control.controller import ControllerConfig
from embodied_pose.control.learned import make_controller
from embodied_pose.control.simulation import Simulation
from embodied_pose.heading_cue import HeadingCueConfig, TravelHeadingCue
from embodied_pose.humanoid.qpos import pose_to_qpos, poses_to_qvel
from embodied_pose.initialisation import InitConfig, auto_initialise
from embodied_pose.mpg import MPGConfig, MultiStepProjectionGradient
from embodied_pose.orientation_tcn import make_orientation_cue
from embodied_pose.policy import KinematicPolicy, PolicyConfig
from embodied_pose.policy.flat_feet import flat_feet
from embodied_pose.policy.foot_lock import FootLock, FootLockConfig
from embodied_pose.policy.learned import make_kinematic_policy
from embodied_pose.policy.swing_clearance import SwingClearanceConfig, swing_clearance
from embodied_pose.pose_prior import load_pose_prior
from embodied_pose.result import SequenceResult
from embodied_pose.root_kalman import RootKalmanConfig, RootKalmanFilter
from embodied_pose.scene.occupancy import occupancy_grid
from embodied_pose.scene.primitives import Scene
from embodied_pose.scene.sdf import CompiledScene, compile_scene, scene_sdf

STAGES = ("mpg", "occupancy", "policy", "control", "frame")
_FOOT_JOINTS = np.array([7, 8, 10, 11])  # L/R ankle, L/R foot


#: frame rates the estimator accepts: the physics steps 1/fps per frame (1 fps: 450 substeps; 480: one)
MIN_FPS, MAX_FPS = 1.0, 480.0


def check_fps(fps: float) -> float:
    """The frame rate, refused (EstimatorError) outside MIN_FPS..MAX_FPS: a wrong header or --fps. -> fps"""
    value = float(fps)
    if not (np.isfinite(value) and MIN_FPS <= value <= MAX_FPS):
        raise EstimatorError(f"frame rate {fps:g} fps is outside {MIN_FPS:g}-{MAX_FPS:g} fps: the file's fps field or "
                             "--fps is wrong (a video's frame rate, e.g. 25, 30 or 60)")
    return value


class EstimateInterrupted(KeyboardInterrupt):
    """An interrupt (Ctrl-C) during `estimate_sequence`: `result` holds the frames done (``partial`` set),
    `frames_total` the sequence's length. Uncaught, it is the interrupt it came from."""

    def __init__(self, result: SequenceResult, frames_total: int) -> None:
        super().__init__(f"interrupted after {len(result)} of {frames_total} frames")
        self.result = result
        self.frames_total = frames_total


class EstimatorError(ValueError):
    """Inputs the estimator cannot work with (e.g. the person behind the camera)."""


@dataclass(frozen=True)
class EstimatorConfig:
    """Every setting of the estimator, one dataclass per stage."""

    mpg: MPGConfig = field(default_factory=MPGConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    # the kinematic policy: "model-based" (target = q_t + phi_t), "learned" (the shipped network,
    # embodied_pose/data/policy) or a weights file (embodied_pose.policy.learned)
    kinematic_policy: str = "model-based"
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    # the humanoid controller: "model-based" (`ModelBasedController` with `controller`), "learned" (the shipped
    # PPO correction of it, embodied_pose/data/controller) or a weights file (embodied_pose.control.learned)
    humanoid_controller: str = "model-based"
    init: InitConfig = field(default_factory=InitConfig)
    heading_cue: HeadingCueConfig = field(default_factory=HeadingCueConfig)
    # the MPG's root-orientation cue: "learned" (the shipped orientation TCN, embodied_pose.orientation_tcn), a
    # TCN weights file, or "travel" (the travel-direction cue, `heading_cue`); bench/RESULTS.md: the TCN
    root_orientation: str = "learned"
    # which ankles stand still in the image (embodied_pose.contact_cue): the MPG's floor row and stance
    # anchor and the foot lock leave a moving one free to swing
    contact_cue: ContactCueConfig = field(default_factory=ContactCueConfig)
    # a simulated foot that must travel to its target is lifted over the floor (policy.swing_clearance)
    swing_clearance: SwingClearanceConfig = field(default_factory=SwingClearanceConfig)
    root_filter: RootKalmanConfig = field(default_factory=RootKalmanConfig)
    physics: bool = True
    occupancy: bool = True
    # the learned pose prior in the MPG: "" = none (the posture pull towards standing), "default" = the
    # shipped CMU prior (embodied_pose/data/pose_prior_cmu.npz), or a prior npz path
    pose_prior: str = "default"
    init_with_prior: bool = False  # the auto-init's refinement uses the pose prior too
    balance_threshold: float = 0.3
    physics_hz: float = 450.0
    # where the MPG descent starts (and its stay prior is centred): 0 = the simulated state q_t (the
    # paper's choice), 1 = the previous target q~_t; phi is always relative to the simulated state. None = the
    # kinematic policy's own (`KinematicPolicy.target_continuity`: 1 model-based, 0 learned)
    target_continuity: float | None = None
    # the MPG's start is moved on by this fraction of the last frame's root-target motion (constant velocity)
    root_velocity_prediction: float = 0.0
    # seconds after `reset` that run kinematically (the state is the target) before the simulation starts at
    # the target with the root filter's velocity: a body started at rest lags a walking target by its stride
    physics_warmup_s: float = 0.5
    # after the body coasted this long (s), the first frame seen well enough again (InitConfig.min_visible
    # keypoints) starts afresh from its own fit, as at the start, instead of the MPG dragging the body to where
    # the person is now (or to whoever the detector follows now); None: never
    reinit_after_coast_s: float | None = 0.5
    # every target is lifted so that no ankle or toe is inside the floor or furniture it stands on: a sunk
    # target makes the controller pull the standing body into the floor (weight support withdrawn)
    lift_targets: bool = True
    # the ankle and toe rotations (no keypoint sees them) set so the feet lie level (policy.flat_feet)
    flat_feet: bool = True
    # stance ankles of the targets held where they touched down (policy.foot_lock)
    foot_lock: FootLockConfig = field(default_factory=FootLockConfig)

    def to_dict(self) -> dict:
        """JSON-ready nested dict."""
        return asdict(self)


@dataclass
class FrameResult:
    """One estimated frame: pose (75) simulated; target_pose (75); joints (24, 3); keypoints3d (12, 3);
    qpos (nq,) MuJoCo state (empty without physics); failed (balance lost, reset); coasted (too few
    keypoints); residual_force (fraction of body weight); visible keypoints; reprojection_px after the
    MPG; timings_ms per stage."""

    pose: np.ndarray
    target_pose: np.ndarray
    joints: np.ndarray
    keypoints3d: np.ndarray
    qpos: np.ndarray
    failed: bool
    coasted: bool
    residual_force: float
    visible: int
    reprojection_px: float
    timings_ms: dict[str, float]


def _support_height(compiled: CompiledScene) -> Callable[[np.ndarray], np.ndarray]:
    """Height of the surface under a point: z - sdf(point), clipped to [0, z] (floor z = 0 included).
    Exact above horizontal faces (a foot over a step or the floor)."""

    def support(points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        return np.clip(p[..., 2] - scene_sdf(compiled, p), 0.0, np.maximum(p[..., 2], 0.0))

    return support


def lift_out_of_support(body: Body, pose: np.ndarray, support: Callable[[np.ndarray], np.ndarray],
                        joints: np.ndarray | None = None) -> np.ndarray:
    """The pose lifted so that no ankle or foot joint is below its rest height over the support under it
    (the simulation must not start inside the floor). pose (75,); support: points (N, 3) -> heights (N,);
    joints (24, 3) the pose's joints when already known. -> (75,)"""
    feet = (forward_kinematics(body, pose).joints if joints is None else joints)[_FOOT_JOINTS]
    floor = support(feet) + body.rest_joints[_FOOT_JOINTS, 2]
    lift = float(np.max(floor - feet[:, 2]))
    if lift <= 0.0:
        return pose
    lifted = np.array(pose, dtype=float)
    lifted[2] += lift
    return lifted


class Estimator:
    """Causal estimator for one person seen by one camera in one scene.

    `reset(init_pose)` starts a sequence at a known pose; `step(keypoints)` consumes the next frame's
    12 keypoints (12, 3) = (x, y, confidence) and returns a FrameResult.
    """

    def __init__(self, camera: Camera, scene: Scene, body: Body, config: EstimatorConfig | None = None, *,
                 fps: float = 30.0, keypoint_format: str = "ep12", policy: KinematicPolicy | None = None) -> None:
        """keypoint_format: the detector format the 12 keypoints were mapped from (its mid-hip definition);
        policy: a kinematic policy object instead of the one `config.kinematic_policy` names (a trainer's)."""
        self.camera, self.scene, self.body = camera, scene, body
        self.config = cfg = config or EstimatorConfig()
        self.fps = float(fps)
        self.compiled_scene = compile_scene(scene)
        self.support = _support_height(self.compiled_scene)
        prior = None
        if cfg.pose_prior:
            prior = load_pose_prior() if cfg.pose_prior == "default" else load_pose_prior(cfg.pose_prior)
        self.keypoint_format = keypoint_format
        self.mpg = MultiStepProjectionGradient(body, camera, cfg.mpg, support_height=self.support, pose_prior=prior,
                                               keypoint_format=keypoint_format)
        self.policy = (policy if policy is not None
                       else make_kinematic_policy(cfg.kinematic_policy, body, self.fps, camera, cfg.policy))
        self.target_continuity = float(cfg.target_continuity if cfg.target_continuity is not None
                                       else self.policy.target_continuity)
        self.heading_cue = (TravelHeadingCue(self.fps, cfg.heading_cue) if cfg.root_orientation == "travel"
                            else make_orientation_cue(cfg.root_orientation, camera))
        self.contact_cue = ContactCue(self.fps, cfg.contact_cue) if cfg.contact_cue.enabled else None
        self.root_filter = RootKalmanFilter(self.fps, cfg.root_filter) if cfg.root_filter.enabled else None
        self.foot_lock = FootLock(body, self.support, cfg.foot_lock, camera) if cfg.foot_lock.enabled else None
        self.sim = Simulation(body, scene, fps=self.fps, physics_hz=cfg.physics_hz) if cfg.physics else None
        self.controller = make_controller(cfg.humanoid_controller, cfg.controller) if cfg.physics else None
        self._state: np.ndarray | None = None
        self._previous_target: np.ndarray | None = None

    # ------------------------------------------------------------------ helpers
    def check_in_front(self, pose: np.ndarray, what: str = "initial pose") -> None:
        """Raise EstimatorError when the pose's keypoints are not in front of the camera."""
        kp = keypoints_from_joints(forward_kinematics(self.body, pose).joints)
        depth = self.camera.to_camera(kp)[:, 2]
        if np.any(depth <= 0.05):
            raise EstimatorError(
                f"the camera sees the {what} from behind the image plane (keypoint depths "
                f"{np.round(depth, 2).tolist()} m): check the camera's R and t (world -> camera) and its frame"
            )

    def _frame(self, pose: np.ndarray, target: np.ndarray, joints: np.ndarray, failed: bool, coasted: bool,
               force: float, visible: int, reproj: float, timings: dict[str, float]) -> FrameResult:
        if self.sim is None:
            qpos = np.zeros(0)
        elif self._warmup_left > 0:  # not simulated yet: the state is the target
            qpos = pose_to_qpos(pose, self.sim.indices)
        else:
            qpos = self.sim.qpos
        return FrameResult(pose, target, joints, keypoints_from_joints(joints), qpos, failed, coasted, force,
                           visible, reproj, timings)

    # ------------------------------------------------------------------ API
    def reset(self, init_pose: np.ndarray) -> FrameResult:
        """Start at `init_pose` (75,) with zero velocity. -> the FrameResult of that first frame"""
        pose = check_pose(init_pose, "initial pose").copy()
        if pose.shape != (75,):
            raise EstimatorError(f"initial pose must be (75,), got {pose.shape}")
        self.check_in_front(pose)
        self.policy.reset()
        self.heading_cue.reset(pose[:2])
        if self.contact_cue is not None:
            self.contact_cue.reset()
        if self.root_filter is not None:
            self.root_filter.reset(pose[:3])
        if self.foot_lock is not None:
            self.foot_lock.reset()
        if self.sim is not None:
            self.sim.reset(pose)
            self.controller.reset()
            pose = self.sim.pose()
            joints = self.sim.joints()
        else:
            joints = forward_kinematics(self.body, pose).joints
        self._state = pose
        self._previous_target = pose.copy()
        self._root_step = np.zeros(3)
        self._warmup_left = int(self.config.physics_warmup_s * self.fps + 0.5) if self.sim is not None else 0
        return self._frame(pose, pose.copy(), joints, False, False, 0.0, 0, float("nan"), {})

    def _lifted(self, target: np.ndarray, target_joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The target (75,) and its joints (24, 3) lifted out of the support (`lift_out_of_support`)."""
        lifted = lift_out_of_support(self.body, target, self.support, target_joints)
        return lifted, target_joints + (lifted[:3] - target[:3])

    def _restart(self, target: np.ndarray, target_joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Restart the simulation at the target (75,) lifted out of the floor, with the hinge velocities
        of the finite difference from the previous target and the root filter's linear velocity (the
        difference of two noisy targets would launch the body). -> (target used (75,), its joints (24, 3))"""
        lifted, joints = self._lifted(target, target_joints)
        lift = lifted[:3] - target[:3]
        previous = self._previous_target.copy()
        previous[:3] += lift  # the lift is no upward velocity
        qvel = poses_to_qvel(previous, lifted, self.sim.frame_dt, self.sim.indices)
        if self.root_filter is not None:
            self.root_filter.shift(lift)  # zero when every target is lifted already (lift_targets)
            qvel[:3] = self.root_filter.velocity
        self.sim.reset(lifted, velocity=qvel)
        self.controller.reset()
        if self.foot_lock is not None:
            self.foot_lock.reset()
        return lifted, self.sim.joints()

    def step(self, keypoints: np.ndarray) -> FrameResult:
        """Consume frame t+1's keypoints (12, 3) (NaN or confidence < 0.1 = missing). -> FrameResult"""
        if self._state is None:
            raise EstimatorError("call reset(init_pose) before step()")
        t0 = time.perf_counter()
        q = self._state
        a = self.target_continuity
        prediction = None if a == 0.0 else (1.0 - a) * q + a * self._previous_target
        if self.config.root_velocity_prediction and prediction is not None:
            prediction = prediction.copy()
            prediction[:3] += self.config.root_velocity_prediction * self._root_step
        root_prior = None if self.root_filter is None else self.root_filter.predict_in_pixels()
        start = q if prediction is None else prediction
        self.heading_cue.observe(keypoints)
        cue, cue_confidence = self.heading_cue.cue(start[3:6])
        contact = None if self.contact_cue is None else self.contact_cue.update(keypoints)
        mpg = self.mpg.increment(q, keypoints, self.fps, prediction=prediction, root_orientation_cue=cue,
                                 cue_confidence=cue_confidence, root_prior=root_prior, contact=contact)
        if self.root_filter is not None:
            if mpg.root_normal_equations is None:
                self.root_filter.skip()
            else:
                self.root_filter.update_in_pixels(*mpg.root_normal_equations)
        t1 = time.perf_counter()
        occ = None
        if self.config.occupancy:
            heading = float(heading_angle(axis_angle_to_matrix(q[3:6])))
            occ = occupancy_grid(self.compiled_scene, q[:3], heading)
        t2 = time.perf_counter()
        target = self.policy.step(q, mpg.phi, occ)
        fk = forward_kinematics(self.body, target)
        target_joints, rotations = fk.joints, fk.rotations
        legs = np.full(2, np.nan) if contact is None else contact[::-1]  # (R, L) ankles -> (left, right) legs
        still = legs == 1.0
        if self.foot_lock is not None:
            ankles = np.asarray(keypoints, dtype=float)[list(ANKLE_KEYPOINTS[::-1])]  # (left, right) legs
            seen = keypoints_present(ankles, self.config.mpg.min_confidence)
            target, target_joints, rotations = self.foot_lock.apply(
                target, target_joints, rotations, legs == 0.0, still, np.where(seen[:, None], ankles[:, :2], np.nan))
        swing = self.sim is not None and self._warmup_left == 0 and self.config.swing_clearance.enabled
        if swing:
            standing = still.copy()
            if self.foot_lock is not None:  # a leg the lock has just bent onto its lock stands
                standing |= np.array([lock is not None for lock in self.foot_lock.locks])
            target, target_joints, rotations = swing_clearance(
                self.body, target, target_joints, rotations, self.sim.joints()[[7, 8]], self.support, standing,
                self.config.swing_clearance)
        if self.config.flat_feet:
            target, target_joints = flat_feet(self.body, target, target_joints, rotations)
        elif self.foot_lock is not None or swing:
            target_joints = forward_kinematics(self.body, target).joints  # the toes of a bent leg
        if self.config.lift_targets:
            target, target_joints = self._lifted(target, target_joints)
        t3 = time.perf_counter()
        failed = False
        force = 0.0
        if self.sim is not None and self._warmup_left > 0:
            self._warmup_left -= 1
            pose, joints = target, target_joints
            if self._warmup_left == 0:
                target, joints = self._restart(target, target_joints)
                pose = self.sim.pose()
        elif self.sim is not None:
            info = self.controller.act(self.sim, target, self.body)
            force = float(info.residual_force)
            joints = self.sim.joints()
            if np.mean(np.linalg.norm(joints - target_joints, axis=-1)) > self.config.balance_threshold:
                failed = True
                target, joints = self._restart(target, target_joints)
                self.policy.reset()
            pose = self.sim.pose()
        else:
            pose, joints = target, target_joints
        t4 = time.perf_counter()
        self._state = pose
        self._root_step = np.zeros(3) if failed else target[:3] - self._previous_target[:3]
        self._previous_target = target
        self.heading_cue.push(pose[:2])
        timings = {"mpg": (t1 - t0) * 1e3, "occupancy": (t2 - t1) * 1e3, "policy": (t3 - t2) * 1e3,
                   "control": (t4 - t3) * 1e3, "frame": (t4 - t0) * 1e3}
        return self._frame(pose, target, joints, failed, mpg.coasted, force, mpg.visible, mpg.reprojection_px,
                           timings)


def estimate_sequence(
    keypoints: np.ndarray, camera: Camera, scene: Scene, body: Body, *, fps: float,
    config: EstimatorConfig | None = None, init: str | np.ndarray = "auto",
    progress: Callable[[int], None] | None = None, keypoint_format: str = "ep12",
) -> SequenceResult:
    """Estimate a whole sequence causally.

    keypoints (T, 12, 3) in ep12 order; init "auto" (fit the first usable frame) or a pose (75,) for
    frame 0. Frames before the initialisation frame repeat the initial pose and count as coasted.
    progress: called with the number of frames done after each frame (e.g. a progress bar's update);
    keypoint_format: the detector format the 12 keypoints were mapped from (`KeypointSequence.format`).
    -> SequenceResult
    """
    cfg = config or EstimatorConfig()
    kp = np.asarray(keypoints, dtype=float)
    if kp.ndim != 3 or kp.shape[1:] != (12, 3):
        raise EstimatorError(f"keypoints must be (T, 12, 3), got shape {kp.shape}")
    T = len(kp)
    if T == 0:
        raise EstimatorError("the keypoint sequence has no frames")
    check_fps(fps)
    est = Estimator(camera, scene, body, cfg, fps=fps, keypoint_format=keypoint_format)
    if isinstance(init, str):
        if init != "auto":
            raise EstimatorError(f"init must be 'auto' or a pose array, got {init!r}")
        fit = auto_initialise(kp, camera, body, scene, fps=fps, config=cfg.init, mpg_config=cfg.mpg,
                              pose_prior=est.mpg.pose_prior if cfg.init_with_prior else None,
                              support_height=est.support, keypoint_format=keypoint_format)
        init_pose, start = lift_out_of_support(body, fit.pose, est.support), fit.frame
    else:
        init_pose, start = np.asarray(init, dtype=float), 0
    frames: list[FrameResult] = []
    first = est.reset(init_pose)
    compute_start = time.perf_counter()
    for _ in range(start + 1):
        frames.append(first)
    if progress:
        progress(start + 1)
    coast_limit = None if cfg.reinit_after_coast_s is None else max(1, round(cfg.reinit_after_coast_s * fps))
    coasting, restarts = 0, []
    try:
        for t in range(start + 1, T):
            if coast_limit is not None and coasting >= coast_limit and \
                    keypoints_present(kp[t], cfg.mpg.min_confidence).sum() >= cfg.init.min_visible:
                frames.append(est.reset(_fit_frame(kp[t:t + 1], camera, body, est, fps, cfg, keypoint_format)))
                restarts.append(t)
            else:
                frames.append(est.step(kp[t]))
            coasting = coasting + 1 if frames[-1].coasted else 0
            if progress:
                progress(1)
    except KeyboardInterrupt:  # an interrupt keeps the frames done: the caller may save them, marked partial
        result = _assemble(frames, start, time.perf_counter() - compute_start, fps, body, cfg, restarts, partial=True)
        raise EstimateInterrupted(result, T) from None
    seconds = time.perf_counter() - compute_start
    try:
        return _assemble(frames, start, seconds, fps, body, cfg, restarts)
    except KeyboardInterrupt:  # every frame is done: the interrupt still gets the whole result
        raise EstimateInterrupted(_assemble(frames, start, seconds, fps, body, cfg, restarts), T) from None


def _fit_frame(kp: np.ndarray, camera: Camera, body: Body, est: Estimator, fps: float, cfg: EstimatorConfig,
               keypoint_format: str) -> np.ndarray:
    """The automatic initialisation's pose (75,) for one frame of keypoints (1, 12, 3), out of the support."""
    fit = auto_initialise(kp, camera, body, est.scene, fps=fps, config=cfg.init, mpg_config=cfg.mpg,
                          pose_prior=est.mpg.pose_prior if cfg.init_with_prior else None,
                          support_height=est.support, keypoint_format=keypoint_format)
    return lift_out_of_support(body, fit.pose, est.support)


def _assemble(frames: list[FrameResult], start: int, seconds: float, fps: float, body: Body, cfg: EstimatorConfig,
              restarts: list[int] = (), *, partial: bool = False) -> SequenceResult:
    """The SequenceResult of the frames estimated so far (frames before `start` repeat the initial pose;
    `restarts`: frames that started afresh from their own fit)."""
    restarted = np.zeros(len(frames), bool)
    restarted[[t for t in restarts if t < len(frames)]] = True
    stepped = [f for t, f in enumerate(frames[start + 1:], start + 1) if not restarted[t]]
    timings = {s: float(np.mean([f.timings_ms[s] for f in stepped])) if stepped else 0.0 for s in STAGES}
    coasted = np.array([f.coasted for f in frames])
    coasted[:start] = True
    return SequenceResult(
        joints=np.stack([f.joints for f in frames]), keypoints3d=np.stack([f.keypoints3d for f in frames]),
        pose=np.stack([f.pose for f in frames]), target_pose=np.stack([f.target_pose for f in frames]),
        qpos=np.stack([f.qpos for f in frames]), failed=np.array([f.failed for f in frames]), coasted=coasted,
        residual_force=np.array([f.residual_force for f in frames]),
        visible=np.array([f.visible for f in frames]),
        reprojection_px=np.array([f.reprojection_px for f in frames]),
        fps=len(stepped) / seconds if seconds > 0 and stepped else float("nan"), fps_input=float(fps), body=body,
        init_frame=start, timings_ms=timings, config=json.loads(json.dumps(cfg.to_dict(), default=float)),
        partial=partial, restarted=restarted,
    )
