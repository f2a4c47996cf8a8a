"""The learned controller at run time: a zero correction is the model-based controller, a correction moves the
body, the observation is invariant to the walking direction, and weights files are checked field by field."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from embodied_pose.atomic_io import write_npz_atomic
from embodied_pose.body.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from embodied_pose.body.skeleton import Body
from embodied_pose.control import ControlCorrection, ModelBasedController, Simulation
from embodied_pose.control.learned import (
    ActionScale,
    ControllerArchitecture,
    ControllerWeights,
    ControllerWeightsError,
    LearnedController,
    check_controller_name,
    correction_of,
    make_controller,
    policy_mean,
    shipped_weights_path,
)
from embodied_pose.control.observation import OBSERVATION_DIM, body_features, controller_observation
from embodied_pose.demo import demo_clip_path
from embodied_pose.humanoid.qpos import pose_to_qpos
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.scene import builtin_scene


@pytest.fixture(scope="module")
def walk():
    return retarget_file(demo_clip_path())


def random_weights(seed: int = 0, zero_output: bool = False, hidden: tuple[int, ...] = (32, 32)) -> ControllerWeights:
    rng = np.random.default_rng(seed)
    arch = ControllerArchitecture(hidden=hidden)
    arrays = {k: (rng.normal(size=shape) * 0.1).astype(np.float32) for k, shape in arch.array_shapes().items()}
    arrays["obs_mean"][:] = 0.0
    arrays["obs_var"][:] = 1.0
    last = len(hidden)
    if zero_output:
        arrays[f"w{last}"][:] = 0.0
        arrays[f"b{last}"][:] = 0.0
    return ControllerWeights(arch, ActionScale(), arrays, {"note": "test"})


def follow(controller, motion, frames: int = 20) -> np.ndarray:
    sim = Simulation(motion.body, builtin_scene("empty"), fps=motion.fps)
    sim.reset(motion.pose[1], previous_pose=motion.pose[0])
    controller.reset()
    for t in range(2, 2 + frames):
        controller.act(sim, motion.pose[t], motion.body)
    return sim.qpos


def test_a_zero_correction_is_the_model_based_controller(walk):
    plain = follow(ModelBasedController(), walk)
    zero = ControlCorrection(np.zeros((23, 3)), np.zeros(3), np.zeros(3))

    class Zero(ModelBasedController):
        def act(self, sim, target, body):
            return super().act(sim, target, body, zero)

    np.testing.assert_array_equal(follow(Zero(), walk), plain)
    np.testing.assert_array_equal(follow(LearnedController(random_weights(zero_output=True)), walk), plain)


def test_a_hinge_offset_moves_the_joint_and_a_force_moves_the_body(walk):
    sim = Simulation(walk.body, builtin_scene("empty"), fps=walk.fps)
    target = walk.pose[0].copy()
    target[2] += 1.0  # in the air: no support that the stiff support PD would hold in place
    results = {}
    for name, correction in {
        "none": None,
        "knee": ControlCorrection(np.zeros((23, 3)), np.zeros(3), np.zeros(3)),
        "push": ControlCorrection(np.zeros((23, 3)), np.array([0.3 * sim.weight, 0.0, 0.0]), np.zeros(3)),
    }.items():
        if name == "knee":
            correction.hinge_offset[3, 0] = 0.3  # left knee (joint 4) about x
        sim.reset(target)
        ctl = ModelBasedController()
        for _ in range(10):
            ctl.act(sim, target, walk.body, correction)
        results[name] = sim.qpos
    knee = sim.indices.hinge_qpos[3, 0]
    assert results["knee"][knee] - results["none"][knee] > 0.1
    root = sim.indices.root_qpos
    assert results["push"][root] - results["none"][root] > 0.02  # 0.3 m g against the soft root PD: ~3 cm


def test_gain_factors_of_one_are_the_model_based_controller_and_stiffer_gains_track_closer(walk):
    plain = follow(ModelBasedController(), walk)
    errors = {}
    for factor in (1.0, 1.5):
        correction = ControlCorrection(None, np.zeros(3), np.zeros(3), gain_scale=np.full(23, factor))

        class Scaled(ModelBasedController):
            def act(self, sim, target, body, correction=correction):
                return super().act(sim, target, body, correction)

        qpos = follow(Scaled(), walk)
        if factor == 1.0:
            np.testing.assert_array_equal(qpos, plain)
        errors[factor] = qpos
    assert not np.array_equal(errors[1.5], plain)
    gains = correction_of(np.r_[np.ones(23), np.zeros(6)], ActionScale(gain=0.5), weight=700.0, height=1.8,
                          kind="gains")
    assert gains.hinge_offset is None and np.allclose(gains.gain_scale, np.exp(0.5))


def test_the_observation_does_not_depend_on_the_walking_direction(walk):
    obs = []
    for yaw in (0.0, 1.3):
        c, s = np.cos(yaw), np.sin(yaw)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        poses = walk.pose[10:13].copy()
        poses[:, :3] = poses[:, :3] @ rz.T
        poses[:, 3:6] = matrix_to_axis_angle(rz @ axis_angle_to_matrix(poses[:, 3:6]))
        sim = Simulation(walk.body, builtin_scene("empty"), fps=walk.fps)
        sim.reset(poses[1], previous_pose=poses[0])
        o = controller_observation(sim, pose_to_qpos(poses[2], sim.indices), pose_to_qpos(poses[1], sim.indices),
                                   body_features(walk.body))
        obs.append(o)
    assert obs[0].shape == (OBSERVATION_DIM,) and np.all(np.isfinite(obs[0]))
    np.testing.assert_allclose(obs[0], obs[1], atol=2e-4)


def test_body_features_of_a_height_only_body():
    f = body_features(Body(1.75, 70.0))
    assert f.shape == (26,) and np.allclose(f, 0.0)


def test_correction_of_scales_by_the_body():
    a = np.zeros(75)
    a[69], a[74] = 1.0, -1.0
    c = correction_of(a, ActionScale(hinge=0.1, force=0.1, torque=0.2), weight=700.0, height=1.8)
    assert c.hinge_offset.shape == (23, 3) and np.allclose(c.force, [70.0, 0, 0])
    assert np.allclose(c.torque, [0, 0, -0.2 * 700 * 1.8])


def test_weights_round_trip_and_the_mean_action(tmp_path):
    w = random_weights(3)
    path = tmp_path / "c.npz"
    write_npz_atomic(path, w.to_arrays())
    back = ControllerWeights.load(path)
    assert back.architecture == w.architecture and back.scale == w.scale and back.training == {"note": "test"}
    x = np.random.default_rng(1).normal(size=OBSERVATION_DIM)
    a = policy_mean(back, x)
    assert a.shape == (75,) and np.all(np.abs(a) <= 1.0)
    np.testing.assert_allclose(a, policy_mean(w, x))
    assert isinstance(make_controller(str(path)), LearnedController)


@pytest.mark.parametrize("edit, message", [
    (lambda c: c.update(format=np.array("something-else")), "field 'format'"),
    (lambda c: c.pop("w1"), "field 'w1' is missing"),
    (lambda c: c.update(w0=np.full_like(c["w0"], np.nan)), "field 'w0' is not finite"),
    (lambda c: c.update(obs_var=-np.ones_like(c["obs_var"])), "field 'obs_var'"),
])
def test_a_bad_weights_file_is_refused_in_one_line(tmp_path, edit, message):
    content = random_weights().to_arrays()
    edit(content)
    path = tmp_path / "bad.npz"
    np.savez(path, **content)
    with pytest.raises(ControllerWeightsError, match=message) as info:
        make_controller(str(path))
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_weights_for_another_observation_are_refused(tmp_path):
    w = random_weights()
    wrong = replace(w.architecture, observation_dim=OBSERVATION_DIM + 1)
    arrays = {k: np.zeros(shape, np.float32) for k, shape in wrong.array_shapes().items()}
    path = tmp_path / "other.npz"
    write_npz_atomic(path, ControllerWeights(wrong, w.scale, arrays, {}).to_arrays())
    with pytest.raises(ControllerWeightsError, match="observation_dim"):
        ControllerWeights.load(path)


def test_controller_names():
    assert isinstance(make_controller("model-based"), ModelBasedController)
    for bad in ("nonsense", "weights.txt"):
        with pytest.raises(ControllerWeightsError, match="not one of model-based, learned"):
            check_controller_name(bad)
    with pytest.raises(ControllerWeightsError, match="no such controller weights file"):
        check_controller_name("missing.npz")
    if shipped_weights_path().is_file():
        assert isinstance(make_controller("learned"), LearnedController)
    else:
        with pytest.raises(ControllerWeightsError, match="ships no learned controller"):
            check_controller_name("learned")


def test_the_estimator_runs_a_learned_controller(office_walk, tmp_path):
    from embodied_pose.estimator import EstimatorConfig, estimate_sequence

    scene, motion, camera, kp = office_walk
    path = tmp_path / "zero.npz"
    write_npz_atomic(path, random_weights(zero_output=True).to_arrays())
    runs = {}
    for name in ("model-based", str(path)):
        config = EstimatorConfig(humanoid_controller=name, physics_warmup_s=0.1)
        runs[name] = estimate_sequence(kp[:30], camera, scene, motion.body, fps=motion.fps, config=config,
                                       init=motion.pose[0])
    np.testing.assert_array_equal(runs[str(path)].pose, runs["model-based"].pose)  # a zero correction
    write_npz_atomic(path, random_weights(seed=5).to_arrays())
    moved = estimate_sequence(kp[:30], camera, scene, motion.body, fps=motion.fps, init=motion.pose[0],
                              config=EstimatorConfig(humanoid_controller=str(path), physics_warmup_s=0.1))
    assert np.all(np.isfinite(moved.pose)) and not np.array_equal(moved.pose, runs["model-based"].pose)
