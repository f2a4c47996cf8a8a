"""The surface metrics work in blocks (frames, points, primitives) with the numbers of one pass, whatever the
scene's size; and a prediction with no finite frame is a clear error, not SR 1 over 0 frames."""

import importlib

import numpy as np
import pytest
from click.testing import CliRunner

from embodied_pose.body import Body, forward_kinematics
from embodied_pose.body.surface import capsules_world, surface_points_local, surface_points_world
from embodied_pose.metrics import (
    EvaluationError,
    chamfer_one_way,
    evaluate,
    floor_distance,
    penetration,
    penetration_depth,
    scene_penetration_sdf,
    self_penetration,
)
from embodied_pose.metrics.plausibility import PlausibilityError, plausibility_metrics, plausibility_series
from embodied_pose.metrics.surface_frames import surface_frames
from embodied_pose.motion.motion import Motion
from embodied_pose.result import SequenceResult
from embodied_pose.scene.primitives import Box, Capsule, Cylinder, Scene, Sphere
from embodied_pose.scene.sdf import primitive_sdfs, scene_sdf, scene_sdf_without_floor

# the modules themselves (the package's `penetration` is the function of that name)
penetration_module = importlib.import_module("embodied_pose.metrics.penetration")
sdf_module = importlib.import_module("embodied_pose.scene.sdf")


def _walk(T: int, body: Body | None = None) -> Motion:
    """A synthetic walk along x (pelvis at standing height, legs and arms swinging)."""
    body = Body() if body is None else body
    t = np.arange(T) / 30.0
    pose = np.zeros((T, 75))
    pose[:, 0] = 1.2 * t - 1.0
    pose[:, 2] = body.offsets[0][2]
    pose[:, 5] = 0.1 * np.sin(t)
    swing = 0.4 * np.sin(2 * np.pi * t)
    pose[:, 6 + 1] = swing
    pose[:, 6 + 3 + 1] = -swing
    pose[:, 6 + 9 + 1] = 0.3 * (1 + np.sin(2 * np.pi * t))
    pose[:, 6 + 45] = 0.3 * swing
    return Motion(pose, 30.0, body, "walk")


def _random_scene(n: int, seed: int = 0, extent: float = 2.0) -> Scene:
    """n random boxes, cylinders, spheres and capsules over [-extent, extent]^2 x [0, 2] m."""
    rng = np.random.default_rng(seed)
    prims = []
    for i in range(n):
        c = (float(rng.uniform(-extent, extent)), float(rng.uniform(-extent, extent)), float(rng.uniform(0, 2)))
        size = rng.uniform(0.05, 0.3, 3)
        kind = i % 4
        if kind == 0:
            prims.append(Box(center=c, half_size=tuple(float(v) for v in size), yaw=float(rng.uniform(-3, 3))))
        elif kind == 1:
            q = rng.normal(size=4)
            prims.append(Cylinder(center=c, radius=float(size[0]), half_height=float(size[1]),
                                  quat=tuple(float(v) for v in q / np.linalg.norm(q))))
        elif kind == 2:
            prims.append(Sphere(center=c, radius=float(size[0])))
        else:
            prims.append(Capsule(a=c, b=tuple(float(v) for v in np.add(c, rng.normal(0, 0.2, 3))),
                                 radius=float(size[0])))
    return Scene(tuple(prims))


def _result(pose: np.ndarray, body: Body, joints: np.ndarray | None = None) -> SequenceResult:
    """A SequenceResult holding the poses (no physics)."""
    T = len(pose)
    return SequenceResult(
        joints=forward_kinematics(body, pose).joints if joints is None else joints, keypoints3d=np.zeros((T, 12, 3)),
        pose=pose, target_pose=pose.copy(), qpos=np.zeros((T, 0)), failed=np.zeros(T, bool),
        coasted=np.zeros(T, bool), residual_force=np.zeros(T), visible=np.full(T, 12),
        reprojection_px=np.zeros(T), fps=0.0, fps_input=30.0, body=body, config={"physics": False},
    )


