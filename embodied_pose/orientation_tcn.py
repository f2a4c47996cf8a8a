"""The learned root-orientation cue (the paper's TCN): a causal temporal convolution over the past 81 frames of
2D keypoints, normalised by the camera, predicting the pelvis orientation that the MPG is pulled towards.

Normalisation (`view_features`, what makes one network fit every camera): each keypoint's pixel becomes its
world ray R^T K^-1 (u, v, 1); the rays are turned about z so the mean visible ray points along +x (the view
yaw) and read as the image of a level virtual camera looking along it: a = -y / x, b = z / x. Per keypoint
(a - a_c, b - b_c) / s and the confidence (0 and 0 where missing), with (a_c, b_c) the mean ray and s the
RMS spread of the visible keypoints, plus b_c and log s: 38 numbers that do not depend on the focal length,
the image size, the camera's pitch or roll, or how far away the person is. The network predicts the pelvis
rotation in the view frame (its first two columns, Gram-Schmidt), turned back by the view yaw.

Network: a 1x1 Conv1d 38 -> C, then blocks of (ReLU, causal Conv1d C -> C kernel 3, dilation 3^i) with
residual connections for dilations 1, 3, 9, 27 (receptive field 81 frames), a 1x1 Conv1d C -> 6. Numpy at run
time (`OrientationTCN.step` keeps each layer's recent outputs), torch for training (`train/tcn_trainer.py`).
Weights file: ``format`` = "embodied-pose-orientation-tcn", ``version``, ``architecture`` (JSON), arrays
``in_w`` (C, 38, 1), ``in_b``, ``block{i}_w`` (C, C, 3), ``block{i}_b``, ``out_w`` (6, C, 1), ``out_b``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from embodied_pose.body.keypoints import keypoints_present
from embodied_pose.body.rotations import elementary_rotation, rotvec_of, z_rotation_of
from embodied_pose.camera import Camera
from embodied_pose.weights_file import check_header, checked_arrays, file_arrays, json_field, read_npz

FORMAT = "embodied-pose-orientation-tcn"
VERSION = 1
INPUT_DIM = 12 * 3 + 2
SHIPPED_WEIGHTS = "orientation_tcn.npz"


class OrientationWeightsError(ValueError):
    """A weights file that is not an orientation TCN this code can run."""


def shipped_tcn_path() -> Path:
    """The packaged weights (embodied_pose/data/policy/orientation_tcn.npz)."""
    return Path(str(resources.files("embodied_pose") / "data" / "policy" / SHIPPED_WEIGHTS))


def ray_matrix(camera: Camera) -> np.ndarray:
    """(3, 3) M with world ray directions = (u, v, 1) @ M, i.e. M = K^-T R (R^T K^-1 as a right product)."""
    return np.linalg.inv(camera.K).T @ camera.R


def view_features(keypoints: np.ndarray, camera: Camera, min_confidence: float = 0.1,
                  rays_of: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The camera-normalised input of frames of keypoints (see the module docstring).

    keypoints (T, 12, 3) pixels + confidence (NaN or confidence < min_confidence: missing); camera; rays_of:
    `ray_matrix(camera)` when already known. -> (features (T, 38) float32, view yaw (T,) rad; NaN yaw and zero
    features where < 2 points are seen)
    """
    kp = np.asarray(keypoints, dtype=float).reshape(-1, 12, 3)
    seen = keypoints_present(kp, min_confidence)  # (T, 12)
    uv1 = np.concatenate([np.nan_to_num(kp[..., :2]), np.ones(kp.shape[:2] + (1,))], axis=-1)
    rays = uv1 @ (ray_matrix(camera) if rays_of is None else rays_of)  # world directions (T, 12, 3)
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    count = seen.sum(axis=1)
    mean = np.where(count[:, None] > 0, (rays * seen[..., None]).sum(1) / np.maximum(count, 1)[:, None], np.nan)
    yaw = np.arctan2(mean[:, 1], mean[:, 0])
    turn = elementary_rotation("z", -np.nan_to_num(yaw))  # so the mean ray points along +x
    local = np.einsum("tij,tkj->tki", turn, rays)
    x = np.maximum(local[..., 0], 1e-6)
    ab = np.stack([-local[..., 1] / x, local[..., 2] / x], axis=-1)  # (T, 12, 2)
    centre = (ab * seen[..., None]).sum(1) / np.maximum(count, 1)[:, None]
    rel = (ab - centre[:, None]) * seen[..., None]
    spread = np.sqrt((rel ** 2).sum((1, 2)) / np.maximum(count, 1))
    ok = (count >= 2) & (spread > 1e-6)
    scale = np.where(ok, spread, 1.0)
    conf = np.where(seen, np.nan_to_num(kp[..., 2]), 0.0)
    feats = np.concatenate([(rel / scale[:, None, None]).reshape(-1, 24), conf,
                            centre[:, 1:2], np.log(scale)[:, None]], axis=1)
    feats[~ok] = 0.0
    yaw[~ok] = np.nan
    return feats.astype(np.float32), yaw


