import struct
from pathlib import Path

import cv2
import numpy as np
import pytest

from embodied_pose.video.frames import FrameSource, VideoError, count_frames, image_size, open_frames

DEMO = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "video" / "sports2d_demo" / "demo.mp4"
needs_demo = pytest.mark.skipif(not DEMO.is_file(), reason="shared Sports2D demo video not present")


def _frame(i: int, w: int = 64, h: int = 48) -> np.ndarray:
    """BGR frame whose mean level encodes i (robust to lossy codecs) and whose left half is red-ish."""
    img = np.full((h, w, 3), 20 * i + 10, np.uint8)
    img[:, : w // 2, 2] = 250  # red channel in BGR
    return img


def _write_video(path: Path, n: int, fourcc: str, fps: float = 25.0) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (64, 48))
    if not writer.isOpened():
        pytest.skip(f"this OpenCV build cannot write {fourcc} to {path.suffix}")
    for i in range(n):
        writer.write(_frame(i))
    writer.release()
    return path


@pytest.mark.parametrize(("suffix", "fourcc"), [(".mp4", "mp4v"), (".avi", "MJPG"), (".mkv", "XVID"), (".mov", "mp4v")])
def test_video_files_open_with_size_fps_and_count(tmp_path, suffix, fourcc):
    src = open_frames(_write_video(tmp_path / f"clip{suffix}", 7, fourcc))
    assert (src.width, src.height, src.n_frames, src.fps, len(src)) == (64, 48, 7, 25.0, 7)
    frames = list(src.frames())
    assert len(frames) == 7
    for i, f in enumerate(frames):
        assert f.shape == (48, 64, 3) and f.dtype == np.uint8
        assert abs(float(f[:, 40:, 1].mean()) - (20 * i + 10)) < 6  # the right half's level is the index
        assert f[:, :20, 0].mean() - f[:, :20, 2].mean() > 100  # RGB order: red is channel 0


def test_frames_is_reiterable_and_ranges_match(tmp_path):
    src = open_frames(_write_video(tmp_path / "clip.avi", 9, "MJPG"))
    first, again = list(src.frames()), list(src.frames())
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    part = list(src.frames(3, 6))
    assert len(part) == 3 and all(np.array_equal(a, b) for a, b in zip(part, first[3:6], strict=True))
    assert len(list(src.frames(7))) == 2 and list(src.frames(5, 5)) == [] and len(list(src.frames(-2))) == 2
    clip = src.clip(2, 8)
    assert (clip.n_frames, clip.offset) == (6, 2)
    sub = clip.clip(1, 3)  # a clip of a clip
    assert (sub.n_frames, sub.offset) == (2, 3)
    assert all(np.array_equal(a, b) for a, b in zip(sub.frames(), first[3:5], strict=True))
    assert src.clip(5, 100).n_frames == 4 and src.clip(8, 3).n_frames == 0


def test_fps_argument_overrides_the_file(tmp_path):
    path = _write_video(tmp_path / "clip.mp4", 3, "mp4v", fps=25.0)
    assert open_frames(path, fps=50).fps == 50.0
    with pytest.raises(VideoError, match="fps must be a positive"):
        open_frames(path, fps=0)


@pytest.mark.parametrize("reported", [20, 3])
def test_a_wrong_frame_count_in_the_header_is_not_believed(tmp_path, reported):
    """An AVI whose headers claim `reported` frames while it holds 7: OpenCV believes the header, we count."""
    path = _write_video(tmp_path / "clip.avi", 7, "MJPG")
    data = bytearray(path.read_bytes())
    avih, strh = data.find(b"avih"), data.find(b"strh")
    data[avih + 24: avih + 28] = struct.pack("<I", reported)  # avih dwTotalFrames
    data[strh + 40: strh + 44] = struct.pack("<I", reported)  # strh dwLength
    lying = tmp_path / "lying.avi"
    lying.write_bytes(bytes(data))
    assert cv2.VideoCapture(str(lying)).get(cv2.CAP_PROP_FRAME_COUNT) == reported
    src = open_frames(lying)
    assert src.n_frames == 7 == count_frames(lying) == len(list(src.frames()))


