"""Ground-truth-free plausibility series and metrics on the shipped CMU walk and on a real estimate of it."""

import numpy as np
import pytest

from embodied_pose.body import joint_positions
from embodied_pose.demo import demo_clip_path
from embodied_pose.estimator import EstimatorConfig, estimate_sequence
from embodied_pose.metrics import METRIC_UNITS, evaluate
from embodied_pose.metrics.plausibility import (
    GROUND_TRUTH_FREE,
    PLAUSIBILITY_UNITS,
    SERIES_UNITS,
    PlausibilityError,
    plausibility_metrics,
    plausibility_series,
)
from embodied_pose.metrics.smoothness import contact_heights
from embodied_pose.motion.placement import place_in_scene
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.observe.synthetic import sample_camera, synthesize
from embodied_pose.result import SequenceResult
from embodied_pose.scene import builtin_scene

FRAMES = 40


def result_from_pose(pose: np.ndarray, body, fps: float) -> SequenceResult:
    """A SequenceResult holding a given motion (the kinematic kind: no physics, no residual force)."""
    T = len(pose)
    return SequenceResult(
        joints=joint_positions(body, pose), keypoints3d=np.zeros((T, 12, 3)), pose=pose, target_pose=pose.copy(),
        qpos=np.zeros((T, 0)), failed=np.zeros(T, bool), coasted=np.zeros(T, bool), residual_force=np.zeros(T),
        visible=np.full(T, 12), reprojection_px=np.full(T, np.nan), fps=float("nan"), fps_input=fps, body=body,
        config={"physics": False},
    )


@pytest.fixture(scope="module")
def walk():
    scene = builtin_scene("office")
    motion = place_in_scene(retarget_file(demo_clip_path()), scene)
    return scene, motion


@pytest.fixture(scope="module")
def estimate(walk):
    scene, motion = walk
    camera, _ = sample_camera(motion, np.random.default_rng(2), scene)
    kp = synthesize(motion, camera, scene, seed=2).keypoints.ep12()[:FRAMES]
    res = estimate_sequence(kp, camera, scene, motion.body, fps=motion.fps, init=motion.pose[0])
    return scene, motion, res, camera, kp


def test_series_keys_shapes_and_units(estimate):
    scene, _, res, _, _ = estimate
    series = plausibility_series(res, scene)
    assert set(series) == set(SERIES_UNITS)
    for key, values in series.items():
        assert values.shape == (FRAMES,), key
        assert values.dtype == (bool if SERIES_UNITS[key] == "bool" else np.float64), key
    np.testing.assert_allclose(series["time_s"], np.arange(FRAMES) / res.fps_input)
    assert np.isnan(series["accel"][[0, -1]]).all() and np.isfinite(series["accel"][1:-1]).all()
    assert np.isnan(series["foot_skate_mm"][0])
    np.testing.assert_array_equal(series["failed"], res.failed)
    np.testing.assert_array_equal(series["residual_force"], res.residual_force)
    assert np.all(series["ground_pen_mm"] >= 0) and np.all(series["scene_pen_mm"] >= 0)


def test_metrics_are_evaluates_own_and_agree_with_the_series(estimate):
    scene, motion, res, _, _ = estimate
    series = plausibility_series(res, scene)
    m = plausibility_metrics(res, scene, series=series)
    assert list(m) == list(PLAUSIBILITY_UNITS)
    assert all(PLAUSIBILITY_UNITS[k] == METRIC_UNITS[k] for k in GROUND_TRUTH_FREE)
    # the same numbers as an evaluation against the real ground truth: none of them looks at it
    truth = evaluate(res.joints, motion.joints()[:FRAMES], fps=motion.fps, body=res.body, pred_pose=res.pose,
                     scene_sdf=scene, failed=res.failed, residual_force=res.residual_force)
    for key in GROUND_TRUTH_FREE:
        assert m[key] == pytest.approx(truth[key], nan_ok=True), key
    assert m["ground_pen_mm"] == pytest.approx(np.mean(series["ground_pen_mm"]))
    assert m["ground_pen_max_mm"] == pytest.approx(np.max(series["ground_pen_mm"]))
    assert m["accel"] == pytest.approx(np.nanmean(series["accel"]))
    assert m["residual_force"] == pytest.approx(np.mean(res.residual_force))
    assert m["SR"] == float(not res.failed.any()) and m["frames"] == FRAMES and m["frames_skipped"] == 0
    either = series["left_foot_contact"] | series["right_foot_contact"]
    assert m["foot_contact_frac"] == pytest.approx(either.mean())
    assert m == plausibility_metrics(res, scene)  # series computed inside: the same figures


