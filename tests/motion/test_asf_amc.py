"""Tests for the ASF/AMC reader, including agreement with the cgspeed BVH of the same capture."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from embodied_pose.motion.asf_amc import (
    amc_forward_kinematics,
    euler_matrix,
    parse_amc,
    read_amc,
    read_asf,
    read_asf_amc,
)
from embodied_pose.motion.bvh import read_bvh
from embodied_pose.motion.skeletal import MotionFileError

CMU_DIR = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "mocap" / "cmu"
HAVE_01 = all((CMU_DIR / f).is_file() for f in ("01.asf", "01_01.amc", "01_01.bvh"))
HAVE_11 = all((CMU_DIR / f).is_file() for f in ("11.asf", "11_01.amc"))

ASF = """# a tiny skeleton
:version 1.10
:name test
:units
  mass 1.0
  length 0.45
  angle deg
:documentation
   free text that is ignored
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name a
     direction 1 0 0
     length 2
     axis 0 0 90 XYZ
    dof rx
    limits (-180.0 180.0)
  end
  begin
     id 2
     name b
     direction 0 1 0
     length 1
     axis 0 0 0 XYZ
    dof rx ry rz
    limits (-180 180)
           (-180 180)
           (-180 180)
  end
  begin
     id 3
     name c
     direction 0 0 1
     length 0.5
     axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root a c
    a b
  end
"""

AMC = """# comment
:FULLY-SPECIFIED
:DEGREES
1
root 0 0 0 0 0 0
a 90
b 0 0 0
2
root 1 2 3 0 0 90
a 0
b 0 0 0
"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_euler_matrix_order() -> None:
    a = np.deg2rad([[10.0, 20.0, 30.0]])
    Rx, Ry, Rz = (euler_matrix(np.array([[v]]), ax)[0] for v, ax in zip(a[0], "XYZ", strict=True))
    np.testing.assert_allclose(euler_matrix(a, "XYZ")[0], Rz @ Ry @ Rx, atol=1e-12)
    np.testing.assert_allclose(euler_matrix(a[:, ::-1], "ZYX")[0], Rx @ Ry @ Rz, atol=1e-12)


def test_euler_matrix_is_euler_to_matrix_reversed() -> None:
    from embodied_pose.body.rotations import euler_to_matrix

    rng = np.random.default_rng(2)
    a = rng.uniform(-3.0, 3.0, (20, 3))
    np.testing.assert_allclose(euler_matrix(a, "XYZ"), euler_to_matrix(a[:, ::-1], "zyx"), atol=1e-15)
    np.testing.assert_allclose(euler_matrix(a, "ZXY"), euler_to_matrix(a[:, ::-1], "yxz"), atol=1e-15)
    Rz, Rx = euler_matrix(a[:, :1], "Z"), euler_matrix(a[:, 1:2], "X")
    np.testing.assert_allclose(euler_matrix(a[:, :2], "ZX"), Rx @ Rz, atol=1e-15)
    np.testing.assert_array_equal(euler_matrix(np.zeros((2, 0)), ""), np.broadcast_to(np.eye(3), (2, 3, 3)))
    for angles, order in ((a, "XY"), (a[:, :2], "XYZ"), (a, "XYW")):
        with pytest.raises(ValueError, match="does not fit angles"):
            euler_matrix(angles, order)


