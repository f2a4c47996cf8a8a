"""Signed distance functions: hand-computed values, brute-force checks, compiled == reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from embodied_pose.scene import (
    Box,
    Capsule,
    Cylinder,
    Primitive,
    Scene,
    SceneError,
    Sphere,
    box_sdf,
    capsule_sdf,
    compile_scene,
    cylinder_sdf,
    frame_with_z_axis,
    primitive_sdf,
    primitive_sdfs,
    quat_to_matrix,
    scene_sdf,
    scene_sdf_without_floor,
    sphere_sdf,
)


def axis_angle_quat(axis: tuple[float, float, float], angle: float) -> tuple[float, float, float, float]:
    u = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), u[0] * s, u[1] * s, u[2] * s)


TILT = axis_angle_quat((1.0, 2.0, 0.5), 0.9)


def sample_primitives() -> list[Primitive]:
    return [
        Box((1.0, 2.0, 0.5), (0.4, 0.2, 0.3), yaw=math.pi / 6, name="yaw_box"),
        Box((-0.5, 0.3, 1.0), (0.3, 0.15, 0.25), quat=TILT, name="tilted_box"),
        Cylinder((0.0, -1.0, 1.0), 0.5, 0.25, name="upright_cyl"),
        Cylinder((1.5, -0.5, 0.8), 0.2, 0.4, quat=TILT, name="tilted_cyl"),
        Sphere((0.2, 0.2, 1.2), 0.3, name="ball"),
        Capsule((-1.0, -1.0, 0.5), (-0.2, -1.6, 1.1), 0.1, name="rod"),
    ]


# --------------------------------------------------------------------------------------------
# hand-computed values
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("local", "expected"),
    [
        ((0.0, 0.0, 0.0), -0.2),  # centre: nearest face is y (half 0.2)
        ((0.3, 0.0, 0.0), -0.1),  # inside, near the +x face
        ((0.0, -0.15, 0.1), -0.05),  # inside, near the -y face
        ((0.4, 0.05, 0.1), 0.0),  # on the +x face
        ((0.6, 0.0, 0.0), 0.2),  # outside the +x face
        ((0.0, 0.0, -0.45), 0.15),  # below the -z face
        ((0.7, 0.6, 0.0), 0.5),  # outside the (+x, +y) edge: hypot(0.3, 0.4)
        ((0.4, 0.2, 0.3), 0.0),  # on a corner
        ((0.5, -0.4, 0.5), 0.3),  # outside a corner: |(0.1, 0.2, 0.2)|
    ],
)
def test_box_sdf_hand_computed(local: tuple[float, float, float], expected: float) -> None:
    box = Box((1.0, 2.0, 0.5), (0.4, 0.2, 0.3), yaw=math.pi / 6)
    world = np.array(box.center) + box.rotation() @ np.array(local)
    assert box_sdf(box, world) == pytest.approx(expected, abs=1e-12)


def test_box_yaw_rotation_direction() -> None:
    box = Box((0.0, 0.0, 0.0), (1.0, 0.1, 0.1), yaw=math.pi / 2)  # long axis now along world y
    assert box_sdf(box, np.array([0.0, 0.95, 0.0])) == pytest.approx(-0.05)
    assert box_sdf(box, np.array([0.95, 0.0, 0.0])) == pytest.approx(0.85)


@pytest.mark.parametrize(
    ("local", "expected"),
    [
        ((0.0, 0.0, 0.0), -0.25),  # centre: nearest is a cap
        ((0.45, 0.0, 0.0), -0.05),  # inside near the side
        ((0.0, 0.3, 0.2), -0.05),  # inside near the top cap
        ((0.1, 0.1, 0.25), 0.0),  # on the top cap
        ((0.3, 0.4, 0.0), 0.0),  # on the side (radius 0.5)
        ((0.2, 0.0, 0.55), 0.3),  # above the top cap
        ((0.0, 0.0, -0.35), 0.1),  # below the bottom cap
        ((0.8, 0.0, 0.0), 0.3),  # outside the side
        ((0.8, 0.0, 0.65), 0.5),  # outside the rim: hypot(0.3, 0.4)
        ((0.0, -0.5, -0.25), 0.0),  # on the bottom rim
    ],
)
def test_cylinder_sdf_hand_computed(local: tuple[float, float, float], expected: float) -> None:
    for quat in (None, TILT):
        cyl = Cylinder((0.0, -1.0, 1.0), 0.5, 0.25, quat=quat)
        world = np.array(cyl.center) + cyl.rotation() @ np.array(local)
        assert cylinder_sdf(cyl, world) == pytest.approx(expected, abs=1e-12)


def test_cylinder_quat_turns_axis() -> None:
    cyl = Cylinder((0.0, 0.0, 1.0), 0.1, 0.5, quat=axis_angle_quat((1, 0, 0), math.pi / 2))  # axis along -y
    assert cylinder_sdf(cyl, np.array([0.0, 0.7, 1.0])) == pytest.approx(0.2)
    assert cylinder_sdf(cyl, np.array([0.0, 0.0, 1.3])) == pytest.approx(0.2)


def test_sphere_sdf_hand_computed() -> None:
    ball = Sphere((1.0, 0.0, 1.0), 0.5)
    pts = np.array([[1.0, 0.0, 1.0], [1.0, 0.0, 1.2], [1.0, 0.5, 1.0], [1.0, 0.0, 2.5], [2.0, 1.0, 1.0]])
    np.testing.assert_allclose(sphere_sdf(ball, pts), [-0.5, -0.3, 0.0, 1.0, math.sqrt(2) - 0.5], atol=1e-12)


def test_capsule_sdf_hand_computed() -> None:
    cap = Capsule((0.0, 0.0, 0.5), (1.0, 0.0, 0.5), 0.1)
    pts = np.array(
        [
            [0.5, 0.0, 0.8],  # above the middle
            [1.3, 0.0, 0.5],  # beyond end b
            [0.5, 0.0, 0.5],  # on the axis
            [-0.3, 0.4, 0.5],  # diagonal behind a: |(-0.3, 0.4)| - 0.1
            [0.2, 0.06, 0.5 + 0.08],  # on the surface (0.06, 0.08) -> 0.1
        ]
    )
    np.testing.assert_allclose(capsule_sdf(cap, pts), [0.2, 0.2, -0.1, 0.4, 0.0], atol=1e-12)


def test_floor_is_half_space() -> None:
    pts = np.array([[5.0, -3.0, 0.7], [0.0, 0.0, -0.2], [1.0, 1.0, 0.0]])
    np.testing.assert_allclose(scene_sdf(Scene(()), pts), [0.7, -0.2, 0.0])
    assert np.all(np.isinf(scene_sdf(Scene((), floor=False), pts)))
    assert np.all(np.isinf(scene_sdf_without_floor(Scene(()), pts)))


# --------------------------------------------------------------------------------------------
# brute-force checks
# --------------------------------------------------------------------------------------------


def surface_samples(prim: Primitive, spacing: float = 0.008) -> np.ndarray:
    """Dense points on the primitive's surface (world frame), (M, 3)."""

    def grid(lo: float, hi: float) -> np.ndarray:
        return np.linspace(lo, hi, max(2, int(math.ceil((hi - lo) / spacing)) + 1))

    if isinstance(prim, Box):
        h = np.array(prim.half_size)
        faces = []
        for axis in range(3):
            u, v = [a for a in range(3) if a != axis]
            gu, gv = np.meshgrid(grid(-h[u], h[u]), grid(-h[v], h[v]), indexing="ij")
            for sign in (-1.0, 1.0):
                f = np.zeros(gu.shape + (3,))
                f[..., u], f[..., v], f[..., axis] = gu, gv, sign * h[axis]
                faces.append(f.reshape(-1, 3))
        local = np.concatenate(faces)
        return np.array(prim.center) + local @ prim.rotation().T
    if isinstance(prim, Cylinder):
        r, hh = prim.radius, prim.half_height
        n_ang = int(2 * math.pi * r / spacing) + 1
        ang = np.linspace(0, 2 * math.pi, n_ang, endpoint=False)
        za, aa = np.meshgrid(grid(-hh, hh), ang, indexing="ij")
        side = np.stack([r * np.cos(aa), r * np.sin(aa), za], axis=-1).reshape(-1, 3)
        gx, gy = np.meshgrid(grid(-r, r), grid(-r, r), indexing="ij")
        disk = np.stack([gx.ravel(), gy.ravel()], axis=1)
        disk = disk[np.hypot(disk[:, 0], disk[:, 1]) <= r]
        caps = [np.column_stack([disk, np.full(len(disk), s * hh)]) for s in (-1.0, 1.0)]
        local = np.concatenate([side, *caps])
        return np.array(prim.center) + local @ prim.rotation().T
    # sphere / capsule: Fibonacci sphere (split into end caps for a capsule) + the capsule's side
    r = prim.radius
    n = int(4 * math.pi * r * r / spacing**2) + 1
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    theta = math.pi * (1 + 5**0.5) * k
    unit = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)
    if isinstance(prim, Sphere):
        return np.array(prim.center) + r * unit
    a, b = np.array(prim.a), np.array(prim.b)
    length = float(np.linalg.norm(b - a))
    frame = frame_with_z_axis(b - a)
    n_ang = int(2 * math.pi * r / spacing) + 1
    ang = np.linspace(0, 2 * math.pi, n_ang, endpoint=False)
    za, aa = np.meshgrid(grid(0.0, length), ang, indexing="ij")
    side = np.stack([r * np.cos(aa), r * np.sin(aa), za], axis=-1).reshape(-1, 3)
    cap_a = r * unit[unit[:, 2] <= 0]
    cap_b = r * unit[unit[:, 2] >= 0] + np.array([0.0, 0.0, length])
    return a + np.concatenate([side, cap_a, cap_b]) @ frame.T


