"""Kalman filter of the root translation: where the pelvis is and how fast it moves, over time.

From one view the root's distance to the camera is measured only through the body's size in the image,
a few centimetres of depth per pixel of keypoint noise, so a per-frame solve wanders along the camera's
depth axis (±10 cm from frame to frame on the CMU walks) while it is sharp across the image. A person's
pelvis moves with bounded acceleration, so the frames can be fused: the filter's state is the root
position and velocity (6,), moved on by a constant-velocity model whose acceleration is white noise of
`acceleration_sigma` m/s^2 per axis (the piecewise-constant acceleration model, Bar-Shalom et al. 2001,
sec. 6.3.2). Each frame, the prediction (position (3,) and its information matrix (3, 3)) enters the
MPG's root least squares as a prior, and the least squares' own normal equations - the keypoint rows,
the lowest ankle on its support - are the measurement, in information form (information matrix and
vector; no inverse of a rank-poor measurement). The measurement's units: the MPG's residuals are
normalised image coordinates (pixels / focal), so multiplying its normal equations by
(focal / keypoint_sigma_px)^2 makes them the information of a detector error of `keypoint_sigma_px`
pixels per keypoint.

The filter's velocity is also the best guess of the body's velocity when the simulation must restart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RootKalmanConfig:
    """Numbers of the root filter: acceleration_sigma (m/s^2, process noise per axis); keypoint_sigma_px
    (px, 2D error of one keypoint); initial_position_sigma (m) and initial_velocity_sigma (m/s) of the
    state at `reset`: the automatic initialisation's depth is off by 0.2-0.6 m at 7-10 m, and the
    velocity is unknown (walks run at 0.9-2.2 m/s; with 1 m/s the filter still believed in half the
    speed of a fast walk when the simulation started, and the body fell behind)."""

    enabled: bool = True
    acceleration_sigma: float = 1.0
    keypoint_sigma_px: float = 6.0
    initial_position_sigma: float = 0.5
    initial_velocity_sigma: float = 3.0


def constant_velocity_model(dt: float, acceleration_sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition F (6, 6) and process covariance Q (6, 6) of the state (position (3,), velocity (3,))
    over dt seconds with white piecewise-constant acceleration of acceleration_sigma per axis."""
    F = np.eye(6)
    F[:3, 3:] = dt * np.eye(3)
    g = np.array([0.5 * dt * dt, dt])
    Q = acceleration_sigma**2 * np.kron(np.outer(g, g), np.eye(3))
    return F, Q


class RootKalmanFilter:
    """State (position, velocity) of the root; `reset`, then per frame `predict` -> prior for the MPG,
    `update` with the MPG's measurement information (or `skip` on a frame without one)."""

    def __init__(self, fps: float, config: RootKalmanConfig | None = None) -> None:
        """fps: frames per second of the measurements (the prediction step is 1 / fps); state mean (6,)
        and covariance (6, 6) start at zero / identity until `reset`."""
        self.config = cfg = config or RootKalmanConfig()
        if fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}")
        self._F, self._Q = constant_velocity_model(1.0 / fps, cfg.acceleration_sigma)
        self.mean = np.zeros(6)
        self.covariance = np.eye(6)
        self._predicted = False

    @property
    def position(self) -> np.ndarray:
        """Filtered root position (3,)."""
        return self.mean[:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Filtered root velocity (3,) m/s."""
        return self.mean[3:].copy()

    def reset(self, position: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Start at position (3,) (and velocity (3,), default 0) with the configured uncertainties."""
        cfg = self.config
        self.mean = np.concatenate([np.asarray(position, dtype=float),
                                    np.zeros(3) if velocity is None else np.asarray(velocity, dtype=float)])
        self.covariance = np.diag([cfg.initial_position_sigma**2] * 3 + [cfg.initial_velocity_sigma**2] * 3)
        self._predicted = False

    def predict(self) -> tuple[np.ndarray, np.ndarray]:
        """Move the state on by one frame. -> (position (3,), its information matrix (3, 3) in 1/m^2)"""
        self.mean = self._F @ self.mean
        self.covariance = self._F @ self.covariance @ self._F.T + self._Q
        self._predicted = True
        return self.mean[:3].copy(), np.linalg.inv(self.covariance[:3, :3])

    def predict_in_pixels(self) -> tuple[np.ndarray, np.ndarray]:
        """`predict`, its information expressed like the MPG's residuals: (position (3,), information
        (3, 3) in pixels^2 per m^2, i.e. times keypoint_sigma_px^2)."""
        position, information = self.predict()
        return position, information * self.config.keypoint_sigma_px**2

    def update_in_pixels(self, normal_matrix: np.ndarray, normal_vector: np.ndarray) -> None:
        """`update` with a least squares' normal equations (A^T A (3, 3), A^T b (3,)) whose residuals are
        pixels (`MPGResult.root_normal_equations`): divided by keypoint_sigma_px^2 into 1/m^2."""
        scale = 1.0 / self.config.keypoint_sigma_px**2
        self.update(np.asarray(normal_matrix) * scale, np.asarray(normal_vector) * scale)

    def update(self, information: np.ndarray, information_vector: np.ndarray) -> None:
        """Fuse a position measurement given in information form, after `predict`: information (3, 3)
        = H^T H and information_vector (3,) = H^T b of the measurement's least squares ||H p - b||^2
        (already in 1/m^2 units). Equivalent to a Kalman update with z = H^-1 b, R = (H^T H)^-1."""
        if not self._predicted:
            raise RuntimeError("RootKalmanFilter.update() needs predict() first")
        P_inv = np.linalg.inv(self.covariance)
        Lam = np.asarray(information, dtype=float)
        eta = np.asarray(information_vector, dtype=float)
        if Lam.shape != (3, 3) or eta.shape != (3,) or not (np.all(np.isfinite(Lam)) and np.all(np.isfinite(eta))):
            raise ValueError("root measurement must be a finite (3, 3) information matrix and (3,) vector")
        post_inv = P_inv.copy()
        post_inv[:3, :3] += Lam
        rhs = P_inv @ self.mean
        rhs[:3] += eta
        self.covariance = np.linalg.inv(post_inv)
        self.covariance = 0.5 * (self.covariance + self.covariance.T)
        self.mean = self.covariance @ rhs
        self._predicted = False

    def skip(self) -> None:
        """A frame without a measurement (coasting): the prediction stands."""
        self._predicted = False

    def shift(self, offset: np.ndarray) -> None:
        """Move the position by offset (3,) (e.g. the estimate was lifted out of the floor)."""
        self.mean[:3] += np.asarray(offset, dtype=float)
