"""2D keypoint sequences and their files (JSON and npz).

Keypoints JSON::

    {"format": "coco17" | "body25" | "blazepose33" | "h36m17" | "ep12",
     "fps": 30.0, "width": W, "height": H,
     "keypoints": [[[x, y, c], ... K points], ... T frames]}

``x, y`` are pixels (origin top-left, y down), ``c`` a confidence in [0, 1]. A missing point is
``null`` or has c = 0 (c < 0.1 counts as missing); a whole missing frame may be ``null`` or ``[]``.
Optional fields: ``"frame_times"`` (T seconds), ``"meta"`` (free-form object).
The npz variant holds ``keypoints`` (T, K, 3) with NaN x, y for missing points, ``format``, ``fps``,
``width``, ``height``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from embodied_pose.body.keypoints import FORMAT_SIZES, canonical_format, keypoints_present, to_ep12


class KeypointFileError(ValueError):
    """A keypoint file or array is malformed; the message names the file, field and frame."""


@dataclass(frozen=True, eq=False)
class KeypointSequence:
    """keypoints (T, K, 3) = (x, y, confidence) in `format`; NaN x, y where missing.
    `empty_frames` lists frames that were missing entirely in the source file."""

    keypoints: np.ndarray
    format: str
    fps: float
    width: int
    height: int
    meta: dict = field(default_factory=dict)
    empty_frames: tuple[int, ...] = ()
    #: (frame, point) of the points whose pixels were NaN or infinite although their confidence was not 0 (set
    #: when read: they are missing now, and a command says so)
    non_finite_points: tuple[tuple[int, int], ...] = field(default=(), init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        fmt = canonical_format(self.format)
        object.__setattr__(self, "format", fmt)
        kp = np.array(self.keypoints, dtype=float)
        n = FORMAT_SIZES[fmt]
        if kp.ndim != 3 or kp.shape[1:] != (n, 3):
            raise KeypointFileError(f"keypoints of format {fmt} must be (T, {n}, 3), got shape {kp.shape}")
        conf = kp[..., 2]
        xy = kp[..., :2]
        garbage = ~np.all(np.isfinite(xy), axis=-1) & (np.isinf(xy).any(axis=-1) | (np.isfinite(conf) & (conf > 0)))
        object.__setattr__(self, "non_finite_points", tuple((int(t), int(k)) for t, k in np.argwhere(garbage)))
        conf[~np.isfinite(conf)] = 0.0
        if np.any(conf < 0) or np.any(conf > 1):
            t, k = np.argwhere((conf < 0) | (conf > 1))[0]
            raise KeypointFileError(f"confidence must lie in [0, 1]: frame {t}, keypoint {k} has {conf[t, k]}")
        missing = ~np.all(np.isfinite(kp[..., :2]), axis=-1)
        kp[missing, :2] = np.nan
        kp[missing, 2] = 0.0
        object.__setattr__(self, "keypoints", kp)
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise KeypointFileError(f"fps must be positive, got {self.fps}")
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise KeypointFileError(f"image size must be positive, got {self.width} x {self.height}")
        object.__setattr__(self, "fps", float(self.fps))
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))

    def __len__(self) -> int:
        return len(self.keypoints)

    def ep12(self) -> np.ndarray:
        """The 12 observation keypoints. -> (T, 12, 3), NaN x, y and c = 0 where missing"""
        return to_ep12(self.keypoints, self.format)

    def visible(self) -> np.ndarray:
        """Mask of present points (finite and confidence >= 0.1). -> (T, K) bool"""
        return keypoints_present(self.keypoints)


def _json_number(value: float) -> float | None:
    return None if not math.isfinite(value) else float(value)


def save_keypoints(seq: KeypointSequence, path: str | Path) -> None:
    """Write a keypoint sequence as JSON (.json) or npz (.npz); see the module docstring."""
    from embodied_pose.atomic_io import write_npz_atomic, write_text_atomic

    path = Path(path)
    if path.suffix == ".npz":
        write_npz_atomic(path, {"keypoints": seq.keypoints, "format": np.array(seq.format), "fps": np.array(seq.fps),
                                "width": np.array(seq.width), "height": np.array(seq.height)})
        return
    frames = []
    for frame in seq.keypoints:
        pts = []
        for x, y, c in frame:
            pts.append(None if not (math.isfinite(x) and math.isfinite(y)) else [float(x), float(y), float(c)])
        frames.append(pts)
    doc = {"format": seq.format, "fps": seq.fps, "width": seq.width, "height": seq.height, "keypoints": frames}
    if seq.meta:
        doc["meta"] = seq.meta
    write_text_atomic(path, json.dumps(doc, allow_nan=False))


def _frame_array(frame: object, t: int, n: int, src: str) -> np.ndarray | None:
    """One JSON frame -> (n, 3) or None for an empty frame."""
    if frame is None or (isinstance(frame, list) and len(frame) == 0):
        return None
    if not isinstance(frame, list):
        raise KeypointFileError(
            f"{src}: field 'keypoints', frame {t}: expected a list of points, got {type(frame).__name__}"
        )
    if len(frame) != n:
        raise KeypointFileError(f"{src}: field 'keypoints', frame {t}: expected {n} points, got {len(frame)}")
    out = np.full((n, 3), np.nan)
    out[:, 2] = 0.0
    for k, pt in enumerate(frame):
        if pt is None:
            continue
        if not isinstance(pt, list | tuple) or len(pt) not in (2, 3):
            raise KeypointFileError(f"{src}: field 'keypoints', frame {t}, point {k}: expected [x, y, c], got {pt!r}")
        vals = [np.nan if v is None else v for v in pt]
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
            raise KeypointFileError(f"{src}: field 'keypoints', frame {t}, point {k}: non-numeric value in {pt!r}")
        out[k, : len(vals)] = vals
        if len(vals) == 2:
            out[k, 2] = 1.0
    return out


def load_keypoints(path: str | Path) -> KeypointSequence:
    """Read a keypoint JSON or npz file. Raises KeypointFileError naming the file, field and frame."""
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise KeypointFileError(f"{src}: no such keypoint file")
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as data:
                fields = {k: data[k] for k in data.files}
        except Exception as exc:
            reason = "it holds pickled objects" if "allow_pickle" in str(exc) else str(exc)
            raise KeypointFileError(f"{src}: not a readable npz file ({reason})") from exc
        for key in ("keypoints", "format", "fps", "width", "height"):
            if key not in fields:
                raise KeypointFileError(f"{src}: field {key!r} is missing")
        for key in ("format", "fps", "width", "height"):
            if fields[key].ndim != 0:
                raise KeypointFileError(f"{src}: field {key!r} must be a single value, got shape {fields[key].shape}")
        if fields["keypoints"].dtype.kind not in "iuf":
            raise KeypointFileError(f"{src}: field 'keypoints' must be numbers, got dtype {fields['keypoints'].dtype}")
        try:
            return KeypointSequence(fields["keypoints"], str(fields["format"]), float(fields["fps"]),
                                    int(fields["width"]), int(fields["height"]))
        except (TypeError, ValueError) as exc:
            raise KeypointFileError(f"{src}: {exc}") from exc
    try:
        doc = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise KeypointFileError(f"{src}: not a JSON keypoint file ({exc})") from exc
    if not isinstance(doc, dict):
        raise KeypointFileError(f"{src}: expected a JSON object with 'format', 'fps', 'width', 'height', 'keypoints'")
    for key in ("format", "fps", "width", "height", "keypoints"):
        if key not in doc:
            raise KeypointFileError(f"{src}: field {key!r} is missing")
    try:
        fmt = canonical_format(str(doc["format"]))
    except ValueError as exc:
        raise KeypointFileError(f"{src}: field 'format': {exc}") from exc
    for key in ("fps", "width", "height"):
        if not isinstance(doc[key], int | float) or isinstance(doc[key], bool):
            raise KeypointFileError(f"{src}: field {key!r} must be a number, got {doc[key]!r}")
    frames = doc["keypoints"]
    if not isinstance(frames, list):
        raise KeypointFileError(f"{src}: field 'keypoints' must be a list of frames")
    n = FORMAT_SIZES[fmt]
    arr = np.full((len(frames), n, 3), np.nan)
    arr[..., 2] = 0.0
    empty = []
    for t, frame in enumerate(frames):
        got = _frame_array(frame, t, n, src)
        if got is None:
            empty.append(t)
        else:
            arr[t] = got
    meta = doc.get("meta") or {}
    if not isinstance(meta, dict):
        raise KeypointFileError(f"{src}: field 'meta' must be an object, got {type(meta).__name__}")
    try:
        return KeypointSequence(arr, fmt, float(doc["fps"]), int(doc["width"]), int(doc["height"]),
                                meta=dict(meta), empty_frames=tuple(empty))
    except ValueError as exc:
        raise KeypointFileError(f"{src}: {exc}") from exc
