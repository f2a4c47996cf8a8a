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

from embodied_pose.body.keypoints import KEYPOINT_NAMES, MISSING_CONFIDENCE, keypoints_present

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
        self._history: deque[np.ndarray] = deque(maxlen=2 * self.frames + 2)  # newest last

    def reset(self) -> None:
        """Forget the history (a new sequence)."""
        self._history.clear()

    def update(self, keypoints: np.ndarray) -> np.ndarray:
        """Take frame t's keypoints (12, 3) = (x, y, confidence). -> (2,) float for (R_ankle, L_ankle):
        1.0 still (standing), 0.0 moving, NaN unknown.

        An ankle is measured between its latest sighting (this frame or the one before: a detection
        dropped for one frame is bridged) and the latest one at least `frames` before that (at most 2
        `frames`), per frame of the gap; unknown when either is missing, or no frame of the history
        shows the neck and both ankles (the body length)."""
        kp = np.asarray(keypoints, dtype=float)
        if kp.shape != (12, 3):
            raise ValueError(f"ContactCue: keypoints must be (12, 3), got {kp.shape}")
        self._history.append(kp.copy())
        out = np.full(2, np.nan)
        frames = list(reversed(self._history))  # frames[age]
        length = next((n for n in map(self._body_length, frames) if n > 0), 0.0)
        if not length > 0:
            return out
        limit = self.config.still_speed * length / self.fps  # px per frame
        for side, i in enumerate(ANKLE_KEYPOINTS):
            new = next((age for age in range(min(2, len(frames))) if self._seen(frames[age], i)), None)
            if new is None:
                continue
            old = next((age for age in range(new + self.frames, min(new + 2 * self.frames + 1, len(frames)))
                        if self._seen(frames[age], i)), None)
            if old is None:
                continue
            speed = np.linalg.norm(frames[new][i, :2] - frames[old][i, :2]) / (old - new)
            out[side] = float(speed < limit)
        return out

    def _body_length(self, frame: np.ndarray) -> float:
        """Image distance (px) from the neck to the mid-ankle, 0 when one of them is missing."""
        if not (self._seen(frame, NECK_KEYPOINT) and all(self._seen(frame, i) for i in ANKLE_KEYPOINTS)):
            return 0.0
        mid_ankle = 0.5 * (frame[ANKLE_KEYPOINTS[0], :2] + frame[ANKLE_KEYPOINTS[1], :2])
        return float(np.linalg.norm(frame[NECK_KEYPOINT, :2] - mid_ankle))

    def _seen(self, frame: np.ndarray, i: int) -> bool:
        return bool(keypoints_present(frame[i], self.config.min_confidence))
