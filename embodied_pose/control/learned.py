"""The learned humanoid controller at run time, and the one place a controller is chosen by name.

`LearnedController` is `ModelBasedController` plus a correction: each frame an MLP (trained with PPO by
`embodied_pose.train.controller_trainer`) maps `controller_observation` to an action in [-1, 1]^75, which
`correction_of` turns into offsets of the hinge targets and an added residual wrench (`ControlCorrection`).
An action of zero is the model-based controller, so the network only has to learn what that one gets wrong.
Inference is numpy (no torch): two tanh layers and a linear head.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from embodied_pose.body.kinematics import check_pose
from embodied_pose.body.skeleton import Body
from embodied_pose.control.controller import (
    ControlCorrection,
    ControlInfo,
    Controller,
    ControllerConfig,
    ModelBasedController,
)
from embodied_pose.control.observation import ACTION_DIMS, OBSERVATION_DIM, body_features, controller_observation
from embodied_pose.control.simulation import Simulation
from embodied_pose.humanoid.qpos import pose_to_qpos
from embodied_pose.weights_file import check_header, checked_arrays, file_arrays, json_field, read_npz

FORMAT = "embodied-pose-humanoid-controller"
VERSION = 1
#: names `make_controller` takes besides a weights path
CONTROLLER_NAMES = ("model-based", "learned")
SHIPPED_WEIGHTS = "humanoid_controller.npz"


class ControllerWeightsError(ValueError):
    """A controller weights file that cannot be used (one line naming the file and the field)."""


@dataclass(frozen=True)
class ActionScale:
    """What an action of 1 means: hinge (rad added to the hinge targets), gain (log of the factor on a joint's PD
    gains: 0.5 is x0.61 to x1.65), force (fraction of the body weight m g), torque (fraction of m g h, h the
    body height)."""

    hinge: float = 0.1
    gain: float = 0.5
    force: float = 0.1
    torque: float = 0.1


@dataclass(frozen=True)
class ControllerArchitecture:
    """observation_dim, action_dim: `observation`'s sizes; action: what the action corrects ("offsets" of the
    hinge targets or "gains" of the joints, each with the residual wrench; `ACTION_DIMS`); hidden: the tanh
    layers' widths; observation_clip: the normalised observation is clipped to +-this (SB3's VecNormalize)."""

    observation_dim: int = OBSERVATION_DIM
    action_dim: int = ACTION_DIMS["offsets"]
    action: str = "offsets"
    hidden: tuple[int, ...] = (256, 256)
    observation_clip: float = 10.0

    def array_shapes(self) -> dict[str, tuple[int, ...]]:
        sizes = (self.observation_dim, *self.hidden, self.action_dim)
        shapes: dict[str, tuple[int, ...]] = {"obs_mean": (self.observation_dim,), "obs_var": (self.observation_dim,)}
        for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
            shapes[f"w{i}"] = (n_out, n_in)
            shapes[f"b{i}"] = (n_out,)
        return shapes


@dataclass(frozen=True, eq=False)
class ControllerWeights:
    """The network's arrays (float32), architecture, action scale and training record."""

    architecture: ControllerArchitecture
    scale: ActionScale
    arrays: dict[str, np.ndarray]
    training: dict

    @classmethod
    def load(cls, path: str | Path) -> ControllerWeights:
        """Read and check a weights file; ControllerWeightsError with one line naming the file and the field."""
        return cls.from_arrays(read_npz(path, "controller", ControllerWeightsError), str(path))

    @classmethod
    def from_arrays(cls, content: dict[str, np.ndarray], source: str = "<weights>") -> ControllerWeights:
        check_header(content, source, FORMAT, VERSION, ControllerWeightsError)
        fields = json_field(content, "architecture", source, ControllerWeightsError)
        scale_fields = fields.pop("scale", {})
        try:
            architecture = ControllerArchitecture(**{**fields, "hidden": tuple(fields.get("hidden", (256, 256)))})
            scale = ActionScale(**scale_fields)
        except TypeError as exc:
            raise ControllerWeightsError(f"{source}: field 'architecture' is unreadable ({exc})") from None
        if architecture.action not in ACTION_DIMS:
            raise ControllerWeightsError(f"{source}: field 'architecture.action' is {architecture.action!r}, not one "
                                         f"of {', '.join(ACTION_DIMS)}")
        expected = {"observation_dim": OBSERVATION_DIM, "action_dim": ACTION_DIMS[architecture.action]}
        for name, value in expected.items():
            if getattr(architecture, name) != value:
                raise ControllerWeightsError(
                    f"{source}: field 'architecture.{name}' is {getattr(architecture, name)}, this code's controller "
                    f"uses {value} (weights made for another observation or action)")
        arrays = checked_arrays(content, architecture.array_shapes(), source, ControllerWeightsError)
        if np.any(arrays["obs_var"] < 0):
            raise ControllerWeightsError(f"{source}: field 'obs_var' has negative entries")
        training = json_field(content, "training", source, ControllerWeightsError, required=False)
        return cls(architecture, scale, arrays, training)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The file's arrays (for `atomic_io.write_npz_atomic`)."""
        architecture = {**asdict(self.architecture), "hidden": list(self.architecture.hidden),
                        "scale": asdict(self.scale)}
        return file_arrays(FORMAT, VERSION, architecture, self.training, self.arrays)


