import math

import numpy as np
import pytest

from embodied_pose.body import Body, forward_kinematics, keypoints_from_joints
from embodied_pose.body.rotations import axis_angle_to_matrix
from embodied_pose.body.surface import capsules_world, surface_points_local, surface_points_world
from embodied_pose.metrics import (
    METRIC_UNITS,
    a_mpjpe,
    acceleration,
    acceleration_error,
    capsule_distance,
    chamfer_one_way,
    contact_heights,
    evaluate,
    floor_distance,
    foot_skating,
    format_table,
    lost_balance,
    mpjpe,
    pa_mpjpe,
    penetration,
    penetration_depth,
    procrustes_align,
    residual_force_stats,
    success_rate,
)
from embodied_pose.motion.motion import Motion


def _walk(T: int = 60, body: Body | None = None) -> Motion:
    """A plausible synthetic walk: pelvis moving forward, legs and arms swinging."""
    body = Body() if body is None else body
    t = np.arange(T) / 30.0
    pose = np.zeros((T, 75))
    pose[:, 0] = 1.2 * t
    pose[:, 2] = body.offsets[0][2]
    pose[:, 5] = 0.1 * np.sin(t)  # yaw
    swing = 0.4 * np.sin(2 * np.pi * t)
    pose[:, 6 + 3 * 0 + 1] = swing  # L_hip about y
    pose[:, 6 + 3 * 1 + 1] = -swing  # R_hip about y
    pose[:, 6 + 3 * 3 + 1] = 0.3 * (1 + np.sin(2 * np.pi * t))  # L_knee
    pose[:, 6 + 3 * 15 + 0] = 0.3 * swing  # L_shoulder
    return Motion(pose, 30.0, body, "walk")


def _noisy(x: np.ndarray, sigma: float = 0.03, seed: int = 0) -> np.ndarray:
    return x + np.random.default_rng(seed).normal(0.0, sigma, x.shape)


# --------------------------------------------------------------------------- joint errors


def test_mpjpe_hand_computed():
    gt = np.array([[[0.0, 0, 0], [1, 0, 0]], [[0, 0, 0], [1, 0, 0]]])
    pred = np.array([[[0.0, 0, 0], [1, 1, 0]], [[5, 5, 5], [6, 6, 5]]])
    res = mpjpe(pred, gt)
    np.testing.assert_allclose(res.per_frame, [500.0, 500.0])
    assert res.mean == pytest.approx(500.0)
    glob = a_mpjpe(pred, gt)
    np.testing.assert_allclose(glob.per_frame, [500.0, (math.sqrt(75) + math.sqrt(86)) / 2 * 1000])


def test_mpjpe_keypoint_root_is_mid_hip():
    gt = np.zeros((1, 12, 3))
    pred = np.zeros((1, 12, 3))
    pred[0, 7] = [0.0, 0.0, 0.12]  # mid_hip moved: every other keypoint is off by 120 mm after alignment
    assert mpjpe(pred, gt, root=7).mean == pytest.approx(11 / 12 * 120.0)
    assert mpjpe(pred, gt, root=0).mean == pytest.approx(10.0)


def test_pa_mpjpe_hand_computed():
    # square gt vs stretched pred: the optimal similarity is R = I, s = 0.6 (Umeyama)
    gt = np.array([[[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]]])
    pred = np.array([[[1.0, 0, 0], [-1, 0, 0], [0, 2, 0], [0, -2, 0]]])
    np.testing.assert_allclose(procrustes_align(pred, gt)[0], 0.6 * pred[0], atol=1e-12)
    assert pa_mpjpe(pred, gt).mean == pytest.approx(300.0)


def test_pa_mpjpe_removes_similarity_but_never_reflects():
    rng = np.random.default_rng(1)
    gt = rng.normal(size=(4, 24, 3))
    R = axis_angle_to_matrix(rng.normal(size=(4, 3)))
    pred = 1.7 * np.einsum("tij,tkj->tki", R, gt) + rng.normal(size=(4, 1, 3))
    np.testing.assert_allclose(pa_mpjpe(pred, gt).per_frame, 0.0, atol=1e-8)
    tetra = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]])
    mirrored = tetra * np.array([-1.0, 1, 1])
    assert pa_mpjpe(mirrored, tetra).mean > 50.0  # a proper rotation cannot undo a mirror


