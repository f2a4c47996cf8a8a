"""Which feet stand, from the 2D keypoints alone: a planted foot is still in the image.

One view cannot tell a swing foot lifted above the floor from one farther away on it (the camera looks
down on both), so a foot's height in the 3D estimate says little about whether it stands. Its image
does: with a static camera a standing ankle stays where it is in the image while a swinging one moves
at several metres per second. `ContactCue` keeps the last `window_s` seconds of ankle keypoints and
calls an ankle still when it moved less than `still_speed` body lengths per second over that window,
the body length being the image distance from the neck to the mid-ankle (so the figure does not depend
on the camera's distance or focal length).

Measured on the synthetic CMU walks (8 clips x 3 seeds, default corruption, 4 frames at 30 fps, 0.45
lengths/s): 94 % of standing frames (ankle slower than 0.3 m/s, on the floor) are still, 90 % of
swinging frames (faster than 1 m/s) are not. A 1-frame difference separates them far worse (noise of a
few pixels against an ankle image ~300 px below the neck).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from embodied_pose.body.keypoints import KEYPOINT_NAMES, MISSING_CONFIDENCE

#: the ankles and the neck in the 12 keypoints; ankles in the order of `ContactCue.update`'s result
ANKLE_KEYPOINTS = (KEYPOINT_NAMES.index("R_ankle"), KEYPOINT_NAMES.index("L_ankle"))
NECK_KEYPOINT = KEYPOINT_NAMES.index("neck")


@dataclass(frozen=True)
class ContactCueConfig:
    """window_s: how far back the ankle's image displacement is measured (s); still_speed: below this
    many body lengths (neck to mid-ankle in the image) per second an ankle is still."""

    enabled: bool = True
    window_s: float = 0.13
    still_speed: float = 0.45
    min_confidence: float = MISSING_CONFIDENCE


class ContactCue:
    """Causal: `reset()`, then `update(keypoints)` once per frame."""

    def __init__(self, fps: float, config: ContactCueConfig | None = None) -> None:
        self.config = cfg = config or ContactCueConfig()
        if not fps > 0:
            raise ValueError(f"ContactCue: fps must be positive, got {fps}")
        self.frames = max(1, round(cfg.window_s * fps))
        self.fps = float(fps)
        self._history: deque[np.ndarray] = deque(maxlen=self.frames + 1)

    def reset(self) -> None:
        """Forget the history (a new sequence)."""
        self._history.clear()

    def update(self, keypoints: np.ndarray) -> np.ndarray:
        """Take frame t's keypoints (12, 3) = (x, y, confidence). -> (2,) float for (R_ankle, L_ankle):
        1.0 still (standing), 0.0 moving, NaN unknown (too little history, or the ankle, the neck or
        both ankles missing at either end of the window)."""
        kp = np.asarray(keypoints, dtype=float)
        if kp.shape != (12, 3):
            raise ValueError(f"ContactCue: keypoints must be (12, 3), got {kp.shape}")
        self._history.append(kp.copy())
        out = np.full(2, np.nan)
        if len(self._history) <= self.frames:
            return out
        old, new = self._history[0], self._history[-1]
        if not (self._seen(new, NECK_KEYPOINT) and all(self._seen(new, i) for i in ANKLE_KEYPOINTS)):
            return out
        mid_ankle = 0.5 * (new[ANKLE_KEYPOINTS[0], :2] + new[ANKLE_KEYPOINTS[1], :2])
        length = float(np.linalg.norm(new[NECK_KEYPOINT, :2] - mid_ankle))
        if not length > 0:
            return out
        limit = self.config.still_speed * length * self.frames / self.fps  # px over the window
        for side, i in enumerate(ANKLE_KEYPOINTS):
            if self._seen(old, i):
                out[side] = float(np.linalg.norm(new[i, :2] - old[i, :2]) < limit)
        return out

    def _seen(self, frame: np.ndarray, i: int) -> bool:
        return bool(frame[i, 2] >= self.config.min_confidence and np.all(np.isfinite(frame[i])))
