import json
import logging
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

pytest.importorskip("mediapipe")

from embodied_pose.detect.cache import cache_identity, input_fingerprint, load_or_detect  # noqa: E402
from embodied_pose.detect.mediapipe_pose import DetectorSettings  # noqa: E402
from embodied_pose.observe.keypoint_file import KeypointSequence, load_keypoints, save_keypoints  # noqa: E402
from embodied_pose.video.frames import open_frames  # noqa: E402

DEMO = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "video" / "sports2d_demo" / "demo.mp4"
needs_demo = pytest.mark.skipif(not DEMO.is_file(), reason="shared Sports2D demo video not present")


@pytest.fixture
def folder(tmp_path):
    """Three small frames of an empty grey room (nobody in view: detection is quick and all NaN)."""
    path = tmp_path / "frames"
    path.mkdir()
    for i in range(3):
        assert cv2.imwrite(str(path / f"{i:03d}.png"), np.full((90, 120, 3), 100 + i, np.uint8))
    return path


def test_second_call_reads_the_cache(folder, tmp_path):
    src = open_frames(folder)
    cache = tmp_path / "out" / "kp.json"
    first, hit = load_or_detect(src, cache, progress=False)
    assert not hit and cache.is_file() and first.meta["cache"]["status"] == "new"
    second, hit = load_or_detect(src, cache, progress=False)
    assert hit and second.meta["cache"]["status"] == "hit"
    np.testing.assert_array_equal(second.keypoints, first.keypoints)
    stored = json.loads(cache.read_text())["meta"]
    assert stored["cache_identity"]["input"]["name"] == "frames" and "cache" not in stored
    assert stored["frames_without_detection"] == 3


def test_changed_settings_person_or_frames_detect_again(folder, tmp_path, caplog):
    src = open_frames(folder)
    cache = tmp_path / "kp.json"
    load_or_detect(src, cache, progress=False)
    caplog.set_level(logging.WARNING, logger="embodied_pose.detect.cache")
    for kwargs, what in [(dict(settings=DetectorSettings(min_detection_confidence=0.6)), "settings"),
                         (dict(person=(60.0, 45.0)), "person")]:
        seq, hit = load_or_detect(src, cache, progress=False, **kwargs)
        assert not hit and seq.meta["cache"]["status"] == "replaced" and what in seq.meta["cache"]["reason"]
        assert what in caplog.text
        assert load_or_detect(src, cache, progress=False, **kwargs)[1]  # now cached with these settings
    seq, hit = load_or_detect(src.clip(0, 2), cache, progress=False, person=(60.0, 45.0))
    assert not hit and len(seq) == 2 and "source_frames" in seq.meta["cache"]["reason"]


def test_changed_input_detects_again(folder, tmp_path):
    cache = tmp_path / "kp.json"
    load_or_detect(open_frames(folder), cache, progress=False)
    before = input_fingerprint(folder)
    assert cv2.imwrite(str(folder / "000.png"), np.full((90, 120, 3), 7, np.uint8))  # same size, new content
    assert input_fingerprint(folder) != before
    seq, hit = load_or_detect(open_frames(folder), cache, progress=False)
    assert not hit and "input" in seq.meta["cache"]["reason"]


def test_a_copied_input_keeps_its_cache(folder, tmp_path):
    cache = tmp_path / "kp.json"
    load_or_detect(open_frames(folder), cache, progress=False)
    copy = tmp_path / "elsewhere" / "frames"
    shutil.copytree(folder, copy)  # new modification times, same name and content
    assert load_or_detect(open_frames(copy), cache, progress=False)[1]


def test_foreign_or_broken_files_are_replaced_with_a_warning(folder, tmp_path, caplog):
    src = open_frames(folder)
    cache = tmp_path / "kp.json"
    other = KeypointSequence(np.zeros((3, 12, 3)), "ep12", 30.0, 120, 90)  # someone's keypoints, no identity
    save_keypoints(other, cache)
    caplog.set_level(logging.WARNING, logger="embodied_pose.detect.cache")
    seq, hit = load_or_detect(src, cache, progress=False)
    assert not hit and "not a detection cache" in seq.meta["cache"]["reason"] and "not a detection cache" in caplog.text
    assert load_keypoints(cache).format == "blazepose33"
    cache.write_text("{ not json")
    seq, hit = load_or_detect(src, cache, progress=False)
    assert not hit and "unreadable" in seq.meta["cache"]["reason"]
    assert load_or_detect(src, cache, progress=False)[1]
    with pytest.raises(ValueError, match="kp.npz: the detection cache must be a .json"):
        load_or_detect(src, tmp_path / "kp.npz", progress=False)


def test_identity_is_json_ready_and_names_what_matters(folder):
    ident = cache_identity(open_frames(folder), DetectorSettings(), (1.0, 2.0))
    assert json.loads(json.dumps(ident, allow_nan=False)) == ident
    assert ident["settings"]["model_complexity"] == 1 and ident["person"] == [1.0, 2.0]
    assert ident["n_frames"] == 3 and ident["fps"] == 30.0 and ident["detector_version"] == "0.10.21"
    assert set(ident["input"]) == {"name", "bytes", "head_sha256"}


@needs_demo
def test_real_detections_round_trip(tmp_path):
    src = open_frames(DEMO).clip(100, 106)
    cache = tmp_path / "demo.json"
    fresh, hit = load_or_detect(src, cache, progress=False)
    assert not hit and np.all(np.isfinite(fresh.keypoints[..., :2]))
    back, hit = load_or_detect(src, cache, progress=False)
    assert hit
    np.testing.assert_allclose(back.keypoints, fresh.keypoints, rtol=0, atol=1e-9)
    assert back.meta["detector_fps"] == fresh.meta["detector_fps"]
    assert back.meta["cache_identity"]["input"]["name"] == "demo.mp4"