def test_invariances_and_ordering():
    m = _walk()
    gt = m.joints()
    pred = _noisy(gt)
    base_pa = pa_mpjpe(pred, gt)
    base_mp = mpjpe(pred, gt)
    R = axis_angle_to_matrix(np.array([0.3, -1.1, 0.4]))
    moved = 0.8 * pred @ R.T + np.array([2.0, -1.0, 0.5])
    np.testing.assert_allclose(pa_mpjpe(moved, gt).per_frame, base_pa.per_frame, rtol=1e-9)
    np.testing.assert_allclose(mpjpe(pred + np.array([3.0, 1.0, -2.0]), gt).per_frame, base_mp.per_frame, rtol=1e-9)
    assert np.all(base_pa.per_frame <= base_mp.per_frame)
    assert base_mp.mean < a_mpjpe(pred + np.array([0.3, 0, 0]), gt).mean


def test_identical_inputs_give_exactly_zero():
    gt = _walk().joints()
    for fn in (mpjpe, a_mpjpe, pa_mpjpe, acceleration_error):
        res = fn(gt, gt.copy())
        assert res.mean == 0.0 and np.all(res.per_frame == 0.0), fn.__name__
    kp = keypoints_from_joints(gt)
    assert mpjpe(kp, kp, root=7).mean == 0.0 and pa_mpjpe(kp, kp).mean == 0.0


def test_non_finite_frames_are_left_out():
    gt = np.zeros((3, 2, 3))
    pred = np.zeros((3, 2, 3))
    pred[:, 1, 0] = [0.1, np.nan, 0.3]
    res = mpjpe(pred, gt)
    assert np.isnan(res.per_frame[1])
    assert res.mean == pytest.approx(100.0)
    assert np.isnan(pa_mpjpe(pred, gt).per_frame[1])
    with pytest.raises(ValueError):
        mpjpe(pred, gt[:, :1])


# --------------------------------------------------------------------------- smoothness


def test_acceleration_hand_computed():
    x = np.array([[[0.0, 0, 0]], [[1, 0, 0]], [[1, 1, 0]]])
    res = acceleration(x)
    np.testing.assert_allclose(res.per_frame, [math.sqrt(2) * 1000])


def test_acceleration_constant_velocity_is_zero_and_parabola_is_two():
    t = np.arange(20, dtype=float)
    const = np.zeros((20, 3, 3))
    const[:, :, 0] = 0.5 * t[:, None]
    const[:, :, 2] = 1.0 - 0.25 * t[:, None]
    assert acceleration(const).mean == 0.0
    parabola = np.zeros((20, 2, 3))
    parabola[:, :, 1] = 1e-3 * t[:, None] ** 2  # x = t^2 mm
    assert acceleration(parabola).mean == pytest.approx(2.0)
    assert acceleration(parabola, 30.0, per_second=True).mean == pytest.approx(2.0 * 900)
    assert acceleration_error(parabola, np.zeros_like(parabola)).mean == pytest.approx(2.0)
    assert acceleration_error(parabola + const[:, :2], const[:, :2]).mean == pytest.approx(2.0)
    with pytest.raises(ValueError):
        acceleration(parabola, per_second=True)


def test_acceleration_skips_second_differences_touching_nan():
    x = np.zeros((6, 1, 3))
    x[:, 0, 0] = 1e-3 * np.arange(6) ** 2
    x[3] = np.nan
    res = acceleration(x)
    assert np.isnan(res.per_frame[1:4]).all()  # frames 2, 3, 4 touch frame 3
    assert res.mean == pytest.approx(2.0)


def test_foot_skating_hand_computed():
    T = 3
    joints = np.ones((T, 24, 3))  # everything 1 m up: no contact
    joints[:, 10] = [[0.0, 0, 0.01], [0.01, 0, 0.01], [0.03, 0, 0.02]]
    res = foot_skating(joints)
    assert res.contacts == 2
    assert res.mean == pytest.approx(15.0)
    np.testing.assert_allclose(res.per_frame, [10.0, 20.0])
    joints[2, 10, 2] = 0.5  # lifted at frame 2: only the pair (0, 1) is in contact
    res = foot_skating(joints, 30.0)
    assert res.contacts == 1 and res.mean == pytest.approx(10.0)
    assert np.isnan(res.per_frame[1])
    assert foot_skating(joints, 30.0, per_second=True).mean == pytest.approx(300.0)
    # vertical motion of a contacting foot is not skating
    joints[:, 11] = [[0.5, 0.5, 0.0], [0.5, 0.5, 0.05], [0.5, 0.5, 0.0]]
    assert foot_skating(joints).contacts == 3
    np.testing.assert_allclose(foot_skating(joints).mean, 10.0 / 3)
    assert np.isnan(foot_skating(np.ones((4, 24, 3))).mean)  # feet 1 m up: no contact at all


