import numpy as np
import pytest

from embodied_pose.body import Body
from embodied_pose.camera import Camera
from embodied_pose.motion.motion import Motion
from embodied_pose.observe.synthetic import (
    CorruptionConfig,
    occluded_by_scene,
    sample_camera,
    synthesize,
)
from embodied_pose.scene.primitives import Box, Scene


def _walk(T=90, fps=30.0, speed=1.0):
    body = Body(1.75)
    pose = np.zeros((T, 75))
    pose[:, 0] = np.linspace(-1.0, -1.0 + speed * T / fps, T)
    pose[:, 2] = body.offsets[0, 2]
    # swing the hips a little so the motion is not rigid
    pose[:, 6 + 1] = 0.3 * np.sin(np.arange(T) / 5.0)
    return Motion(pose, fps, body, "walk")


def test_clean_projection_matches_the_camera():
    motion = _walk()
    camera = Camera.look_at([0.0, -5.0, 1.2], [0.5, 0.0, 1.0], 60.0, 1280, 720)
    obs = synthesize(motion, camera, None, seed=0, config=CorruptionConfig(pixel_noise=0.0, dropout=0.0,
                                                                           burst_rate=0.0))
    expected, _ = camera.project(motion.keypoints())
    np.testing.assert_allclose(obs.clean, expected)
    np.testing.assert_allclose(obs.keypoints.keypoints[..., :2], expected)
    assert obs.keypoints.format == "ep12"


def test_seeded_and_reproducible():
    motion = _walk()
    camera = Camera.look_at([0.0, -5.0, 1.2], [0.5, 0.0, 1.0], 60.0, 1280, 720)
    a = synthesize(motion, camera, None, seed=3).keypoints.keypoints
    b = synthesize(motion, camera, None, seed=3).keypoints.keypoints
    c = synthesize(motion, camera, None, seed=4).keypoints.keypoints
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(np.nan_to_num(a), np.nan_to_num(c))


def test_corruption_statistics():
    motion = _walk(T=900, speed=0.02)
    camera = Camera.look_at([-0.7, -6.0, 1.2], [-0.7, 0.0, 1.0], 60.0, 1280, 720)
    cfg = CorruptionConfig(pixel_noise=2.0, dropout=0.05, burst_rate=0.5)
    obs = synthesize(motion, camera, None, seed=1, config=cfg)
    kp = obs.keypoints.keypoints
    visible = np.isfinite(kp[..., 0])
    assert obs.counts["out_of_view"] == 0
    assert 0.03 < obs.counts["dropout"] / obs.counts["points"] < 0.07
    assert obs.counts["bursts"] > 3
    err = np.linalg.norm(kp[..., :2] - obs.clean, axis=-1)[visible]
    assert 2.0 < np.sqrt(np.mean(err**2)) < 8.0  # 2D rms of sigma * (1 + 2 (1 - c)) with c ~ 0.8
    assert np.all(kp[visible][:, 2] > 0)
    assert np.all(kp[~visible][:, 2] == 0)


def test_occlusion_behind_a_box():
    camera = Camera.look_at([0.0, -4.0, 1.0], [0.0, 0.0, 1.0], 60.0, 640, 480)
    wall = Scene((Box(center=(0.0, -2.0, 0.5), half_size=(1.0, 0.05, 0.5)),))
    points = np.array([[0.0, 0.0, 0.3], [0.0, 0.0, 1.6], [0.0, -2.5, 0.3]])
    # the low point behind the wall is hidden, the high one is seen over the wall
    np.testing.assert_array_equal(occluded_by_scene(camera, points, wall), [True, False, False])


def test_occluded_points_get_low_confidence():
    motion = _walk(T=60)
    camera = Camera.look_at([0.5, -4.0, 1.0], [0.5, 0.0, 0.9], 70.0, 1280, 720)
    wall = Scene((Box(center=(0.5, -2.0, 0.4), half_size=(3.0, 0.05, 0.4)),))
    obs = synthesize(motion, camera, wall, seed=0, config=CorruptionConfig(dropout=0.0, burst_rate=0.0))
    knees_ankles = [8, 9, 10, 11]
    assert obs.occluded[:, knees_ankles].all()
    assert not obs.occluded[:, 0].any()
    assert np.all(obs.keypoints.keypoints[obs.occluded][:, 2] <= 0.3)


def test_sampled_camera_keeps_the_person_in_view():
    motion = _walk(T=120)
    pelvis = motion.joints()[:, 0]
    centre = 0.5 * (pelvis.min(axis=0) + pelvis.max(axis=0))  # the trajectory centre sample_camera aims at
    assert centre[0] > 0.9  # the walk goes from x = -1 to 3: the centre is not the origin
    target = np.array([centre[0], centre[1], 0.55 * motion.body.height])
    for seed in range(3):
        camera, frac = sample_camera(motion, np.random.default_rng(seed))
        assert frac == 1.0
        d = np.linalg.norm(camera.center[:2] - centre[:2])
        assert 0.5 - 1e-9 <= camera.center[2] <= 2.5 + 1e-9
        assert 2.0 - 1e-9 <= d <= 8.0 + 1e-9, d
        np.testing.assert_allclose(camera.project(target)[0], [640.0, 360.0], atol=1e-6)
        assert 40.0 - 1e-6 <= np.degrees(camera.fov_x) <= 90.0 + 1e-6
        obs = synthesize(motion, camera, None, seed=seed)
        assert obs.counts["out_of_view"] == 0


@pytest.mark.parametrize("T", [1, 2])
def test_short_sequences(T):
    motion = _walk(T=T)
    camera = Camera.look_at([0.0, -5.0, 1.2], [0.0, 0.0, 1.0], 60.0, 1280, 720)
    assert len(synthesize(motion, camera, None, seed=0).keypoints) == T
