import numpy as np
import pytest

from embodied_pose.body import KEYPOINT_WEIGHTS, Body, joint_positions, keypoint_positions
from embodied_pose.body.rotations import axis_angle_to_matrix
from embodied_pose.camera import Camera
from embodied_pose.mpg import (
    MPGConfig,
    MultiStepProjectionGradient,
    root_translation_normal_equations,
    unobserved_joints,
)


@pytest.fixture(scope="module")
def setup():
    body = Body(1.75)
    camera = Camera.look_at([1.0, -4.5, 1.6], [0.0, 0.0, 0.9], 60.0, 1280, 720, dist=[0.02, 0.0, 0.0, 0.0, 0.0])
    rng = np.random.default_rng(0)
    pose = np.zeros(75)
    pose[:3] = [0.0, 0.0, body.offsets[0, 2]]
    pose[5] = 0.4
    pose[6:] = rng.normal(0.0, 0.15, 69)
    return body, camera, pose


def _observe(camera, body, pose, conf=1.0):
    px, _ = camera.project(keypoint_positions(body, pose))
    return np.concatenate([px, np.full((12, 1), conf)], axis=1)


def test_unobserved_joints_are_the_ones_no_keypoint_depends_on():
    assert set(np.flatnonzero(unobserved_joints())) == {7, 8, 10, 11, 12, 15, 20, 21, 22, 23}


def test_root_translation_least_squares_is_exact_for_noise_free_points(setup):
    body, camera, pose = setup
    kp = keypoint_positions(body, pose)
    px, _ = camera.project(kp)
    n = camera.normalized_coordinates(px)
    H, g = root_translation_normal_equations(camera, kp - pose[:3], n, np.ones(12), pose[:3] + [0.5, -0.3, 0.2])
    np.testing.assert_allclose(np.linalg.solve(H, g), pose[:3], atol=1e-6)


def test_mpg_moves_towards_the_next_frame_and_reduces_the_reprojection_error(setup):
    body, camera, pose = setup
    nxt = pose.copy()
    nxt[0] += 0.04  # walking 1.2 m/s at 30 fps
    nxt[6 + 3 * 3 + 1] += 0.1  # bend the left knee a little more
    obs = _observe(camera, body, nxt)
    # the descent itself: the posture and upright priors (tested below) would pull this random pose elsewhere
    mpg = MultiStepProjectionGradient(body, camera, MPGConfig(posture_weight=0.0, upright_sigma=0.0))
    res = mpg.increment(pose, obs, 30.0)
    assert not res.coasted and res.visible == 12 and res.accepted_steps >= 1
    assert res.loss_end < 0.5 * res.loss_start
    before_px = np.linalg.norm(_observe(camera, body, pose)[:, :2] - obs[:, :2], axis=1).mean()
    assert res.reprojection_px < 0.2 * before_px
    np.testing.assert_allclose(res.pose, pose + res.phi)
    err_before = np.linalg.norm(joint_positions(body, pose) - joint_positions(body, nxt), axis=1).mean()
    err_after = np.linalg.norm(joint_positions(body, res.pose) - joint_positions(body, nxt), axis=1).mean()
    assert err_after < 0.6 * err_before


def test_too_few_keypoints_means_zero_increment(setup):
    body, camera, pose = setup
    obs = _observe(camera, body, pose)
    obs[2:, :2] = np.nan
    res = MultiStepProjectionGradient(body, camera).increment(pose, obs, 30.0)
    assert res.coasted and res.visible == 2
    np.testing.assert_array_equal(res.phi, 0.0)
    low = _observe(camera, body, pose, conf=0.05)  # all below the 0.1 threshold
    assert MultiStepProjectionGradient(body, camera).increment(pose, low, 30.0).coasted


def test_root_change_per_frame_is_capped(setup):
    body, camera, pose = setup
    far = pose.copy()
    far[:2] += [1.5, 0.5]
    obs = _observe(camera, body, far)
    cfg = MPGConfig(max_root_speed=3.0)
    res = MultiStepProjectionGradient(body, camera, cfg).increment(pose, obs, 30.0)
    assert np.linalg.norm(res.phi[:3]) <= 3.0 / 30.0 + 1e-9


