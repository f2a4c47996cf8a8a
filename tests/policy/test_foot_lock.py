"""Foot locking: the analytic two-bone IK reaches its goal exactly, and a skating stance foot stays put."""

import numpy as np
import pytest

from embodied_pose.body import Body
from embodied_pose.body.kinematics import forward_kinematics
from embodied_pose.body.skeleton import neutral_pose
from embodied_pose.camera import Camera
from embodied_pose.policy.foot_lock import LEGS, FootLock, FootLockConfig, rotation_taking, two_bone_ik


def _floor(points):
    return np.zeros(np.asarray(points).shape[:-1])


@pytest.mark.parametrize("a, b", [([1.0, 0.2, -0.3], [0.1, 1.0, 0.5]), ([0.0, 0.0, 1.0], [0.0, 0.0, -2.0]),
                                  ([1.0, 1.0, 0.0], [2.0, 2.0, 0.0])])
def test_rotation_taking_turns_one_direction_into_the_other(a, b):
    R = rotation_taking(np.array(a), np.array(b))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R @ (np.array(a) / np.linalg.norm(a)), np.array(b) / np.linalg.norm(b), atol=1e-12)


def test_two_bone_ik_puts_the_ankle_on_the_goal_and_reports_the_forward_kinematics():
    body = Body(1.75)
    rng = np.random.default_rng(0)
    pose = neutral_pose(body, 0.3)
    pose[6:] += rng.normal(0.0, 0.15, 69)
    pose[3 + 3 * 4 + 1] = 0.6  # left knee bent
    fk = forward_kinematics(body, pose)
    for leg in LEGS:
        hip, knee, ankle = leg
        for offset in ([0.05, -0.03, 0.02], [-0.1, 0.04, 0.08], [0.02, 0.0, 0.06]):
            goal = fk.joints[ankle] + offset
            out_pose, joints, rotations = two_bone_ik(pose, fk.joints, fk.rotations, leg, goal)
            again = forward_kinematics(body, out_pose)
            np.testing.assert_allclose(again.joints[ankle], goal, atol=1e-9)
            np.testing.assert_allclose(joints[[hip, knee, ankle]], again.joints[[hip, knee, ankle]], atol=1e-9)
            np.testing.assert_allclose(rotations[[hip, knee, ankle]], again.rotations[[hip, knee, ankle]], atol=1e-9)
            others = [j for j in range(24) if j not in leg and j not in (10, 11)]
            np.testing.assert_allclose(again.joints[others], fk.joints[others], atol=1e-12)
        assert two_bone_ik(pose, fk.joints, fk.rotations, leg, fk.joints[hip] + [0.0, 0.0, -1.5]) is None
    with pytest.raises(ValueError, match="finite"):
        two_bone_ik(pose, fk.joints, fk.rotations, LEGS[0], np.full(3, np.nan))


@pytest.mark.parametrize("knee_y", [-0.05, 0.0, 0.3])
def test_a_shortened_leg_flexes_its_knee_even_when_it_starts_hyperextended(knee_y):
    body = Body(1.75)
    pose = neutral_pose(body, 0.0)
    pose[3 + 3 * 4 + 1] = knee_y  # left knee: y > 0 flexes, -5 deg hyperextension is within its range
    fk = forward_kinematics(body, pose)
    goal = fk.joints[7] + [0.0, 0.0, 0.08]  # the ankle 8 cm nearer the hip
    out, _, _ = two_bone_ik(pose, fk.joints, fk.rotations, LEGS[0], goal)
    np.testing.assert_allclose(forward_kinematics(body, out).joints[7], goal, atol=1e-9)
    flex = out[3 + 3 * 4 : 6 + 3 * 4]
    assert flex[1] > 0.3 and abs(flex[0]) < 1e-6 and abs(flex[2]) < 1e-6  # a flexion about the knee's y axis


def test_a_skating_stance_foot_is_held_where_it_touched_down_and_released_when_lifted():
    body = Body(1.75)
    pose = neutral_pose(body, 0.0)
    pose[2] -= 0.02  # both ankles a little nearer the floor than rest: down
    lock = FootLock(body, _floor, FootLockConfig())
    held = []
    for t in range(5):  # up to 8 cm: within the release distance (10 cm)
        target = pose.copy()
        target[0] += 0.02 * t  # the target's root (and its rigid legs) glide forwards 2 cm per frame
        fk = forward_kinematics(body, target)
        out, joints, _ = lock.apply(target, fk.joints, fk.rotations)
        np.testing.assert_allclose(forward_kinematics(body, out).joints[7], joints[7], atol=1e-9)
        held.append(joints[[7, 8]].copy())
    first = held[0]
    for ankles in held[1:]:
        np.testing.assert_allclose(ankles[:, :2], first[:, :2], atol=1e-9)  # the feet stay, the legs lean
    # locked on the floor: at the ankle's rest height over it (it touched down 2 cm low), and held there
    rest = body.rest_joints[7, 2]
    np.testing.assert_allclose([lk[2] for lk in lock.locks], [rest, rest])
    for ankles in held[1:]:
        np.testing.assert_allclose(ankles[:, 2], rest, atol=1e-9)
    lifted = pose.copy()
    lifted[2] += 0.1
    fk = forward_kinematics(body, lifted)
    out, joints, _ = lock.apply(lifted, fk.joints, fk.rotations)
    np.testing.assert_array_equal(out, lifted)
    assert lock.locks == [None, None]


