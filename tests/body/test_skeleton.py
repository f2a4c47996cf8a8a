import numpy as np
import pytest

from embodied_pose.body import PARENTS, Body, BodyError


@pytest.mark.parametrize("height", [1.45, 1.60, 1.75, 1.90, 2.05])
def test_proportions_are_plausible_for_adults(height):
    body = Body(height)
    rest = body.rest_joints
    d = body.describe()
    assert d["head_top"] == pytest.approx(height, abs=0.01)
    assert 1.0 <= d["arm_span"] / height <= 1.08
    assert 0.50 <= rest[1, 2] / height <= 0.55  # hip joint height
    assert 0.80 <= rest[16, 2] / height <= 0.83  # shoulder height
    # the rest pose stands on the floor: the lowest capsule surface point is at z ~ 0
    a, b, r = body.capsules
    lowest = min(min(rest[j, 2] + a[j, 2], rest[j, 2] + b[j, 2]) - r[j] for j in range(24))
    assert lowest == pytest.approx(0.0, abs=0.005)
    # left/right symmetry
    mirror = rest * np.array([1, -1, 1])
    pairs = [(1, 2), (4, 5), (7, 8), (10, 11), (13, 14), (16, 17), (18, 19), (20, 21), (22, 23)]
    for left, right in pairs:
        np.testing.assert_allclose(mirror[left], rest[right], atol=1e-12)


def test_masses_inertias_and_coms():
    body = Body(1.80, 80.0)
    assert body.segment_masses.sum() == pytest.approx(80.0)
    assert body.segment_masses[1] / 80.0 == pytest.approx(0.1416, rel=1e-3)  # de Leva thigh
    for inertia in body.segment_inertias:
        ev = np.linalg.eigvalsh(inertia)
        assert np.all(ev > 0)
        assert ev[0] + ev[1] >= ev[2] - 1e-12  # triangle inequality of a physical body
    a, b, _ = body.capsules
    # the thigh's centre of mass is 40.95 % down the thigh from the hip
    np.testing.assert_allclose(body.segment_coms[1], 0.4095 * (b[1] - a[1]) + a[1])


def test_segment_scale_lengthens_one_segment_only():
    scale = np.ones(24)
    scale[4] = 1.2  # the left knee's offset from the hip: the left thigh
    base, long = Body(1.75), Body(1.75, segment_scale=scale)
    np.testing.assert_allclose(long.offsets[4], 1.2 * base.offsets[4])
    np.testing.assert_allclose(np.delete(long.offsets, [0, 4], axis=0), np.delete(base.offsets, [0, 4], axis=0))
    # the pelvis is raised so that the long (lower) left leg's foot still stands on the floor
    np.testing.assert_allclose(long.rest_joints[10], base.rest_joints[10], atol=1e-12)
    assert long.rest_joints[11, 2] > base.rest_joints[11, 2]


def test_heavier_body_has_thicker_capsules_but_stands_on_the_floor():
    heavy, light = Body(1.95, 110.0), Body(1.75, 60.0)
    assert heavy.capsules[2][1] / 1.95 > light.capsules[2][1] / 1.75
    a, b, r = heavy.capsules
    rest = heavy.rest_joints
    lowest = min(min(rest[j, 2] + a[j, 2], rest[j, 2] + b[j, 2]) - r[j] for j in range(24))
    assert lowest == pytest.approx(0.0, abs=0.005)


@pytest.mark.parametrize(
    "kwargs, field",
    [({"height": 0.5}, "height"), ({"height": float("nan")}, "height"), ({"mass": 5.0}, "mass"),
     ({"segment_scale": np.ones(3)}, "segment_scale"), ({"joint_offsets": np.zeros((23, 3))}, "joint_offsets")],
)
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(BodyError, match=field):
        Body(**kwargs)


def test_parents_precede_children():
    assert PARENTS[0] == -1
    assert all(PARENTS[j] < j for j in range(1, 24))
