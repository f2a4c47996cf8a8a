import numpy as np
import pytest

from embodied_pose.body import Body
from embodied_pose.body.skeleton import NUM_JOINTS
from embodied_pose.dataset.augment import (
    LEFT_RIGHT_PAIRS,
    MIRROR_PERMUTATION,
    change_speed,
    mirror_body,
    mirror_motion,
    reshape_body,
    retime_window,
    sample_body,
)
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.retarget import floor_shift


def _asymmetric_body() -> Body:
    scale = np.ones(NUM_JOINTS)
    scale[4] = 1.1  # left shank longer
    scale[17] = 0.9  # right upper arm shorter
    scale[20] = 1.05
    return Body(1.72, 70.0, segment_scale=scale)


def _random_motion(body: Body, T: int = 40, fps: float = 30.0, seed: int = 0) -> Motion:
    """Smooth random rotations of every joint and a wandering root."""
    rng = np.random.default_rng(seed)
    t = np.arange(T)[:, None] / fps
    pose = np.zeros((T, 75))
    freq = rng.uniform(0.3, 1.5, size=72)
    phase = rng.uniform(0, 2 * np.pi, size=72)
    pose[:, 3:] = 0.4 * np.sin(2 * np.pi * freq * t + phase)
    pose[:, 0] = 0.8 * t[:, 0] + 0.3
    pose[:, 1] = 0.2 * np.sin(t[:, 0]) - 0.4
    pose[:, 2] = body.offsets[0, 2] + 0.02 * np.sin(5 * t[:, 0])
    return Motion(pose, fps, body, "random")


def _walk(body: Body, T: int = 61, fps: float = 30.0) -> Motion:
    """A stylised walk: forward at 1.2 m/s with swinging hips and knees."""
    t = np.arange(T) / fps
    pose = np.zeros((T, 75))
    pose[:, 0] = 1.2 * t
    pose[:, 2] = body.offsets[0, 2]
    swing = 0.35 * np.sin(2 * np.pi * t)
    pose[:, 6 + 3 * 0 + 1] = swing  # L_hip about y
    pose[:, 6 + 3 * 1 + 1] = -swing  # R_hip about y
    pose[:, 6 + 3 * 3 + 1] = 0.3 * np.maximum(np.sin(2 * np.pi * t), 0)  # L_knee
    pose[:, 6 + 3 * 4 + 1] = 0.3 * np.maximum(-np.sin(2 * np.pi * t), 0)  # R_knee
    return Motion(pose, fps, body, "walk")


def test_mirror_permutation_swaps_the_pairs():
    assert sorted(MIRROR_PERMUTATION.tolist()) == list(range(NUM_JOINTS))
    for left, right in LEFT_RIGHT_PAIRS:
        assert MIRROR_PERMUTATION[left] == right and MIRROR_PERMUTATION[right] == left
    assert np.array_equal(MIRROR_PERMUTATION[MIRROR_PERMUTATION], np.arange(NUM_JOINTS))


@pytest.mark.parametrize("offsets", [False, True])
def test_mirror_reflects_the_joints_with_sides_swapped(offsets):
    body = _asymmetric_body()
    if offsets:  # a body given by explicit, asymmetric rest offsets
        off = body.offsets.copy()
        off[16] += [0.01, 0.02, -0.01]
        body = Body(1.72, 70.0, joint_offsets=off)
    motion = _random_motion(body)
    mirrored = mirror_motion(motion)
    expected = (motion.joints() * [1.0, -1.0, 1.0])[:, MIRROR_PERMUTATION]
    np.testing.assert_allclose(mirrored.joints(), expected, atol=1e-9)
    assert mirrored.meta["mirrored"] is True


def test_mirror_twice_is_the_identity():
    body = _asymmetric_body()
    motion = _random_motion(body, seed=3)
    back = mirror_motion(mirror_motion(motion))
    np.testing.assert_allclose(back.pose, motion.pose, atol=1e-12)
    np.testing.assert_array_equal(back.body.segment_scale, body.segment_scale)
    assert back.meta["mirrored"] is False
    assert back.fps == motion.fps and back.name == motion.name


def test_mirror_body_swaps_segment_scales():
    body = _asymmetric_body()
    m = mirror_body(body)
    assert m.segment_scale[5] == pytest.approx(1.1) and m.segment_scale[4] == pytest.approx(1.0)
    assert m.segment_scale[16] == pytest.approx(0.9) and m.segment_scale[21] == pytest.approx(1.05)
    plain = mirror_body(Body(1.8))
    assert plain.segment_scale is None and plain.joint_offsets is None


