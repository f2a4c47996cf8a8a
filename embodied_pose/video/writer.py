"""H.264 mp4 output that browsers play: RGB uint8 frames in, one ``.mp4`` file out.

`Mp4Writer` streams frames to ffmpeg (the binary shipped with imageio-ffmpeg) through
``imageio_ffmpeg.write_frames``: codec libx264, pixel format yuv420p (the only one every browser
decodes), ``-movflags +faststart`` (the index at the front, so a browser starts playing before the
whole file has arrived). yuv420p needs an even width and height: a frame with an odd size is padded
by one row and/or column that repeats its last row/column (the first frame fixes the size; every
later frame must have the same one). Frames are never rescaled.

ffmpeg writes to a temporary name in the target's folder (``.NAME.XXXX.part.mp4``); closing the writer
finalises that file and renames it to ``path``, so a reader sees a whole video or none. Leaving the ``with``
block on an exception (an interrupt included) removes the temporary file: an earlier video at ``path`` stays
as it was. Closing a writer that received no frame raises `VideoWriteError` (an mp4 without frames cannot
exist).
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

#: File suffixes accepted for the output (all are MP4 containers).
MP4_SUFFIXES = (".mp4", ".m4v")


class VideoWriteError(ValueError):
    """The output cannot be written or a frame is unusable; the message names the file and the frame."""


def even_frame(frame: np.ndarray) -> np.ndarray:
    """The frame padded to an even width and height by repeating its last row/column.

    frame: (H, W, 3) -> (H + H % 2, W + W % 2, 3), the same array when both are already even.
    """
    h, w = frame.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return frame
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


class Mp4Writer:
    """Write RGB uint8 frames to an H.264 (yuv420p) mp4.

    path: the ``.mp4`` (or ``.m4v``) file; its folder is created. fps: frames per second (> 0).
    crf: x264 constant rate factor (0 lossless .. 51 worst; 18-23 looks clean for drawings).
    preset: x264 speed preset ("ultrafast" ... "veryslow").

    Use as a context manager::

        with Mp4Writer("out.mp4", fps=30) as writer:
            for frame in frames:  # (H, W, 3) uint8 RGB, all the same size
                writer.write(frame)

    Attributes after writing: ``frames_written``, ``frame_size`` ((width, height) of the input frames)
    and ``video_size`` ((width, height) in the file, even).
    """

    def __init__(self, path: str | Path, fps: float, *, crf: int = 20, preset: str = "veryfast") -> None:
        self.path = Path(path)
        if self.path.suffix.lower() not in MP4_SUFFIXES:
            raise VideoWriteError(f"{self.path}: the output must be an .mp4 file, got suffix {self.path.suffix!r}")
        try:
            fps_value = float(fps)
        except (TypeError, ValueError):
            raise VideoWriteError(f"{self.path}: fps must be a number, got {fps!r}") from None
        if not (math.isfinite(fps_value) and fps_value > 0):
            raise VideoWriteError(f"{self.path}: fps must be positive and finite, got {fps!r}")
        if isinstance(crf, bool) or not isinstance(crf, int | np.integer) or not 0 <= crf <= 51:
            raise VideoWriteError(f"{self.path}: crf must be an integer in [0, 51], got {crf!r}")
        self.fps = fps_value
        self.crf = int(crf)
        self.preset = str(preset)
        self.frames_written = 0
        self.frame_size: tuple[int, int] | None = None
        self.video_size: tuple[int, int] | None = None
        self._gen: Any = None
        self._closed = False
        self._tmp: Path | None = None

    # ------------------------------------------------------------------ context manager
    def __enter__(self) -> Mp4Writer:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is None:
            self.close()
        else:  # whole or not at all: drop what was written, and let the original exception through
            self._finish(raise_errors=False)
            self._discard()

    # ------------------------------------------------------------------ writing
    def _check_frame(self, frame: Any) -> np.ndarray:
        index = self.frames_written
        arr = np.asarray(frame)
        if arr.dtype != np.uint8:
            raise VideoWriteError(f"{self.path}: frame {index}: expected dtype uint8 (RGB 0-255), got {arr.dtype}")
        if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] == 0 or arr.shape[1] == 0:
            raise VideoWriteError(f"{self.path}: frame {index}: expected shape (H, W, 3) RGB, got {arr.shape}")
        size = (int(arr.shape[1]), int(arr.shape[0]))
        if self.frame_size is not None and size != self.frame_size:
            raise VideoWriteError(
                f"{self.path}: frame {index}: size {size[0]}x{size[1]} differs from the first frame's "
                f"{self.frame_size[0]}x{self.frame_size[1]}"
            )
        return arr

    def _start(self, size: tuple[int, int]) -> None:
        import imageio_ffmpeg

        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise VideoWriteError(f"{self.path}: cannot create the output folder ({exc})") from None
        self.frame_size = size
        self.video_size = (size[0] + size[0] % 2, size[1] + size[1] % 2)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=f".part{self.path.suffix}",
                                   dir=self.path.parent)
        os.close(fd)
        self._tmp = Path(tmp)
        self._gen = imageio_ffmpeg.write_frames(
            str(self._tmp), self.video_size, fps=self.fps, codec="libx264", pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p", quality=None, macro_block_size=2, ffmpeg_log_level="error",
            output_params=["-crf", str(self.crf), "-preset", self.preset, "-movflags", "+faststart"],
        )
        try:
            self._gen.send(None)  # starts ffmpeg
        except Exception as exc:
            self._gen = None
            self._discard()
            raise VideoWriteError(f"{self.path}: cannot start ffmpeg ({exc})") from None

    def write(self, frame: np.ndarray) -> None:
        """Append one frame. frame: (H, W, 3) uint8 RGB, the same size as the first frame."""
        if self._closed:
            raise VideoWriteError(f"{self.path}: frame {self.frames_written}: the writer is already closed")
        arr = self._check_frame(frame)
        if self._gen is None:
            self._start((int(arr.shape[1]), int(arr.shape[0])))
        data = np.ascontiguousarray(even_frame(arr))
        try:
            self._gen.send(data)
        except Exception as exc:
            index = self.frames_written
            self._finish(raise_errors=False)
            self._discard()
            raise VideoWriteError(f"{self.path}: frame {index}: ffmpeg failed ({str(exc).strip()[:500]})") from None
        self.frames_written += 1

    def _finish(self, *, raise_errors: bool) -> None:
        self._closed = True
        gen, self._gen = self._gen, None
        if gen is None:
            return
        try:
            gen.close()
        except Exception as exc:
            if raise_errors:
                raise VideoWriteError(f"{self.path}: ffmpeg failed to finish the file ({exc})") from None

    def _discard(self) -> None:
        """Remove the temporary file (nothing reaches `path`)."""
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)
            self._tmp = None

    def close(self) -> None:
        """Finalise the file and move it to `path`. Raises VideoWriteError when no frame was written
        (idempotent otherwise)."""
        if self._closed:
            return
        if self._gen is None:
            self._closed = True
            raise VideoWriteError(f"{self.path}: no frames were written, so no video was created")
        try:
            self._finish(raise_errors=True)
        except BaseException:
            self._discard()
            raise
        assert self._tmp is not None
        from embodied_pose.atomic_io import new_file_mode

        os.chmod(self._tmp, new_file_mode())  # mkstemp made it 0600
        os.replace(self._tmp, self.path)
        self._tmp = None
