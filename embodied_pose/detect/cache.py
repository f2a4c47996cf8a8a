"""Detection cache: detect once per video and settings, read the keypoints JSON back afterwards.

The cache is an ordinary keypoints JSON (`embodied_pose.observe.keypoint_file`, format "blazepose33") whose
``meta.cache_identity`` says what it was made from:

* the input: file (or folder) name, size in bytes, SHA-256 of its first MiB (for an image folder: of the
  image names and sizes and the first MiB of the first image), the frame range, frame count, fps and image
  size; the modification time is not used, so a copied video keeps its cache;
* the detector: name, mediapipe version, all settings (`DetectorSettings.as_dict`) and the person point.

`load_or_detect` uses the cache when the identity matches exactly; a stale one (another identity), a
foreign one (no identity: some other keypoints file) or an unreadable one is ignored, detected anew and
overwritten, and says so: a warning on the ``embodied_pose.detect.cache`` logger and the returned
sequence's ``meta["cache"]`` (status "hit", "new" or "replaced", with the reason).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

from embodied_pose.detect.mediapipe_pose import DETECTOR_NAME, DetectorSettings, detect_keypoints, mediapipe_version
from embodied_pose.json_output import json_ready
from embodied_pose.observe.keypoint_file import KeypointFileError, KeypointSequence, load_keypoints, save_keypoints
from embodied_pose.video.frames import FrameSource, VideoError, image_files

LOG = logging.getLogger(__name__)
CACHE_KIND = "embodied-pose detection cache"
CACHE_VERSION = 1  # bump when the detection or tracking code changes what it returns
_HEAD_BYTES = 1 << 20


def _head(path: Path) -> bytes:
    with path.open("rb") as f:
        return f.read(_HEAD_BYTES)


def input_fingerprint(path: Path) -> dict:
    """Name, size and content hash of a video file or image folder. -> {"name", "bytes", "head_sha256"}.
    Raises VideoError naming the path when it cannot be read."""
    path = Path(path)
    digest = hashlib.sha256()
    try:
        if path.is_dir():
            files = image_files(path)
            size = 0
            for file in files:
                n = file.stat().st_size
                size += n
                digest.update(f"{file.name}\0{n}\0".encode())
            if files:
                digest.update(_head(files[0]))
        else:
            size = path.stat().st_size
            digest.update(_head(path))
    except OSError as exc:
        raise VideoError(f"{path}: cannot read it to check the detection cache ({exc})") from exc
    return {"name": path.name, "bytes": size, "head_sha256": digest.hexdigest()}


def cache_identity(source: FrameSource, settings: DetectorSettings,
                   person: tuple[float, float] | None) -> dict:
    """What a cached detection was made from (see the module docstring). -> JSON-ready dict"""
    return json_ready({
        "kind": CACHE_KIND,
        "version": CACHE_VERSION,
        "input": input_fingerprint(source.path),
        "source_frames": [source.offset, source.offset + source.n_frames],
        "n_frames": source.n_frames,
        "fps": source.fps,
        "width": source.width,
        "height": source.height,
        "detector": DETECTOR_NAME,
        "detector_version": mediapipe_version(),
        "settings": settings.as_dict(),
        "person": None if person is None else [float(person[0]), float(person[1])],
    })


def _differences(stored: object, wanted: dict) -> list[str]:
    """Top-level keys whose values differ (the whole identity when `stored` is not a dict)."""
    if not isinstance(stored, dict):
        return ["cache_identity"]
    keys = sorted(set(stored) | set(wanted))
    return [k for k in keys if json.dumps(stored.get(k), sort_keys=True) != json.dumps(wanted.get(k), sort_keys=True)]


def _with_meta(seq: KeypointSequence, **extra: object) -> KeypointSequence:
    return KeypointSequence(seq.keypoints, seq.format, seq.fps, seq.width, seq.height,
                            meta={**seq.meta, **extra}, empty_frames=seq.empty_frames)


def _check_cache(cache_path: Path, identity: dict) -> tuple[KeypointSequence | None, str]:
    """-> (the cached sequence or None, why not)"""
    if not cache_path.exists():
        return None, "no cache file"
    try:
        seq = load_keypoints(cache_path)
    except KeypointFileError as exc:
        return None, f"unreadable ({exc})"
    stored = seq.meta.get("cache_identity")
    if stored is None:
        return None, "not a detection cache (no meta.cache_identity)"
    changed = _differences(stored, identity)
    if changed:
        return None, "made from another input or settings (differs in: " + ", ".join(changed) + ")"
    if (len(seq), seq.format, seq.width, seq.height) != (identity["n_frames"], "blazepose33", identity["width"],
                                                         identity["height"]):
        return None, "its keypoints do not match the video (frames, format or image size)"
    return seq, ""


def load_or_detect(source: FrameSource, cache_path: str | Path, *, person: tuple[float, float] | None = None,
                   progress: bool = True, settings: DetectorSettings | None = None,
                   ) -> tuple[KeypointSequence, bool]:
    """Keypoints of `source` from the cache at `cache_path` (a .json file) when it was made from the same
    input, frames, detector settings and person; otherwise detect them (`detect_keypoints`) and write the
    cache, replacing a stale or foreign file (with a logged warning).

    -> (KeypointSequence "blazepose33" (T, 33, 3), True when it came from the cache). Its meta["cache"] =
    {"path", "status": "hit" | "new" | "replaced", "reason"}.
    """
    cache_path = Path(cache_path)
    if cache_path.suffix.lower() != ".json":
        raise ValueError(f"{cache_path}: the detection cache must be a .json keypoints file")
    settings = settings or DetectorSettings()
    identity = cache_identity(source, settings, person)
    cached, reason = _check_cache(cache_path, identity)
    if cached is not None:
        LOG.info("%s: detections read from the cache", cache_path)
        return _with_meta(cached, cache={"path": str(cache_path), "status": "hit", "reason": ""}), True
    status = "new" if not cache_path.exists() else "replaced"
    if status == "replaced":
        LOG.warning("%s: cache ignored, %s; detecting again and overwriting it", cache_path, reason)
    seq = detect_keypoints(source, person=person, progress=progress, settings=settings)
    seq = _with_meta(seq, cache_identity=identity)
    cache_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = cache_path.with_name(cache_path.stem + ".partial.json")
    save_keypoints(_with_meta(seq, **json_ready(seq.meta)), tmp)
    os.replace(tmp, cache_path)
    return _with_meta(seq, cache={"path": str(cache_path), "status": status, "reason": reason}), False
