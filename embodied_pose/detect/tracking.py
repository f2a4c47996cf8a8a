"""Choosing one person in a video and following that person from frame to frame.

mediapipe's legacy pose graph follows one person: the one its detector scores highest on the frame where
it (re)starts, which need not be the largest, and whoever it finds anywhere in the image after it lost
that person (on the Sports2D demo it follows the person on the building, loses them in their flip and
goes on with the walker). `PersonTracker` makes the choice explicit and keeps it:

* **choose** (until somebody is chosen): find people (run the single-image detector, paint the person
  found black, run it again, up to `max_people`; on the whole frame and on square tiles as high as the
  image, then on smaller tiles when that shows nobody, for small people) and keep one: by default the
  most prominent = the largest (`body_length`, which does not depend on what the arms do) among the
  well-seen ones; with ``person=(x, y)`` the one nearest that pixel (looked for in windows around it; the
  point must lie within `point_radius` box sizes of the person's landmark box). While nobody qualifies,
  the frame has no detection and the search is repeated every `search_interval` seconds;
* **follow**: run the video-mode detector on a square window around the person (centred near the last
  mid-hip, `enlarge` times the body's extent around it, clamped to the image) and map its landmarks back
  to full-frame pixels. A result that moved further than the person can move in a frame, or changed size
  by more than `max_size_change`, is someone else: rejected, the person is lost;
* **re-acquire** when lost: look for people near where the person should be (the last mid-hip moved on at
  the tracked velocity, for at most a second; the radius grows with the time lost at `max_speed` body
  lengths per second, at most `max_reacquire` body lengths) and of a similar size, so the track does not
  jump to someone elsewhere in the image (the same test gates every followed frame); until then the
  frames have no detection. A person who leaves the image and comes back far away is not re-acquired.

Landmarks are (33, 3) arrays of BlazePose points: x, y in full-frame pixels and visibility in [0, 1].
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np

Window = tuple[int, int, int, int]  # x0, y0, x1, y1 in pixels, half-open

_L_HIP, _R_HIP = 23, 24
#: the 12 body points (shoulders, elbows, wrists, hips, knees, ankles) whose visibility says how well a person is seen
BODY_POINTS: tuple[int, ...] = (11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28)
#: shoulder-hip-knee-ankle chains, left and right
_LEG_CHAINS: tuple[tuple[int, ...], ...] = ((11, 23, 25, 27), (12, 24, 26, 28))


class LandmarkDetector(Protocol):
    """One person's BlazePose landmarks in (a window of) an RGB frame, or None when nobody is found."""

    def __call__(self, image: np.ndarray, window: Window | None = None) -> np.ndarray | None:
        """image (H, W, 3) RGB uint8, window in its pixels (None = all). -> (33, 3) x, y in pixels of
        `image`, visibility; or None"""
        ...

    def reset(self) -> None:
        """Forget the person followed so far (video mode)."""
        ...


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in pixels."""

    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def center(self) -> np.ndarray:
        """-> (2,) x, y"""
        return np.array([(self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2])

    @property
    def size(self) -> float:
        """The longer side."""
        return max(self.x1 - self.x0, self.y1 - self.y0)

    def distance_to(self, point: np.ndarray) -> float:
        """Distance from a pixel (2,) to the box; 0 inside."""
        dx = max(self.x0 - point[0], 0.0, point[0] - self.x1)
        dy = max(self.y0 - point[1], 0.0, point[1] - self.y1)
        return float(np.hypot(dx, dy))


def _seen(landmarks: np.ndarray, min_visibility: float) -> np.ndarray:
    """Mask of landmarks with visibility >= min_visibility; all of them when fewer than 4 are. -> (33,) bool"""
    visible = landmarks[:, 2] >= min_visibility
    return visible if np.count_nonzero(visible) >= 4 else np.ones(len(landmarks), dtype=bool)


def landmark_box(landmarks: np.ndarray, min_visibility: float = 0.3) -> Box:
    """Box around the landmarks with visibility >= min_visibility (all of them when fewer than 4 are).
    landmarks (33, 3). -> Box"""
    xy = landmarks[_seen(landmarks, min_visibility), :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    return Box(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def mid_hip(landmarks: np.ndarray) -> np.ndarray:
    """Mean of the two hips. landmarks (33, 3). -> (2,) pixels"""
    return landmarks[[_L_HIP, _R_HIP], :2].mean(axis=0)


def hip_radius(landmarks: np.ndarray, min_visibility: float = 0.3) -> float:
    """Largest |dx| or |dy| from the mid-hip to a landmark with visibility >= min_visibility (all of them
    when fewer than 4 are). landmarks (33, 3). -> pixels"""
    xy = landmarks[_seen(landmarks, min_visibility), :2]
    return float(np.max(np.abs(xy - mid_hip(landmarks))))


def body_length(landmarks: np.ndarray) -> float:
    """Length of the body in pixels, whatever the arms do and however the joints bend: the shoulder-hip-
    knee-ankle polyline, mean of the left and right sides (about 0.75 of the standing height).
    landmarks (33, 3). -> float"""
    lengths = [np.sum(np.linalg.norm(np.diff(landmarks[list(c), :2], axis=0), axis=1)) for c in _LEG_CHAINS]
    return float(np.mean(lengths))


def visibility(landmarks: np.ndarray) -> float:
    """Mean visibility of the 12 body points. landmarks (33, 3). -> float in [0, 1]"""
    return float(np.mean(landmarks[list(BODY_POINTS), 2]))


def most_prominent(people: list[np.ndarray], min_visibility: float = 0.5) -> np.ndarray | None:
    """The largest person (`body_length`) among those whose body is well seen (`visibility` >=
    min_visibility; among all when nobody is). people: list of (33, 3). -> (33, 3), None for no people"""
    if not people:
        return None
    seen = [p for p in people if visibility(p) >= min_visibility] or people
    return max(seen, key=body_length)


def nearest_to_point(people: list[np.ndarray], point: np.ndarray, radius: float = 0.5) -> np.ndarray | None:
    """The person whose landmark box is nearest the pixel `point` (2,) (0 inside; ties: the nearest mid-hip),
    among those whose box is within `radius` box sizes of it. -> (33, 3) or None when nobody is near"""
    near = [p for p in people if landmark_box(p).distance_to(point) <= radius * landmark_box(p).size]
    if not near:
        return None
    return min(near, key=lambda p: (landmark_box(p).distance_to(point), float(np.linalg.norm(mid_hip(p) - point))))


def square_window(center: np.ndarray, side: float, width: int, height: int) -> Window:
    """Square of `side` pixels centred on `center` (2,), moved inside the image where it fits, else cut
    to it. -> (x0, y0, x1, y1) integers, half-open, non-empty"""
    side_x, side_y = min(side, width), min(side, height)
    x0 = float(np.clip(center[0] - side_x / 2, 0, width - side_x))
    y0 = float(np.clip(center[1] - side_y / 2, 0, height - side_y))
    ix0, iy0 = int(np.floor(x0)), int(np.floor(y0))
    ix1, iy1 = min(width, int(np.ceil(x0 + side_x))), min(height, int(np.ceil(y0 + side_y)))
    return ix0, iy0, max(ix1, ix0 + 1), max(iy1, iy0 + 1)


def tiles(width: int, height: int, side: int, overlap: float = 0.25) -> list[Window]:
    """Square windows of `side` pixels covering the image, neighbours overlapping by `overlap` of a side.
    -> list of (x0, y0, x1, y1)"""
    side = int(min(side, width, height))
    stride = max(1, int(side * (1 - overlap)))

    def starts(extent: int) -> list[int]:
        n = max(1, int(np.ceil((extent - side) / stride)) + 1)
        return sorted({min(k * stride, extent - side) for k in range(n)})

    return [(x, y, x + side, y + side) for y in starts(height) for x in starts(width)]


def find_people(detector: LandmarkDetector, image: np.ndarray, window: Window | None = None,
                max_people: int = 3) -> list[np.ndarray]:
    """Up to `max_people` people in a window of the image: detect one, paint a box around them black,
    detect again. detector: single-image mode. image (H, W, 3). -> list of (33, 3) full-frame landmarks"""
    h, w = image.shape[:2]
    x0, y0, x1, y1 = window if window is not None else (0, 0, w, h)
    crop = np.array(image[y0:y1, x0:x1])
    offset = np.array([x0, y0, 0.0])
    people: list[np.ndarray] = []
    for _ in range(max_people):
        found = detector(crop)
        if found is None:
            break
        if any(landmark_box(p - offset, 0.0).distance_to(mid_hip(found)) == 0.0 for p in people):
            break  # the same person again: the paint did not cover them
        people.append(found + offset)
        box = landmark_box(found, min_visibility=0.0)
        pad = 0.1 * box.size
        bx0, by0 = max(int(box.x0 - pad), 0), max(int(box.y0 - pad), 0)
        bx1, by1 = min(int(np.ceil(box.x1 + pad)), crop.shape[1]), min(int(np.ceil(box.y1 + pad)), crop.shape[0])
        if bx1 <= bx0 or by1 <= by0:
            break
        crop[by0:by1, bx0:bx1] = 0
    return people


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of `PersonTracker`. Distances are in body lengths (`body_length`) unless said otherwise."""

    enlarge: float = 1.3  # follow window side / (2 * the body's extent around the mid-hip)
    follow_gain: float = 0.5  # the window centre moves this fraction of the way to the mid-hip each frame
    shrink: float = 0.7  # the window shrinks when the body needs less than this fraction of it
    min_window: int = 96  # smallest follow window side, pixels
    max_people: int = 3  # people looked for in one window when choosing
    tile_fraction: float = 0.5  # tiles for small people: side = this fraction of the shorter image side
    max_speed: float = 2.0  # body lengths per second the person may move (per-frame gate, re-acquire radius)
    step_slack: float = 0.15  # allowance for detector noise in the per-frame gate
    max_size_change: float = 1.5  # largest body-length ratio to the last frame the person was seen
    max_reacquire: float = 1.5  # largest re-acquire radius
    point_radius: float = 0.5  # person=(x, y): the point at most this many box sizes outside the box
    velocity_gain: float = 0.3  # smoothing of the mid-hip velocity used to predict where a lost person is
    search_interval: float = 0.1  # seconds between searches while nobody is followed (the first at once)

    def as_dict(self) -> dict:
        """-> plain dict of the settings"""
        return asdict(self)


