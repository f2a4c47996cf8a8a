"""The causal estimator end to end on the shipped CMU walk, synthetic observations, real MuJoCo."""

import numpy as np
import pytest

from embodied_pose.body import joint_positions
from embodied_pose.camera import Camera
from embodied_pose.estimator import Estimator, EstimatorConfig, EstimatorError, estimate_sequence
from embodied_pose.metrics import evaluate
from embodied_pose.result import load_result


@pytest.fixture(scope="module")
def case(office_walk):
    return office_walk


def test_estimate_sequence_tracks_the_walk_and_physics_is_smoother_than_the_baseline(case):
    scene, motion, camera, kp = case
    metrics = {}
    for physics in (True, False):
        res = estimate_sequence(kp, camera, scene, motion.body, fps=motion.fps,
                                config=EstimatorConfig(physics=physics))
        assert len(res) == len(motion) and res.joints.shape == (len(motion), 24, 3)
        assert set(res.timings_ms) == {"mpg", "occupancy", "policy", "control", "frame"}
        metrics[physics] = m = evaluate(res.joints, motion.joints(), fps=motion.fps, body=motion.body,
                                        pred_pose=res.pose, scene_sdf=scene, failed=res.failed)
        assert m["A-MPJPE"] < 400 and m["MPJPE"] < 250
        assert m["ground_pen_freq"] == 0.0 and m["scene_pen_freq"] == 0.0
        if physics:
            assert res.qpos.shape[1] > 0 and np.all(res.residual_force >= 0)
            assert np.all(res.residual_force <= EstimatorConfig().controller.max_force + 1e-9)
    assert metrics[True]["accel"] < metrics[False]["accel"]  # the simulated body moves more smoothly


def test_given_initial_pose_and_streaming_api(case):
    scene, motion, camera, kp = case
    est = Estimator(camera, scene, motion.body, EstimatorConfig(physics=True), fps=motion.fps)
    first = est.reset(motion.pose[0])
    np.testing.assert_allclose(first.joints, joint_positions(motion.body, motion.pose[0]), atol=1e-6)
    errors = []
    for t in range(1, 30):
        frame = est.step(kp[t])
        assert frame.pose.shape == (75,) and frame.keypoints3d.shape == (12, 3)
        errors.append(np.linalg.norm(frame.joints - joint_positions(motion.body, motion.pose[t]), axis=1).mean())
    assert np.mean(errors) < 0.25


def test_missing_frames_coast_and_are_reported(case):
    scene, motion, camera, kp = case
    kp = kp.copy()
    kp[20:26] = np.nan  # the detector lost the person for 6 frames
    res = estimate_sequence(kp, camera, scene, motion.body, fps=motion.fps, init=motion.pose[0])
    assert res.coasted[20:26].all() and not res.coasted[30:].any()
    assert np.all(np.isfinite(res.joints))


def test_camera_behind_the_person_is_a_clear_error(case):
    scene, motion, camera, kp = case
    pelvis = motion.pose[0, :3]
    away = Camera.look_at(pelvis + [0.0, 3.0, 0.5], pelvis + [0.0, 6.0, 0.5], 60.0, 1280, 720)
    with pytest.raises(EstimatorError, match="behind the image plane"):
        estimate_sequence(kp, away, scene, motion.body, fps=motion.fps, init=motion.pose[0])


def test_step_before_reset_and_bad_init(case):
    scene, motion, camera, _ = case
    est = Estimator(camera, scene, motion.body, EstimatorConfig(physics=False), fps=motion.fps)
    with pytest.raises(EstimatorError, match="reset"):
        est.step(np.zeros((12, 3)))
    with pytest.raises(EstimatorError, match="init must be 'auto'"):
        estimate_sequence(np.zeros((3, 12, 3)), camera, scene, motion.body, fps=30.0, init="first")


def test_result_file_round_trip(case, tmp_path):
    scene, motion, camera, kp = case
    res = estimate_sequence(kp[:20], camera, scene, motion.body, fps=motion.fps, init=motion.pose[0])
    res.save(tmp_path / "r.npz")
    back = load_result(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.joints, res.joints)
    np.testing.assert_array_equal(back.failed, res.failed)
    assert back.fps_input == motion.fps and back.body.height == motion.body.height
    assert back.config["physics"] is True


def test_lift_out_of_support_raises_a_sunken_pose_to_stand_on_the_floor_and_leaves_a_standing_one():
    from embodied_pose.body import Body, joint_positions
    from embodied_pose.body.skeleton import neutral_pose
    from embodied_pose.estimator import lift_out_of_support

    body = Body(1.75)

    def floor(points):
        return np.zeros(points.shape[:-1])

    standing = neutral_pose(body)
    np.testing.assert_array_equal(lift_out_of_support(body, standing, floor), standing)
    sunk = standing.copy()
    sunk[2] -= 0.3
    lifted = lift_out_of_support(body, sunk, floor)
    np.testing.assert_allclose(lifted, standing, atol=1e-9)
    feet = joint_positions(body, lifted)[[7, 8, 10, 11], 2]
    assert feet.min() >= body.rest_joints[[7, 8, 10, 11], 2].min() - 1e-9


