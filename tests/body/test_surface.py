import numpy as np
import pytest

from embodied_pose.body import Body, forward_kinematics
from embodied_pose.body.surface import (
    capsule_areas,
    capsules_world,
    surface_points_local,
    surface_points_world,
)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(np.einsum("...c,...c->...", p - a, ab) / np.einsum("...c,...c->...", ab, ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def _random_pose(n: int, body: Body, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pose = rng.normal(0.0, 0.4, (n, 75))
    pose[:, :3] = body.offsets[0] + rng.normal(0.0, 0.5, (n, 3))
    return pose


@pytest.mark.parametrize("allocation", ["area", "fixed"])
@pytest.mark.parametrize("height", [1.5, 1.75, 2.0])
def test_every_local_point_lies_on_its_capsule(allocation, height):
    body = Body(height)
    pts, idx = surface_points_local(body, 32, allocation=allocation)
    a, b, r = body.capsules
    assert pts.shape == (24 * 32, 3) and idx.shape == (24 * 32,)
    np.testing.assert_allclose(_segment_distance(pts, a[idx], b[idx]), r[idx], atol=1e-12)


def test_counts_and_ordering():
    body = Body()
    _, idx = surface_points_local(body, 64, allocation="fixed")
    np.testing.assert_array_equal(np.bincount(idx), np.full(24, 64))
    _, idx = surface_points_local(body, 64)
    counts = np.bincount(idx, minlength=24)
    assert counts.sum() == 24 * 64 and counts.min() >= 8
    assert np.all(np.diff(idx) >= 0)
    # area-proportional beyond the minimum: the largest capsule gets the most points
    assert np.argmax(counts) == np.argmax(capsule_areas(body))
    spare = counts - 8
    share = capsule_areas(body) / capsule_areas(body).sum() * spare.sum()
    assert np.all(np.abs(spare - share) <= 1.0)


def test_capsule_area_formula():
    body = Body()
    a, b, r = body.capsules
    L = np.linalg.norm(b - a, axis=-1)
    np.testing.assert_allclose(capsule_areas(body), 4 * np.pi * r**2 + 2 * np.pi * r * L)


def test_deterministic_and_seeded():
    body = Body()
    p0, i0 = surface_points_local(body, 16, seed=3)
    p1, i1 = surface_points_local(body, 16, seed=3)
    p2, _ = surface_points_local(body, 16, seed=4)
    np.testing.assert_array_equal(p0, p1)
    np.testing.assert_array_equal(i0, i1)
    assert not np.allclose(p0, p2)


def test_quasi_uniform_cap_and_cylinder_shares():
    """The share of a capsule's points on its caps matches the caps' share of its area."""
    body = Body()
    pts, idx = surface_points_local(body, 200, allocation="fixed")
    a, b, r = body.capsules
    for j in range(24):
        p = pts[idx == j]
        u = (b[j] - a[j]) / np.linalg.norm(b[j] - a[j])
        axial = (p - a[j]) @ u
        L = np.linalg.norm(b[j] - a[j])
        on_caps = np.mean((axial < -1e-12) | (axial > L + 1e-12))
        assert on_caps == pytest.approx(2 * r[j] / (L + 2 * r[j]), abs=2.5 / 200)
        # angles around the axis are spread evenly: the centroid of the radial directions is ~ 0
        radial = p - a[j] - np.outer(axial, u)
        radial /= np.linalg.norm(radial, axis=-1, keepdims=True)
        assert np.linalg.norm(radial.mean(axis=0)) < 0.05


def test_world_points_at_rest_are_translated_local_points():
    body = Body()
    pose = np.zeros(75)
    pose[:3] = body.offsets[0]
    local, idx = surface_points_local(body, 8)
    world = surface_points_world(body, forward_kinematics(body, pose), local, idx)
    np.testing.assert_allclose(world, body.rest_joints[idx] + local, atol=1e-12)


def test_world_points_lie_on_world_capsules_for_random_poses():
    body = Body(1.8)
    pose = _random_pose(5, body)
    kin = forward_kinematics(body, pose)
    local, idx = surface_points_local(body, 16)
    world = surface_points_world(body, kin, local, idx)
    assert world.shape == (5, 24 * 16, 3)
    a, b, r = capsules_world(body, kin)
    assert a.shape == (5, 24, 3)
    np.testing.assert_allclose(_segment_distance(world, a[:, idx], b[:, idx]), np.broadcast_to(r[idx], (5, len(idx))),
                               atol=1e-12)
    # a pose array gives the same as its kinematics
    np.testing.assert_allclose(surface_points_world(body, pose, local, idx), world)
    a2, b2, _ = capsules_world(body, pose)
    np.testing.assert_allclose(a2, a)
    np.testing.assert_allclose(b2, b)


def test_world_rotation_matches_definition():
    body = Body()
    pose = _random_pose(2, body, seed=1)
    kin = forward_kinematics(body, pose)
    local, idx = surface_points_local(body, 4, allocation="fixed")
    world = surface_points_world(body, kin, local, idx)
    n = 37
    expected = kin.joints[1, idx[n]] + kin.rotations[1, idx[n]] @ local[n]
    np.testing.assert_allclose(world[1, n], expected, atol=1e-12)


def test_bad_arguments():
    body = Body()
    with pytest.raises(ValueError):
        surface_points_local(body, 0)
    with pytest.raises(ValueError):
        surface_points_local(body, 8, allocation="random")
    with pytest.raises(ValueError):
        surface_points_world(body, np.zeros(75), np.zeros((4, 2)), np.zeros(4, int))