def inside_dense(prim: Primitive, pts: np.ndarray) -> np.ndarray:
    """Inside test that does not use the SDF code (local-frame inequalities / sampled segment)."""
    if isinstance(prim, Box):
        local = (pts - np.array(prim.center)) @ prim.rotation()
        return np.all(np.abs(local) <= np.array(prim.half_size), axis=-1)
    if isinstance(prim, Cylinder):
        local = (pts - np.array(prim.center)) @ prim.rotation()
        return (np.hypot(local[:, 0], local[:, 1]) <= prim.radius) & (np.abs(local[:, 2]) <= prim.half_height)
    if isinstance(prim, Sphere):
        return np.linalg.norm(pts - np.array(prim.center), axis=-1) <= prim.radius
    seg = np.array(prim.a) + np.linspace(0, 1, 4001)[:, None] * (np.array(prim.b) - np.array(prim.a))
    dist, _ = cKDTree(seg).query(pts)
    return dist <= prim.radius


def points_around(prim: Primitive, rng: np.random.Generator, n: int, pad: float = 0.3) -> np.ndarray:
    lo, hi = prim.aabb()
    return rng.uniform(lo - pad, hi + pad, size=(n, 3))


@pytest.mark.parametrize("index", range(len(sample_primitives())))
def test_sdf_matches_brute_force_surface_distance(index: int) -> None:
    prim = sample_primitives()[index]
    rng = np.random.default_rng(index)
    pts = points_around(prim, rng, 400)
    d = primitive_sdf(prim, pts)
    nearest, _ = cKDTree(surface_samples(prim)).query(pts)
    # the true distance is at most the distance to any surface sample, and close to the nearest one
    assert np.all(np.abs(d) <= nearest + 1e-9)
    assert np.all(nearest - np.abs(d) < 0.008)


