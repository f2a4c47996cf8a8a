"""The real mediapipe detector on the real Sports2D demo clip (skipped when the clip is absent).

Frames 100-120 of the clip: the walker crosses the foreground (mid-hip near y = 725 px, moving left from
x = 1030 px), the person on the small building does jumping jacks (mid-hip near (650, 260) px). The walker
is the larger of the two (body length about 320 px against 290 px).
"""

from pathlib import Path

import cv2
import numpy as np
import pytest

pytest.importorskip("mediapipe")

from embodied_pose.body.keypoints import to_ep12  # noqa: E402
from embodied_pose.detect.mediapipe_pose import (  # noqa: E402
    MODEL_COMPLEXITY,
    BlazePose,
    DetectorError,
    DetectorSettings,
    detect_keypoints,
    frames_without_detection,
)
from embodied_pose.video.frames import open_frames  # noqa: E402

DEMO = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "video" / "sports2d_demo" / "demo.mp4"
needs_demo = pytest.mark.skipif(not DEMO.is_file(), reason="shared Sports2D demo video not present")
START, STOP = 100, 120


def _mid_hip(kp: np.ndarray) -> np.ndarray:
    return kp[:, [23, 24], :2].mean(axis=1)


@pytest.fixture(scope="module")
def demo():
    return open_frames(DEMO)


@pytest.fixture(scope="module")
def walker(demo):
    return detect_keypoints(demo.clip(START, STOP), progress=False)


@needs_demo
def test_default_follows_the_walker_in_full_frame_pixels(walker):
    kp = walker.keypoints
    assert walker.format == "blazepose33" and kp.shape == (STOP - START, 33, 3)
    assert (walker.width, walker.height, walker.fps) == (1768, 994, 30.0)
    assert frames_without_detection(walker) == 0 == walker.meta["frames_without_detection"]
    hip = _mid_hip(kp)
    assert np.all((hip[:, 1] > 650) & (hip[:, 1] < 800)), "mid-hip is not on the walker in the foreground"
    assert np.all((hip[:, 0] > 750) & (hip[:, 0] < 1100))
    assert hip[-1, 0] < hip[0, 0] - 100, "the walker moves left"
    ankles_y = kp[:, [27, 28], 1]
    assert np.all(ankles_y > hip[:, 1:2] + 100), "ankles are not below the hips"
    shoulders_y = kp[:, [11, 12], 1]
    assert np.all(shoulders_y < hip[:, 1:2] - 60), "shoulders are not above the hips"
    body = kp[:, [11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28]]
    assert np.all((body[..., 0] >= 0) & (body[..., 0] < 1768) & (body[..., 1] >= 0) & (body[..., 1] < 994))
    assert np.all((kp[..., 2] >= 0) & (kp[..., 2] <= 1)) and np.mean(body[..., 2]) > 0.6


@needs_demo
def test_ep12_feeds_the_estimator(walker):
    ep = walker.ep12()
    assert ep.shape == (STOP - START, 12, 3)
    np.testing.assert_array_equal(ep, to_ep12(walker.keypoints, "blazepose33"))
    assert np.mean(ep[..., 2] >= 0.1) > 0.8  # most of the 12 points count as present
    present = ep[..., 2] >= 0.1
    np.testing.assert_allclose(ep[present[:, 0], 0, :2], walker.keypoints[present[:, 0]][:, [11, 12], :2].mean(1))


@needs_demo
def test_meta_names_detector_settings_source_and_speed(walker):
    meta = walker.meta
    assert meta["detector"] == "mediapipe.solutions.pose" and meta["detector_version"] == "0.10.21"
    assert meta["settings"]["model_complexity"] == MODEL_COMPLEXITY == 1
    assert meta["settings"]["static_image_mode"] is False
    assert meta["settings"]["min_detection_confidence"] == 0.5
    assert meta["source"].endswith("demo.mp4") and meta["source_frames"] == [START, STOP]
    assert meta["frames"] == STOP - START and meta["person"] is None
    assert meta["detector_fps"] > 0 and meta["acquisitions"] >= 1


@needs_demo
def test_point_near_the_other_person_follows_that_person(demo):
    seq = detect_keypoints(demo.clip(START, STOP), person=(650, 250), progress=False)
    hip = _mid_hip(seq.keypoints)
    assert frames_without_detection(seq) <= 2
    ok = np.isfinite(hip[:, 0])
    assert np.all((hip[ok, 1] > 150) & (hip[ok, 1] < 400)), "mid-hip is not on the person on the building"
    assert np.all((hip[ok, 0] > 550) & (hip[ok, 0] < 800))
    assert seq.meta["person"] == [650.0, 250.0]


@needs_demo
def test_image_folder_of_the_same_frames_gives_the_same_detections(demo, walker, tmp_path):
    n = 8
    for i, frame in enumerate(demo.frames(START, START + n)):
        assert cv2.imwrite(str(tmp_path / f"frame_{i:04d}.png"), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    folder = open_frames(tmp_path, fps=30)
    seq = detect_keypoints(folder, progress=False)
    np.testing.assert_allclose(seq.keypoints, walker.keypoints[:n], atol=1e-3)


def test_frames_without_anybody_are_nan_not_an_error(tmp_path):
    for i in range(3):
        assert cv2.imwrite(str(tmp_path / f"{i}.png"), np.full((120, 160, 3), 90, np.uint8))
    seq = detect_keypoints(open_frames(tmp_path), progress=False)
    assert seq.keypoints.shape == (3, 33, 3)
    assert np.all(np.isnan(seq.keypoints[..., :2])) and np.all(seq.keypoints[..., 2] == 0)
    assert frames_without_detection(seq) == 3 == seq.meta["frames_without_detection"]


def test_bad_arguments_raise_clear_errors(tmp_path):
    assert cv2.imwrite(str(tmp_path / "0.png"), np.zeros((50, 60, 3), np.uint8))
    src = open_frames(tmp_path)
    with pytest.raises(DetectorError, match=r"person point .* not inside the 60 x 50 image"):
        detect_keypoints(src, person=(70, 10), progress=False)
    with pytest.raises(DetectorError, match="min_detection_confidence"):
        DetectorSettings(min_detection_confidence=1.5)
    with BlazePose(video=False) as pose:
        with pytest.raises(DetectorError, match="uint8 RGB"):
            pose(np.zeros((50, 60), np.uint8))
        with pytest.raises(DetectorError, match="window"):
            pose(np.zeros((50, 60, 3), np.uint8), (0, 0, 70, 50))
        assert pose(np.zeros((50, 60, 3), np.uint8)) is None
