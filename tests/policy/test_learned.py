"""The learned policy at run time: weights files refused with one line, numpy equal to the trained network,
an untrained network equal to the model-based policy inside the estimator."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from embodied_pose.atomic_io import write_npz_atomic
from embodied_pose.body.skeleton import Body
from embodied_pose.camera import Camera
from embodied_pose.estimator import Estimator, EstimatorConfig, estimate_sequence
from embodied_pose.policy.learned import LearnedPolicy, make_kinematic_policy, shipped_weights_path
from embodied_pose.policy.network import PolicyArchitecture, PolicyNetwork, PolicyWeights, PolicyWeightsError

CAMERA = Camera.look_at(eye=(4.0, 0.0, 1.5), target=(0.0, 0.0, 1.0), fov_deg=60.0, width=1280, height=720)


@pytest.fixture(scope="module")
def walk_setup(office_walk):
    scene, motion, camera, kp = office_walk
    return motion, camera, scene, kp


def random_weights(seed: int = 0, zero_mean: bool = False) -> PolicyWeights:
    """Weights of the shapes the architecture needs, random (numbers only: no torch)."""
    rng = np.random.default_rng(seed)
    arch = PolicyArchitecture()
    arrays = {k: rng.normal(0.0, 0.05, shape).astype(np.float32) for k, shape in arch.array_shapes().items()}
    arrays["feature_mean"][:] = 0.0
    arrays["feature_std"][:] = 1.0
    if zero_mean:
        arrays["prim_w2"][:, :75] = 0.0
        arrays["prim_b2"][:, :75] = 0.0
    return PolicyWeights(arch, arrays, {"made": "test"})


def test_weights_round_trip_through_a_file(tmp_path):
    w = random_weights()
    write_npz_atomic(tmp_path / "w.npz", w.to_arrays())
    back = PolicyWeights.load(tmp_path / "w.npz")
    assert back.architecture == w.architecture and back.training == {"made": "test"}
    x = np.random.default_rng(1).normal(size=w.architecture.feature_dim)
    assert np.allclose(PolicyNetwork(back).step(x, None), PolicyNetwork(w).step(x, None))


@pytest.mark.parametrize("change, message", [
    (lambda a: a.update(format=np.array("something-else")), "field 'format'"),
    (lambda a: a.update(version=np.array(99)), "field 'version'"),
    (lambda a: a.pop("gru_w_ih"), "field 'gru_w_ih' is missing"),
    (lambda a: a.update(occ_b=np.zeros(5, np.float32)), "field 'occ_b' has shape"),
    (lambda a: a.update(architecture=np.array(json.dumps({**json.loads(str(a["architecture"])),
                                                          "keypoints": "coco17"}))), "architecture.keypoints"),
    (lambda a: a.update(architecture=np.array(json.dumps({**json.loads(str(a["architecture"])),
                                                          "feature_dim": 10}))), "architecture.feature_dim"),
    (lambda a: a["comp_b2"].__setitem__(0, np.nan), "not finite"),
])
def test_a_wrong_weights_file_is_refused_with_one_line(tmp_path, change, message):
    arrays = random_weights().to_arrays()
    change(arrays)
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(PolicyWeightsError, match=message) as err:
        PolicyWeights.load(tmp_path / "bad.npz")
    assert "\n" not in str(err.value) and "bad.npz" in str(err.value)


def test_a_truncated_or_foreign_file_is_refused(tmp_path):
    write_npz_atomic(tmp_path / "w.npz", random_weights().to_arrays())
    (tmp_path / "cut.npz").write_bytes((tmp_path / "w.npz").read_bytes()[:500])
    with pytest.raises(PolicyWeightsError, match="cut.npz: not a readable npz"):
        PolicyWeights.load(tmp_path / "cut.npz")
    with pytest.raises(PolicyWeightsError, match="no such policy weights file"):
        make_kinematic_policy(str(tmp_path / "missing.npz"), Body(), 30.0, CAMERA)
    with pytest.raises(PolicyWeightsError, match="not one of model-based, learned"):
        make_kinematic_policy("fancy", Body(), 30.0, CAMERA)


def test_an_untrained_network_is_the_model_based_policy_in_the_estimator(walk_setup):
    """The mean layers start at zero: the estimator's whole loop gives the model-based result."""
    motion, camera, scene, kp = walk_setup
    config = replace(EstimatorConfig(), physics=True, target_continuity=0.0)
    base = estimate_sequence(kp[:25], camera, scene, motion.body, fps=motion.fps, config=config, init=motion.pose[0])
    est = Estimator(camera, scene, motion.body, config, fps=motion.fps,
                    policy=LearnedPolicy(random_weights(zero_mean=True), motion.body, motion.fps, camera))
    est.reset(motion.pose[0])
    poses = [est.step(kp[t]).pose for t in range(1, 25)]
    assert np.allclose(np.stack(poses), base.pose[1:25], atol=1e-6)


def test_a_trained_network_changes_the_targets_and_records_its_inputs(walk_setup):
    motion, camera, scene, kp = walk_setup
    policy = LearnedPolicy(random_weights(seed=3), motion.body, motion.fps, camera)
    policy.record = []
    est = Estimator(camera, scene, motion.body, replace(EstimatorConfig(), physics=False), fps=motion.fps,
                    policy=policy)
    est.reset(motion.pose[0])
    est.step(kp[1])
    est.step(kp[2])
    assert len(policy.record) == 2 and policy.record[0].reset and not policy.record[1].reset
    assert policy.record[0].occupancy.dtype == np.uint8 and policy.record[0].occupancy.shape == (16 ** 3,)


def test_the_shipped_policy_loads_and_steers_the_estimator(walk_setup):
    motion, camera, scene, kp = walk_setup
    config = replace(EstimatorConfig(), kinematic_policy="learned")
    res = estimate_sequence(kp[:20], camera, scene, motion.body, fps=motion.fps, config=config, init=motion.pose[0])
    base = estimate_sequence(kp[:20], camera, scene, motion.body, fps=motion.fps, init=motion.pose[0])
    assert np.all(np.isfinite(res.pose)) and not np.allclose(res.pose, base.pose)
    weights = PolicyWeights.load(shipped_weights_path())
    assert weights.training["iterations_done"] >= 1 and weights.architecture == PolicyArchitecture()
