"""Occupancy grid: layout, floor layers, a box in known cells, heading rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from embodied_pose.scene import (
    Box,
    Capsule,
    Cylinder,
    Scene,
    Sphere,
    builtin_scene,
    compile_scene,
    grid_offsets,
    grid_points,
    occupancy_from_sdf,
    occupancy_grid,
    scene_sdf,
)

N, SIZE, SIGMA = 16, 1.8, 0.05
CELL = SIZE / N


def offset(m: int) -> float:
    return (m + 0.5) * CELL - SIZE / 2


def test_grid_points_are_cell_centres_in_heading_frame() -> None:
    center = np.array([0.4, -1.2, 0.9])
    heading = 0.7
    pts = grid_points(center, heading)
    assert pts.shape == (N, N, N, 3)
    f = np.array([math.cos(heading), math.sin(heading), 0.0])
    left = np.array([-math.sin(heading), math.cos(heading), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    for i, j, k in [(0, 0, 0), (15, 0, 3), (4, 9, 15), (15, 15, 15)]:
        expected = center + offset(i) * f + offset(j) * left + offset(k) * up
        np.testing.assert_allclose(pts[i, j, k], expected, atol=1e-12)
    assert grid_offsets()[0, 0, 0].tolist() == pytest.approx([-SIZE / 2 + CELL / 2] * 3)


def test_empty_scene_only_floor_layers() -> None:
    empty = Scene(())
    # pelvis at 0.8 m: the lowest layer (z = -0.04375) is below the floor, the next (0.06875) is clear
    occ = occupancy_grid(compile_scene(empty), np.array([0.0, 0.0, 0.8]), 0.3)
    assert occ.shape == (N, N, N) and occ.dtype == np.float32
    np.testing.assert_array_equal(occ[:, :, 0], 1.0)
    np.testing.assert_array_equal(occ[:, :, 1:], 0.0)
    # pelvis at 0.85 m: lowest layer 6.25 mm above the floor -> 1 - 0.00625 / 0.05
    occ = occupancy_grid(empty, np.array([2.0, 1.0, 0.85]), -1.0)
    np.testing.assert_allclose(occ[:, :, 0], 1.0 - 0.00625 / SIGMA, atol=1e-5)
    np.testing.assert_array_equal(occ[:, :, 1:], 0.0)
    # pelvis low (crouching, 0.5 m): every layer below the floor is fully occupied
    occ = occupancy_grid(empty, np.array([0.0, 0.0, 0.5]), 0.0)
    below = np.array([0.5 + offset(k) <= 0.0 for k in range(N)])
    np.testing.assert_array_equal(occ[:, :, below], 1.0)
    assert below.sum() == 4  # z = -0.34, -0.23, -0.12, -0.006
    # no floor at all
    np.testing.assert_array_equal(occupancy_grid(Scene((), floor=False), np.zeros(3), 0.0), 0.0)


def cell_aligned_box(center: np.ndarray, i: tuple[int, int], j: tuple[int, int], k: tuple[int, int]) -> Box:
    """An axis-aligned box whose faces lie on the cell boundaries of the heading-0 grid at ``center``."""
    lo = np.array([i[0], j[0], k[0]]) * CELL - SIZE / 2
    hi = (np.array([i[1], j[1], k[1]]) + 1) * CELL - SIZE / 2
    return Box(tuple(center + 0.5 * (lo + hi)), tuple(0.5 * (hi - lo)))


def test_box_fills_the_right_cells() -> None:
    center = np.array([1.0, 2.0, 1.2])  # pelvis high enough that the floor stays out of the grid
    box = cell_aligned_box(center, (10, 12), (3, 5), (6, 8))
    occ = occupancy_grid(Scene((box,)), center, 0.0)
    expected = np.zeros((N, N, N), dtype=np.float32)
    expected[10:13, 3:6, 6:9] = 1.0  # neighbouring centres are CELL / 2 = 5.6 cm > sigma away
    np.testing.assert_array_equal(occ, expected)


def test_heading_rotates_cells() -> None:
    center = np.array([0.0, 0.0, 1.2])
    box = cell_aligned_box(center, (11, 14), (2, 4), (5, 9))
    scene = Scene((box,))
    base = occupancy_grid(scene, center, 0.0)
    # heading +90 deg: grid x = world y, grid y = world -x  =>  o'[i, j, k] = o[N - 1 - j, i, k]
    turned = occupancy_grid(scene, center, math.pi / 2)
    i, j, k = np.meshgrid(np.arange(N), np.arange(N), np.arange(N), indexing="ij")
    np.testing.assert_allclose(turned, base[N - 1 - j, i, k], atol=1e-5)
    # heading 180 deg: front and left flip
    np.testing.assert_allclose(occupancy_grid(scene, center, math.pi), base[::-1, ::-1, :], atol=1e-5)


def test_obstacle_in_front_appears_at_high_i() -> None:
    ball = Sphere((0.0, 0.6, 1.0), 0.15)  # 0.6 m along +y from the pelvis
    center = np.array([0.0, 0.0, 1.0])
    facing_y = occupancy_grid(Scene((ball,)), center, math.pi / 2)
    ii, jj, _ = np.nonzero(facing_y > 0.5)
    assert ii.min() > N // 2 and abs(jj.mean() - (N - 1) / 2) < 1.0  # ahead, centred left-right
    facing_x = occupancy_grid(Scene((ball,)), center, 0.0)
    ii, jj, _ = np.nonzero(facing_x > 0.5)
    assert jj.min() > N // 2 and abs(ii.mean() - (N - 1) / 2) < 1.0  # on the person's left


def test_matches_reference_sdf_mapping() -> None:
    rng = np.random.default_rng(5)
    prims = (
        Box((0.3, 0.2, 0.4), (0.3, 0.2, 0.4), yaw=0.4),
        Cylinder((-0.4, 0.5, 0.9), 0.2, 0.3, quat=(0.9, 0.3, 0.3, 0.1)),
        Sphere((0.1, -0.6, 1.3), 0.25),
        Capsule((-0.8, -0.5, 0.2), (0.6, -0.2, 1.4), 0.06),
    )
    scene = Scene(prims)
    for _ in range(5):
        center = np.array([*rng.uniform(-0.5, 0.5, 2), rng.uniform(0.6, 1.0)])
        heading = float(rng.uniform(-math.pi, math.pi))
        occ = occupancy_grid(scene, center, heading)
        ref = occupancy_from_sdf(scene_sdf(scene, grid_points(center, heading)), SIGMA)
        np.testing.assert_allclose(occ, ref, atol=1e-4)
        assert 0.0 < occ.mean() < 1.0
        assert occ.min() >= 0.0 and occ.max() <= 1.0


def test_custom_grid_parameters_and_builtin_scene() -> None:
    scene = builtin_scene("office")
    center = np.array([1.3, 0.0, 0.8])
    occ = occupancy_grid(scene, center, 0.2, n=8, size=1.0, sigma=0.1)
    ref = occupancy_from_sdf(scene_sdf(scene, grid_points(center, 0.2, n=8, size=1.0)), 0.1)
    assert occ.shape == (8, 8, 8)
    np.testing.assert_allclose(occ, ref, atol=1e-4)
    assert occ.max() == 1.0  # the chair is there


def test_occupancy_from_sdf_band() -> None:
    np.testing.assert_allclose(occupancy_from_sdf(np.array([-1.0, 0.0, 0.025, 0.05, 0.2]), 0.05), [1, 1, 0.5, 0, 0])


@pytest.mark.parametrize(
    ("kwargs", "match"), [({"n": 0}, "n must"), ({"size": -1.0}, "size must"), ({"sigma": 0.0}, "sigma")]
)
def test_invalid_parameters(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        occupancy_grid(Scene(()), np.zeros(3), 0.0, **kwargs)  # type: ignore[arg-type]


def test_heading_rotation_is_the_yaw_matrix():
    from embodied_pose.scene import heading_rotation, yaw_matrix

    for h in (0.0, 0.3, -2.0, math.pi):
        np.testing.assert_array_equal(heading_rotation(h), yaw_matrix(h))
        np.testing.assert_array_equal(heading_rotation(h)[:, 0], [math.cos(h), math.sin(h), 0.0])
