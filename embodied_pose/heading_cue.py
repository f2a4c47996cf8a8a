"""Model-based root-orientation cue: a walking person faces where they go.

One camera sees a torso's heading only up to a mirror ambiguity (turning the shoulders towards or away
from the camera by the same angle projects almost alike), so the MPG can settle on the wrong twin and
hold it. The direction of travel of the estimated root over the last `window_s` tells them apart: while
the body moves faster than `min_speed`, the cue asks the MPG to turn the root's heading towards the
travel direction, by at most `max_turn` per frame and with a weight that ramps up to `full_speed`. It
fills the MPG's slot for the learned root-orientation cue (the paper's TCN, a later issue).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from embodied_pose.body.rotations import axis_angle_to_matrix, elementary_rotation, heading_angle, matrix_to_axis_angle


@dataclass(frozen=True)
class HeadingCueConfig:
    """Numbers of the travel-direction cue (speeds in m/s, angles in rad)."""

    enabled: bool = True
    window_s: float = 0.5
    min_speed: float = 0.4
    full_speed: float = 0.8
    max_turn: float = 0.3


def travel_heading(root_xy: np.ndarray, fps: float, window_s: float) -> tuple[float, float]:
    """Direction and speed of travel over the last `window_s` seconds.

    root_xy (N, 2) root positions of the last frames (oldest first), fps frames per second.
    -> (heading rad about z, speed m/s); (nan, 0.0) with fewer than 2 positions
    """
    xy = np.asarray(root_xy, dtype=float)
    if len(xy) < 2:
        return float("nan"), 0.0
    n = min(len(xy) - 1, max(1, round(window_s * fps)))
    d = xy[-1] - xy[-1 - n]
    return float(np.arctan2(d[1], d[0])), float(np.linalg.norm(d) * fps / n)


def turned_towards(root_aa: np.ndarray, heading: float, max_turn: float) -> np.ndarray:
    """The root orientation turned about z towards `heading`, by at most max_turn.
    root_aa (3,) axis-angle -> (3,) axis-angle"""
    R = axis_angle_to_matrix(np.asarray(root_aa, dtype=float))
    current = float(heading_angle(R))
    turn = float(np.clip(np.angle(np.exp(1j * (heading - current))), -max_turn, max_turn))
    return matrix_to_axis_angle(elementary_rotation("z", turn) @ R)


class TravelHeadingCue:
    """Causal cue: `push(root_xy)` every frame, `cue(root_aa)` -> (cue (3,) axis-angle, weight in [0, 1])."""

    def __init__(self, fps: float, config: HeadingCueConfig | None = None) -> None:
        self.fps = float(fps)
        self.config = cfg = config or HeadingCueConfig()
        self._xy: deque[np.ndarray] = deque(maxlen=max(2, round(cfg.window_s * self.fps) + 1))

    def reset(self, root_xy: np.ndarray | None = None) -> None:
        """Forget the history (optionally start it at root_xy (2,))."""
        self._xy.clear()
        if root_xy is not None:
            self.push(root_xy)

    def push(self, root_xy: np.ndarray) -> None:
        """Record this frame's root position (2,) (x, y metres)."""
        self._xy.append(np.asarray(root_xy, dtype=float)[:2].copy())

    def observe(self, keypoints: np.ndarray) -> None:
        """(The learned cue's hook: this cue reads the root's travel, not the keypoints.)"""

    def cue(self, root_aa: np.ndarray) -> tuple[np.ndarray | None, float]:
        """root_aa (3,) current root axis-angle -> (cue (3,) or None, weight in [0, 1])"""
        cfg = self.config
        if not cfg.enabled:
            return None, 0.0
        heading, speed = travel_heading(np.array(self._xy), self.fps, cfg.window_s)
        weight = float(np.clip((speed - cfg.min_speed) / max(cfg.full_speed - cfg.min_speed, 1e-9), 0.0, 1.0))
        if weight <= 0.0:
            return None, 0.0
        return turned_towards(root_aa, heading, cfg.max_turn), weight