def test_change_speed_plays_faster_at_the_same_rate():
    motion = _random_motion(Body(1.75), T=61)
    fast = change_speed(motion, 2.0)
    assert fast.fps == motion.fps
    assert len(fast) == 31
    np.testing.assert_allclose(fast.joints(), motion.joints()[::2], atol=1e-9)  # integer source times: exact frames
    slow = change_speed(motion, 0.8)
    assert len(slow) == 76
    assert slow.duration == pytest.approx(motion.duration / 0.8, abs=1.5 / motion.fps)
    np.testing.assert_allclose(slow.pose[::5, :3], motion.pose[::4, :3], atol=1e-9)
    with pytest.raises(ValueError, match="speed factor"):
        change_speed(motion, 0.0)


def test_change_speed_interpolates_between_frames():
    motion = _random_motion(Body(1.75), T=21)
    slow = change_speed(motion, 0.5)
    mid = 0.5 * (motion.pose[3, :3] + motion.pose[4, :3])
    np.testing.assert_allclose(slow.pose[7, :3], mid, atol=1e-12)


def test_retime_window_resamples_to_another_frame_rate():
    motion = _random_motion(Body(1.75), T=121, fps=120.0)
    window = retime_window(motion, 0.25, 10, 1.0, fps_out=30.0)
    assert window.fps == 30.0 and len(window) == 10
    np.testing.assert_allclose(window.pose[:, :3], motion.pose[30:70:4, :3], atol=1e-9)
    short = retime_window(motion, 0.9, 100, 1.0, fps_out=30.0)  # clipped to the clip's end
    assert len(short) == 4


def test_reshape_body_keeps_rotations_and_feet_on_the_floor():
    source = _walk(Body(1.75))
    scale = np.ones(NUM_JOINTS)
    scale[[4, 5]] = 1.1
    tall = reshape_body(source, 1.95, scale)
    assert tall.body.height == 1.95
    np.testing.assert_array_equal(tall.body.segment_scale, scale)
    np.testing.assert_array_equal(tall.pose[:, 3:], source.pose[:, 3:])
    assert abs(floor_shift(tall.body, tall.pose, tall.fps)) < 1e-9  # already standing on the floor
    ratio = tall.body.offsets[0, 2] / source.body.offsets[0, 2]
    step = np.linalg.norm(tall.pose[-1, :2] - tall.pose[0, :2])
    assert step == pytest.approx(ratio * np.linalg.norm(source.pose[-1, :2] - source.pose[0, :2]))
    np.testing.assert_array_equal(tall.pose[0, :2], source.pose[0, :2])
    # the same body-mass index at the new height when no mass is given
    assert tall.body.mass / 1.95**2 == pytest.approx(source.body.mass / 1.75**2)
    assert reshape_body(source, 1.6, mass=55.0).body.mass == 55.0


def test_sample_body_within_the_span():
    a = np.ones(NUM_JOINTS)
    b = np.ones(NUM_JOINTS)
    a[1:], b[1:] = 0.9, 1.2
    bodies = [Body(1.7, segment_scale=a), Body(1.8, segment_scale=b), Body(1.6)]
    rng = np.random.default_rng(0)
    drawn = [sample_body(rng, bodies) for _ in range(50)]
    heights = np.array([d.height for d in drawn])
    assert heights.min() >= 1.45 and heights.max() <= 2.0 and heights.std() > 0.1
    scales = np.array([d.segment_scale for d in drawn])
    assert np.all(scales[:, 1:] >= 0.9) and np.all(scales[:, 1:] <= 1.2)
    assert scales[:, 4].std() > 0.05
    for left, right in LEFT_RIGHT_PAIRS:
        np.testing.assert_array_equal(scales[:, left], scales[:, right])
    again = sample_body(np.random.default_rng(0), bodies)
    assert again.height == drawn[0].height
    np.testing.assert_array_equal(again.segment_scale, drawn[0].segment_scale)
    assert sample_body(rng, [Body(1.7)]).segment_scale is None
    assert sample_body(rng, []).segment_scale is None
    custom = sample_body(rng, bodies, height_range=(1.5, 1.5))
    assert custom.height == 1.5