def test_contact_heights_follow_the_body():
    body = Body(2.0)
    np.testing.assert_allclose(contact_heights(body, 0.0), body.rest_joints[[7, 8, 10, 11], 2])
    assert np.all(contact_heights() > 0.05)


def test_foot_skating_of_a_standing_body_is_zero_and_of_a_gliding_one_is_its_speed():
    body = Body()
    pose = np.zeros((10, 75))
    pose[:, 2] = body.offsets[0][2]
    joints = forward_kinematics(body, pose).joints
    res = foot_skating(joints, 30.0, contact_heights(body))
    assert res.contacts == 4 * 9 and res.mean == 0.0
    pose[:, 0] = 0.02 * np.arange(10)  # sliding at 2 cm per frame
    res = foot_skating(forward_kinematics(body, pose).joints, 30.0, contact_heights(body))
    assert res.mean == pytest.approx(20.0)


# --------------------------------------------------------------------------- distances and penetration


def test_capsule_distance_and_chamfer_hand_computed():
    a = np.array([[0.0, 0, 0]])
    b = np.array([[1.0, 0, 0]])
    r = np.array([0.1])
    pts = np.array([[0.5, 0.3, 0.0], [2.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
    np.testing.assert_allclose(capsule_distance(pts, a, b, r)[:, 0], [0.2, 0.9, -0.1])
    assert chamfer_one_way(pts, (a, b, r)).mean == pytest.approx(400.0)
    # two frames, capsule moved up by 1 m in the second; and a NaN point ignored
    a2 = np.stack([a, a + [0, 0, 1]])
    b2 = np.stack([b, b + [0, 0, 1]])
    res = chamfer_one_way(np.vstack([pts, [np.nan] * 3]), (a2, b2, r))
    assert res.per_frame.shape == (2,)
    assert res.per_frame[0] == pytest.approx(400.0)
    expected = np.mean([math.hypot(0.3, 1.0) - 0.1, math.hypot(1.0, 1.0) - 0.1, 0.9]) * 1000
    assert res.per_frame[1] == pytest.approx(expected)
    # the nearest of several capsules wins; a degenerate capsule is a sphere
    a3 = np.array([[0.0, 0, 0], [5.0, 0, 0]])
    d = capsule_distance(np.array([5.0, 0.0, 2.0]), a3, a3, np.array([0.5, 0.5]))
    np.testing.assert_allclose(d, [math.hypot(5, 2) - 0.5, 1.5])


def test_capsule_distance_of_body_surface_points_is_zero():
    body = Body()
    pose = np.zeros((3, 75))
    pose[:, 2] = body.offsets[0][2]
    pose[:, 3:] = np.random.default_rng(2).normal(0, 0.3, (3, 72))
    kin = forward_kinematics(body, pose)
    local, idx = surface_points_local(body, 16)
    world = surface_points_world(body, kin, local, idx)
    a, b, r = capsules_world(body, kin)
    d = capsule_distance(world, a[:, None], b[:, None], r)  # (3, N, 24)
    np.testing.assert_allclose(np.take_along_axis(d, idx[None, :, None], axis=-1)[..., 0], 0.0, atol=1e-12)
    assert chamfer_one_way(world, (a, b, r)).mean == pytest.approx(0.0, abs=1e-9)


def test_penetration_hand_computed():
    z = np.array([[0.2, -0.05], [-0.12, 0.3]])
    pts = np.zeros((2, 2, 3))
    pts[..., 2] = z
    np.testing.assert_allclose(penetration_depth(pts, floor_distance), [0.05, 0.12])
    res = penetration(pts, floor_distance)
    assert res["frequency"] == 0.5
    assert res["mean_depth_mm"] == pytest.approx(85.0)
    assert res["mean_depth_penetrating_mm"] == pytest.approx(120.0)
    assert res["max_depth_mm"] == pytest.approx(120.0)
    assert penetration(pts, floor_distance, threshold=0.01)["frequency"] == 1.0
    # a sphere of radius 0.5 at (0, 0, 1): its centre is 0.5 deep
    sphere = lambda p: np.linalg.norm(p - np.array([0.0, 0, 1]), axis=-1) - 0.5  # noqa: E731
    res = penetration(np.array([[[0.0, 0, 1], [3, 0, 0]], [[3, 3, 3], [4, 4, 4]]]), sphere)
    assert res["frequency"] == 0.5 and res["mean_depth_mm"] == pytest.approx(250.0)
    none = penetration(np.full((1, 2, 3), 1.0), floor_distance)
    assert none["frequency"] == 0.0 and none["mean_depth_mm"] == 0.0 and none["mean_depth_penetrating_mm"] == 0.0


def test_body_pushed_into_the_floor():
    body = Body()
    local, idx = surface_points_local(body)
    pose = np.zeros((2, 75))
    pose[:, 2] = body.offsets[0][2]
    rest = penetration(surface_points_world(body, pose, local, idx), floor_distance)
    assert rest["frequency"] == 0.0 and rest["mean_depth_mm"] < 1.0
    pose[:, 2] -= 0.15
    sunk = penetration(surface_points_world(body, pose, local, idx), floor_distance)
    assert sunk["frequency"] == 1.0
    assert sunk["mean_depth_mm"] == pytest.approx(150.0, abs=3.0)


# --------------------------------------------------------------------------- physics


def test_success_and_lost_balance():
    res = success_rate(np.array([False, False, True, True, False, True]))
    assert res == {"frame_success": 0.5, "sequence_success": 0.0, "failures": 2.0, "frames": 6.0}
    ok = success_rate(np.zeros(4, bool))
    assert ok["frame_success"] == 1.0 and ok["sequence_success"] == 1.0 and ok["failures"] == 0.0
    sim = np.zeros((3, 2, 3))
    target = np.zeros((3, 2, 3))
    target[1, :, 0] = 0.31
    target[2, 0, 0] = 0.5  # mean 0.25: not lost
    np.testing.assert_array_equal(lost_balance(sim, target), [False, True, False])


def test_residual_force_stats():
    assert residual_force_stats(np.array([0.1, 0.3])) == pytest.approx({"mean": 0.2, "max": 0.3})
    vec = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0], [np.nan, 0, 0]])
    assert residual_force_stats(vec, body_weight=50.0) == pytest.approx({"mean": 0.05, "max": 0.1})


