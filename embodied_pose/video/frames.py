"""Video frames in: video files (mp4, avi, mov, mkv via OpenCV) and folders of images, as RGB uint8 arrays.

``open_frames(path)`` checks the input once (it opens, has frames, all images share one size) and returns a
`FrameSource`: the path, frame rate, image size and the number of frames. ``FrameSource.frames()`` yields
(H, W, 3) RGB uint8 frames and opens the file anew on every call, so a source can be iterated many times.
``FrameSource.clip(start, stop)`` is the same input limited to a range of frames (for tests and for a
part of a long video).

Frame count: a container's ``CAP_PROP_FRAME_COUNT`` is an estimate for some files (it can be off either
way). `open_frames` checks it by seeking to the last reported frame (it must decode, the next one must
not) and counts by decoding the whole file when the check fails. Frames are reached by decoding from
the start of the file (``grab``), never by seeking, so frame t is frame t for every backend.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

VIDEO_SUFFIXES: tuple[str, ...] = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm")
IMAGE_SUFFIXES: tuple[str, ...] = (".png", ".jpg", ".jpeg")
DEFAULT_IMAGE_FPS = 30.0


class VideoError(ValueError):
    """A video or image folder cannot be used; the message names the file (and the frame)."""


def _natural_key(path: Path) -> tuple:
    """Sort key that orders frame_2 before frame_10 (digit runs compare as numbers)."""
    return tuple(int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name.lower()))


def image_files(folder: Path) -> list[Path]:
    """The images of a folder (*.png, *.jpg, *.jpeg, any case), in natural name order. -> list of paths"""
    return sorted((p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
                  key=_natural_key)


def _png_size(head: bytes) -> tuple[int, int] | None:
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def _jpeg_size(path: Path) -> tuple[int, int] | None:
    """Width and height from a JPEG's start-of-frame marker, without decoding the image."""
    sof = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
    with path.open("rb") as f:
        if f.read(2) != b"\xff\xd8":
            return None
        while True:
            if f.read(1) != b"\xff":
                return None
            marker = f.read(1)
            while marker == b"\xff":  # fill bytes before a marker code
                marker = f.read(1)
            if not marker or marker[0] in (0xD9, 0xDA):  # end of file or image data before any frame header
                return None
            code = marker[0]
            if code == 0x01 or 0xD0 <= code <= 0xD7:  # markers without a length field
                continue
            length_bytes = f.read(2)
            if len(length_bytes) < 2:
                return None
            length = int.from_bytes(length_bytes, "big")
            if code in sof:
                data = f.read(5)
                if len(data) < 5:
                    return None
                return int.from_bytes(data[3:5], "big"), int.from_bytes(data[1:3], "big")
            f.seek(length - 2, 1)


