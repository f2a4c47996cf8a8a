"""Limb self-penetration: exact segment distances, left-right limb capsule overlap, its metrics."""

import warnings
from pathlib import Path

import numpy as np
import pytest

from embodied_pose.body import Body, forward_kinematics, joint_positions
from embodied_pose.body.skeleton import JOINT_NAMES, neutral_pose
from embodied_pose.body.surface import capsules_world
from embodied_pose.metrics import (
    LIMB_OVERLAP_TOLERANCE,
    METRIC_DESCRIPTIONS,
    METRIC_UNITS,
    evaluate,
    limb_overlap,
    limb_pair_overlap,
    segment_distance,
    self_penetration,
)
from embodied_pose.metrics.plausibility import (
    GROUND_TRUTH_FREE,
    PLAUSIBILITY_UNITS,
    SERIES_UNITS,
    plausibility_metrics,
    plausibility_series,
)
from embodied_pose.metrics.self_penetration import LEFT_LIMBS, RIGHT_LIMBS
from embodied_pose.result import SequenceResult
from embodied_pose.scene import builtin_scene

CMU = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "mocap" / "cmu"
WALKS = ("02_01", "05_01", "06_01", "07_01")  # the walks the notes measured the truth's overlap on

L_HIP_X = 6  # pose index of the left hip's rotation about x (6 + 3 (j - 1), j = 1); x < 0 adducts


# --------------------------------------------------------------------------- segment distance