def test_root_orientation_cue_pulls_the_root(setup):
    body, camera, pose = setup
    obs = _observe(camera, body, pose)
    obs[:, 2] = 0.2
    cue = pose[3:6] + [0.0, 0.0, 0.3]
    plain = MultiStepProjectionGradient(body, camera).increment(pose, obs, 30.0)
    cued = MultiStepProjectionGradient(body, camera, MPGConfig(cue_weight=1.0)).increment(
        pose, obs, 30.0, root_orientation_cue=cue)
    assert np.linalg.norm(cued.pose[3:6] - cue) < np.linalg.norm(plain.pose[3:6] - cue)


def test_support_height_keeps_the_lowest_ankle_on_the_floor(setup):
    body, camera, pose = setup
    sunk = pose.copy()
    sunk[2] -= 0.1  # start 10 cm in the floor; the keypoints say nothing about height at this distance
    obs = _observe(camera, body, pose)
    res = MultiStepProjectionGradient(body, camera).increment(sunk, obs, 30.0)
    ankles = keypoint_positions(body, res.pose)[[10, 11], 2]
    assert abs(ankles.min() - body.rest_joints[7, 2]) < 0.03


def test_bad_keypoint_shape():
    body = Body()
    camera = Camera.look_at([0, -4, 1.5], [0, 0, 1], 60, 640, 480)
    with pytest.raises(ValueError, match=r"\(12, 3\)"):
        MultiStepProjectionGradient(body, camera).increment(np.zeros(75), np.zeros((17, 3)), 30.0)


def test_stance_ankle_stays_where_it_stood_when_depth_is_ambiguous():
    """Observations of the same standing body slid 10 cm along the camera ray differ by a few pixels only:
    the stance anchor makes the standing ankle follow the slide less than the reprojection alone would."""
    body = Body(1.75)
    camera = Camera.look_at([0.0, -6.0, 1.0], [0.0, 0.0, 1.0], 50.0, 1280, 720)
    pose = np.zeros(75)
    pose[:3] = [0.0, 0.0, body.offsets[0, 2]]
    slid = pose.copy()
    slid[1] += 0.10  # away from the camera
    obs = _observe(camera, body, slid)
    moved = {}
    for sigma in (0.0, 0.05):
        cfg = MPGConfig(stance_sigma=sigma, posture_weight=0.0, upright_sigma=0.0)
        res = MultiStepProjectionGradient(body, camera, cfg).increment(pose, obs, 30.0)
        ankles0 = keypoint_positions(body, pose)[[10, 11], :2]
        ankles = keypoint_positions(body, res.pose)[[10, 11], :2]
        moved[sigma] = np.linalg.norm(ankles - ankles0, axis=1).min()
    assert moved[0.0] > 0.05  # without the anchor the ankle follows most of the slide
    assert moved[0.05] < 0.9 * moved[0.0]


def test_upright_prior_stands_a_tilted_pelvis_up_when_the_keypoints_allow_it(setup):
    body, camera, pose = setup
    upright = pose.copy()
    upright[3:5] = 0.0  # heading only
    tilted = upright.copy()
    tilted[3] = 0.25  # 14 degrees of lean the 2D keypoints barely see
    kp = _observe(camera, body, tilted)

    def tilt_after(sigma: float) -> float:
        mpg = MultiStepProjectionGradient(body, camera, MPGConfig(steps=10, upright_sigma=sigma, stance_sigma=0.0,
                                                                   posture_weight=0.0))
        q = mpg.increment(tilted, kp, 30.0).pose
        return float(np.arccos(axis_angle_to_matrix(q[3:6])[2, 2]))

    assert tilt_after(0.0) == pytest.approx(0.25, abs=0.02)  # nothing moves an exact fit
    assert tilt_after(0.02) < 0.2  # the prior trades a little reprojection for an upright pelvis


def test_posture_prior_pulls_observed_joints_towards_the_neutral_standing_pose(setup):
    from embodied_pose.body.skeleton import neutral_pose

    body, camera, pose = setup
    kp = _observe(camera, body, pose, conf=0.2)
    rest = neutral_pose(body)

    def distance_to_rest(weight: float) -> float:
        mpg = MultiStepProjectionGradient(body, camera, MPGConfig(steps=10, posture_weight=weight, stance_sigma=0.0,
                                                                   upright_sigma=0.0))
        q = mpg.increment(pose, kp, 30.0).pose
        return float(np.linalg.norm(q[6:] - rest[6:]))

    assert distance_to_rest(0.05) < distance_to_rest(0.0) - 0.05