def test_kinematic_baseline_has_no_residual_force(estimate):
    scene, motion, _, camera, kp = estimate
    kp = kp[:12].copy()
    kp[8:] = np.nan  # the detector lost the person: the last 4 frames coast
    kin = estimate_sequence(kp, camera, scene, motion.body, fps=motion.fps, init=motion.pose[0],
                            config=EstimatorConfig(physics=False))
    series = plausibility_series(kin, scene)
    assert np.isnan(series["residual_force"]).all()
    np.testing.assert_array_equal(series["coasted"], np.arange(12) >= 8)
    m = plausibility_metrics(kin, scene, series=series)
    assert np.isnan(m["residual_force"]) and np.isnan(m["residual_force_max"])
    assert m["coasted_frames"] == 4 and m["SR"] == 1.0 and m["failures"] == 0


def test_clean_mocap_does_not_penetrate_and_sinking_it_does(walk):
    scene, motion = walk
    clean = result_from_pose(motion.pose, motion.body, motion.fps)
    s_clean = plausibility_series(clean, scene)
    m_clean = plausibility_metrics(clean, scene, series=s_clean)
    assert m_clean["ground_pen_max_mm"] < 5.0 and m_clean["ground_pen_freq"] == 0.0
    assert m_clean["scene_pen_max_mm"] == 0.0 and m_clean["accel"] < 10.0
    sunk_pose = motion.pose.copy()
    sunk_pose[:, 2] -= 0.10
    s_sunk = plausibility_series(result_from_pose(sunk_pose, motion.body, motion.fps), scene)
    # the lowest surface point of a walk is always within a few cm of the floor
    assert np.all((s_sunk["ground_pen_mm"] > 85.0) & (s_sunk["ground_pen_mm"] < 101.5))
    np.testing.assert_allclose(s_sunk["ground_pen_mm"][s_clean["ground_pen_mm"] > 0],
                               s_clean["ground_pen_mm"][s_clean["ground_pen_mm"] > 0] + 100.0, atol=1e-6)
    np.testing.assert_array_equal(s_sunk["scene_pen_mm"], 0.0)
    deeper = sunk_pose.copy()
    deeper[:, 2] -= 0.05
    m_deep = plausibility_metrics(result_from_pose(deeper, motion.body, motion.fps), scene)
    assert m_deep["ground_pen_freq"] == 1.0 and m_deep["ground_pen_mm"] > 135.0


def test_a_body_standing_inside_the_sofa_penetrates_the_scene_not_the_floor(walk):
    _, motion = walk
    sofa_room = builtin_scene("living_room")
    pose = motion.pose[:10].copy()
    pose[:, :2] = [0.0, 2.25]  # the sofa seat: a box 1.7 m x 0.7 m x 0.42 m high centred at (0, 2.25)
    series = plausibility_series(result_from_pose(pose, motion.body, motion.fps), sofa_room)
    assert np.all(series["scene_pen_mm"] > 100.0) and np.all(series["scene_pen_mm"] <= 210.0 + 1e-9)
    assert np.all(series["ground_pen_mm"] < 5.0)
    m = plausibility_metrics(result_from_pose(pose, motion.body, motion.fps), sofa_room, series=series)
    assert m["scene_pen_freq"] == 1.0 and m["ground_pen_freq"] == 0.0


