import numpy as np
import pytest

from embodied_pose.body import Body, keypoint_positions
from embodied_pose.body.skeleton import neutral_pose
from embodied_pose.camera import Camera
from embodied_pose.demo import demo_clip_path
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.mpg import MPGConfig, MultiStepProjectionGradient
from embodied_pose.pose_prior import PosePriorError, fit_pose_prior, load_pose_prior


def test_fit_recovers_the_gaussian_it_was_drawn_from(tmp_path):
    rng = np.random.default_rng(0)
    mean = rng.normal(0.0, 0.3, 69)
    scale = rng.uniform(0.05, 0.4, 69)
    poses = np.zeros((20000, 75))
    poses[:, 6:] = mean + rng.normal(size=(20000, 69)) * scale
    prior = fit_pose_prior(poses, shrinkage=1e-6, clips=("a", "b"))
    np.testing.assert_allclose(prior.mean, mean, atol=0.02)
    np.testing.assert_allclose(np.sqrt(np.diag(np.linalg.inv(prior.precision))), scale, rtol=0.05)
    prior.save(tmp_path / "p.npz")
    back = load_pose_prior(tmp_path / "p.npz")
    np.testing.assert_array_equal(back.precision, prior.precision)
    assert back.clips == ("a", "b") and back.frames == 20000


def test_bad_training_data_and_files_are_clear_errors(tmp_path):
    with pytest.raises(PosePriorError, match=r"\(N, 75\)"):
        fit_pose_prior(np.zeros((10, 72)))
    bad = np.zeros((10, 75))
    bad[3, 10] = np.nan
    with pytest.raises(PosePriorError, match="non-finite"):
        fit_pose_prior(bad)
    np.savez(tmp_path / "x.npz", mean=np.zeros(69))
    with pytest.raises(PosePriorError, match="format"):
        load_pose_prior(tmp_path / "x.npz")
    with pytest.raises(PosePriorError, match="no such"):
        load_pose_prior(tmp_path / "missing.npz")


def test_shipped_prior_prefers_a_real_walk_to_a_knee_bent_the_wrong_way():
    prior = load_pose_prior()
    # fitted without subject 02's walks (the demo's clip is 02_01), with the other subjects'
    assert not {"02_01", "02_02"} & set(prior.clips)
    assert {"03_01", "05_01", "06_01", "07_03"} <= set(prior.clips) and len(prior.clips) >= 5
    walk = retarget_file(demo_clip_path())
    pose = walk.pose[20].copy()
    wrong = pose.copy()
    wrong[6 + 3 * 4] -= 1.0  # left knee (joint 4) about x, bent against its hinge
    assert prior.penalty(pose) < prior.penalty(wrong)
    assert np.mean([prior.penalty(q) for q in walk.pose]) < prior.penalty(np.zeros(75))  # T-pose is unusual


def test_mpg_with_the_prior_moves_an_ambiguous_pose_towards_likely_poses():
    body = Body(1.75)
    camera = Camera.look_at([0.0, -5.0, 1.5], [0.0, 0.0, 0.9], 60.0, 1280, 720)
    prior = load_pose_prior()
    pose = neutral_pose(body)
    pose[6:] += np.random.default_rng(1).normal(0.0, 0.3, 69)
    px, _ = camera.project(keypoint_positions(body, pose))
    kp = np.concatenate([px, np.full((12, 1), 0.3)], axis=1)
    cfg = MPGConfig(steps=10, upright_sigma=0.0, stance_sigma=0.0, pose_prior_weight=1e-3)
    without = MultiStepProjectionGradient(body, camera, cfg).increment(pose, kp, 30.0).pose
    with_prior = MultiStepProjectionGradient(body, camera, cfg, pose_prior=prior).increment(pose, kp, 30.0).pose
    assert prior.penalty(with_prior) < prior.penalty(without) - 1.0
