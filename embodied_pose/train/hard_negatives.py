"""Hard-negative mining of reference clips (Luo et al. 2021, UHC): clips the controller fails on are drawn
more often. Per clip an exponentially weighted success s over its last `window` tries (the newest weighs
most, weights `decay` ** age); a clip is drawn with probability proportional to exp(-s / temperature). A clip
never tried has s = 0 (drawn as often as the hardest)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class HardNegativeConfig:
    """window: tries remembered per clip; decay: weight of a try per newer try; temperature: of exp(-s / T)
    (small: the hardest clips dominate; large: uniform)."""

    window: int = 50
    decay: float = 0.95
    temperature: float = 0.5

    def __post_init__(self) -> None:
        if self.window < 1:
            raise ValueError(f"HardNegativeConfig.window must be >= 1, got {self.window}")
        if not 0.0 < self.decay <= 1.0:
            raise ValueError(f"HardNegativeConfig.decay must be in (0, 1], got {self.decay}")
        if not self.temperature > 0.0:
            raise ValueError(f"HardNegativeConfig.temperature must be > 0, got {self.temperature}")


class HardNegativeSampler:
    """Success history of n clips and the drawing probabilities they give (see the module docstring)."""

    def __init__(self, n_clips: int, config: HardNegativeConfig | None = None) -> None:
        if n_clips < 1:
            raise ValueError("HardNegativeSampler needs at least one clip")
        self.config = config if config is not None else HardNegativeConfig()
        self.history: list[deque[float]] = [deque(maxlen=self.config.window) for _ in range(n_clips)]

    def record(self, clip: int, success: bool) -> None:
        """One try of `clip` ended (success: it reached its end without a balance failure)."""
        self.history[clip].append(1.0 if success else 0.0)

    def success(self) -> np.ndarray:
        """(n,) each clip's weighted success over its remembered tries (0 for a clip never tried)."""
        out = np.zeros(len(self.history))
        for i, h in enumerate(self.history):
            if h:
                w = self.config.decay ** np.arange(len(h) - 1, -1, -1)
                out[i] = float(np.dot(w, np.fromiter(h, float)) / w.sum())
        return out

    def probabilities(self) -> np.ndarray:
        """(n,) drawing probabilities, summing to 1."""
        logits = -self.success() / self.config.temperature
        p = np.exp(logits - logits.max())
        return p / p.sum()

    def state(self) -> list[list[float]]:
        """JSON-ready history (for a checkpoint)."""
        return [list(h) for h in self.history]

    def load_state(self, state: list[list[float]]) -> None:
        """Restore `state` (from a checkpoint of the same clips)."""
        if len(state) != len(self.history):
            raise ValueError(f"sampler state holds {len(state)} clips, this run has {len(self.history)}")
        for h, values in zip(self.history, state, strict=True):
            h.clear()
            h.extend(float(v) for v in values[-self.config.window:])
