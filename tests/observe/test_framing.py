"""Tests for cameras framed like real footage (embodied_pose.observe.framing) and a detector's keypoint
definitions in the synthetic observations (embodied_pose.observe.synthetic.detector_keypoints)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from embodied_pose.camera_auto import camera_attitude
from embodied_pose.demo import demo_clip_path
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.observe.framing import Framing, FramingError, attitude_rotation, frame_camera
from embodied_pose.observe.synthetic import DefinitionOffsets, detector_keypoints, synthesize


@functools.lru_cache(maxsize=1)
def walk() -> Motion:
    return retarget_file(demo_clip_path())


def test_attitude_rotation_has_the_asked_pitch_roll_and_heading():
    from embodied_pose.camera import Camera

    R = attitude_rotation(np.radians(25.0), np.radians(-18.0), np.radians(130.0))
    cam = Camera(K=np.diag([1000.0, 1000.0, 1.0]), R=R, t=-R @ np.array([1.0, 2.0, 1.6]), width=1080, height=1920)
    att = camera_attitude(cam)
    assert att["pitch_deg"] == pytest.approx(25.0)
    assert att["roll_deg"] == pytest.approx(-18.0)
    assert att["heading_deg"] == pytest.approx(130.0)
    assert att["camera_height"] == pytest.approx(1.6)


@pytest.mark.parametrize("portrait", [True, False])
def test_whole_body_framing_keeps_every_keypoint_in_view(portrait):
    motion = walk()
    cam = frame_camera(motion, np.random.default_rng(3), Framing(portrait=portrait), pitch_deg=20.0, roll_deg=25.0)
    assert (cam.width, cam.height) == ((1080, 1920) if portrait else (1920, 1080))
    att = camera_attitude(cam)
    assert att["pitch_deg"] == pytest.approx(20.0) and att["roll_deg"] == pytest.approx(25.0)
    px, depth = cam.project(motion.keypoints())
    assert np.all(depth > 0) and np.all(cam.in_image(px))
    # the long side's field of view is in the sampled range
    fov_long = np.degrees(2 * np.arctan(0.5 * max(cam.width, cam.height) / cam.K[0, 0]))
    assert 55.0 <= fov_long <= 80.0


def test_feet_cut_framing_loses_the_ankles_not_the_trunk():
    motion = walk().slice(0, 10)  # a close camera keeps the trunk of a short stretch in view, not a long walk
    cam = frame_camera(motion, np.random.default_rng(0), Framing(portrait=True, feet_cut=True))
    obs = synthesize(motion, cam, seed=0)
    kp = obs.keypoints.keypoints
    seen = kp[..., 2] > 0
    assert np.mean(~seen[:, 10] & ~seen[:, 11]) >= 0.6  # both ankles out of view in most frames
    assert np.mean(seen[:, [0, 7]].all(axis=1)) > 0.9  # neck and mid-hip in view
    below = obs.clean[:, [10, 11], 1] > cam.height
    assert np.mean(below.all(axis=1)) >= 0.7


def test_impossible_framing_is_refused():
    with pytest.raises(FramingError, match="no camera"):
        frame_camera(walk(), np.random.default_rng(0), Framing(camera_height=(50.0, 60.0), tries=5))


def test_detector_offsets_move_each_point_along_its_segment():
    motion = walk().slice(0, 20)
    ours = motion.keypoints()
    off = DefinitionOffsets(hip=-0.04, shoulder=0.02, knee=-0.03, ankle=0.01)
    theirs = detector_keypoints(motion, off)
    moved = np.linalg.norm(theirs - ours, axis=-1)
    np.testing.assert_allclose(moved[:, 7], 0.04, atol=1e-9)
    np.testing.assert_allclose(moved[:, [0, 1, 2]], 0.02, atol=1e-9)
    np.testing.assert_allclose(moved[:, [8, 9]], 0.03, atol=1e-9)
    np.testing.assert_allclose(moved[:, [10, 11]], 0.01, atol=1e-9)
    np.testing.assert_allclose(moved[:, 3:7], 0.0, atol=1e-12)  # elbows and wrists stay
    # the hip moves down the trunk (negative = towards the feet), the shoulders up
    assert np.all(theirs[:, 7, 2] < ours[:, 7, 2]) and np.all(theirs[:, 0, 2] > ours[:, 0, 2])
    # synthesize projects the detector's points
    cam = frame_camera(motion, np.random.default_rng(1), Framing())
    clean = synthesize(motion, cam, seed=0, offsets=off).clean
    np.testing.assert_allclose(clean, cam.project(theirs)[0])
