import json

import numpy as np
import pytest

from embodied_pose.observe.keypoint_file import (
    KeypointFileError,
    KeypointSequence,
    load_keypoints,
    save_keypoints,
)


def _sequence(T=5, fmt="coco17", K=17, seed=0):
    rng = np.random.default_rng(seed)
    kp = np.concatenate([rng.uniform(0, 640, (T, K, 2)), rng.uniform(0.1, 1, (T, K, 1))], axis=-1)
    kp[1, 3] = [np.nan, np.nan, 0.0]
    kp[2, 4, 2] = 0.0  # present coordinates with zero confidence
    return KeypointSequence(kp, fmt, 29.97, 640, 480)


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_round_trip_is_exact(tmp_path, suffix):
    seq = _sequence()
    path = tmp_path / f"kp{suffix}"
    save_keypoints(seq, path)
    back = load_keypoints(path)
    np.testing.assert_array_equal(back.keypoints, seq.keypoints)
    assert (back.format, back.fps, back.width, back.height) == (seq.format, seq.fps, seq.width, seq.height)


def test_json_writes_null_for_missing_and_reads_empty_frames(tmp_path):
    seq = _sequence()
    path = tmp_path / "kp.json"
    save_keypoints(seq, path)
    doc = json.loads(path.read_text())
    assert doc["keypoints"][1][3] is None
    doc["keypoints"][2] = None
    doc["keypoints"][3] = []
    path.write_text(json.dumps(doc))
    back = load_keypoints(path)
    assert back.empty_frames == (2, 3)
    assert not back.visible()[2].any()


def test_ep12_mapping_from_coco():
    seq = _sequence()
    ep = seq.ep12()
    assert ep.shape == (5, 12, 3)
    np.testing.assert_allclose(ep[0, 1, :2], seq.keypoints[0, 6, :2])  # R_shoulder = COCO 6
    np.testing.assert_allclose(ep[0, 0, :2], seq.keypoints[0, 5:7, :2].mean(axis=0))  # neck
    # COCO 4 (right ear) zero confidence does not matter; frame 1 point 3 (left ear) neither
    assert np.all(ep[:, :, 2] > 0)


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.pop("fps"), "field 'fps' is missing"),
        (lambda d: d.update(format="coco99"), "field 'format'"),
        (lambda d: d["keypoints"][3].pop(), "frame 3: expected 17 points, got 16"),
        (lambda d: d["keypoints"][2].__setitem__(5, ["a", 1, 1]), "frame 2, point 5: non-numeric"),
        (lambda d: d["keypoints"][0].__setitem__(0, [1.0, 2.0, 1.5]), "frame 0, keypoint 0"),
        (lambda d: d.update(width=-3), "image size"),
    ],
)
def test_bad_files_name_file_field_and_frame(tmp_path, mutate, message):
    path = tmp_path / "kp.json"
    save_keypoints(_sequence(), path)
    doc = json.loads(path.read_text())
    mutate(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(KeypointFileError, match="kp.json") as err:
        load_keypoints(path)
    assert message in str(err.value)


def test_not_json_and_missing_file(tmp_path):
    bad = tmp_path / "kp.json"
    bad.write_bytes(b"\x00\x01 not json")
    with pytest.raises(KeypointFileError, match="not a JSON keypoint file"):
        load_keypoints(bad)
    with pytest.raises(KeypointFileError, match="no such keypoint file"):
        load_keypoints(tmp_path / "absent.json")