# --------------------------------------------------------------------------- evaluate and table


def test_evaluate_motion_against_itself_gives_zero_errors():
    m = _walk()
    joints = m.joints()
    res = evaluate(joints, joints.copy(), fps=m.fps, body=m.body, pred_pose=m.pose,
                   failed=np.zeros(len(m), bool), residual_force=np.full(len(m), 0.02))
    assert set(res) == set(METRIC_UNITS)
    for key in ("MPJPE", "PA-MPJPE", "A-MPJPE", "MPJPE-24", "PA-MPJPE-24", "A-MPJPE-24", "accel_err"):
        assert res[key] == 0.0, key
    assert res["SR"] == 1.0 and res["SR_frames"] == 1.0
    assert res["frames"] == len(m) and res["frames_skipped"] == 0
    assert res["residual_force"] == pytest.approx(0.02)
    assert res["accel"] > 0 and np.isfinite(res["foot_skate_mm"])
    assert res["ground_pen_freq"] == 0.0
    assert np.isnan(res["scene_pen_freq"]) and np.isnan(res["ACD"])


def test_evaluate_scene_ground_and_nan_frames():
    m = _walk(30)
    joints = m.joints()
    pred = _noisy(joints, 0.02)
    pose = m.pose.copy()
    pred[5] = np.nan
    pose[7, 10] = np.nan
    # a sphere swallowing the pelvis path (floor not included): every frame penetrates the scene
    sphere = lambda p: np.linalg.norm(p[..., 1:] - np.array([0.0, 1.0]), axis=-1) - 0.3  # noqa: E731
    cloud = np.array([[0.5, 0.0, 1.0], [1.0, 0.0, 0.0]])
    res = evaluate(pred, joints, fps=30.0, body=m.body, pred_pose=pose, scene_sdf=sphere,
                   failed=np.arange(30) == 12, scene_points=cloud)
    assert res["frames_skipped"] == 2 and res["frames"] == 28
    assert all(np.isfinite(res[k]) for k in METRIC_UNITS if k not in ("residual_force", "residual_force_max"))
    assert res["scene_pen_freq"] == 1.0 and res["scene_pen_mm"] > 100.0
    assert res["ground_pen_freq"] == 0.0
    assert res["SR"] == 0.0 and res["SR_frames"] == pytest.approx(29 / 30)
    assert 0.0 < res["ACD"] < 1000.0
    assert res["PA-MPJPE"] <= res["MPJPE"] and res["PA-MPJPE-24"] <= res["MPJPE-24"]
    # ground penetration when a standing prediction sinks 15 cm (the ground truth is irrelevant here)
    sunk = np.zeros((30, 75))
    sunk[:, 2] = m.body.offsets[0][2] - 0.15
    res = evaluate(joints, joints, fps=30.0, body=m.body, pred_pose=sunk)
    assert res["ground_pen_freq"] == 1.0
    assert res["ground_pen_mm"] == pytest.approx(150.0, abs=3.0)
    assert res["ground_pen_mm_penetrating"] == res["ground_pen_mm"]


