"""The root-orientation TCN at run time: camera-normalised inputs, the streaming numpy network, weights files
refused with one line, and the cue inside the estimator."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from embodied_pose.atomic_io import write_npz_atomic
from embodied_pose.body import keypoints_from_joints
from embodied_pose.body.rotations import axis_angle_to_matrix, elementary_rotation
from embodied_pose.camera import Camera
from embodied_pose.estimator import EstimatorConfig, estimate_sequence
from embodied_pose.orientation_tcn import (
    LearnedOrientationCue,
    OrientationTCN,
    OrientationWeightsError,
    TCNArchitecture,
    TCNWeights,
    make_orientation_cue,
    rotation_from_6d,
    view_features,
    view_frame_target,
)


def random_tcn(seed: int = 0) -> TCNWeights:
    rng = np.random.default_rng(seed)
    arch = TCNArchitecture(channels=16)
    return TCNWeights(arch, {k: rng.normal(0, 0.1, s).astype(np.float32) for k, s in arch.array_shapes().items()}, {})


def _observe(joints: np.ndarray, camera: Camera) -> np.ndarray:
    kp = keypoints_from_joints(joints)
    uv, _ = camera.project(kp)
    return np.concatenate([uv, np.ones((len(uv), 1))], axis=1)[None]


def test_features_do_not_depend_on_focal_roll_or_the_camera_turning(office_walk):
    _, motion, camera, _ = office_walk
    joints = motion.joints()[10]
    base, yaw = view_features(_observe(joints, camera), camera)
    K = camera.K.copy()
    K[:2] *= 1.7  # another focal length (and principal point scaled with it)
    rolled = Camera(K, elementary_rotation("z", 0.4) @ camera.R, elementary_rotation("z", 0.4) @ camera.t,
                    camera.width * 2, camera.height * 2)
    again, yaw2 = view_features(_observe(joints, rolled), rolled)
    assert np.allclose(base, again, atol=1e-4) and np.isclose(yaw[0], yaw2[0])
    assert base.shape == (1, 38)


def test_the_view_frame_target_turns_back_into_the_rotation():
    R = axis_angle_to_matrix(np.array([[0.2, -0.1, 2.5]]))
    yaw = np.array([1.2])
    local = rotation_from_6d(view_frame_target(R, yaw).astype(float))
    assert np.allclose(elementary_rotation("z", 1.2) @ local[0], R[0], atol=1e-6)


def test_missing_keypoints_give_zero_features_and_no_view():
    feats, yaw = view_features(np.full((2, 12, 3), np.nan), Camera.look_at((4, 0, 1.5), (0, 0, 1), 60, 640, 480))
    assert np.all(feats == 0) and np.all(np.isnan(yaw))


def test_streaming_numpy_equals_the_trained_network():
    torch = pytest.importorskip("torch")
    from embodied_pose.train.tcn_trainer import TCNModel

    torch.manual_seed(0)
    model = TCNModel(TCNArchitecture(channels=16))
    x = torch.randn(1, 100, 38)
    with torch.no_grad():
        out = model(x)[0].numpy()
    net = OrientationTCN(TCNWeights.from_arrays(model.to_weights({}).to_arrays()))
    steps = np.stack([net.step(f) for f in x[0].numpy()])
    assert np.allclose(steps, out, atol=1e-5)


def test_a_wrong_weights_file_is_refused_with_one_line(tmp_path):
    arrays = random_tcn().to_arrays()
    arrays.pop("block2_w")
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(OrientationWeightsError, match="bad.npz: field 'block2_w' is missing"):
        TCNWeights.load(tmp_path / "bad.npz")
    arrays = random_tcn().to_arrays()
    arrays["training"] = np.array("{not json")
    np.savez(tmp_path / "training.npz", **arrays)
    with pytest.raises(OrientationWeightsError, match="training.npz: field 'training' is not JSON"):
        TCNWeights.load(tmp_path / "training.npz")
    np.savez(tmp_path / "policy.npz", format=np.array("embodied-pose-policy"))
    with pytest.raises(OrientationWeightsError, match="field 'format'"):
        make_orientation_cue(str(tmp_path / "policy.npz"), Camera.look_at((4, 0, 1.5), (0, 0, 1), 60, 640, 480))


def test_the_cue_inside_the_estimator(office_walk, tmp_path):
    scene, motion, camera, kp = office_walk
    write_npz_atomic(tmp_path / "tcn.npz", random_tcn().to_arrays())
    cue = LearnedOrientationCue(TCNWeights.load(tmp_path / "tcn.npz"), camera)
    cue.observe(kp[3])
    aa, weight = cue.cue(np.zeros(3))
    assert aa.shape == (3,) and weight == 1.0
    few = kp[3].copy()
    few[3:, 2] = 0.0
    cue.observe(few)
    assert cue.cue(np.zeros(3)) == (None, 0.0)
    config = replace(EstimatorConfig(), physics=False, root_orientation=str(tmp_path / "tcn.npz"))
    res = estimate_sequence(kp[:15], camera, scene, motion.body, fps=motion.fps, config=config, init=motion.pose[0])
    assert np.all(np.isfinite(res.pose))