@pytest.fixture(scope="module")
def big_scene() -> Scene:
    """10 000 primitives over 8 m x 8 m x 2 m, compiled once."""
    scene = _random_scene(10_000, seed=10, extent=4.0)
    sdf_module.compile_scene(scene)
    return scene


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks far smaller than the data, so every loop of the blocked paths runs many times."""
    monkeypatch.setattr(sdf_module, "_LOCAL_BYTES", 3 * 8 * 40 * 97)  # 40 primitives: 97 points a block
    monkeypatch.setattr(penetration_module, "_BLOCK", 5000)  # 3 frames of 1536 points per SDF call
    monkeypatch.setattr(penetration_module, "_SCENE_QUERY_POINTS", 777)


# --------------------------------------------------------------------------- the scene SDF in blocks


def test_scene_sdf_in_blocks_is_the_one_pass_value(monkeypatch):
    scene = _random_scene(120, seed=1)
    points = np.random.default_rng(2).uniform([-2.5, -2.5, -0.5], [2.5, 2.5, 2.5], (3000, 3))
    one_pass = [scene_sdf(scene, points), scene_sdf_without_floor(scene, points),
                scene_sdf(scene, points, clip=0.1), scene_sdf_without_floor(scene, points.astype(np.float32))]
    monkeypatch.setattr(sdf_module, "_LOCAL_BYTES", 3 * 8 * 120 * 13)  # 13 points a block
    blocked = [scene_sdf(scene, points), scene_sdf_without_floor(scene, points),
               scene_sdf(scene, points, clip=0.1), scene_sdf_without_floor(scene, points.astype(np.float32))]
    for a, b in zip(one_pass, blocked, strict=True):
        np.testing.assert_array_equal(a, b)
    reference = primitive_sdfs(scene, points).min(axis=0)  # the per-primitive reference path
    np.testing.assert_allclose(blocked[1], reference, rtol=0, atol=1e-12)


def test_a_query_holds_a_bounded_block_whatever_the_scene(monkeypatch, big_scene):
    seen = []
    original = sdf_module._min_over_groups

    def recording(local, *args):
        seen.append(local.nbytes)
        return original(local, *args)

    monkeypatch.setattr(sdf_module, "_min_over_groups", recording)
    points = np.random.default_rng(4).uniform(-1, 1, (2000, 3))
    d = scene_sdf_without_floor(big_scene, points)
    assert np.isfinite(d).all() and len(seen) > 1
    assert max(seen) <= sdf_module._LOCAL_BYTES


def test_scene_penetration_sdf_is_the_negative_part_of_the_sdf(small_blocks):
    scene = _random_scene(60, seed=5)
    points = np.random.default_rng(6).uniform([-2.5, -2.5, 0.0], [2.5, 2.5, 2.0], (40, 50, 3))
    full = scene_sdf_without_floor(scene, points)
    assert (full < 0).any() and (full > 0).any()
    np.testing.assert_array_equal(scene_penetration_sdf(scene)(points), np.minimum(full, 0.0))
    np.testing.assert_array_equal(scene_penetration_sdf(Scene())(points), np.zeros((40, 50)))


# --------------------------------------------------------------------------- the metrics in blocks


def _one_pass(body: Body, pose: np.ndarray, scene: Scene, cloud: np.ndarray) -> dict:
    """The surface metrics as `evaluate` computed them before the blocks: every frame's surface at once."""
    kin = forward_kinematics(body, pose)
    local, index = surface_points_local(body, 64)
    surface = surface_points_world(body, kin, local, index)
    sdf = surface.reshape(-1, 3)
    scene_d = np.maximum(-primitive_sdfs(scene, sdf).min(axis=0).reshape(surface.shape[:2]).min(axis=-1), 0.0)
    return {
        "ground": penetration(surface, floor_distance),
        "ground_depth": penetration_depth(surface, floor_distance),
        "scene_depth": scene_d,
        "scene_direct": penetration_depth(surface, lambda p: scene_sdf_without_floor(scene, p)),
        "limbs": self_penetration(kin, body),
        "acd": chamfer_one_way(cloud, capsules_world(body, kin)).mean,
    }