def test_contact_flags_follow_the_foot_heights(walk):
    scene, motion = walk
    res = result_from_pose(motion.pose, motion.body, motion.fps)
    series = plausibility_series(res, scene)
    h = contact_heights(motion.body)  # L_ankle, R_ankle, L_foot, R_foot
    z = res.joints[:, [7, 8, 10, 11], 2]
    np.testing.assert_array_equal(series["left_foot_contact"], (z[:, 0] < h[0]) | (z[:, 2] < h[2]))
    np.testing.assert_array_equal(series["right_foot_contact"], (z[:, 1] < h[1]) | (z[:, 3] < h[3]))
    swing = (z[:, 0] > 0.17) & (z[:, 2] > 0.075)  # left ankle and toes in the air: left foot in swing
    assert swing.any() and not series["left_foot_contact"][swing].any()
    planted = z[:, 0] < 0.08  # left ankle low: heel on the floor
    assert planted.any() and series["left_foot_contact"][planted].all()
    assert series["left_foot_contact"].any() and series["right_foot_contact"].any()
    # a walk always has a foot on the floor; lifted 30 cm it never has
    assert (series["left_foot_contact"] | series["right_foot_contact"]).all()
    lifted = motion.pose.copy()
    lifted[:, 2] += 0.3
    s_up = plausibility_series(result_from_pose(lifted, motion.body, motion.fps), scene)
    assert not s_up["left_foot_contact"].any() and not s_up["right_foot_contact"].any()
    assert np.isnan(s_up["foot_skate_mm"]).all()
    m_up = plausibility_metrics(result_from_pose(lifted, motion.body, motion.fps), scene, series=s_up)
    assert m_up["foot_contact_frac"] == 0.0 and np.isnan(m_up["foot_skate_mm"])


def test_series_are_aligned_with_their_frames(walk):
    scene, motion = walk
    pose = np.repeat(motion.pose[:1], 12, axis=0)  # standing still
    k = 6
    pose[k:, 0] += 0.05  # one 5 cm step of the whole body between frames k - 1 and k
    series = plausibility_series(result_from_pose(pose, motion.body, motion.fps), scene)
    accel = series["accel"]
    np.testing.assert_allclose(accel[[k - 1, k]], 50.0, atol=1e-9)  # second difference touches k - 1 and k
    np.testing.assert_allclose(np.delete(accel, [0, k - 1, k, 11]), 0.0, atol=1e-9)
    skate = series["foot_skate_mm"]
    assert skate[k] == pytest.approx(50.0)  # the pair (k - 1, k) belongs to frame k
    np.testing.assert_allclose(np.delete(skate, [0, k]), 0.0, atol=1e-9)


def test_non_finite_frames_are_skipped(walk):
    scene, motion = walk
    res = result_from_pose(motion.pose[:20].copy(), motion.body, motion.fps)
    res.pose[5] = np.nan
    res.joints[5] = np.nan
    series = plausibility_series(res, scene)
    assert np.isnan(series["ground_pen_mm"][5]) and np.isnan(series["scene_pen_mm"][5])
    assert not series["left_foot_contact"][5] and not series["right_foot_contact"][5]
    assert np.isnan(series["accel"][4:7]).all() and np.isnan(series["foot_skate_mm"][5:7]).all()
    m = plausibility_metrics(res, scene, series=series)
    assert m["frames"] == 19 and m["frames_skipped"] == 1 and np.isfinite(m["ground_pen_mm"])


def test_inconsistent_result_is_a_clear_error(walk):
    scene, motion = walk
    res = result_from_pose(motion.pose[:10], motion.body, motion.fps)
    res.failed = np.zeros(9, bool)
    with pytest.raises(PlausibilityError, match=r"'failed' must be \(T,\) = \(10,\), got \(9,\)"):
        plausibility_series(res, scene)
    res = result_from_pose(motion.pose[:10], motion.body, motion.fps)
    res.pose = res.pose[:, :72]
    with pytest.raises(PlausibilityError, match="'pose' must be"):
        plausibility_metrics(res, scene)
    res = result_from_pose(motion.pose[:10], motion.body, 0.0)
    with pytest.raises(PlausibilityError, match="fps_input"):
        plausibility_series(res, scene)