def _write_images(folder: Path, names: list[str], sizes: list[tuple[int, int]] | None = None) -> None:
    folder.mkdir(exist_ok=True)
    for i, name in enumerate(names):
        w, h = sizes[i] if sizes else (64, 48)
        assert cv2.imwrite(str(folder / name), _frame(i, w, h))


def test_image_folder_natural_order_default_fps_and_override(tmp_path):
    folder = tmp_path / "frames"
    names = ["f10.png", "f2.png", "f1.jpg", "F3.JPEG"]
    _write_images(folder, names)
    (folder / "notes.txt").write_text("not an image")
    src = open_frames(folder)
    assert (src.width, src.height, src.n_frames, src.fps) == (64, 48, 4, 30.0)
    levels = [float(f[:, 40:, 1].mean()) for f in src.frames()]
    expected = [20 * names.index(n) + 10 for n in ("f1.jpg", "f2.png", "F3.JPEG", "f10.png")]
    np.testing.assert_allclose(levels, expected, atol=3)
    assert open_frames(folder, fps=12.5).fps == 12.5
    assert len(list(src.clip(1, 3).frames())) == 2


def test_image_size_reads_png_and_jpeg_headers(tmp_path):
    for name in ("a.png", "b.jpg"):
        assert cv2.imwrite(str(tmp_path / name), np.zeros((37, 91, 3), np.uint8))
        assert image_size(tmp_path / name) == (91, 37)
    (tmp_path / "c.jpg").write_bytes(b"\xff\xd8\xff\xe0 truncated")
    with pytest.raises(VideoError, match="c.jpg"):
        image_size(tmp_path / "c.jpg")


def test_image_folder_with_mixed_sizes_names_the_file(tmp_path):
    folder = tmp_path / "frames"
    _write_images(folder, ["0001.png", "0002.png", "0003.jpg"], [(64, 48), (64, 48), (80, 48)])
    with pytest.raises(VideoError, match="0003.jpg.*80 x 48"):
        open_frames(folder)


def test_unreadable_image_in_a_folder_names_the_file_and_frame(tmp_path):
    folder = tmp_path / "frames"
    _write_images(folder, ["0001.png", "0002.png"])
    data = (folder / "0002.png").read_bytes()
    (folder / "0002.png").write_bytes(data[:40])  # header intact, image data gone
    src = open_frames(folder)
    with pytest.raises(VideoError, match=r"0002.png: frame 1"):
        list(src.frames())


def test_errors_name_the_path(tmp_path):
    with pytest.raises(VideoError, match="missing.mp4: no such"):
        open_frames(tmp_path / "missing.mp4")
    text = tmp_path / "notes.mp4"
    text.write_text("this is not a video\n" * 50)
    with pytest.raises(VideoError, match="notes.mp4"):
        open_frames(text)
    empty = tmp_path / "empty.avi"
    empty.write_bytes(b"")
    with pytest.raises(VideoError, match="empty.avi"):
        open_frames(empty)
    (tmp_path / "none").mkdir()
    with pytest.raises(VideoError, match="none: no frames"):
        open_frames(tmp_path / "none")
    assert cv2.imwrite(str(tmp_path / "one.png"), _frame(0))
    with pytest.raises(VideoError, match="one.png: a single image"):
        open_frames(tmp_path / "one.png")
    assert issubclass(VideoError, ValueError)


def test_a_source_whose_file_shrank_raises_naming_the_frame(tmp_path):
    path = _write_video(tmp_path / "clip.avi", 4, "MJPG")
    src = FrameSource(path, 25.0, 64, 48, 6)  # claims more frames than the file holds
    with pytest.raises(VideoError, match=r"clip.avi: frame 4: cannot be decoded"):
        list(src.frames())


@needs_demo
def test_sports2d_demo_properties_and_last_frames():
    src = open_frames(DEMO)
    assert (src.width, src.height, src.fps, src.n_frames) == (1768, 994, 30.0, 230)
    last = list(src.frames(228))
    assert len(last) == 2 and last[0].shape == (994, 1768, 3) and last[0].dtype == np.uint8