def policy_mean(weights: ControllerWeights, observation: np.ndarray) -> np.ndarray:
    """The network's mean action for a raw observation (331,), clipped to [-1, 1]. -> (action_dim,) float64"""
    a, arch = weights.arrays, weights.architecture
    x = (np.asarray(observation, dtype=np.float32) - a["obs_mean"]) / np.sqrt(a["obs_var"] + 1e-8)
    x = np.clip(x, -arch.observation_clip, arch.observation_clip)
    n = len(arch.hidden)
    for i in range(n):
        x = np.tanh(a[f"w{i}"] @ x + a[f"b{i}"])
    return np.clip(a[f"w{n}"] @ x + a[f"b{n}"], -1.0, 1.0).astype(np.float64)


def correction_of(action: np.ndarray, scale: ActionScale, weight: float, height: float,
                  kind: str = "offsets") -> ControlCorrection:
    """An action in [-1, 1] of `kind` (`ACTION_DIMS`) -> the correction: hinge offsets (23, 3) rad or gain factors
    (23,), force (3,) N, torque (3,) N m. weight: m g (N); height: the body's height (m)."""
    action = np.asarray(action, dtype=float)
    if action.shape != (ACTION_DIMS[kind],):
        raise ValueError(f"a {kind!r} action has {ACTION_DIMS[kind]} numbers, got shape {action.shape}")
    if kind == "gains":
        return ControlCorrection(hinge_offset=None, force=scale.force * weight * action[23:26],
                                 torque=scale.torque * weight * height * action[26:29],
                                 gain_scale=np.exp(scale.gain * action[:23]))
    return ControlCorrection(hinge_offset=scale.hinge * action[:69].reshape(23, 3),
                             force=scale.force * weight * action[69:72],
                             torque=scale.torque * weight * height * action[72:75])


class LearnedController:
    """`ModelBasedController` corrected by a trained network (see the module docstring)."""

    def __init__(self, weights: ControllerWeights, config: ControllerConfig | None = None) -> None:
        self.weights = weights
        self.base = ModelBasedController(config)
        self.config = self.base.config
        self._previous_target: np.ndarray | None = None
        self._body: Body | None = None
        self._model = None
        self._body_part = np.zeros(26)

    def reset(self) -> None:
        self.base.reset()
        self._previous_target = None

    def act(self, sim: Simulation, target: np.ndarray, body: Body) -> ControlInfo:
        """Advance `sim` by one frame towards target (75,) (see `ModelBasedController.act`)."""
        target = check_pose(target, "target")
        if body is not self._body or sim.model is not self._model:  # a new body or simulation: no previous frame
            self._body, self._model, self._body_part = body, sim.model, body_features(body)
            self._previous_target = None
        target_qpos = pose_to_qpos(target, sim.indices)
        previous = self._previous_target if self._previous_target is not None else sim.data.qpos.copy()
        observation = controller_observation(sim, target_qpos, previous, self._body_part)
        correction = correction_of(policy_mean(self.weights, observation), self.weights.scale, sim.weight,
                                   body.height, self.weights.architecture.action)
        info = self.base.act(sim, target, body, correction, target_qpos)
        self._previous_target = target_qpos
        return info


def shipped_weights_path() -> Path:
    """The packaged weights file (embodied_pose/data/controller/humanoid_controller.npz)."""
    return Path(str(resources.files("embodied_pose") / "data" / "controller" / SHIPPED_WEIGHTS))


def _weights_of(name: str) -> ControllerWeights | None:
    """None for 'model-based', else the checked weights 'learned' or a path names."""
    if name == "model-based":
        return None
    if name == "learned":
        path = shipped_weights_path()
        if not path.is_file():
            raise ControllerWeightsError(f"{path}: this installation ships no learned controller; use --controller "
                                         "model-based or a weights file")
    else:
        path = Path(name)
        if path.suffix != ".npz":
            raise ControllerWeightsError(
                f"controller {name!r}: not one of {', '.join(CONTROLLER_NAMES)} or a weights .npz file")
    return ControllerWeights.load(path)


def check_controller_name(name: str) -> None:
    """Raise ControllerWeightsError (one line) unless `make_controller` can make `name`."""
    _weights_of(name)


def make_controller(name: str, config: ControllerConfig | None = None) -> Controller:
    """'model-based', 'learned' (the shipped weights) or a weights file path -> the controller."""
    weights = _weights_of(name)
    return ModelBasedController(config) if weights is None else LearnedController(weights, config)
