import numpy as np

from embodied_pose.body.rotations import (
    axis_angle_to_matrix,
    axis_angle_to_quaternion,
    euler_to_matrix,
    frame_with_z_axis,
    left_jacobian,
    matrix_to_axis_angle,
    matrix_to_euler_xyz,
    matrix_to_quaternion,
    quaternion_to_matrix,
    skew,
)


def _random_axis_angles(n, seed=0, max_angle=np.pi):
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return axis * rng.uniform(0, max_angle, (n, 1))


def test_axis_angle_round_trip_including_zero_and_near_pi():
    aa = _random_axis_angles(200)
    aa[0] = 0.0
    aa[1] = [0.0, 0.0, np.pi - 1e-9]
    aa[2] = [1e-9, 0, 0]
    R = axis_angle_to_matrix(aa)
    np.testing.assert_allclose(axis_angle_to_matrix(matrix_to_axis_angle(R)), R, atol=1e-9)
    np.testing.assert_allclose(matrix_to_axis_angle(R)[3:], aa[3:], atol=1e-9)


def test_quaternion_round_trip_and_agreement():
    aa = _random_axis_angles(100, seed=1)
    q = axis_angle_to_quaternion(aa)
    np.testing.assert_allclose(quaternion_to_matrix(q), axis_angle_to_matrix(aa), atol=1e-12)
    q2 = matrix_to_quaternion(quaternion_to_matrix(q))
    np.testing.assert_allclose(np.abs(np.sum(q * q2, axis=1)), 1.0, atol=1e-12)


def test_hand_computed_rotation():
    R = axis_angle_to_matrix(np.array([0.0, 0.0, np.pi / 2]))
    np.testing.assert_allclose(R @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-15)


def test_euler_xyz_round_trip():
    rng = np.random.default_rng(2)
    angles = rng.uniform(-1.4, 1.4, (100, 3))
    R = euler_to_matrix(angles, "xyz")
    np.testing.assert_allclose(matrix_to_euler_xyz(R), angles, atol=1e-10)


def test_left_jacobian_by_finite_differences():
    aa = _random_axis_angles(10, seed=3)
    aa[0] = 0.0
    eps = 1e-6
    for r in aa:
        R = axis_angle_to_matrix(r)
        Jl = left_jacobian(r)
        for k in range(3):
            d = np.zeros(3)
            d[k] = eps
            dR = (axis_angle_to_matrix(r + d) - axis_angle_to_matrix(r - d)) / (2 * eps)
            np.testing.assert_allclose(dR, skew(Jl[:, k]) @ R, atol=1e-8)


def test_frame_with_z_axis_is_batched_and_the_one_the_scene_and_surface_use():
    import pytest

    from embodied_pose.body import surface
    from embodied_pose.scene import primitives

    rng = np.random.default_rng(7)
    axes = rng.normal(size=(4, 5, 3)) * rng.uniform(0.01, 10.0, (4, 5, 1))
    axes[0, :3] = [[0.0, 0.0, 2.0], [0.0, -1.0, 0.0], [1.0, 1.0, 1.0]]  # coordinate axes, ties
    R = frame_with_z_axis(axes)
    assert R.shape == (4, 5, 3, 3)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    np.testing.assert_allclose(R[..., :, 2], axes / np.linalg.norm(axes, axis=-1, keepdims=True), atol=1e-15)
    np.testing.assert_array_equal(frame_with_z_axis(axes[1, 2]), R[1, 2])
    for bad in ([0.0, 0.0, 0.0], [np.nan, 0.0, 1.0]):
        with pytest.raises(ValueError, match="non-zero"):
            frame_with_z_axis(bad)
    assert primitives.frame_with_z_axis is frame_with_z_axis
    assert surface.frame_with_z_axis is frame_with_z_axis and not hasattr(surface, "_perpendicular_basis")


def test_the_single_rotation_helpers_equal_the_batched_ones():
    from embodied_pose.body.rotations import rotation_of, rotvec_of

    rng = np.random.default_rng(5)
    for aa in list(rng.normal(0.0, 1.2, (300, 3))) + [np.zeros(3), np.array([0.0, 0.0, np.pi - 1e-4])]:
        R = axis_angle_to_matrix(aa)
        assert np.allclose(rotation_of(aa), R, atol=1e-9)
        assert np.allclose(axis_angle_to_matrix(rotvec_of(R)), R, atol=1e-6)