class PersonTracker:
    """Follows one person through a video, frame by frame (see the module docstring).

    follow: video-mode detector (keeps its own state between calls); find: single-image detector.
    width, height: image size; fps: frame rate (speeds are per second). person: (x, y) pixel near the
    person to follow, on the first frame (None: the most prominent person).
    Call it once per frame, in order: tracker(image (H, W, 3)) -> (33, 3) landmarks, or None.
    Counters: `acquired` (choices and re-acquisitions), `rejected` (follow results taken for someone else);
    `acquired_at`: the frames of those choices and re-acquisitions (a re-acquisition may be another person).
    """

    def __init__(self, follow: LandmarkDetector, find: LandmarkDetector, width: int, height: int, fps: float,
                 person: tuple[float, float] | None = None, config: TrackerConfig | None = None) -> None:
        self.follow, self.find = follow, find
        self.width, self.height, self.fps = int(width), int(height), float(fps)
        self.person = None if person is None else np.array(person, dtype=float)
        self.config = config or TrackerConfig()
        self.last: np.ndarray | None = None  # landmarks on the last frame the person was seen
        self.tracking = False  # the follow detector is on the person
        self.lost_frames = 0  # frames since the person was last seen (or since the start)
        self.acquired = 0
        self.acquired_at: list[int] = []
        self.frame = 0  # frames seen so far
        self.rejected = 0
        self.velocity = np.zeros(2)  # mid-hip pixels per frame, smoothed over the frames followed
        self.window: Window | None = None  # the follow window of the last frame
        self._side: float | None = None  # its side and centre before clamping to the image
        self._center: np.ndarray | None = None

    # --- choosing ---------------------------------------------------------------------------------------
    def _choose_first(self, image: np.ndarray) -> np.ndarray | None:
        cfg = self.config
        short = min(self.width, self.height)
        if self.person is None:
            people = find_people(self.find, image, None, cfg.max_people)
            if self.width != self.height:  # square tiles: the detector sees people larger than on the whole frame
                for tile in tiles(self.width, self.height, short):
                    people += find_people(self.find, image, tile, cfg.max_people)
            if not people:  # small people only: look closer
                for tile in tiles(self.width, self.height, int(cfg.tile_fraction * short)):
                    people += find_people(self.find, image, tile, cfg.max_people)
            return most_prominent(people)
        people = []
        for side in (0.25 * short, 0.5 * short, short, None):
            window = None if side is None else square_window(self.person, side, self.width, self.height)
            people += find_people(self.find, image, window, cfg.max_people)
            chosen = nearest_to_point(people, self.person, cfg.point_radius)
            if chosen is not None:
                return chosen
        return None

    def _frames_since_seen(self) -> int:
        return self.lost_frames + 1

    def _predicted_hip(self) -> np.ndarray:
        """Where the mid-hip should be now: the last one moved on at the tracked velocity (for at most one
        second). -> (2,) pixels"""
        assert self.last is not None
        steps = min(self._frames_since_seen(), max(1, round(self.fps)))
        return mid_hip(self.last) + self.velocity * steps

    def _radius(self) -> float:
        """How far (pixels) the mid-hip may be from `_predicted_hip` now."""
        assert self.last is not None
        cfg = self.config
        steps = cfg.step_slack + cfg.max_speed * self._frames_since_seen() / self.fps
        return body_length(self.last) * min(cfg.max_reacquire, steps)

    def _plausible(self, landmarks: np.ndarray) -> bool:
        """The mid-hip within `_radius` of `_predicted_hip` and the body length within `max_size_change` of
        the last one."""
        assert self.last is not None
        ratio = body_length(landmarks) / max(body_length(self.last), 1.0)
        near = np.linalg.norm(mid_hip(landmarks) - self._predicted_hip()) <= self._radius()
        return bool(near and 1.0 / self.config.max_size_change <= ratio <= self.config.max_size_change)

    def _reacquire(self, image: np.ndarray) -> np.ndarray | None:
        assert self.last is not None
        center = self._predicted_hip()
        side = 2 * (self._radius() + self.config.enlarge * hip_radius(self.last))
        window = square_window(center, side, self.width, self.height)
        good = [p for p in find_people(self.find, image, window, self.config.max_people) if self._plausible(p)]
        return min(good, key=lambda p: float(np.linalg.norm(mid_hip(p) - center))) if good else None

    # --- following --------------------------------------------------------------------------------------
    def _follow_window(self) -> Window:
        """Square window near the last mid-hip: its centre moves `follow_gain` of the way there each frame (the
        person then stays nearly still in the window, which suits mediapipe's frame-to-frame tracking), as
        long as the body stays inside; its side changes only when the body outgrows it or needs less than
        `shrink` of it."""
        assert self.last is not None
        cfg = self.config
        hip, extent = mid_hip(self.last), hip_radius(self.last)
        needed = max(2 * cfg.enlarge * extent, cfg.min_window)
        if self._side is None or needed > self._side or needed < cfg.shrink * self._side:
            self._side = needed
        center = hip
        if self._center is not None:
            moved = self._center + cfg.follow_gain * (hip - self._center)
            if np.max(np.abs(moved - hip)) + extent <= self._side / 2:  # the body still fits
                center = moved
        self._center = center
        self.window = square_window(center, self._side, self.width, self.height)
        return self.window

    def _restart_follow(self) -> None:
        self.window, self._side, self._center = None, None, None
        self.follow.reset()

    def _follow_step(self, image: np.ndarray) -> np.ndarray | None:
        found = self.follow(image, self._follow_window())
        if found is not None and not self._plausible(found):
            self.rejected += 1
            found = None
        if found is None:
            self.tracking = False
            self._restart_follow()
        return found

    def __call__(self, image: np.ndarray) -> np.ndarray | None:
        """One frame (H, W, 3) RGB uint8. -> (33, 3) landmarks of the followed person, or None"""
        self.frame += 1
        followed = self._follow_step(image) if self.tracking else None
        found = followed
        interval = max(1, round(self.config.search_interval * self.fps))
        if found is None and (self.lost_frames == 0 or self.lost_frames % interval == 0):
            found = self._choose_first(image) if self.last is None else self._reacquire(image)
            if found is not None:
                self.acquired += 1
                self.acquired_at.append(self.frame - 1)
                self.tracking = True
                self._restart_follow()
        if found is None:
            self.lost_frames += 1
            return None
        if followed is not None:  # seen on the previous frame too
            step = mid_hip(found) - mid_hip(self.last)
            self.velocity = self.velocity + self.config.velocity_gain * (step - self.velocity)
        self.last = found
        self.lost_frames = 0
        return found