def test_a_lock_the_target_strays_from_is_released():
    body = Body(1.75)
    pose = neutral_pose(body, 0.0)
    pose[2] -= 0.02
    lock = FootLock(body, _floor, FootLockConfig(release_distance=0.1))
    fk = forward_kinematics(body, pose)
    lock.apply(pose, fk.joints, fk.rotations)
    first = [None if lk is None else lk.copy() for lk in lock.locks]
    assert all(lk is not None for lk in first)
    moved = pose.copy()
    moved[0] += 0.15  # the MPG now sees both feet 15 cm further on: beyond the release distance
    fk = forward_kinematics(body, moved)
    out, joints, _ = lock.apply(moved, fk.joints, fk.rotations)
    np.testing.assert_array_equal(out, moved)  # released, not bent back to the old place
    assert lock.locks == [None, None]
    out, joints, _ = lock.apply(moved, fk.joints, fk.rotations)  # and locked again where they are now
    np.testing.assert_allclose(lock.locks[0][:2], fk.joints[7, :2])


def test_an_ankle_moving_in_the_image_is_not_locked_and_loses_its_lock():
    body = Body(1.75)
    pose = neutral_pose(body, 0.0)
    pose[2] -= 0.02  # both ankles down by height
    lock = FootLock(body, _floor, FootLockConfig())
    fk = forward_kinematics(body, pose)
    lock.apply(pose, fk.joints, fk.rotations, moving=np.array([True, False]))
    assert lock.locks[0] is None and lock.locks[1] is not None  # the left one swings: no lock
    lock.apply(pose, fk.joints, fk.rotations)
    assert lock.locks[0] is not None
    moved = pose.copy()
    moved[0] += 0.05
    fk = forward_kinematics(body, moved)
    out, _, _ = lock.apply(moved, fk.joints, fk.rotations, moving=np.array([False, True]))
    assert lock.locks[1] is None and lock.locks[0] is not None  # the right one starts to swing: released
    np.testing.assert_allclose(forward_kinematics(body, out).joints[8], fk.joints[8], atol=1e-9)


def test_an_ankle_still_in_the_image_is_locked_a_few_centimetres_high_but_not_higher():
    body = Body(1.75)
    pose = neutral_pose(body, 0.0)
    pose[2] += 0.03  # both ankles 3 cm above rest: too high by height alone (contact_height 1.5 cm)
    fk = forward_kinematics(body, pose)
    lock = FootLock(body, _floor, FootLockConfig())
    lock.apply(pose, fk.joints, fk.rotations)
    assert lock.locks == [None, None]
    lock.apply(pose, fk.joints, fk.rotations, still=np.array([True, False]))
    assert lock.locks[0] is not None and lock.locks[1] is None  # still in the image: down up to 5 cm
    assert lock.locks[0][2] == pytest.approx(body.rest_joints[7, 2] + 0.03)  # not pulled into the floor
    high = pose.copy()
    high[2] += 0.05
    fk = forward_kinematics(body, high)
    lock.apply(high, fk.joints, fk.rotations, still=np.array([True, True]))
    assert lock.locks == [None, None]  # 8 cm up is a lifted foot, still or not


def _feet_and_camera(body):
    """A standing pose, knees a little bent (the legs can reach a few cm further), both ankles at rest
    height on the floor, and a camera 4 m away, 1.6 m up."""
    truth = neutral_pose(body, 0.0)
    goals = forward_kinematics(body, truth).joints[[7, 8]]
    truth[2] -= 0.06
    for leg, goal in zip(LEGS, goals, strict=True):
        fk = forward_kinematics(body, truth)
        truth = two_bone_ik(truth, fk.joints, fk.rotations, leg, goal)[0]
    ankles = forward_kinematics(body, truth).joints[[7, 8]]
    camera = Camera.look_at(np.array([0.5, -4.0, 1.6]), ankles.mean(0), 60.0, 1280, 720)
    return truth, ankles, camera


def _stand(body, lock, pose, frames, pixels_of, still=True):
    """apply() the same target pose `frames` times; pixels_of(t) -> the (2, 2) observed ankles."""
    fk = forward_kinematics(body, pose)
    for t in range(frames):
        lock.apply(pose, fk.joints, fk.rotations, still=np.array([still, still]), ankle_pixels=pixels_of(t))


