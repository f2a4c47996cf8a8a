"""The learned kinematic policy's network in plain numpy, read from a weights file (no torch at run time).

Architecture (Luo et al. 2022, appendix B.2, sizes in the file): the normalised frame features x (F) go
through a GRU cell (hidden H, PyTorch's gate convention); the occupancy grid (16^3) through its own MLP to
an embedding (E); P primitives, each an MLP of [h, x] with one hidden layer (M), give a Gaussian
(mean, log-std) over the residual (75); a composer MLP of [h, x, occupancy embedding] gives each primitive
a weight in (0, 1); the residual is the multiplicative composition's mean
sum_i (w_i / s_i^2) mu_i / sum_i (w_i / s_i^2).

Weights file (npz, no pickles): ``format`` = "embodied-pose-policy", ``version``, ``architecture`` (JSON:
feature_dim, residual_dim, hidden, occupancy_n, occupancy_embed, primitives, primitive_hidden,
composer_hidden, keypoints), ``feature_mean`` / ``feature_std`` (F,) and the arrays of ``ARRAY_SHAPES``.
``training`` (JSON) records how it was made. Anything else is refused with one line.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from embodied_pose.policy.features import FEATURE_DIM, RESIDUAL_DIM
from embodied_pose.weights_file import check_header, checked_arrays, file_arrays, json_field, read_npz

FORMAT = "embodied-pose-policy"
VERSION = 1
KEYPOINT_SET = "ep12"


class PolicyWeightsError(ValueError):
    """A weights file that is not a policy this code can run."""


@dataclass(frozen=True)
class PolicyArchitecture:
    """Sizes of the network (see the module docstring)."""

    feature_dim: int = FEATURE_DIM
    residual_dim: int = RESIDUAL_DIM
    hidden: int = 128
    occupancy_n: int = 16
    occupancy_embed: int = 32
    primitives: int = 6
    primitive_hidden: int = 128
    composer_hidden: int = 64
    keypoints: str = KEYPOINT_SET

    def array_shapes(self) -> dict[str, tuple[int, ...]]:
        """name -> shape of every weight array."""
        F, H, R, P, M = self.feature_dim, self.hidden, self.residual_dim, self.primitives, self.primitive_hidden
        O, E, C = self.occupancy_n ** 3, self.occupancy_embed, self.composer_hidden
        return {
            "feature_mean": (F,), "feature_std": (F,),
            "gru_w_ih": (3 * H, F), "gru_w_hh": (3 * H, H), "gru_b_ih": (3 * H,), "gru_b_hh": (3 * H,),
            "occ_w": (E, O), "occ_b": (E,),
            "prim_w1": (P, M, H + F), "prim_b1": (P, M), "prim_w2": (P, 2 * R, M), "prim_b2": (P, 2 * R),
            "comp_w1": (C, H + F + E), "comp_b1": (C,), "comp_w2": (P, C), "comp_b2": (P,),
        }


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))


@dataclass(frozen=True, eq=False)
class PolicyWeights:
    """A policy network's arrays (float32) and architecture; `load` reads and checks a weights file."""

    architecture: PolicyArchitecture
    arrays: dict[str, np.ndarray]
    training: dict

    @classmethod
    def load(cls, path: str | Path) -> PolicyWeights:
        """Read and check a weights file; raises PolicyWeightsError with one line naming the file and field."""
        return cls.from_arrays(read_npz(path, "policy", PolicyWeightsError), str(path))

    @classmethod
    def from_arrays(cls, content: dict[str, np.ndarray], source: str = "<weights>") -> PolicyWeights:
        """Check the arrays of a weights file (see `load`)."""
        check_header(content, source, FORMAT, VERSION, PolicyWeightsError)
        try:
            architecture = PolicyArchitecture(**json_field(content, "architecture", source, PolicyWeightsError))
        except TypeError as exc:
            raise PolicyWeightsError(f"{source}: field 'architecture' is unreadable ({exc})") from None
        expected = PolicyArchitecture()
        for name in ("feature_dim", "residual_dim", "keypoints"):
            if getattr(architecture, name) != getattr(expected, name):
                raise PolicyWeightsError(
                    f"{source}: field 'architecture.{name}' is {getattr(architecture, name)!r}, this code's policy "
                    f"uses {getattr(expected, name)!r} (weights made for another feature or keypoint set)")
        arrays = checked_arrays(content, architecture.array_shapes(), source, PolicyWeightsError)
        if np.any(arrays["feature_std"] <= 0):
            raise PolicyWeightsError(f"{source}: field 'feature_std' has entries <= 0")
        training = json_field(content, "training", source, PolicyWeightsError, required=False)
        return cls(architecture, arrays, training)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The file's arrays (for `atomic_io.write_npz_atomic`)."""
        return file_arrays(FORMAT, VERSION, asdict(self.architecture), self.training, self.arrays)


class PolicyNetwork:
    """One step of the network in numpy: `step(x (F,), occupancy (n, n, n) | None) -> residual (75,)`;
    the GRU's hidden state is kept between steps, `reset()` clears it."""

    def __init__(self, weights: PolicyWeights) -> None:
        self.weights = weights
        self.arch = weights.architecture
        a = weights.arrays
        self._a = a
        self._inv_std = (1.0 / a["feature_std"]).astype(np.float32)
        self.h = np.zeros(self.arch.hidden, dtype=np.float32)

    def reset(self) -> None:
        """Clear the GRU state (a sequence start or a balance reset)."""
        self.h = np.zeros(self.arch.hidden, dtype=np.float32)

    def step(self, x: np.ndarray, occupancy: np.ndarray | None) -> np.ndarray:
        """x (F,) raw features, occupancy (n, n, n) in [0, 1] or None (empty). -> residual (75,) float64"""
        a, H, R = self._a, self.arch.hidden, self.arch.residual_dim
        xn = np.clip((np.asarray(x, dtype=np.float32) - a["feature_mean"]) * self._inv_std, -10.0, 10.0)
        gi = a["gru_w_ih"] @ xn + a["gru_b_ih"]
        gh = a["gru_w_hh"] @ self.h + a["gru_b_hh"]
        r = _sigmoid(gi[:H] + gh[:H])
        z = _sigmoid(gi[H:2 * H] + gh[H:2 * H])
        n = np.tanh(gi[2 * H:] + r * gh[2 * H:])
        self.h = ((1.0 - z) * n + z * self.h).astype(np.float32)
        occ = np.zeros(self.arch.occupancy_n ** 3, np.float32) if occupancy is None else \
            np.asarray(occupancy, dtype=np.float32).reshape(-1)
        e = np.maximum(a["occ_w"] @ occ + a["occ_b"], 0.0)
        hx = np.concatenate([self.h, xn])
        hidden = np.maximum(np.einsum("pmi,i->pm", a["prim_w1"], hx) + a["prim_b1"], 0.0)
        out = np.einsum("pom,pm->po", a["prim_w2"], hidden) + a["prim_b2"]
        mu, log_std = out[:, :R], np.clip(out[:, R:], -5.0, 5.0)
        c = np.maximum(a["comp_w1"] @ np.concatenate([hx, e]) + a["comp_b1"], 0.0)
        w = _sigmoid(a["comp_w2"] @ c + a["comp_b2"])
        precision = w[:, None] * np.exp(-2.0 * log_std)
        return (np.sum(precision * mu, axis=0) / np.sum(precision, axis=0)).astype(np.float64)
