"""The kinematic policy interface and its model-based implementation.

A kinematic policy maps (state s_t, MPG increment phi_t, occupancy o_t) to the target pose
q~_{t+1} the controller should reach. The paper's learned policy (GRU + multiplicative primitives,
later issue) predicts a residual on top of q_t; the model-based one uses the MPG increment itself:
q~_{t+1} = q_t + phi_t, optionally low-pass filtered (exponential smoothing of phi), and ignores the
occupancy (the physics keeps the body out of the furniture).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from embodied_pose.body.skeleton import POSE_DIM


@runtime_checkable
class KinematicPolicy(Protocol):
    """step(state (75,) current pose, phi (75,), occupancy (n, n, n)) -> target pose (75,);
    target_continuity: where the estimator starts the MPG for this policy (0 the simulated state, 1 the
    previous target; `EstimatorConfig.target_continuity`)."""

    target_continuity: float

    def reset(self) -> None: ...

    def step(self, state: np.ndarray, phi: np.ndarray, occupancy: np.ndarray | None) -> np.ndarray: ...


@dataclass(frozen=True)
class PolicyConfig:
    """smoothing in [0, 1): weight of the previous increment in phi_s = s phi_s' + (1 - s) phi
    (0 = no filtering, the target is exactly q_t + phi_t); root_smoothing: the same for the root
    translation alone (its depth is the noisiest part of a monocular increment; None = `smoothing`)."""

    smoothing: float = 0.0
    root_smoothing: float | None = None
    # alpha-beta (constant-velocity) filter on the root translation target: 0 = off; alpha weighs the
    # new measurement, beta its velocity correction (no steady lag at a constant walking speed)
    root_alpha: float = 0.0
    root_beta: float = 0.0

    def __post_init__(self) -> None:
        for name in ("smoothing", "root_smoothing"):
            value = getattr(self, name)
            if value is not None and not 0.0 <= value < 1.0:
                raise ValueError(f"PolicyConfig.{name} must be in [0, 1), got {value}")


class ModelBasedPolicy:
    """target = state + phi (filtered). Holds only the previous filtered increment. The MPG starts at the
    previous target (measured better for this policy than the simulated state)."""

    target_continuity = 1.0

    def __init__(self, config: PolicyConfig | None = None) -> None:
        self.config = config or PolicyConfig()
        self._phi = np.zeros(POSE_DIM)
        self._root: np.ndarray | None = None
        self._root_velocity = np.zeros(3)

    def reset(self) -> None:
        """Forget the filter state (call at a sequence start or after a balance reset)."""
        self._phi = np.zeros(POSE_DIM)
        self._root = None
        self._root_velocity = np.zeros(3)

    def _filter_root(self, measured: np.ndarray) -> np.ndarray:
        cfg = self.config
        if cfg.root_alpha <= 0.0:
            return measured
        if self._root is None:
            self._root = measured.copy()
            return measured
        predicted = self._root + self._root_velocity
        innovation = measured - predicted
        self._root = predicted + cfg.root_alpha * innovation
        self._root_velocity = self._root_velocity + cfg.root_beta * innovation
        return self._root.copy()

    def step(self, state: np.ndarray, phi: np.ndarray, occupancy: np.ndarray | None) -> np.ndarray:
        """state (75,), phi (75,), occupancy (unused) -> target pose (75,)"""
        s = np.full(POSE_DIM, self.config.smoothing)
        if self.config.root_smoothing is not None:
            s[:3] = self.config.root_smoothing
        self._phi = s * self._phi + (1.0 - s) * np.asarray(phi, dtype=float)
        target = np.asarray(state, dtype=float) + self._phi
        target[:3] = self._filter_root(target[:3])
        return target