def test_a_hips_only_mid_hip_is_read_as_such_and_no_depth_bias_follows():
    """BlazePose/COCO put the mid-hip between the hips, a few cm below ours: with keypoint_format the MPG
    fits those observations exactly; read as ours they pull the body off."""
    from embodied_pose.body.keypoints import keypoint_weights

    body = Body(1.75)
    camera = Camera.look_at([0.0, -3.0, 1.2], [0.0, 0.0, 0.9], 60.0, 1280, 720)
    pose = np.zeros(75)
    pose[:3] = [0.0, 0.0, body.offsets[0, 2]]
    joints = joint_positions(body, pose)
    hips_only = keypoint_weights("blazepose33") @ joints
    assert np.linalg.norm(hips_only[7] - (KEYPOINT_WEIGHTS @ joints)[7]) > 0.01
    px, _ = camera.project(hips_only)
    kp = np.concatenate([px, np.ones((12, 1))], axis=1)
    cfg = MPGConfig(steps=10, upright_sigma=0.0, stance_sigma=0.0, posture_weight=0.0)
    right = MultiStepProjectionGradient(body, camera, cfg, keypoint_format="blazepose33").increment(pose, kp, 30.0)
    wrong = MultiStepProjectionGradient(body, camera, cfg).increment(pose, kp, 30.0)
    assert right.reprojection_px < 0.05 and wrong.reprojection_px > right.reprojection_px + 0.5
    np.testing.assert_allclose(right.pose[:3], pose[:3], atol=1e-3)


def test_root_measurement_is_the_unregularised_least_squares_and_a_firm_root_prior_holds_the_root(setup):
    body, camera, pose = setup
    obs = _observe(camera, body, pose)
    # no descent step: the limbs stay those of the observed pose, so the measurement alone (clean
    # observations) puts the root where it is
    still = MultiStepProjectionGradient(body, camera, MPGConfig(steps=0, stance_sigma=0.0, floor_sigma=1e3))
    H, g = still.increment(pose, obs, 30.0).root_normal_equations
    assert H.shape == (3, 3) and g.shape == (3,)
    np.testing.assert_allclose(np.linalg.solve(H, g), pose[:3], atol=1e-6)
    # after the descent it is the measurement at the final limbs: with the weak default tie, the MPG's root
    mpg = MultiStepProjectionGradient(body, camera)
    res = mpg.increment(pose, obs, 30.0)
    np.testing.assert_allclose(np.linalg.solve(*res.root_normal_equations), res.pose[:3], atol=2e-3)
    centre = pose[:3] + [0.0, 0.05, 0.0]
    held = mpg.increment(pose, obs, 30.0, root_prior=(centre, 1e12 * np.eye(3)))
    np.testing.assert_allclose(held.pose[:3], centre, atol=1e-4)
    assert mpg.increment(pose, np.full((12, 3), np.nan), 30.0).root_normal_equations is None


def test_the_floor_row_holds_the_still_ankle_not_a_lower_moving_one(setup):
    """The 2D contact cue says the lower ankle moves (it swings, only seemingly low): the floor row then
    stands the other, still ankle on the support."""
    body, camera, _ = setup
    pose = np.zeros(75)
    pose[:3] = [0.0, 0.0, body.offsets[0, 2]]
    pose[3 + 3 * 4 + 1] = 0.6  # left knee bent: the left ankle ~5 cm higher than the right
    obs = _observe(camera, body, pose)
    sunk = pose.copy()
    sunk[2] -= 0.1
    rest = body.rest_joints[7, 2]
    # a firm floor row (2 mm per px) so that it, not the image, decides the height
    mpg = MultiStepProjectionGradient(body, camera, MPGConfig(floor_sigma=0.002, stance_sigma=0.0))
    right, left = keypoint_positions(body, mpg.increment(sunk, obs, 30.0).pose)[[10, 11], 2]
    assert abs(right - rest) < 0.01 and left > right + 0.03  # by height: the lower, right ankle stands
    cued = mpg.increment(sunk, obs, 30.0, contact=np.array([0.0, 1.0]))
    right, left = keypoint_positions(body, cued.pose)[[10, 11], 2]
    assert abs(left - rest) < 0.015 and right < left - 0.03  # the still, left ankle stands
    unknown = mpg.increment(sunk, obs, 30.0, contact=np.array([np.nan, np.nan]))
    np.testing.assert_allclose(unknown.pose, mpg.increment(sunk, obs, 30.0).pose)  # unknown: by height