def image_size(path: Path) -> tuple[int, int]:
    """(width, height) of a PNG or JPEG file, read from its header (decodes only when the header is unusual).
    Raises VideoError naming the file when it is not a readable image."""
    try:
        with path.open("rb") as f:
            head = f.read(32)
        size = _png_size(head) or (_jpeg_size(path) if head[:2] == b"\xff\xd8" else None)
    except OSError as exc:
        raise VideoError(f"{path}: cannot read image ({exc})") from exc
    if size is None or size[0] <= 0 or size[1] <= 0:
        img = cv2.imread(str(path), cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
        if img is None:
            raise VideoError(f"{path}: not a readable PNG or JPEG image")
        size = (img.shape[1], img.shape[0])
    return size


def _open_capture(path: Path) -> cv2.VideoCapture:
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        cap.release()
        raise VideoError(f"{path}: not a readable video file (OpenCV cannot open it)")
    return cap


def count_frames(path: Path) -> int:
    """Number of frames of a video file, by decoding every frame (slow but exact). -> int"""
    cap = _open_capture(path)
    n = 0
    try:
        while cap.grab():
            n += 1
    finally:
        cap.release()
    return n


def _reported_count_holds(path: Path, n: int) -> bool:
    """True when frame n - 1 decodes and frame n does not (the container's frame count is right)."""
    if n <= 0:
        return False
    cap = _open_capture(path)
    try:
        if not cap.set(cv2.CAP_PROP_POS_FRAMES, n - 1):
            return False
        if int(round(cap.get(cv2.CAP_PROP_POS_FRAMES))) != n - 1:
            return False
        ok, _ = cap.read()
        return bool(ok) and not cap.grab()
    finally:
        cap.release()


@dataclass(frozen=True)
class FrameSource:
    """A video file or an image folder, checked by `open_frames`.

    path: the file or folder; fps: frames per second; width, height: image size in pixels; n_frames: the
    number of frames of this source. offset: index in the file of this source's frame 0 (non-zero for a
    `clip`). frames() yields (height, width, 3) RGB uint8 arrays.
    """

    path: Path
    fps: float
    width: int
    height: int
    n_frames: int
    offset: int = 0

    @property
    def is_image_folder(self) -> bool:
        return self.path.is_dir()

    def __len__(self) -> int:
        return self.n_frames

    def clip(self, start: int = 0, stop: int | None = None) -> FrameSource:
        """The same input limited to frames [start, stop) of this source (Python slice rules, no negative
        step). -> FrameSource with n_frames = len(range(start, stop)) and offset moved by start"""
        begin, end, _ = slice(start, stop).indices(self.n_frames)
        end = max(begin, end)
        return FrameSource(self.path, self.fps, self.width, self.height, end - begin, self.offset + begin)

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[np.ndarray]:
        """Frames [start, stop) of this source (Python slice rules). -> iterator of (height, width, 3) RGB
        uint8. Opens the file anew on every call. Raises VideoError naming the file and frame when a frame
        that open_frames counted cannot be decoded, or an image has another size."""
        begin, end, _ = slice(start, stop).indices(self.n_frames)
        if end <= begin:
            return
        if self.is_image_folder:
            yield from self._image_frames(begin, end)
        else:
            yield from self._video_frames(begin, end)

    def _image_frames(self, begin: int, end: int) -> Iterator[np.ndarray]:
        files = image_files(self.path)
        if len(files) < self.offset + end:
            raise VideoError(f"{self.path}: the folder now holds {len(files)} images, expected at least "
                             f"{self.offset + end}")
        for t in range(begin, end):
            file = files[self.offset + t]
            img = cv2.imread(str(file), cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
            if img is None:
                raise VideoError(f"{file}: frame {t}: not a readable image")
            if img.shape[:2] != (self.height, self.width):
                raise VideoError(f"{file}: frame {t}: image is {img.shape[1]} x {img.shape[0]}, the folder's "
                                 f"frames are {self.width} x {self.height}")
            yield cv2.cvtColor(img, cv2.COLOR_BGR2RGB)

    def _video_frames(self, begin: int, end: int) -> Iterator[np.ndarray]:
        cap = _open_capture(self.path)
        try:
            for skipped in range(self.offset + begin):
                if not cap.grab():
                    raise VideoError(f"{self.path}: frame {skipped} of the file: cannot be decoded "
                                     f"(the file has fewer frames than the {self.offset + self.n_frames} counted)")
            for t in range(begin, end):
                ok, img = cap.read()
                if not ok or img is None:
                    raise VideoError(f"{self.path}: frame {t}: cannot be decoded (the file has fewer frames "
                                     f"than the {self.offset + self.n_frames} counted)")
                if img.shape[:2] != (self.height, self.width):
                    raise VideoError(f"{self.path}: frame {t}: frame is {img.shape[1]} x {img.shape[0]}, "
                                     f"expected {self.width} x {self.height}")
                yield cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
        finally:
            cap.release()


def _check_fps(fps: float | None, path: Path) -> None:
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise VideoError(f"{path}: fps must be a positive number, got {fps}")


def _open_folder(path: Path, fps: float | None) -> FrameSource:
    files = image_files(path)
    if not files:
        raise VideoError(f"{path}: no frames (the folder holds no *.png, *.jpg or *.jpeg image)")
    width, height = image_size(files[0])
    for file in files[1:]:
        size = image_size(file)
        if size != (width, height):
            raise VideoError(f"{file}: image is {size[0]} x {size[1]}, but {files[0].name} is {width} x {height}; "
                             "all images of a folder must have the same size")
    return FrameSource(path, float(fps if fps is not None else DEFAULT_IMAGE_FPS), width, height, len(files))


def _open_video(path: Path, fps: float | None) -> FrameSource:
    cap = _open_capture(path)
    try:
        file_fps = cap.get(cv2.CAP_PROP_FPS)
        reported = int(round(cap.get(cv2.CAP_PROP_FRAME_COUNT)))
        ok, first = cap.read()
    finally:
        cap.release()
    if not ok or first is None:
        raise VideoError(f"{path}: no frames (the video holds no decodable frame)")
    height, width = first.shape[:2]
    n = reported if _reported_count_holds(path, reported) else count_frames(path)
    if fps is None:
        if not (np.isfinite(file_fps) and file_fps > 0):
            raise VideoError(f"{path}: the file gives no frame rate ({file_fps}); pass fps")
        fps = file_fps
    return FrameSource(path, float(fps), int(width), int(height), n)


def open_frames(path: str | Path, fps: float | None = None) -> FrameSource:
    """Open a video file (mp4, avi, mov, mkv, m4v, webm) or a folder of images (*.png, *.jpg, *.jpeg, natural
    name order, all the same size).

    fps: overrides the file's frame rate; an image folder has 30 fps unless given. -> FrameSource.
    Raises VideoError naming the path: missing, unreadable or not a video, no frames, images of different
    sizes.
    """
    path = Path(path)
    _check_fps(fps, path)
    if not path.exists():
        raise VideoError(f"{path}: no such video file or image folder")
    if path.is_dir():
        return _open_folder(path, fps)
    if path.suffix.lower() in IMAGE_SUFFIXES:
        raise VideoError(f"{path}: a single image is not a video; put the frames in a folder and open the folder")
    try:
        return _open_video(path, fps)
    except cv2.error as exc:
        raise VideoError(f"{path}: not a readable video file ({exc})") from exc