def test_blocked_surface_metrics_equal_the_one_pass_computation(small_blocks):
    motion = _walk(30)
    pose = motion.pose.copy()
    pose[:, 2] -= 0.06  # sink a little, so the floor penetrates too
    scene = _random_scene(80, seed=7, extent=1.5)
    cloud = np.random.default_rng(8).uniform(-1, 1, (30, 3))
    ref = _one_pass(motion.body, pose, scene, cloud)
    assert ref["scene_depth"].max() > 0.05 and ref["ground_depth"].max() > 0.03  # both penetrate
    frames = surface_frames(motion.body, pose, scene_sdf=scene_penetration_sdf(scene), block_frames=4)
    np.testing.assert_array_equal(frames.ground, ref["ground_depth"])
    np.testing.assert_array_equal(frames.scene, ref["scene_direct"])
    np.testing.assert_allclose(frames.scene, ref["scene_depth"], rtol=0, atol=1e-12)
    whole = surface_frames(motion.body, pose, scene_sdf=scene_penetration_sdf(scene), block_frames=1000)
    for a, b in zip(frames[:3], whole[:3], strict=True):
        np.testing.assert_array_equal(a, b)

    joints = forward_kinematics(motion.body, pose).joints
    res = evaluate(joints, joints, fps=30.0, body=motion.body, pred_pose=pose, scene_sdf=scene, scene_points=cloud)
    assert res["ground_pen_mm"] == ref["ground"]["mean_depth_mm"]
    assert res["ground_pen_freq"] == ref["ground"]["frequency"]
    assert res["ground_pen_mm_penetrating"] == ref["ground"]["mean_depth_penetrating_mm"]
    assert res["limb_overlap_mm"] == ref["limbs"]["mean_depth_mm"]
    assert res["limb_overlap_freq"] == ref["limbs"]["frequency"]
    assert res["ACD"] == ref["acd"]
    assert res["scene_pen_mm"] == pytest.approx(ref["scene_depth"].mean() * 1000.0, rel=0, abs=1e-9)
    assert res["scene_pen_freq"] == (ref["scene_depth"] > 0.1).mean()

    series = plausibility_series(_result(pose, motion.body), scene)
    np.testing.assert_array_equal(series["scene_pen_mm"], ref["scene_direct"] * 1000.0)
    np.testing.assert_array_equal(series["ground_pen_mm"], ref["ground_depth"] * 1000.0)


def test_penetration_depth_calls_the_sdf_in_bounded_blocks_and_skips_non_finite_frames():
    calls = []

    def sdf(points):
        calls.append(points.shape)
        return points[..., 2] - 0.5

    pts = np.random.default_rng(9).uniform(0, 1, (700, 1000, 3))
    pts[3, 7] = np.nan
    pts[400] = np.inf
    depth = penetration_depth(pts, sdf)
    expected = np.maximum(0.5 - pts[..., 2].min(axis=-1), 0.0)
    expected[[3, 400]] = np.nan
    np.testing.assert_array_equal(depth, expected)
    assert all(shape[0] * shape[1] <= penetration_module._BLOCK for shape in calls) and len(calls) > 1
    assert sum(shape[0] for shape in calls) == 698