def test_a_lock_moves_to_where_the_camera_sees_the_still_ankle_on_the_floor():
    """The target's feet touched down 9 cm nearer the camera (a depth error); the rays through the
    observed ankles meet the floor plane at the true ankles, and the locks move there, on the floor."""
    body = Body(1.75)
    truth, ankles, camera = _feet_and_camera(body)
    np.testing.assert_allclose(ankles[:, 2], body.rest_joints[7, 2], atol=1e-9)
    pixels, _ = camera.project(ankles)
    wrong = truth.copy()
    wrong[1] -= 0.09
    lock = FootLock(body, _floor, FootLockConfig(), camera=camera)
    _stand(body, lock, wrong, 1, lambda t: pixels)  # touch down: locked where the target's ankles are
    np.testing.assert_allclose(lock.locks[0][:2], ankles[0, :2] - [0.0, 0.09], atol=1e-9)
    _stand(body, lock, wrong, 20, lambda t: pixels)
    for side in range(2):
        np.testing.assert_allclose(lock.locks[side][:2], ankles[side, :2], atol=0.005)
        assert lock.locks[side][2] == pytest.approx(body.rest_joints[7, 2])
    fk = forward_kinematics(body, wrong)
    out, joints, _ = lock.apply(wrong, fk.joints, fk.rotations, still=np.array([True, True]), ankle_pixels=pixels)
    np.testing.assert_allclose(joints[[7, 8]], ankles, atol=0.005)  # the legs reach the fused locks


def test_ray_fusion_averages_pixel_noise_and_leaves_out_an_outlier_a_moving_or_an_unseen_ankle():
    body = Body(1.75)
    truth, ankles, camera = _feet_and_camera(body)
    pixels, _ = camera.project(ankles)
    wrong = truth.copy()
    wrong[1] -= 0.06  # touched down 6 cm off
    touchdown = forward_kinematics(body, wrong).joints[[7, 8], :2]
    rng = np.random.default_rng(3)
    noisy = [pixels + rng.normal(0.0, 3.0, pixels.shape) for _ in range(30)]  # 3 px: ~3 cm along the ray
    lock = FootLock(body, _floor, FootLockConfig(), camera=camera)
    _stand(body, lock, wrong, 30, lambda t: noisy[t])
    for side in range(2):
        assert np.linalg.norm(lock.locks[side][:2] - ankles[side, :2]) < 0.025
    # a detection 25 px up the shin (~0.3 m further along the floor) once the lock has settled is left out
    seen = [pixels] * 15 + [pixels + [[0.0, -25.0], [0.0, -25.0]]]
    for gate, error in ((3.0, 0.001), (300.0, 0.01)):
        lock = FootLock(body, _floor, FootLockConfig(ray_gate=gate), camera=camera)
        _stand(body, lock, wrong, 16, lambda t: seen[t])
        worst = max(np.linalg.norm(lock.locks[side][:2] - ankles[side, :2]) for side in range(2))
        assert worst < error if gate == 3.0 else worst > error
    for camera_given, pixels_of, still in ((camera, lambda t: np.full((2, 2), np.nan), True),  # not seen
                                           (None, lambda t: pixels, True),  # no camera
                                           (camera, lambda t: pixels, False)):  # not still in the image
        lock = FootLock(body, _floor, FootLockConfig(), camera=camera_given)
        _stand(body, lock, wrong, 5, pixels_of, still=still)
        np.testing.assert_allclose([lk[:2] for lk in lock.locks], touchdown, atol=1e-9)


def test_a_floor_point_is_trusted_more_across_the_ray_than_along_it():
    """The camera looks along +y, 21 deg down: one exact ray corrects a touchdown error across the ray (x)
    almost wholly, one along it (y, depth) less (the floor point's error along the ray is 1 / sin(21 deg)
    = 2.8 times its error across)."""
    body = Body(1.75)
    truth, ankles, camera = _feet_and_camera(body)
    pixels, _ = camera.project(ankles)
    left = []
    for axis in (0, 1):
        wrong = truth.copy()
        wrong[axis] -= 0.06
        lock = FootLock(body, _floor, FootLockConfig(), camera=camera)
        _stand(body, lock, wrong, 2, lambda t: pixels)  # touch down, then one ray
        left.append(abs(lock.locks[0][axis] - ankles[0, axis]))
    across, along = left
    assert across < 0.003 and 0.004 < along < 0.012
    assert along > 2.0 * across


def test_a_floor_point_over_another_surface_is_not_fused():
    """A step 20 cm high begins 3 cm before the true left ankle: the left foot's touchdown (6 cm nearer the
    camera) is on the floor, the point where its ray meets the floor plane is over the step, so that
    lock stays; the right foot's point is over the floor like its lock, and it moves."""
    body = Body(1.75)
    truth, ankles, camera = _feet_and_camera(body)
    pixels, _ = camera.project(ankles)
    edge = ankles[0, 1] - 0.03

    def step(points):
        return np.where(np.asarray(points)[..., 1] > edge, 0.2, 0.0)

    wrong = truth.copy()
    wrong[1] -= 0.06
    lock = FootLock(body, step, FootLockConfig(), camera=camera)
    _stand(body, lock, wrong, 10, lambda t: pixels)
    touchdown = forward_kinematics(body, wrong).joints[[7, 8], :2]
    np.testing.assert_allclose(lock.locks[0][:2], touchdown[0], atol=1e-9)
    np.testing.assert_allclose(lock.locks[1][:2], ankles[1, :2], atol=0.005)