def _project(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points (N, S, 3) to segments a, b (N, 3), written out independently. -> (N, S)"""
    ab = (b - a)[:, None]
    t = np.einsum("nsc,nsc->ns", points - a[:, None], ab) / np.maximum(np.einsum("nsc,nsc->ns", ab, ab), 1e-300)
    closest = a[:, None] + np.clip(t, 0.0, 1.0)[..., None] * ab
    return np.linalg.norm(points - closest, axis=-1)


def _brute_force(p0, p1, q0, q1, samples: int = 2001) -> np.ndarray:
    """Min over dense samples of the first segment of the exact distance to the second, refined once around
    the best sample (the distance is convex along the first segment). (N, 3) each -> (N,)"""
    s = np.linspace(0.0, 1.0, samples)
    pts = p0[:, None] + s[None, :, None] * (p1 - p0)[:, None]
    best = np.argmin(_project(pts, q0, q1), axis=1)
    h = 1.0 / (samples - 1)
    lo, hi = np.clip(s[best] - h, 0.0, 1.0), np.clip(s[best] + h, 0.0, 1.0)
    fine = lo[:, None] + np.linspace(0.0, 1.0, samples)[None] * (hi - lo)[:, None]
    pts = p0[:, None] + fine[..., None] * (p1 - p0)[:, None]
    return _project(pts, q0, q1).min(axis=1)


def test_segment_distance_matches_dense_sampling_on_random_segments():
    rng = np.random.default_rng(7)
    p0, p1, q0, q1 = rng.normal(size=(4, 300, 3))
    # a third of the pairs short and close together, where the interior minimum matters
    q0[:100] = p0[:100] + 0.1 * rng.normal(size=(100, 3))
    q1[:100] = p1[:100] + 0.1 * rng.normal(size=(100, 3))
    d = segment_distance(p0, p1, q0, q1)
    brute = _brute_force(p0, p1, q0, q1)
    assert d.shape == (300,)
    assert np.all(d <= brute + 1e-12)  # exact: never above any sampled pair of points
    np.testing.assert_allclose(d, brute, atol=1e-6)
    np.testing.assert_allclose(segment_distance(q0, q1, p0, p1), d, atol=1e-12)  # symmetric
    np.testing.assert_allclose(segment_distance(p1, p0, q1, q0), d, atol=1e-12)  # direction-free


@pytest.mark.parametrize(("q0", "q1", "expected"), [
    ((0.5, 0.3, 0.0), (2.0, 0.3, 0.0), 0.3),  # parallel, overlapping along the axis
    ((2.0, 0.0, 0.4), (3.0, 0.0, 0.4), np.hypot(1.0, 0.4)),  # parallel, end to end
    ((3.0, 0.0, 0.0), (0.25, 0.0, 0.0), 0.0),  # collinear, antiparallel, overlapping
    ((3.0, 0.0, 0.0), (2.0, 0.0, 0.0), 1.0),  # collinear, apart
    ((0.2, 0.3, 0.0), (0.7, 0.3 + 1e-13, 1e-13), 0.3),  # parallel within rounding
    ((0.5, -1.0, 0.2), (0.5, 1.0, 0.2), 0.2),  # crossing at right angles, 0.2 apart
    ((0.5, -1.0, 0.0), (0.5, 1.0, 0.0), 0.0),  # intersecting
    ((1.5, -1.0, 0.2), (1.5, 1.0, 0.2), np.hypot(0.5, 0.2)),  # crossing beyond the first segment's end
    ((0.3, 0.4, 0.0), (0.3, 0.4, 0.0), 0.4),  # the second one a point above the first
    ((-0.3, 0.4, 0.0), (-0.3, 0.4, 0.0), 0.5),  # a point beyond an end
])
def test_segment_distance_special_cases(q0, q1, expected):
    p0, p1 = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    q0, q1 = np.array(q0), np.array(q1)
    assert segment_distance(p0, p1, q0, q1) == pytest.approx(expected, abs=1e-9)
    assert segment_distance(q0, q1, p0, p1) == pytest.approx(expected, abs=1e-9)


def test_segment_distance_degenerate_broadcast_and_non_finite():
    a, b = np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 4.5])
    assert segment_distance(a, a, b, b) == pytest.approx(1.5)  # two points
    assert segment_distance(a, a, a, a) == 0.0
    assert segment_distance(a, a, a - 1.0, a + 1.0) == 0.0  # a point on a segment
    rng = np.random.default_rng(3)
    p0, p1 = rng.normal(size=(2, 5, 1, 3))
    q0, q1 = rng.normal(size=(2, 1, 4, 3))
    d = segment_distance(p0, p1, q0, q1)
    assert d.shape == (5, 4)
    for i in range(5):
        for j in range(4):
            assert d[i, j] == pytest.approx(float(segment_distance(p0[i, 0], p1[i, 0], q0[0, j], q1[0, j])))
    ends = rng.normal(size=(4, 3, 3))
    ends[2, 1, 0] = np.nan
    ends[0, 2, 1] = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "invalid value" warnings either
        d = segment_distance(*ends)
    assert np.isfinite(d[0]) and np.isnan(d[1:]).all()
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        segment_distance(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))


# --------------------------------------------------------------------------- limb overlap


def _crossed(body: Body, degrees: float = 20.0) -> np.ndarray:
    """Standing, the left thigh adducted so far that the left leg passes through the right one. -> (75,)"""
    pose = neutral_pose(body)
    pose[L_HIP_X] = -np.deg2rad(degrees)
    return pose


def _mirror(pose: np.ndarray) -> np.ndarray:
    """The pose reflected in the sagittal plane (y -> -y): left and right joints swap, axis-angles
    (x, y, z) -> (-x, y, -z), the root translation (x, y, z) -> (x, -y, z). (..., 75) -> (..., 75)"""
    rot = pose[..., 3:].reshape(pose.shape[:-1] + (24, 3)) * np.array([-1.0, 1.0, -1.0])
    swap = [JOINT_NAMES.index({"L": "R", "R": "L"}[n[0]] + n[1:]) if n[:2] in ("L_", "R_") else j
            for j, n in enumerate(JOINT_NAMES)]
    out = pose.copy()
    out[..., :3] = pose[..., :3] * np.array([1.0, -1.0, 1.0])
    out[..., 3:] = rot[..., swap, :].reshape(pose.shape[:-1] + (72,))
    return out


def test_limb_bodies_are_the_simulations():
    from embodied_pose.humanoid.mjcf import LIMB_BODIES

    assert sorted(LEFT_LIMBS + RIGHT_LIMBS) == sorted(JOINT_NAMES.index(n) for n in LIMB_BODIES)
    assert all(JOINT_NAMES[i].startswith("L_") for i in LEFT_LIMBS)
    assert [JOINT_NAMES[i][2:] for i in LEFT_LIMBS] == [JOINT_NAMES[i][2:] for i in RIGHT_LIMBS]


def test_standing_poses_stay_below_the_tolerance():
    body = Body(1.75)
    rest = np.zeros(75)
    rest[2] = body.offsets[0, 2]
    poses = np.stack([rest, neutral_pose(body), neutral_pose(body, heading=2.0)])
    overlap = limb_overlap(poses, body)
    assert overlap.shape == (3,)
    # the thighs' capsules just touch at rest (their radii add up to the hip width), nothing else is near
    np.testing.assert_allclose(overlap, 0.0, atol=1e-9)
    pairs = limb_pair_overlap(poses, body)
    assert pairs.shape == (3, 7, 7)
    assert np.all(np.delete(pairs.reshape(3, -1), 0, axis=1) < -0.02)  # all but the thighs 2 cm apart or more


def test_crossed_legs_overlap_beyond_the_tolerance_and_by_the_capsules_own_geometry():
    body = Body(1.75)
    poses = np.stack([neutral_pose(body), _crossed(body, 10.0), _crossed(body, 20.0)])
    overlap = limb_overlap(poses, body)
    assert overlap[0] < LIMB_OVERLAP_TOLERANCE < overlap[1] < overlap[2]
    # the same pairs from the posed capsules, by dense sampling of both axes
    a, b, r = capsules_world(body, poses)
    s = np.linspace(0.0, 1.0, 401)
    for t in range(3):
        for i, li in enumerate(LEFT_LIMBS):
            for j, rj in enumerate(RIGHT_LIMBS):
                pts_l = a[t, li] + s[:, None] * (b[t, li] - a[t, li])
                pts_r = a[t, rj] + s[:, None] * (b[t, rj] - a[t, rj])
                d = np.linalg.norm(pts_l[:, None] - pts_r[None], axis=-1).min()
                got = limb_pair_overlap(poses[t], body)[i, j]
                assert r[li] + r[rj] - d <= got + 1e-12 and got == pytest.approx(r[li] + r[rj] - d, abs=2e-3)


def test_overlap_is_rigid_motion_invariant_and_mirrors_left_and_right():
    body = Body(1.70, 80.0)
    rng = np.random.default_rng(11)
    poses = np.repeat(neutral_pose(body)[None], 6, axis=0)
    poses[:, 6:] += rng.normal(0.0, 0.35, size=(6, 69))  # random limbs, some crossing
    overlap = limb_overlap(poses, body)
    moved = poses.copy()
    moved[:, :2] += [3.0, -2.0]
    moved[:, 5] += 1.3  # heading about z
    np.testing.assert_allclose(limb_overlap(moved, body), overlap, atol=1e-12)
    pairs = limb_pair_overlap(poses, body)
    np.testing.assert_allclose(limb_pair_overlap(_mirror(poses), body), np.swapaxes(pairs, -1, -2), atol=1e-12)
    assert np.all(overlap >= 0) and np.any(overlap > 0)


def test_kinematics_input_and_non_finite_frames():
    body = Body(1.75)
    poses = np.stack([neutral_pose(body), _crossed(body), _crossed(body, 30.0), neutral_pose(body)])
    expected = limb_overlap(poses, body)
    np.testing.assert_allclose(limb_overlap(forward_kinematics(body, poses), body), expected, atol=1e-12)
    bad = poses.copy()
    bad[1, 20] = np.nan
    bad[3, 0] = np.inf
    out = limb_overlap(bad, body)
    assert np.isnan(out[[1, 3]]).all()
    np.testing.assert_allclose(out[[0, 2]], expected[[0, 2]], atol=1e-12)
    stats = self_penetration(bad, body)
    assert stats["frames"] == 2.0 and stats["frequency"] == 0.5
    assert stats["mean_depth_mm"] == pytest.approx(expected[[0, 2]].mean() * 1000.0)
    assert stats["max_depth_mm"] == pytest.approx(expected[2] * 1000.0)
    nothing = self_penetration(np.full((2, 75), np.nan), body)
    assert nothing["frames"] == 0.0 and np.isnan(nothing["frequency"]) and np.isnan(nothing["mean_depth_mm"])
    assert self_penetration(poses, body, tolerance=1.0)["frequency"] == 0.0
    with pytest.raises(ValueError, match="75"):
        limb_overlap(np.zeros((2, 72)), body)


# --------------------------------------------------------------------------- metrics


def _sequence(body: Body, T: int = 12) -> np.ndarray:
    """Standing, then the left leg crossing the right one in the second half. -> (T, 75)"""
    pose = np.repeat(neutral_pose(body)[None], T, axis=0)
    pose[T // 2:, L_HIP_X] = -np.deg2rad(20.0)
    return pose


def _result(pose: np.ndarray, body: Body) -> SequenceResult:
    T = len(pose)
    return SequenceResult(
        joints=joint_positions(body, pose), keypoints3d=np.zeros((T, 12, 3)), pose=pose, target_pose=pose.copy(),
        qpos=np.zeros((T, 0)), failed=np.zeros(T, bool), coasted=np.zeros(T, bool), residual_force=np.zeros(T),
        visible=np.full(T, 12), reprojection_px=np.full(T, np.nan), fps=float("nan"), fps_input=30.0, body=body,
        config={"physics": False},
    )


def test_evaluate_reports_limb_overlap():
    body = Body(1.75)
    pose = _sequence(body)
    joints = joint_positions(body, pose)
    assert METRIC_UNITS["limb_overlap_freq"] == "fraction" and METRIC_UNITS["limb_overlap_mm"] == "mm"
    assert "limb_overlap_freq" in METRIC_DESCRIPTIONS and "limb_overlap_mm" in METRIC_DESCRIPTIONS
    depth = limb_overlap(pose, body)
    pose[3, 40] = np.nan  # skipped everywhere
    m = evaluate(joints, None, fps=30.0, body=body, pred_pose=pose)
    assert m["limb_overlap_freq"] == pytest.approx(6 / 11)
    assert m["limb_overlap_mm"] == pytest.approx(np.delete(depth, 3).mean() * 1000.0)
    strict = evaluate(joints, None, fps=30.0, body=body, pred_pose=pose, limb_overlap_tolerance=0.5)
    assert strict["limb_overlap_freq"] == 0.0
    no_pose = evaluate(joints, joints, fps=30.0, body=body)
    assert np.isnan(no_pose["limb_overlap_freq"]) and np.isnan(no_pose["limb_overlap_mm"])


def test_plausibility_reports_limb_overlap():
    body = Body(1.75)
    scene = builtin_scene("office")
    pose = _sequence(body)
    pose[:, :2] = [0.0, 0.0]
    res = _result(pose, body)
    assert {"limb_overlap_freq", "limb_overlap_mm"} <= set(GROUND_TRUTH_FREE)
    assert PLAUSIBILITY_UNITS["limb_overlap_freq"] == "fraction" and PLAUSIBILITY_UNITS["limb_overlap_mm"] == "mm"
    assert PLAUSIBILITY_UNITS["limb_overlap_max_mm"] == "mm" and SERIES_UNITS["limb_overlap_mm"] == "mm"
    series = plausibility_series(res, scene)
    np.testing.assert_allclose(series["limb_overlap_mm"], limb_overlap(pose, body) * 1000.0)
    m = plausibility_metrics(res, scene, series=series)
    assert m["limb_overlap_freq"] == 0.5
    assert m["limb_overlap_mm"] == pytest.approx(series["limb_overlap_mm"].mean())
    assert m["limb_overlap_max_mm"] == pytest.approx(series["limb_overlap_mm"].max())
    res.pose[2] = np.nan
    res.joints[2] = np.nan
    assert np.isnan(plausibility_series(res, scene)["limb_overlap_mm"][2])


# --------------------------------------------------------------------------- real mocap


@pytest.mark.parametrize("clip", WALKS)
def test_real_cmu_walks_stay_within_the_tolerance(clip):
    path = CMU / f"{clip}.bvh"
    if not path.is_file():
        pytest.skip(f"shared CMU clip not found at {path}")
    from embodied_pose.motion.retarget import retarget_file

    motion = retarget_file(path)
    stats = self_penetration(motion.pose, motion.body)
    # measured (30 fps, 437 frames in all): no frame beyond 50 mm; the deepest 47.3 mm (07_01, a foot
    # against the other shank), means 2.5-9.7 mm (mostly the thighs touching)
    assert stats["frames"] == len(motion.pose)
    assert stats["frequency"] == 0.0
    assert stats["max_depth_mm"] < LIMB_OVERLAP_TOLERANCE * 1000 and stats["mean_depth_mm"] < 15.0