def test_physics_starts_after_the_warmup_with_the_root_filters_velocity(case):
    scene, motion, camera, kp = case
    cfg = EstimatorConfig(physics_warmup_s=0.2)
    res = estimate_sequence(kp[:20], camera, scene, motion.body, fps=motion.fps, init=motion.pose[0], config=cfg)
    warm = round(0.2 * motion.fps)  # 6 frames
    # warm-up frames: the state is the target itself (no physics, no residual force)
    np.testing.assert_array_equal(res.pose[1:warm], res.target_pose[1:warm])
    assert np.all(res.residual_force[:warm] == 0.0)
    from embodied_pose.control.simulation import Simulation
    from embodied_pose.humanoid.qpos import pose_to_qpos

    indices = Simulation(motion.body, scene, fps=motion.fps).indices
    for t in range(1, warm):  # the qpos of a warm-up frame is its (kinematic) pose's
        np.testing.assert_allclose(res.qpos[t], pose_to_qpos(res.pose[t], indices), atol=1e-12)
    # then the simulation runs and leaves the target
    assert np.abs(res.pose[warm + 1:] - res.target_pose[warm + 1:]).max() > 1e-4
    assert np.any(res.residual_force[warm + 1:] > 0.0)
    # the body that starts moving is not at rest: it keeps up with the walk (no balance failure)
    assert not res.failed.any()
    # streaming: at the restart the simulated root moves at the root filter's velocity (walking speed)
    est = Estimator(camera, scene, motion.body, cfg, fps=motion.fps)
    est.reset(motion.pose[0])
    for t in range(1, warm + 1):
        est.step(kp[t])
    np.testing.assert_allclose(est.sim.data.qvel[:3], est.root_filter.velocity, atol=1e-12)
    true_speed = np.linalg.norm(motion.pose[warm, :2] - motion.pose[warm - 1, :2]) * motion.fps
    assert 0.5 * true_speed < np.linalg.norm(est.root_filter.velocity[:2]) < 1.5 * true_speed


def test_targets_are_lifted_out_of_the_floor(case):
    from embodied_pose.policy.foot_lock import FootLockConfig

    scene, motion, camera, kp = case
    from embodied_pose.body.kinematics import forward_kinematics

    feet = [7, 8, 10, 11]  # ankles and toes, each at least at its rest height over the floor
    rest = motion.body.rest_joints[feet, 2]
    for lift in (True, False):
        config = EstimatorConfig(physics=False, lift_targets=lift, flat_feet=False, foot_lock=FootLockConfig(False))
        est = Estimator(camera, scene, motion.body, config, fps=motion.fps)
        est.reset(motion.pose[0])
        lowest = []
        for t in range(1, 40):
            joints = forward_kinematics(motion.body, est.step(kp[t]).target_pose).joints
            lowest.append(np.min(joints[feet, 2] - est.support(joints[feet]) - rest))
        if lift:
            assert min(lowest) > -1e-9 and min(lowest) < 1e-6  # on the floor, not in it (and not floating)
        else:
            assert min(lowest) < -0.01  # the MPG's own targets put a foot into the floor


def test_foot_locks_fused_with_the_ankle_rays_stand_nearer_the_true_feet(case):
    """The estimator hands each leg's observed ankle to its own lock (ep12 11 = L_ankle, 10 = R_ankle):
    on the demo walk the locks held while the contact cue sees the ankle still stand nearer the true
    ankles with the rays fused than at the MPG's touchdown."""
    from dataclasses import replace

    scene, motion, camera, kp = case
    truth = motion.joints()
    error = {}
    for fused in (True, False):
        base = EstimatorConfig(physics=False)
        config = replace(base, foot_lock=replace(base.foot_lock, ray_fusion=fused))
        est = Estimator(camera, scene, motion.body, config, fps=motion.fps)
        est.reset(motion.pose[0])
        distances = []
        for t in range(1, len(motion)):
            est.step(kp[t])
            for side, ankle in enumerate((7, 8)):  # LEGS: left, right
                lock = est.foot_lock.locks[side]
                if lock is not None:
                    distances.append(np.linalg.norm(lock[:2] - truth[t, ankle, :2]))
        assert len(distances) > 20
        error[fused] = float(np.mean(distances))
    assert error[True] < 0.85 * error[False]


def test_a_long_coast_ends_in_a_fresh_start_from_the_frame_s_own_fit(office_walk):
    """The person unseen for 0.7 s and seen again 1.5 m further on (another part of the walk): the estimate
    starts afresh there instead of dragging the body across; with the restart off it drags and lags."""
    from dataclasses import replace as dc_replace

    from embodied_pose.body.skeleton import Body
    from embodied_pose.estimator import EstimatorConfig, estimate_sequence

    scene, motion, camera, kp = office_walk
    kp = kp.copy()
    kp[20:41] = [np.nan, np.nan, 0.0]  # 21 frames unseen
    truth = motion.joints()
    shown = np.r_[np.arange(41), np.arange(41, 60) + 20]  # after the gap the walk is 20 frames further on
    kp, truth = kp[np.minimum(shown, len(kp) - 1)], truth[np.minimum(shown, len(truth) - 1)]
    body = Body(motion.body.height)
    config = EstimatorConfig()
    fresh = estimate_sequence(kp, camera, scene, body, fps=motion.fps, config=config)
    dragged = estimate_sequence(kp, camera, scene, body, fps=motion.fps,
                                config=dc_replace(config, reinit_after_coast_s=None))
    assert np.flatnonzero(fresh.restarted).tolist() == [41]
    assert dragged.restarted is not None and not dragged.restarted.any()
    err = lambda r: float(np.linalg.norm(r.joints[41:46, 0] - truth[41:46, 0], axis=-1).mean())  # noqa: E731
    assert err(fresh) < 0.3 and err(fresh) < err(dragged)
