"""Tests for the Motion npz format: field validation and error messages."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from embodied_pose.body import Body
from embodied_pose.motion.motion import Motion, MotionError, body_from_npz, load_motion


def _fields(T: int = 3) -> dict[str, np.ndarray]:
    pose = np.zeros((T, 75))
    pose[:, 2] = 0.95
    return {
        "format": np.array("embodied-pose-motion"), "version": np.array(1), "pose": pose,
        "fps": np.array(30.0), "height": np.array(1.7), "mass": np.array(70.0), "name": np.array("walk"),
    }


def _write(tmp_path: Path, name: str, **changes: object) -> Path:
    fields = _fields()
    for key, value in changes.items():
        if value is None:
            fields.pop(key)
        else:
            fields[key] = np.asarray(value)
    path = tmp_path / name
    np.savez(path, **fields)
    return path


def test_round_trip(tmp_path: Path) -> None:
    motion = Motion(_fields()["pose"], 30.0, Body(1.7, 70.0), "walk")
    motion.save(tmp_path / "m.npz")
    loaded = load_motion(tmp_path / "m.npz")
    np.testing.assert_array_equal(loaded.pose, motion.pose)
    assert loaded.fps == 30.0 and loaded.body.height == 1.7 and loaded.name == "walk"


@pytest.mark.parametrize("key", ["fps", "height", "mass"])
@pytest.mark.parametrize(
    ("value", "pattern"),
    [
        ([30.0, 31.0], r"must be a scalar, got an array of shape \(2,\)"),
        ([[1.7]], r"must be a scalar, got an array of shape \(1, 1\)"),
        (np.nan, "must be finite, got nan"),
        (np.inf, "must be finite, got inf"),
        ("fast", "must be a number"),
    ],
)
def test_bad_scalar_fields_name_file_and_field(tmp_path: Path, key: str, value: object, pattern: str) -> None:
    path = _write(tmp_path, "bad.npz", **{key: value})
    with pytest.raises(MotionError, match=f"field '{key}' {pattern}") as info:
        load_motion(path)
    assert str(info.value).startswith(f"{path}: field '{key}'")


@pytest.mark.parametrize("key", ["fps", "height", "mass"])
def test_missing_field_names_the_file_once(tmp_path: Path, key: str) -> None:
    path = _write(tmp_path, "noheight.npz", **{key: None})
    with pytest.raises(MotionError) as info:
        load_motion(path)
    assert str(info.value) == f"{path}: field '{key}' is missing"


def test_body_errors_name_the_file_once(tmp_path: Path) -> None:
    path = _write(tmp_path, "tall.npz", height=7.0)
    with pytest.raises(MotionError, match="Body.height") as info:
        load_motion(path)
    assert str(info.value).count(str(path)) == 1
    with pytest.raises(MotionError, match="must be a scalar") as info:
        body_from_npz({"height": np.ones(2), "mass": np.array(70.0)}, "result.npz")
    assert str(info.value).startswith("result.npz: field 'height'")


def test_motion_needs_at_least_one_frame(tmp_path: Path) -> None:
    with pytest.raises(MotionError, match="at least one frame"):
        Motion(np.zeros((0, 75)), 30.0, Body())
    path = _write(tmp_path, "empty.npz", pose=np.zeros((0, 75)))
    with pytest.raises(MotionError, match="at least one frame") as info:
        load_motion(path)
    assert str(info.value).startswith(f"{path}: ")
    motion = Motion(_fields()["pose"], 30.0, Body())
    assert len(motion.slice(1, 2)) == 1
    with pytest.raises(MotionError, match="at least one frame"):
        motion.slice(2, 2)
