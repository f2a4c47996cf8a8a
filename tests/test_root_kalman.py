"""The root translation's Kalman filter: model, information-form update, and what it does to a noisy track."""

import numpy as np
import pytest

from embodied_pose.root_kalman import RootKalmanConfig, RootKalmanFilter, constant_velocity_model


def test_constant_velocity_model_moves_position_by_velocity_and_has_the_textbook_noise():
    dt, sigma = 0.1, 2.0
    F, Q = constant_velocity_model(dt, sigma)
    state = np.array([1.0, 2.0, 3.0, 0.5, -1.0, 0.0])
    np.testing.assert_allclose(F @ state, [1.05, 1.9, 3.0, 0.5, -1.0, 0.0])
    assert Q[0, 0] == pytest.approx(sigma**2 * dt**4 / 4)
    assert Q[0, 3] == pytest.approx(sigma**2 * dt**3 / 2)
    assert Q[3, 3] == pytest.approx(sigma**2 * dt**2)
    assert Q[0, 1] == 0.0 and np.allclose(Q, Q.T)


def test_information_form_update_equals_the_covariance_form_kalman_update():
    rng = np.random.default_rng(0)
    kf = RootKalmanFilter(30.0, RootKalmanConfig())
    kf.reset([0.5, 1.0, 0.9], velocity=[1.0, 0.0, 0.0])
    kf.predict()
    P, x = kf.covariance.copy(), kf.mean.copy()
    A = rng.normal(size=(8, 3))
    b = rng.normal(size=8)
    kf.update(A.T @ A, A.T @ b)
    # textbook: z = (A^T A)^-1 A^T b, R = (A^T A)^-1, H = [I 0]
    R = np.linalg.inv(A.T @ A)
    z = R @ A.T @ b
    H = np.hstack([np.eye(3), np.zeros((3, 3))])
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    np.testing.assert_allclose(kf.mean, x + K @ (z - H @ x), atol=1e-9)
    np.testing.assert_allclose(kf.covariance, (np.eye(6) - K @ H) @ P, atol=1e-9)


def test_filter_of_a_noisy_walk_is_closer_to_the_truth_than_the_measurements_and_learns_the_speed():
    rng = np.random.default_rng(1)
    fps, sigma = 30.0, 0.1
    kf = RootKalmanFilter(fps, RootKalmanConfig())
    truth = np.array([[1.2 * t / fps, 0.3 * t / fps, 0.95] for t in range(120)])
    kf.reset(truth[0])
    raw, filtered = [], []
    for t in range(1, len(truth)):
        kf.predict()
        z = truth[t] + rng.normal(0.0, sigma, 3)
        kf.update(np.eye(3) / sigma**2, z / sigma**2)
        raw.append(np.linalg.norm(z - truth[t]))
        filtered.append(np.linalg.norm(kf.position - truth[t]))
    assert np.mean(filtered[30:]) < 0.5 * np.mean(raw[30:])
    np.testing.assert_allclose(kf.velocity, [1.2, 0.3, 0.0], atol=0.25)


def test_skip_keeps_the_prediction_and_shift_moves_the_position():
    kf = RootKalmanFilter(10.0)
    kf.reset([0.0, 0.0, 1.0], velocity=[1.0, 0.0, 0.0])
    kf.predict()
    kf.skip()
    np.testing.assert_allclose(kf.position, [0.1, 0.0, 1.0])
    kf.shift([0.0, 0.0, 0.05])
    np.testing.assert_allclose(kf.position, [0.1, 0.0, 1.05])


def test_misuse_is_a_clear_error():
    kf = RootKalmanFilter(30.0)
    kf.reset(np.zeros(3))
    with pytest.raises(RuntimeError, match="predict"):
        kf.update(np.eye(3), np.zeros(3))
    kf.predict()
    with pytest.raises(ValueError, match="information"):
        kf.update(np.eye(2), np.zeros(3))
    with pytest.raises(ValueError, match="information"):
        kf.update(np.full((3, 3), np.nan), np.zeros(3))
    with pytest.raises(ValueError, match="fps"):
        RootKalmanFilter(0.0)


def test_pixel_units_are_the_keypoint_sigma_squared_both_ways():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(6, 3))
    b = rng.normal(size=6)
    plain, pixels = RootKalmanFilter(30.0), RootKalmanFilter(30.0)
    for kf in (plain, pixels):
        kf.reset([0.0, 0.0, 1.0])
    _, info = plain.predict()
    centre, info_px = pixels.predict_in_pixels()
    sigma2 = RootKalmanConfig().keypoint_sigma_px ** 2
    np.testing.assert_allclose(info_px, info * sigma2)
    plain.update(A.T @ A / sigma2, A.T @ b / sigma2)
    pixels.update_in_pixels(A.T @ A, A.T @ b)
    np.testing.assert_allclose(pixels.mean, plain.mean)
    np.testing.assert_allclose(pixels.covariance, plain.covariance)