@pytest.mark.parametrize("index", range(len(sample_primitives())))
def test_sdf_sign_matches_dense_inside_test(index: int) -> None:
    prim = sample_primitives()[index]
    rng = np.random.default_rng(100 + index)
    pts = points_around(prim, rng, 4000, pad=0.1)
    d = primitive_sdf(prim, pts)
    inside = inside_dense(prim, pts)
    clear = np.abs(d) > 1e-3  # sampled-segment inside test is only accurate to ~1e-4
    assert inside[clear].sum() > 50 and (~inside[clear]).sum() > 50
    np.testing.assert_array_equal(d[clear] < 0, inside[clear])


@pytest.mark.parametrize("index", range(len(sample_primitives())))
def test_sdf_gradient_has_unit_norm(index: int) -> None:
    prim = sample_primitives()[index]
    rng = np.random.default_rng(200 + index)
    pts = points_around(prim, rng, 1000)

    def fd_grad(h: float) -> np.ndarray:
        g = np.empty_like(pts)
        for axis in range(3):
            e = np.zeros(3)
            e[axis] = h
            g[:, axis] = (primitive_sdf(prim, pts + e) - primitive_sdf(prim, pts - e)) / (2 * h)
        return g

    g1, g2 = fd_grad(1e-6), fd_grad(1e-5)
    norm = np.linalg.norm(g1, axis=1)
    assert np.all(norm <= 1.0 + 1e-5)  # 1-Lipschitz everywhere
    smooth = np.all(np.abs(g1 - g2) < 1e-5, axis=1)  # away from the medial axis (gradient kinks)
    assert smooth.mean() > 0.95
    np.testing.assert_allclose(norm[smooth], 1.0, atol=1e-5)


