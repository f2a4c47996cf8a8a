"""Tests for the 2D contact cue: a standing ankle is still in the image, a swinging one moves."""

import numpy as np
import pytest

from embodied_pose.contact_cue import ANKLE_KEYPOINTS, NECK_KEYPOINT, ContactCue, ContactCueConfig
from embodied_pose.demo import demo_clip_path
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.observe.synthetic import sample_camera, synthesize


def _frame(right_x: float, left_x: float) -> np.ndarray:
    kp = np.ones((12, 3))
    kp[:, :2] = 300.0
    kp[NECK_KEYPOINT, :2] = (300.0, 100.0)
    kp[ANKLE_KEYPOINTS[0], :2] = (right_x, 400.0)  # 300 px below the neck: the body length
    kp[ANKLE_KEYPOINTS[1], :2] = (left_x, 400.0)
    return kp


def test_a_still_ankle_stands_and_a_moving_one_swings():
    cue = ContactCue(30.0)  # 4 frames of window, 0.45 lengths/s = 18 px over it at 300 px
    assert cue.frames == 4
    out = [cue.update(_frame(300.0, 300.0 + 10.0 * t)) for t in range(7)]
    assert all(np.isnan(o).all() for o in out[:4])  # not enough history yet
    for o in out[4:]:
        np.testing.assert_array_equal(o, [1.0, 0.0])  # right still, left 40 px over the window
    slow = ContactCue(30.0)
    for t in range(5):
        o = slow.update(_frame(300.0, 300.0 + 4.0 * t))  # 16 px over the window: under the limit
    np.testing.assert_array_equal(o, [1.0, 1.0])


def test_a_dropped_detection_is_bridged_and_a_long_gap_is_unknown():
    cue = ContactCue(30.0)
    for t in range(6):
        cue.update(_frame(300.0, 300.0 + 10.0 * t))
    gone = _frame(300.0, 360.0)
    gone[ANKLE_KEYPOINTS[1], 2] = 0.0  # the left ankle not detected in this frame
    np.testing.assert_array_equal(cue.update(gone), [1.0, 0.0])  # measured from its last sighting
    gone = _frame(300.0, 370.0)
    gone[ANKLE_KEYPOINTS[1]] = np.nan  # nor in the next: two frames without it
    np.testing.assert_array_equal(cue.update(gone), [1.0, np.nan])
    no_neck = _frame(300.0, 300.0)
    no_neck[NECK_KEYPOINT] = np.nan
    fresh = ContactCue(30.0)
    for _ in range(6):
        out = fresh.update(no_neck)  # no frame shows the body length
    assert np.isnan(out).all()
    cue.reset()
    assert np.isnan(cue.update(_frame(300.0, 300.0))).all()
    with pytest.raises(ValueError, match=r"\(12, 3\)"):
        cue.update(np.zeros((17, 3)))
    with pytest.raises(ValueError, match="fps"):
        ContactCue(0.0)


def test_the_cue_finds_the_standing_feet_of_a_real_walk():
    walk = retarget_file(demo_clip_path())
    joints = walk.joints()
    agree, n = 0, 0
    for seed in range(3):
        camera, _ = sample_camera(walk, np.random.default_rng(seed))
        kp = synthesize(walk, camera, None, seed=seed).keypoints.keypoints
        cue = ContactCue(walk.fps, ContactCueConfig())
        k = cue.frames
        for t in range(len(kp)):
            still = cue.update(kp[t])
            if t < k:
                continue
            for side, ankle in enumerate((8, 7)):  # R, L ankles (SMPL)
                speed = np.linalg.norm(joints[t, ankle, :2] - joints[t - k, ankle, :2]) * walk.fps / k
                truth = 1.0 if speed < 0.3 else 0.0 if speed > 1.0 else np.nan
                if np.isfinite(truth) and np.isfinite(still[side]):
                    agree += still[side] == truth
                    n += 1
    assert n > 200
    assert agree / n > 0.85
