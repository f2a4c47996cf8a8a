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
    """step(state (75,) current pose, phi (75,), occupancy (n, n, n)) -> target pose (75,)."""

    def reset(self) -> None: ...

    def step(self, state: np.ndarray, phi: np.ndarray, occupancy: np.ndarray | None) -> np.ndarray: ...


@dataclass(frozen=True)
class PolicyConfig:
    """smoothing in [0, 1): weight of the previous increment in phi_s = s phi_s' + (1 - s) phi
    (0 = no filtering, the target is exactly q_t + phi_t)."""

    smoothing: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.smoothing < 1.0:
            raise ValueError(f"PolicyConfig.smoothing must be in [0, 1), got {self.smoothing}")


class ModelBasedPolicy:
    """target = state + phi (filtered). Holds only the previous filtered increment."""

    def __init__(self, config: PolicyConfig | None = None) -> None:
        self.config = config or PolicyConfig()
        self._phi = np.zeros(POSE_DIM)

    def reset(self) -> None:
        """Forget the filter state (call at a sequence start or after a balance reset)."""
        self._phi = np.zeros(POSE_DIM)

    def step(self, state: np.ndarray, phi: np.ndarray, occupancy: np.ndarray | None) -> np.ndarray:
        """state (75,), phi (75,), occupancy (unused) -> target pose (75,)"""
        s = self.config.smoothing
        self._phi = s * self._phi + (1.0 - s) * np.asarray(phi, dtype=float)
        return np.asarray(state, dtype=float) + self._phi