# --------------------------------------------------------------------------------------------
# compiled scene == per-primitive reference
# --------------------------------------------------------------------------------------------


def test_compiled_scene_matches_reference() -> None:
    scene = Scene(tuple(sample_primitives()))
    rng = np.random.default_rng(7)
    pts = rng.uniform([-2, -2.5, -0.3], [2.5, 3, 2], size=(5000, 3))
    per = primitive_sdfs(scene, pts)
    assert per.shape == (len(scene), 5000)
    ref_no_floor = per.min(axis=0)
    ref = np.minimum(ref_no_floor, pts[:, 2])
    np.testing.assert_allclose(scene_sdf(scene, pts), ref, atol=1e-12)
    np.testing.assert_allclose(scene_sdf_without_floor(scene, pts), ref_no_floor, atol=1e-12)
    out32 = scene_sdf(scene, pts.astype(np.float32))
    assert out32.dtype == np.float32
    np.testing.assert_allclose(out32, ref, atol=2e-5)
    for clip in (0.05, 0.5):
        np.testing.assert_allclose(scene_sdf(scene, pts, clip=clip), np.minimum(ref, clip), atol=1e-12)
        near = pts[:50] * 0.01 + np.array([5.0, 5.0, 1.0])  # far from everything: all culled
        np.testing.assert_allclose(scene_sdf_without_floor(scene, near, clip=clip), clip)


def test_scene_sdf_keeps_leading_shape_and_accepts_compiled() -> None:
    scene = Scene(tuple(sample_primitives()))
    compiled = compile_scene(scene)
    assert compile_scene(scene) is compiled  # cached on the scene
    assert compile_scene(compiled) is compiled
    pts = np.random.default_rng(3).uniform(-1, 1, size=(2, 5, 7, 3))
    out = scene_sdf(compiled, pts)
    assert out.shape == (2, 5, 7)
    np.testing.assert_allclose(out, scene_sdf(scene, pts.reshape(-1, 3)).reshape(2, 5, 7))
    assert scene_sdf(scene, np.array([0.0, 0.0, 3.0])).shape == ()
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        scene_sdf(scene, np.zeros((4, 2)))