def test_format_table():
    m = _walk(20)
    j = m.joints()
    one = evaluate(j, j, fps=30.0, body=m.body)
    text = format_table(one)
    assert "MPJPE [mm]" in text and "-" in text
    many = {"ours": one, "noisy": evaluate(_noisy(j), j, fps=30.0, body=m.body)}
    table = format_table(many, ["MPJPE", "PA-MPJPE", "accel", "frames"])
    lines = table.splitlines()
    assert len(lines) == 4 and lines[2].startswith("ours") and lines[3].startswith("noisy")
    assert "0.0" in lines[2]
    side = format_table(many, ["MPJPE", "SR"], transpose=True)
    assert side.splitlines()[0].split() == ["metric", "ours", "noisy"]
    assert "SR [fraction]" in side


def test_evaluate_shape_errors_name_the_wrong_array_and_the_shapes():
    j = np.zeros((5, 24, 3))
    cases = [
        (np.zeros((5, 17, 3)), j, r"got pred_joints \(5, 17, 3\) and gt_joints \(5, 24, 3\): pred_joints is not"),
        (j, np.zeros((5, 24)), r"got pred_joints \(5, 24, 3\) and gt_joints \(5, 24\): gt_joints is not"),
        (j[:, :3], j[:, :, :2],
         r"got pred_joints \(5, 3, 3\) and gt_joints \(5, 24, 2\): pred_joints and gt_joints are not"),
        (j, j[:4], r"got pred_joints \(5, 24, 3\) and gt_joints \(4, 24, 3\): different numbers of frames, 5 and 4"),
    ]
    for pred, gt, pattern in cases:
        with pytest.raises(ValueError, match=r"^pred_joints and gt_joints must both be \(T, 24, 3\), " + pattern):
            evaluate(pred, gt, fps=30.0, body=Body())
    m = _walk(T=5)
    with pytest.raises(ValueError, match=r"scene_points must be \(P, 3\) or \(T, P, 3\), got \(7, 2\)"):
        evaluate(m.joints(), m.joints(), fps=30.0, body=m.body, pred_pose=m.pose, scene_points=np.zeros((7, 2)))


def test_evaluate_accepts_a_scene_and_ignores_its_floor():
    from embodied_pose.scene import primitives

    body = Body()
    pose = np.zeros((4, 75))
    pose[:, 2] = body.offsets[0][2]
    joints = forward_kinematics(body, pose).joints
    empty = primitives.Scene()  # floor only: standing on it is no scene penetration
    res = evaluate(joints, joints, fps=30.0, body=body, pred_pose=pose, scene_sdf=empty)
    assert res["scene_pen_freq"] == 0.0 and res["scene_pen_mm"] == 0.0
    ball = primitives.Scene((primitives.Sphere(center=tuple(joints[0, 0]), radius=0.3),))
    res = evaluate(joints, joints, fps=30.0, body=body, pred_pose=pose, scene_sdf=ball)
    assert res["scene_pen_freq"] == 1.0 and res["scene_pen_mm"] > 250.0


def test_evaluate_without_ground_truth_gives_the_plausibility_figures_and_nan_errors():
    from embodied_pose.body import Body, joint_positions
    from embodied_pose.body.skeleton import neutral_pose
    from embodied_pose.metrics import evaluate

    body = Body(1.75)
    pose = np.repeat(neutral_pose(body)[None], 12, axis=0)
    pose[:, 0] = np.arange(12) * 0.04
    joints = joint_positions(body, pose)
    alone = evaluate(joints, None, fps=30.0, body=body, pred_pose=pose, failed=np.zeros(12, bool))
    with_gt = evaluate(joints, joints + 0.01, fps=30.0, body=body, pred_pose=pose, failed=np.zeros(12, bool))
    assert np.isnan(alone["MPJPE"]) and np.isnan(alone["accel_err"]) and np.isfinite(with_gt["MPJPE"])
    for name in ("accel", "foot_skate_mm", "ground_pen_freq", "ground_pen_mm", "SR", "SR_frames", "frames"):
        assert alone[name] == with_gt[name], name
