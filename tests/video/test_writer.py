"""Mp4Writer: H.264 yuv420p mp4 that round-trips through OpenCV; odd sizes padded; clear errors."""

import subprocess

import imageio_ffmpeg
import numpy as np
import pytest

from embodied_pose.video.frames import open_frames
from embodied_pose.video.writer import Mp4Writer, VideoWriteError, even_frame


def _frames(n: int, width: int, height: int) -> list[np.ndarray]:
    """Frames whose grey level encodes their index, with a red square that moves right."""
    frames = []
    for i in range(n):
        f = np.full((height, width, 3), 20 + 15 * i, dtype=np.uint8)
        f[4:14, 2 + 3 * i:12 + 3 * i] = (230, 20, 20)
        frames.append(f)
    return frames


def _read_back(path) -> tuple[list[np.ndarray], float]:
    video = open_frames(path)  # the project's own reader (OpenCV underneath)
    return list(video.frames()), video.fps


def _stream_info(path) -> str:
    """ffmpeg's description of the file's streams (what a browser would see)."""
    proc = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path)],
                          capture_output=True, text=True, check=False)
    return proc.stderr


def test_round_trip_frame_count_size_order_and_codec(tmp_path):
    path = tmp_path / "sub" / "clip.mp4"  # the folder is created
    frames = _frames(12, 64, 48)
    with Mp4Writer(path, fps=25) as writer:
        for f in frames:
            writer.write(f)
    assert writer.frames_written == 12 and writer.frame_size == (64, 48) and writer.video_size == (64, 48)
    back, fps = _read_back(path)
    assert len(back) == 12
    assert all(b.shape == (48, 64, 3) for b in back)
    assert fps == pytest.approx(25.0)
    for i, b in enumerate(back):  # order and content survive the compression
        assert abs(float(b[30:, 40:].mean()) - (20 + 15 * i)) < 4
        square = b[5:13, 4 + 3 * i:10 + 3 * i].reshape(-1, 3).mean(axis=0)
        assert square[0] > 180 and square[1] < 70 and square[2] < 70
    info = _stream_info(path)
    assert "h264" in info and "yuv420p" in info


def test_odd_sizes_are_padded_to_even(tmp_path):
    path = tmp_path / "odd.mp4"
    frames = _frames(3, 63, 47)
    with Mp4Writer(path, fps=10) as writer:
        for f in frames:
            writer.write(f)
    assert writer.frame_size == (63, 47) and writer.video_size == (64, 48)
    back, _ = _read_back(path)
    assert len(back) == 3 and back[0].shape == (48, 64, 3)
    # the added column and row repeat the last ones
    assert abs(float(back[2][20:40, 63].mean()) - float(frames[2][20:40, 62].mean())) < 4
    padded = even_frame(frames[0])
    assert padded.shape == (48, 64, 3)
    np.testing.assert_array_equal(padded[:47, :63], frames[0])
    np.testing.assert_array_equal(padded[47, :63], frames[0][46])
    even = frames[0][:46, :62]
    assert even_frame(even) is even


def test_an_exception_leaves_no_half_video_and_the_old_one_untouched(tmp_path):
    path = tmp_path / "video.mp4"
    with Mp4Writer(path, fps=30) as writer:
        for f in _frames(3, 32, 32):
            writer.write(f)
    before = path.read_bytes()
    for interrupt in (RuntimeError("boom"), KeyboardInterrupt()):
        with pytest.raises(type(interrupt)), Mp4Writer(path, fps=30) as writer:
            for f in _frames(4, 32, 32):
                writer.write(f)
            raise interrupt
        assert path.read_bytes() == before
        assert sorted(p.name for p in tmp_path.iterdir()) == ["video.mp4"]  # no temporary file left
    back, _ = _read_back(path)
    assert len(back) == 3


def test_bad_frames_raise_clear_errors(tmp_path):
    path = tmp_path / "bad.mp4"
    with Mp4Writer(path, fps=30) as writer:
        with pytest.raises(VideoWriteError, match=r"bad\.mp4.*frame 0.*uint8"):
            writer.write(np.zeros((32, 32, 3), dtype=np.float32))
        with pytest.raises(VideoWriteError, match=r"frame 0.*\(H, W, 3\)"):
            writer.write(np.zeros((32, 32), dtype=np.uint8))
        writer.write(np.zeros((32, 32, 3), dtype=np.uint8))
        with pytest.raises(VideoWriteError, match=r"frame 1: size 40x32 differs from the first frame's 32x32"):
            writer.write(np.zeros((32, 40, 3), dtype=np.uint8))
    with pytest.raises(VideoWriteError, match="already closed"):
        writer.write(np.zeros((32, 32, 3), dtype=np.uint8))
    assert len(_read_back(path)[0]) == 1


def test_bad_arguments_and_empty_video(tmp_path):
    with pytest.raises(VideoWriteError, match=r"\.mp4 file"):
        Mp4Writer(tmp_path / "clip.avi", fps=30)
    with pytest.raises(VideoWriteError, match="fps must be positive"):
        Mp4Writer(tmp_path / "clip.mp4", fps=0)
    with pytest.raises(VideoWriteError, match="fps must be a number"):
        Mp4Writer(tmp_path / "clip.mp4", fps="fast")
    with pytest.raises(VideoWriteError, match="crf"):
        Mp4Writer(tmp_path / "clip.mp4", fps=30, crf=99)
    with pytest.raises(VideoWriteError, match="no frames were written"), Mp4Writer(tmp_path / "empty.mp4", fps=30):
        pass
    assert not (tmp_path / "empty.mp4").exists()