def test_scene_sdf_inside_union_sign() -> None:
    scene = Scene(tuple(sample_primitives()))
    rng = np.random.default_rng(11)
    pts = rng.uniform([-2, -2.5, -0.3], [2.5, 3, 2], size=(4000, 3))
    d = scene_sdf(scene, pts)
    inside = np.zeros(len(pts), dtype=bool)
    for prim in scene.primitives:
        inside |= inside_dense(prim, pts)
    inside |= pts[:, 2] <= 0
    clear = np.abs(d) > 1e-3
    np.testing.assert_array_equal(d[clear] < 0, inside[clear])


def test_quat_to_matrix_is_rotation() -> None:
    rot = quat_to_matrix(TILT)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


def test_primitive_validation_messages() -> None:
    with pytest.raises(SceneError, match=r"box 'desk': field 'half_size': every entry must be > 0"):
        Box((0, 0, 0), (1, 0, 1), name="desk")
    with pytest.raises(SceneError, match=r"sphere: field 'radius': must be > 0"):
        Sphere((0, 0, 0), -1)
    with pytest.raises(SceneError, match=r"cylinder: field 'center': must be finite"):
        Cylinder((0, math.nan, 0), 1, 1)
    with pytest.raises(SceneError, match=r"box: field 'quat': quaternion is zero"):
        Box((0, 0, 0), (1, 1, 1), quat=(0, 0, 0, 0))
    with pytest.raises(SceneError, match=r"field 'quat': .*unit norm"):
        Cylinder((0, 0, 0), 1, 1, quat=(2, 0, 0, 0))
    with pytest.raises(SceneError, match=r"capsule 'c': field 'b': .*coincide"):
        Capsule((1, 1, 1), (1, 1, 1), 0.1, name="c")
    with pytest.raises(SceneError, match=r"field 'center': expected 3 numbers"):
        Sphere((0, 0), 1)
    with pytest.raises(SceneError, match=r"not both"):
        Box((0, 0, 0), (1, 1, 1), yaw=0.3, quat=(1, 0, 0, 0))
    with pytest.raises(SceneError, match=r"primitives\[1\]"):
        Scene((Sphere((0, 0, 1), 0.1), "not a primitive"))  # type: ignore[arg-type]


def test_near_unit_quaternion_is_normalised() -> None:
    box = Box((0, 0, 0), (1, 1, 1), quat=(0.984, 0.0, -0.178, 0.0))
    assert np.linalg.norm(box.quat) == pytest.approx(1.0, abs=1e-15)


def test_scene_bounds() -> None:
    assert [b.tolist() for b in Scene(()).bounds()] == [[0, 0, 0], [0, 0, 0]]
    scene = Scene(
        (
            Box((1, 0, 0.5), (0.5, 0.1, 0.5), yaw=math.pi / 2),
            Capsule((-1, 0, 0.2), (-1, 0, 1.2), 0.1),
            Cylinder((0, 2, 0.3), 0.2, 0.3, quat=axis_angle_quat((1, 0, 0), math.pi / 2)),
        )
    )
    lo, hi = scene.bounds()
    np.testing.assert_allclose(lo, [-1.1, -0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(hi, [1.1, 2.3, 1.3], atol=1e-12)


def test_scene_and_metrics_share_one_segment_and_floor_distance():
    import embodied_pose.geometry as geometry
    import embodied_pose.metrics as metrics
    import embodied_pose.scene.sdf as sdf

    assert sdf.floor_sdf is metrics.floor_distance is geometry.floor_distance
    assert metrics.point_segment_distance is geometry.point_segment_distance
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(50, 3))
    cap = Capsule(a=(0.1, 0.2, 0.3), b=(1.0, -0.5, 0.8), radius=0.2)
    want = metrics.capsule_distance(pts, np.array([cap.a]), np.array([cap.b]), np.array([cap.radius]))[:, 0]
    np.testing.assert_array_equal(capsule_sdf(cap, pts), want)
    z = sdf.floor_sdf(pts)
    np.testing.assert_array_equal(z, pts[:, 2])
    z[0] = 99.0  # a new array, not a view of the points
    assert pts[0, 2] != 99.0
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        metrics.floor_distance(np.zeros((4, 2)))
