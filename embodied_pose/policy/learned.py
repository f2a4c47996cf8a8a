"""The learned kinematic policy at run time, and the one place a policy is chosen by name.

`LearnedPolicy` turns (q_t, phi_t, o_t) into the target q~_{t+1} = compose(q_t + phi_t, network residual)
(`policy.features`, `policy.network`): a residual of zero is the model-based target. A trainer that wants
the policy's inputs sets `record` to a list: each step appends one `PolicyRecord` (the estimator's loop is
the same at training and at run time).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from embodied_pose.body.skeleton import Body
from embodied_pose.camera import Camera
from embodied_pose.policy.features import RESIDUAL_CLIP, body_features, compose_target, policy_features
from embodied_pose.policy.kinematic import KinematicPolicy, ModelBasedPolicy, PolicyConfig
from embodied_pose.policy.network import PolicyNetwork, PolicyWeights, PolicyWeightsError

#: names `kinematic_policy` takes besides a weights path
POLICY_NAMES = ("model-based", "learned")
SHIPPED_WEIGHTS = "kinematic_policy.npz"


def shipped_weights_path() -> Path:
    """The packaged weights file (embodied_pose/data/policy/kinematic_policy.npz)."""
    return Path(str(resources.files("embodied_pose") / "data" / "policy" / SHIPPED_WEIGHTS))


@dataclass(frozen=True)
class PolicyRecord:
    """One step's inputs as the network saw them: features (F,) float32, occupancy (n^3,) uint8 (x 255, or
    None), proposal q_t + phi_t (75,), heading of q_t, and whether the GRU state was cleared before it."""

    features: np.ndarray
    occupancy: np.ndarray | None
    proposal: np.ndarray
    heading: float
    reset: bool


class LearnedPolicy:
    """KinematicPolicy of a trained network (see the module docstring). The MPG starts at the simulated state
    (the paper's choice): the network's corrections are not fed back through the MPG's start, where the next
    proposal would carry them and the network add them again."""

    target_continuity = 0.0

    def __init__(self, weights: PolicyWeights, body: Body, fps: float, camera: Camera) -> None:
        self.weights = weights
        self.network = PolicyNetwork(weights)
        self._body_part = body_features(body, fps)
        self._camera_centre = np.asarray(camera.center, dtype=float)
        self._camera_up = -np.asarray(camera.R, dtype=float)[1]
        self._previous: np.ndarray | None = None
        self._reset_pending = True
        self.record: list[PolicyRecord] | None = None

    def reset(self) -> None:
        """Clear the network's memory (sequence start, balance reset)."""
        self.network.reset()
        self._previous = None
        self._reset_pending = True

    def step(self, state: np.ndarray, phi: np.ndarray, occupancy: np.ndarray | None) -> np.ndarray:
        """state (75,), phi (75,), occupancy (n, n, n) or None -> target pose (75,)"""
        state = np.asarray(state, dtype=float)
        proposal = state + np.asarray(phi, dtype=float)
        previous = state if self._previous is None else self._previous
        x, heading = policy_features(state, previous, proposal, self._body_part, self._camera_centre, self._camera_up)
        if self.record is not None:
            occ = None if occupancy is None else np.round(np.asarray(occupancy).reshape(-1) * 255).astype(np.uint8)
            self.record.append(PolicyRecord(x, occ, proposal, heading, self._reset_pending))
        self._reset_pending = False
        self._previous = state
        residual = np.clip(self.network.step(x, occupancy), -RESIDUAL_CLIP, RESIDUAL_CLIP)  # as the labels are
        return compose_target(proposal, residual, heading)


def _weights_of(name: str) -> PolicyWeights | None:
    """None for 'model-based', else the checked weights 'learned' or a path names (PolicyWeightsError otherwise)."""
    if name == "model-based":
        return None
    if name == "learned":
        path = shipped_weights_path()
        if not path.is_file():
            raise PolicyWeightsError(f"{path}: this installation ships no learned policy; use --policy model-based "
                                     "or a weights file")
    else:
        path = Path(name)
        if path.suffix != ".npz":
            raise PolicyWeightsError(f"policy {name!r}: not one of {', '.join(POLICY_NAMES)} or a weights .npz file")
    return PolicyWeights.load(path)


def check_policy_name(name: str) -> None:
    """Raise PolicyWeightsError (one line) unless `name` is a policy `make_kinematic_policy` can make."""
    _weights_of(name)


def make_kinematic_policy(name: str, body: Body, fps: float, camera: Camera,
                          config: PolicyConfig | None = None) -> KinematicPolicy:
    """'model-based', 'learned' (the shipped weights) or a weights file path -> the policy.
    Raises PolicyWeightsError (one line) for a file that is not a policy, or 'learned' with none shipped."""
    weights = _weights_of(name)
    return ModelBasedPolicy(config) if weights is None else LearnedPolicy(weights, body, fps, camera)