def rotation_from_6d(six: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from two (unnormalised) columns (..., 6) by Gram-Schmidt."""
    a, b = six[..., :3], six[..., 3:]
    c1 = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-9)
    b = b - (c1 * b).sum(-1, keepdims=True) * c1
    c2 = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), 1e-9)
    return np.stack([c1, c2, np.cross(c1, c2)], axis=-1)


def view_frame_target(root_rotation: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """The training target: root rotations (T, 3, 3) in the view frame, first two columns. -> (T, 6)"""
    local = elementary_rotation("z", -np.nan_to_num(yaw)) @ root_rotation
    return np.concatenate([local[..., :, 0], local[..., :, 1]], axis=-1).astype(np.float32)


@dataclass(frozen=True)
class TCNArchitecture:
    """channels: width of every layer; dilations: of the residual blocks (receptive field 1 + 2 sum)."""

    input_dim: int = INPUT_DIM
    channels: int = 96
    dilations: tuple[int, ...] = (1, 3, 9, 27)
    keypoints: str = "ep12"

    @property
    def receptive_field(self) -> int:
        """Frames one output sees: 1 + 2 x sum(dilations) (81)."""
        return 1 + 2 * sum(self.dilations)

    def array_shapes(self) -> dict[str, tuple[int, ...]]:
        """name -> shape of every weight array."""
        C = self.channels
        shapes = {"in_w": (C, self.input_dim, 1), "in_b": (C,), "out_w": (6, C, 1), "out_b": (6,)}
        for i in range(len(self.dilations)):
            shapes[f"block{i}_w"] = (C, C, 3)
            shapes[f"block{i}_b"] = (C,)
        return shapes


@dataclass(frozen=True, eq=False)
class TCNWeights:
    """An orientation TCN's arrays and architecture; `load` reads and checks a weights file."""

    architecture: TCNArchitecture
    arrays: dict[str, np.ndarray]
    training: dict

    @classmethod
    def load(cls, path: str | Path) -> TCNWeights:
        """Read and check; raises OrientationWeightsError with one line naming the file and field."""
        return cls.from_arrays(read_npz(path, "orientation TCN", OrientationWeightsError), str(path))

    @classmethod
    def from_arrays(cls, content: dict[str, np.ndarray], source: str = "<weights>") -> TCNWeights:
        """Check the arrays of a weights file (see `load`)."""
        check_header(content, source, FORMAT, VERSION, OrientationWeightsError)
        d = json_field(content, "architecture", source, OrientationWeightsError)
        try:
            arch = TCNArchitecture(**{**d, "dilations": tuple(d.get("dilations", ()))})
        except TypeError as exc:
            raise OrientationWeightsError(f"{source}: field 'architecture' is unreadable ({exc})") from None
        if arch.input_dim != INPUT_DIM or arch.keypoints != "ep12":
            raise OrientationWeightsError(f"{source}: field 'architecture' is for {arch.input_dim} inputs of "
                                          f"{arch.keypoints!r} keypoints, this code gives {INPUT_DIM} of 'ep12'")
        arrays = checked_arrays(content, arch.array_shapes(), source, OrientationWeightsError)
        training = json_field(content, "training", source, OrientationWeightsError, required=False)
        return cls(arch, arrays, training)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The file's arrays."""
        return file_arrays(FORMAT, VERSION, asdict(self.architecture), self.training, self.arrays)


class OrientationTCN:
    """Streaming numpy TCN: `step(features (38,)) -> six (6,)`; each layer keeps its last 2 d + 1 inputs."""

    def __init__(self, weights: TCNWeights) -> None:
        self.weights = weights
        self.arch = weights.architecture
        self.reset()

    def reset(self) -> None:
        """Forget the past frames (as zero padding: the start of a sequence)."""
        C = self.arch.channels
        self._history = [deque([np.zeros(C, np.float32)] * (2 * d + 1), maxlen=2 * d + 1) for d in self.arch.dilations]

    def step(self, features: np.ndarray) -> np.ndarray:
        """features (38,) of the newest frame -> the 6D output for it."""
        a = self.weights.arrays
        h = a["in_w"][:, :, 0] @ np.asarray(features, dtype=np.float32) + a["in_b"]
        for i, d in enumerate(self.arch.dilations):
            hist = self._history[i]
            hist.append(np.maximum(h, 0.0))
            w = a[f"block{i}_w"]  # (C, C, 3): taps at t - 2d, t - d, t
            h = h + w[:, :, 0] @ hist[0] + w[:, :, 1] @ hist[d] + w[:, :, 2] @ hist[2 * d] + a[f"block{i}_b"]
        return a["out_w"][:, :, 0] @ h + a["out_b"]


class LearnedOrientationCue:
    """The MPG's root-orientation cue from the TCN: `observe(keypoints)` each frame, then `cue(root_aa)` ->
    (axis-angle (3,), weight 1) or (None, 0) while fewer than `min_visible` keypoints are seen."""

    def __init__(self, weights: TCNWeights, camera: Camera, min_visible: int = 6) -> None:
        self.network = OrientationTCN(weights)
        self.camera = camera
        self._rays_of = ray_matrix(camera)
        self.min_visible = min_visible
        self._prediction: np.ndarray | None = None

    def reset(self, root_xy: np.ndarray | None = None) -> None:
        """Forget the past frames."""
        self.network.reset()
        self._prediction = None

    def push(self, root_xy: np.ndarray) -> None:
        """(The travel cue's hook; the TCN reads keypoints, not the root.)"""

    def observe(self, keypoints: np.ndarray) -> None:
        """Feed the newest frame's keypoints (12, 3)."""
        kp = np.asarray(keypoints, dtype=float)
        feats, yaw = view_features(kp[None], self.camera, rays_of=self._rays_of)
        six = self.network.step(feats[0])
        if not np.isfinite(yaw[0]) or int(keypoints_present(kp).sum()) < self.min_visible:
            self._prediction = None
            return
        self._prediction = rotvec_of(z_rotation_of(float(yaw[0])) @ rotation_from_6d(six.astype(float)))

    def cue(self, root_aa: np.ndarray) -> tuple[np.ndarray | None, float]:
        """root_aa (unused) -> (the predicted root axis-angle (3,) or None, weight)"""
        return (None, 0.0) if self._prediction is None else (self._prediction, 1.0)


def _tcn_weights_of(name: str) -> TCNWeights:
    path = shipped_tcn_path() if name == "learned" else Path(name)
    if name == "learned" and not path.is_file():
        raise OrientationWeightsError(f"{path}: this installation ships no orientation TCN; use --orientation travel")
    return TCNWeights.load(path)


def check_orientation_name(name: str) -> None:
    """Raise OrientationWeightsError (one line) unless `name` is 'travel', 'learned' or a readable TCN file."""
    if name != "travel":
        _tcn_weights_of(name)


def make_orientation_cue(name: str, camera: Camera) -> LearnedOrientationCue:
    """'learned' (the shipped weights) or a weights file -> the cue; one-line errors otherwise."""
    return LearnedOrientationCue(_tcn_weights_of(name), camera)