def test_tiny_skeleton_fk_follows_c_m_cinv(tmp_path: Path) -> None:
    skel = read_asf(write(tmp_path, "t.asf", ASF))
    assert [b.name for b in skel.bones] == ["a", "b", "c"]
    assert skel.parents.tolist() == [-1, 0, -1]
    assert skel.bones[1].limits == [(-180, 180)] * 3
    frames = parse_amc(write(tmp_path, "t.amc", AMC), skel)
    raw = amc_forward_kinematics(skel, frames)  # file units, file axes
    # frame 0: C_a = Rz(90), M_a = Rx(90) => L_a = C M C^-1 = Ry(90), a rotation about global y.
    # a's end = Ry(90) @ (2, 0, 0) = (0, 0, -2); b's end adds Ry(90) @ (0, 1, 0) = (0, 1, 0).
    np.testing.assert_allclose(raw[0, 1], [0, 0, -2], atol=1e-12)
    np.testing.assert_allclose(raw[0, 2], [0, 1, -2], atol=1e-12)
    np.testing.assert_allclose(raw[0, 3], [0, 0, 0.5], atol=1e-12)
    # frame 1: root at (1, 2, 3) rotated Rz(90): a's end = root + Rz(90) @ (2, 0, 0)
    np.testing.assert_allclose(raw[1, 0], [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(raw[1, 1], [1, 4, 3], atol=1e-12)
    np.testing.assert_allclose(raw[1, 2], [0, 4, 3], atol=1e-12)


def test_read_amc_units_and_z_up(tmp_path: Path) -> None:
    skel = read_asf(write(tmp_path, "t.asf", ASF))
    m = read_amc(write(tmp_path, "t.amc", AMC), skel, fps=60.0)
    s = 0.0254 / 0.45
    assert m.names == ("root", "a", "b", "c")
    assert m.parents.tolist() == [-1, 0, 1, 0]
    assert m.fps == 60.0 and m.meta["unit_scale"] == pytest.approx(s)
    # Y-up (0, 0, -2) -> Z-up (0, 2, 0)
    np.testing.assert_allclose(m.joint("a")[0], [0, 2 * s, 0], atol=1e-12)
    np.testing.assert_allclose(m.joint("b")[0], [0, 2 * s, s], atol=1e-12)
    m_z = read_amc(write(tmp_path, "t.amc", AMC), skel, up="z")
    np.testing.assert_allclose(m_z.joint("a")[0], [0, 0, -2 * s], atol=1e-12)
    m_cm = read_amc(write(tmp_path, "t.amc", AMC), read_asf(write(tmp_path, "t.asf", ASF), unit_scale=0.01))
    np.testing.assert_allclose(m_cm.joint("a")[0], [0, 0.02, 0], atol=1e-12)


def test_radians(tmp_path: Path) -> None:
    asf = ASF.replace("angle deg", "angle rad").replace("axis 0 0 90 XYZ", f"axis 0 0 {np.pi / 2} XYZ")
    amc = AMC.replace(":DEGREES\n", "").replace("a 90", f"a {np.pi / 2}").replace("0 0 90", f"0 0 {np.pi / 2}")
    skel = read_asf(write(tmp_path, "r.asf", asf))
    raw = amc_forward_kinematics(skel, parse_amc(write(tmp_path, "r.amc", amc), skel))
    np.testing.assert_allclose(raw[0, 1], [0, 0, -2], atol=1e-12)
    np.testing.assert_allclose(raw[1, 1], [1, 4, 3], atol=1e-12)


@pytest.mark.parametrize(
    ("asf", "pattern", "line"),
    [
        (ASF.split(":hierarchy")[0], "no :hierarchy", None),
        (ASF.replace("    a b\n", "    a q\n"), "unknown bone 'q'", 46),
        (ASF.replace("dof rx ry rz", "dof rx rq rz"), "unknown dof 'rq'", 31),
        (ASF.replace("length 2\n", "length two\n"), "non-numeric value 'two'", 20),
        (ASF.replace("    a b\n", ""), "not connected to the root: b", None),
    ],
)
def test_malformed_asf(tmp_path: Path, asf: str, pattern: str, line: int | None) -> None:
    with pytest.raises(MotionFileError, match=pattern) as info:
        read_asf(write(tmp_path, "bad.asf", asf))
    assert "bad.asf" in str(info.value)
    if line is not None:
        assert info.value.line == line


@pytest.mark.parametrize(
    ("amc", "pattern", "line"),
    [
        (AMC.replace("a 90", "a 90 1"), "has 2 values, the ASF declares 1", 6),
        (AMC.replace("a 90", "z 90"), "unknown bone 'z'", 6),
        (AMC.replace("b 0 0 0\n2", "b 0 x 0\n2"), "non-numeric value 'x'", 7),
        (AMC.replace("a 0\n", ""), "AMC frame 2: the frame lacks bone", 8),
        (AMC.replace("\n2\n", "\n3\n"), "frame number 3 follows 1", 8),
        (AMC.replace("1\nroot", "root", 1), "values before the first frame", 4),
    ],
)
def test_malformed_amc(tmp_path: Path, amc: str, pattern: str, line: int) -> None:
    skel = read_asf(write(tmp_path, "t.asf", ASF))
    with pytest.raises(MotionFileError, match=pattern) as info:
        read_amc(write(tmp_path, "bad.amc", amc), skel)
    assert "bad.amc" in str(info.value) and info.value.line == line


@pytest.mark.parametrize(
    ("amc", "value", "line"),
    [
        (AMC.replace("a 90", "a nan"), "nan", 6),
        (AMC.replace("root 1 2 3 0 0 90", "root 1 inf 3 0 0 90"), "inf", 9),
        (AMC.replace("b 0 0 0\n2", "b 0 -Infinity 0\n2"), "-Infinity", 7),
    ],
)
def test_amc_rejects_non_finite_values(tmp_path: Path, amc: str, value: str, line: int) -> None:
    skel = read_asf(write(tmp_path, "t.asf", ASF))
    number = 1 if line < 8 else 2
    with pytest.raises(MotionFileError, match=f"non-finite value '{value}'") as info:
        read_amc(write(tmp_path, "bad.amc", amc), skel)
    msg = str(info.value)
    assert msg.startswith(f"{tmp_path / 'bad.amc'}, line {line}, AMC frame {number}: "), msg
    assert info.value.line == line and info.value.frame == number - 1


@pytest.mark.parametrize(
    ("amc", "number"),
    [
        (AMC.replace("a 0\n", "a 0 1\n"), 2),
        (AMC.replace("a 0\n", "q 0\n"), 2),
        (AMC.replace("a 0\n", "a 0\na 0\n"), 2),
        (AMC.replace("a 0\n", "a x\n"), 2),
        (AMC.replace("a 90\n", ""), 1),
        (AMC.replace("\n2\n", "\n5\n"), 5),
    ],
)
def test_amc_errors_name_the_files_frame_number(tmp_path: Path, amc: str, number: int) -> None:
    # the file numbers its frames from 1: no message may name the 0-based index instead
    skel = read_asf(write(tmp_path, "t.asf", ASF))
    with pytest.raises(MotionFileError) as info:
        read_amc(write(tmp_path, "bad.amc", amc), skel)
    msg = str(info.value)
    assert f", AMC frame {number}: " in msg, msg
    assert "frame 0" not in msg and (number != 2 or "frame 1" not in msg), msg


def test_asf_rejects_non_finite_values(tmp_path: Path) -> None:
    for bad in ("length nan\n", "length inf\n"):
        with pytest.raises(MotionFileError, match="non-finite value") as info:
            read_asf(write(tmp_path, "bad.asf", ASF.replace("length 2\n", bad)))
        assert "bad.asf" in str(info.value) and info.value.line == 20


def test_guard_line_numbers() -> None:
    lines = ASF.splitlines()
    assert lines[45] == "    a b" and "dof rx ry rz" in lines[30] and lines[19].strip() == "length 2"
    assert AMC.splitlines()[5] == "a 90" and AMC.splitlines()[7] == "2"


# --------------------------------------------------------------------------------------------------
# real CMU data

# ASF bone (distal end) -> the cgspeed BVH joint at the same point. The BVH drops two bones:
# ``thorax`` (its Neck joint has OFFSET 0) and the wrists (``*FingerBase`` has OFFSET 0).
LOWER = {
    "root": "Hips", "lhipjoint": "LeftUpLeg", "lfemur": "LeftLeg", "ltibia": "LeftFoot",
    "lfoot": "LeftToeBase", "ltoes": "LeftToeBase_end", "rhipjoint": "RightUpLeg",
    "rfemur": "RightLeg", "rtibia": "RightFoot", "rfoot": "RightToeBase",
    "rtoes": "RightToeBase_end", "lowerback": "Spine", "upperback": "Spine1",
}  # fmt: skip
UPPER = {  # compared relative to thorax end / BVH Neck
    "lowerneck": "Neck1", "upperneck": "Head", "head": "Head_end", "lclavicle": "LeftArm",
    "lhumerus": "LeftForeArm", "lradius": "LeftHand", "rclavicle": "RightArm",
    "rhumerus": "RightForeArm", "rradius": "RightHand",
}  # fmt: skip


@pytest.mark.skipif(not HAVE_01, reason="shared CMU 01_01 data not present")
def test_asf_amc_matches_bvh_of_same_capture() -> None:
    amc = read_asf_amc(CMU_DIR / "01.asf", CMU_DIR / "01_01.amc")
    bvh = read_bvh(CMU_DIR / "01_01.bvh")
    assert amc.num_frames == 2751 and bvh.num_frames == 2752
    assert amc.fps == 120.0
    bvh = bvh.subset(slice(1, None))  # the BVH's frame 0 is a prepended T-pose
    lower = np.stack([amc.joint(a) - bvh.joint(b) for a, b in LOWER.items()], axis=1)
    assert np.linalg.norm(lower, axis=-1).max() < 1e-3  # metres; observed 5e-6
    upper = np.stack(
        [(amc.joint(a) - amc.joint("thorax")) - (bvh.joint(b) - bvh.joint("Neck")) for a, b in UPPER.items()],
        axis=1,
    )
    assert np.linalg.norm(upper, axis=-1).max() < 1e-3
    # the BVH's upper body is shifted by the dropped thorax bone: constant length 2.06488 units
    shift = np.linalg.norm(amc.joint("thorax") - bvh.joint("Neck"), axis=-1)
    np.testing.assert_allclose(shift, 2.06488 * 0.0254 / 0.45, atol=1e-4)
    # a bone-length-free check: limb directions agree
    for a0, a1, b0, b1 in [
        ("lfemur", "ltibia", "LeftLeg", "LeftFoot"),
        ("rhumerus", "rradius", "RightForeArm", "RightHand"),
    ]:
        va, vb = amc.joint(a1) - amc.joint(a0), bvh.joint(b1) - bvh.joint(b0)
        cos = (va * vb).sum(-1) / np.linalg.norm(va, axis=-1) / np.linalg.norm(vb, axis=-1)
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 0.05
    assert 1.4 <= amc.meta["height_m"] <= 2.1


@pytest.mark.skipif(not HAVE_11, reason="shared CMU 11_01 data not present")
def test_real_11_01_loads() -> None:
    skel = read_asf(CMU_DIR / "11.asf")
    assert len(skel.bones) == 30 and skel.units["length"] == "0.45"
    m = read_amc(CMU_DIR / "11_01.amc", skel)
    assert m.num_frames == 597 and m.positions.shape == (597, 31, 3)
    assert 1.4 <= m.meta["height_m"] <= 2.1
    low = m.positions[:, :, 2].argmin(axis=1)
    assert np.mean([m.names[j] in ("lfoot", "rfoot", "ltoes", "rtoes", "ltibia", "rtibia") for j in low]) > 0.9
    assert abs(m.meta["floor_z"]) < 0.25