def test_ten_thousand_primitives_on_a_short_result(big_scene):
    motion = _walk(4)
    joints = motion.joints()
    res = evaluate(joints, joints, fps=30.0, body=motion.body, pred_pose=motion.pose, scene_sdf=big_scene)
    series = plausibility_series(_result(motion.pose, motion.body), big_scene)
    assert res["frames"] == 4 and np.isfinite(res["scene_pen_mm"]) and res["scene_pen_mm"] > 0.0
    assert res["scene_pen_mm"] == pytest.approx(series["scene_pen_mm"].mean(), rel=1e-12)
    # the same depths from the exact per-primitive SDFs of the primitives that can reach the body
    local, index = surface_points_local(motion.body, 64)
    surface = surface_points_world(motion.body, forward_kinematics(motion.body, motion.pose), local, index)
    lo, hi = surface.reshape(-1, 3).min(axis=0), surface.reshape(-1, 3).max(axis=0)
    near = []
    for prim in big_scene.primitives:
        centre, radius = prim.bounding_sphere()
        if np.all(centre > lo - radius) and np.all(centre < hi + radius):
            near.append(prim)
    assert 10 < len(near) < 2000
    d = primitive_sdfs(Scene(tuple(near)), surface).min(axis=0)
    np.testing.assert_allclose(series["scene_pen_mm"], np.maximum(-d.min(axis=-1), 0.0) * 1000.0, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------- nothing to evaluate


def test_an_all_nan_prediction_is_a_one_line_error():
    motion = _walk(20)
    joints = motion.joints()
    nan = np.full_like(joints, np.nan)
    with pytest.raises(EvaluationError, match=r"^nothing to evaluate: pred_joints is finite in 0 of 20 frames$"):
        evaluate(nan, joints, fps=30.0, body=motion.body, failed=np.zeros(20, bool))
    assert issubclass(EvaluationError, ValueError)
    with pytest.raises(EvaluationError, match=r"pred_joints is finite in 0 of 20 frames"):
        evaluate(nan, None, fps=30.0, body=motion.body)
    with pytest.raises(EvaluationError, match=r"pred_pose is finite in 0 of 20 frames"):
        evaluate(joints, joints, fps=30.0, body=motion.body, pred_pose=np.full((20, 75), np.nan))
    with pytest.raises(EvaluationError, match=r"pred_joints and gt_joints are finite in 0 of 20 frames"):
        evaluate(nan, nan, fps=30.0, body=motion.body)
    half, other = joints.copy(), joints.copy()
    half[10:] = np.nan
    other[:10] = np.nan
    with pytest.raises(EvaluationError, match=r"no frame where pred_joints and gt_joints are all finite "
                                              r"\(pred_joints in 10, gt_joints in 10 of 20 frames\)"):
        evaluate(half, other, fps=30.0, body=motion.body)
    with pytest.raises(EvaluationError, match="pred_joints has no frames"):
        evaluate(np.zeros((0, 24, 3)), None, fps=30.0, body=motion.body)
    one = joints.copy()
    one[1:] = np.nan  # a single finite frame still evaluates
    assert evaluate(one, joints, fps=30.0, body=motion.body)["frames"] == 1


def test_plausibility_of_an_all_nan_result_is_a_clear_error():
    motion = _walk(6)
    res = _result(np.full((6, 75), np.nan), motion.body, joints=np.full((6, 24, 3), np.nan))
    series = plausibility_series(res, Scene())  # the series stay NaN, for the plots
    assert np.isnan(series["ground_pen_mm"]).all()
    with pytest.raises(PlausibilityError, match=r"no frame to evaluate: field 'joints' is finite in 0 of 6 frames"):
        plausibility_metrics(res, Scene())


def test_eval_command_of_an_all_nan_result_prints_one_line(tmp_path):
    from embodied_pose.cli import main

    motion = _walk(12)
    motion.save(tmp_path / "truth.npz")
    nan_pose = np.full((12, 75), np.nan)
    _result(nan_pose, motion.body, joints=np.full((12, 24, 3), np.nan)).save(tmp_path / "pred.npz")
    out = CliRunner().invoke(main, ["eval", "--pred", str(tmp_path / "pred.npz"), "--gt", str(tmp_path / "truth.npz")])
    assert out.exit_code != 0
    assert "Traceback" not in out.output and "SR" not in out.output
    assert "nothing to evaluate: pred_joints" in out.output and "finite in 0 of 12 frames" in out.output
    assert len(out.output.strip().splitlines()) == 1
