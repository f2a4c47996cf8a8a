import numpy as np
import pytest

from embodied_pose.body.rotations import axis_angle_to_matrix, heading_angle
from embodied_pose.heading_cue import HeadingCueConfig, TravelHeadingCue, travel_heading, turned_towards


def test_travel_heading_of_a_straight_walk():
    fps = 30.0
    t = np.arange(20) / fps
    xy = np.stack([np.cos(0.6) * 1.2 * t, np.sin(0.6) * 1.2 * t], axis=-1)
    heading, speed = travel_heading(xy, fps, window_s=0.5)
    assert heading == pytest.approx(0.6, abs=1e-9)
    assert speed == pytest.approx(1.2, rel=1e-9)


def test_travel_heading_needs_two_positions():
    heading, speed = travel_heading(np.zeros((1, 2)), 30.0, 0.5)
    assert np.isnan(heading) and speed == 0.0


@pytest.mark.parametrize("current, target", [(0.0, 0.2), (0.0, 2.0), (3.0, -3.0)])
def test_turned_towards_turns_by_at_most_max_turn_the_short_way(current, target):
    root = np.array([0.1, -0.05, current])  # a slight tilt, heading ~ current
    h0 = float(heading_angle(axis_angle_to_matrix(root)))
    cue = turned_towards(root, target, max_turn=0.3)
    h1 = float(heading_angle(axis_angle_to_matrix(cue)))
    turn = np.angle(np.exp(1j * (h1 - h0)))
    want = np.clip(np.angle(np.exp(1j * (target - h0))), -0.3, 0.3)
    assert turn == pytest.approx(want, abs=1e-6)
    # the tilt is kept: the up axis keeps its angle to vertical
    up0 = axis_angle_to_matrix(root)[:, 2]
    up1 = axis_angle_to_matrix(cue)[:, 2]
    assert up1[2] == pytest.approx(up0[2], abs=1e-9)


def test_cue_is_silent_while_standing_and_weights_up_with_speed():
    cue = TravelHeadingCue(30.0, HeadingCueConfig(min_speed=0.4, full_speed=0.8))
    cue.reset(np.zeros(2))
    for _ in range(20):
        cue.push(np.zeros(2) + 1e-3)
    assert cue.cue(np.zeros(3)) == (None, 0.0)
    cue.reset(np.zeros(2))
    for i in range(1, 20):
        cue.push(np.array([0.0, 0.6 * i / 30.0]))  # 0.6 m/s along +y
    target, weight = cue.cue(np.zeros(3))
    assert weight == pytest.approx(0.5, abs=1e-6)
    assert float(heading_angle(axis_angle_to_matrix(target))) == pytest.approx(0.3, abs=1e-6)  # towards +y, capped


def test_disabled_cue_gives_nothing():
    cue = TravelHeadingCue(30.0, HeadingCueConfig(enabled=False))
    for i in range(20):
        cue.push(np.array([i * 0.1, 0.0]))
    assert cue.cue(np.zeros(3)) == (None, 0.0)
