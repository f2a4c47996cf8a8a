"""Tests for the AMASS npz reader, on small synthetic files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from embodied_pose.motion.amass import SMPL_JOINT_NAMES, read_amass_npz
from embodied_pose.motion.skeletal import MotionFileError

T = 7


def make_npz(tmp_path: Path, name: str = "m.npz", *, width: int = 156, **overrides: Any) -> tuple[Path, dict]:
    rng = np.random.default_rng(1)
    data: dict[str, Any] = {
        "poses": rng.normal(scale=0.3, size=(T, width)),
        "trans": np.column_stack([np.linspace(0, 1, T), np.zeros(T), np.full(T, 0.93)]),
        "betas": rng.normal(size=16),
        "gender": np.array("female"),
        "mocap_framerate": np.array(120.0),
    }
    for k, v in overrides.items():
        if v is None:
            data.pop(k, None)
        else:
            data[k] = v
    path = tmp_path / name
    np.savez(path, **data)
    return path, data


def test_smplh_file(tmp_path: Path) -> None:
    path, data = make_npz(tmp_path)
    m = read_amass_npz(path)
    assert m.model == "smplh" and m.num_frames == T and m.fps == 120.0 and m.gender == "female"
    assert m.body_pose.shape == (T, 23, 3) and m.root_orient.shape == (T, 3) and m.betas.shape == (16,)
    joints = data["poses"].reshape(T, 52, 3)
    np.testing.assert_array_equal(m.root_orient, joints[:, 0])
    np.testing.assert_array_equal(m.body_pose[:, :21], joints[:, 1:22])  # L_hip .. R_wrist
    np.testing.assert_array_equal(m.body_pose[:, 21:], 0.0)  # L_hand, R_hand: fingers are not SMPL hands
    assert m.meta["up"] == "z" and any("L_hand" in n for n in m.meta["notes"])
    assert m.subset(slice(2, 5)).num_frames == 3


def test_smpl_72_keeps_hand_joints(tmp_path: Path) -> None:
    path, data = make_npz(tmp_path, width=72)
    m = read_amass_npz(path)
    assert m.model == "smpl"
    np.testing.assert_array_equal(m.body_pose.reshape(T, 69), data["poses"][:, 3:])
    assert SMPL_JOINT_NAMES[22:] == ("L_hand", "R_hand") and len(SMPL_JOINT_NAMES) == 24


def test_body_only_66_and_frame_rate_spelling_and_bytes_gender(tmp_path: Path) -> None:
    path, data = make_npz(
        tmp_path, width=66, mocap_framerate=None, mocap_frame_rate=np.array(60.0), gender=np.array(b"male")
    )
    m = read_amass_npz(path)
    assert m.model == "smpl_body" and m.fps == 60.0 and m.gender == "male"
    assert m.meta["fps_source"] == "mocap_frame_rate"
    np.testing.assert_array_equal(m.body_pose[:, :21].reshape(T, 63), data["poses"][:, 3:])
    assert read_amass_npz(path, fps=30.0).fps == 30.0


def test_split_layout(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    path, _ = make_npz(
        tmp_path,
        poses=None,
        root_orient=rng.normal(size=(T, 3)),
        pose_body=rng.normal(size=(T, 63)),
        pose_hand=rng.normal(size=(T, 90)),
    )
    m = read_amass_npz(path)
    assert m.model == "smplh" and m.poses.shape == (T, 156)


@pytest.mark.parametrize(
    ("overrides", "pattern"),
    [
        ({"poses": None}, "no 'poses'"),
        ({"poses": None, "trans": None, "mocap_framerate": None}, "shape file"),
        ({"poses": np.zeros((T, 70))}, r"expected \(T, 72"),
        ({"trans": np.zeros((T - 1, 3))}, "'trans' has shape"),
        ({"trans": None}, "no 'trans'"),
        ({"mocap_framerate": None}, "pass fps"),
        ({"betas": np.zeros((2, 3, 4))}, "'betas' has shape"),
    ],
)
def test_invalid_files(tmp_path: Path, overrides: dict, pattern: str) -> None:
    path, _ = make_npz(tmp_path, "bad.npz", **overrides)
    with pytest.raises(MotionFileError, match=pattern) as info:
        read_amass_npz(path)
    assert "bad.npz" in str(info.value) and "keys present" in str(info.value)


def test_non_finite_names_frame(tmp_path: Path) -> None:
    poses = np.zeros((T, 156))
    poses[4, 10] = np.nan
    path, _ = make_npz(tmp_path, "nan.npz", poses=poses)
    with pytest.raises(MotionFileError, match="frame 4"):
        read_amass_npz(path)


def test_not_an_npz(tmp_path: Path) -> None:
    p = tmp_path / "x.npz"
    p.write_text("hello")
    with pytest.raises(MotionFileError, match="x.npz"):
        read_amass_npz(p)
