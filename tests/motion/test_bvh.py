"""Tests for the BVH reader and the SkeletalMotion container."""

from __future__ import annotations

import functools
import itertools
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from embodied_pose.motion.bvh import detect_family, parse_bvh, read_bvh
from embodied_pose.motion.skeletal import MotionFileError, SkeletalMotion, detect_unit

CMU_DIR = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "mocap" / "cmu"
REAL_BVH = sorted(CMU_DIR.glob("*.bvh")) if CMU_DIR.is_dir() else []


def write(tmp_path: Path, text: str, name: str = "t.bvh") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def chain_bvh(root_channels: str, child_channels: str, child_offset: str, frames: list[str], ft: float = 0.01) -> str:
    """Root at the origin, one child joint, an End Site at (0, 1, 0) under the child."""
    n_root = len(root_channels.split())
    n_child = len(child_channels.split())
    child_block = f"CHANNELS {n_child} {child_channels}" if n_child else ""
    return (
        f"""HIERARCHY
ROOT Root
{{
  OFFSET 0 0 0
  CHANNELS {n_root} {root_channels}
  JOINT Child
  {{
    OFFSET {child_offset}
    {child_block}
    End Site
    {{
      OFFSET 0 1 0
    }}
  }}
}}
MOTION
Frames: {len(frames)}
Frame Time: {ft}
"""
        + "\n".join(frames)
        + "\n"
    )


# --------------------------------------------------------------------------------------------------
# forward kinematics on tiny files


def test_channel_order_zxy_vs_xyz_known_90_degrees(tmp_path: Path) -> None:
    # Root rotation Z=90, X=90 applied in the listed order (intrinsic): R = Rz @ Rx for ZXY,
    # R = Rx @ Rz for XZY. The child sits at (0, 1, 0) from the root.
    zxy = chain_bvh("Zrotation Xrotation Yrotation", "", "0 1 0", ["90 90 0"])
    xzy = chain_bvh("Xrotation Zrotation Yrotation", "", "0 1 0", ["90 90 0"])
    m1 = read_bvh(write(tmp_path, zxy, "a.bvh"), unit="m", up="z")
    m2 = read_bvh(write(tmp_path, xzy, "b.bvh"), unit="m", up="z")
    # Rz(90) @ Rx(90) @ (0,1,0) = Rz(90) @ (0,0,1) = (0,0,1)
    np.testing.assert_allclose(m1.joint("Child")[0], [0, 0, 1], atol=1e-12)
    # Rx(90) @ Rz(90) @ (0,1,0) = Rx(90) @ (-1,0,0) = (-1,0,0)
    np.testing.assert_allclose(m2.joint("Child")[0], [-1, 0, 0], atol=1e-12)


@pytest.mark.parametrize("order", ["".join(p) for p in itertools.permutations("XYZ")])
def test_every_rotation_order_matches_intrinsic_euler(tmp_path: Path, order: str) -> None:
    rng = np.random.default_rng(0)
    a_root = rng.uniform(-170, 170, size=(4, 3))
    a_child = rng.uniform(-170, 170, size=(4, 3))
    trans = rng.normal(size=(4, 3))
    chans = " ".join(f"{c}rotation" for c in order)
    frames = [
        " ".join(f"{v:.10f}" for v in np.concatenate([t, ar, ac]))
        for t, ar, ac in zip(trans, a_root, a_child, strict=True)
    ]
    text = chain_bvh("Xposition Yposition Zposition " + chans, chans, "0.3 0.5 -0.2", frames)
    m = read_bvh(write(tmp_path, text), unit="m", up="z")
    R_root = Rotation.from_euler(order, a_root, degrees=True).as_matrix()  # uppercase = intrinsic
    R_child = Rotation.from_euler(order, a_child, degrees=True).as_matrix()
    child = trans + np.einsum("tij,j->ti", R_root, [0.3, 0.5, -0.2])
    end = child + np.einsum("tij,j->ti", R_root @ R_child, [0, 1, 0])
    np.testing.assert_allclose(m.joint("Root"), trans, atol=1e-9)
    np.testing.assert_allclose(m.joint("Child"), child, atol=1e-9)
    np.testing.assert_allclose(m.joint("Child_end"), end, atol=1e-9)


def test_position_channels_on_non_root_joint_with_odd_channel_count(tmp_path: Path) -> None:
    # Child has 4 channels: Xposition Zrotation Yposition Xrotation.
    # local translation = offset + (px, py, 0); rotation = Rz(90) @ Rx(0).
    text = chain_bvh(
        "Xposition Yposition Zposition",
        "Xposition Zrotation Yposition Xrotation",
        "1 0 0",
        ["0 0 0 0.5 90 2 0", "1 1 1 0 0 0 0"],
    )
    m = read_bvh(write(tmp_path, text), unit="m", up="z")
    np.testing.assert_allclose(m.joint("Child")[0], [1.5, 2.0, 0.0], atol=1e-12)
    # End Site (0,1,0) rotated by Rz(90) -> (-1, 0, 0)
    np.testing.assert_allclose(m.joint("Child_end")[0], [0.5, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(m.joint("Child")[1], [2.0, 1.0, 1.0], atol=1e-12)
    assert m.meta["channels"]["Child"] == ("Xposition", "Zrotation", "Yposition", "Xrotation")


def test_end_sites_are_joints_named_after_their_parent(tmp_path: Path) -> None:
    text = chain_bvh("Xposition Yposition Zposition", "Zrotation", "0 1 0", ["0 0 0 0"])
    m = read_bvh(write(tmp_path, text), unit="m", up="z")
    assert m.names == ("Root", "Child", "Child_end")
    assert m.parents.tolist() == [-1, 0, 1]
    np.testing.assert_allclose(m.joint("child_end")[0], [0, 2, 0])
    m2 = read_bvh(write(tmp_path, text), unit="m", up="z", end_sites=False)
    assert m2.names == ("Root", "Child")
    assert m2.positions.shape == (1, 2, 3)


def _standing_figure(scale: float, up: str) -> str:
    """A stick figure 1.7 m tall (in metres times ``scale``), feet at 0, facing +forward."""

    def v(x: float, h: float, f: float) -> str:  # lateral, height, forward (file axes)
        x, h, f = x * scale, h * scale, f * scale
        return f"{x} {h} {f}" if up == "y" else f"{x} {-f} {h}"

    return f"""HIERARCHY
ROOT Hips
{{
  OFFSET {v(0, 0.95, 0)}
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT LeftUpLeg
  {{
    OFFSET {v(0.1, 0, 0)}
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftFoot
    {{
      OFFSET {v(0, -0.9, 0)}
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {{
        OFFSET {v(0, -0.05, 0.15)}
      }}
    }}
  }}
  JOINT Head
  {{
    OFFSET {v(0, 0.6, 0)}
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {{
      OFFSET {v(0, 0.15, 0)}
    }}
  }}
}}
MOTION
Frames: 2
Frame Time: 0.008333333
0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
{v(0.01, 0, 0)} 0 0 0 0 0 0 0 0 0 0 0 0
"""


def test_cm_units_detected_and_y_up_rotated_to_z_up(tmp_path: Path) -> None:
    m = read_bvh(write(tmp_path, _standing_figure(100.0, "y")))
    assert m.meta["unit"] == "cm" and m.meta["unit_source"].startswith("detected")
    assert m.meta["up"] == "y" and m.meta["up_source"].startswith("detected")
    np.testing.assert_allclose(m.height(0), 1.7, atol=1e-9)
    np.testing.assert_allclose(m.joint("Hips")[0], [0, 0, 0.95], atol=1e-12)
    # the toe End Site points forward: +z in the Y-up file -> -y in Z-up (x -> x, y -> z, z -> -y)
    np.testing.assert_allclose(m.joint("LeftFoot_end")[0], [0.1, -0.15, 0.0], atol=1e-12)
    assert m.fps == pytest.approx(120.0, rel=1e-6)


def test_z_up_metres_untouched_and_overrides(tmp_path: Path) -> None:
    path = write(tmp_path, _standing_figure(1.0, "z"))
    m = read_bvh(path)
    assert (m.meta["unit"], m.meta["up"]) == ("m", "z")
    np.testing.assert_allclose(m.joint("LeftFoot_end")[0], [0.1, -0.15, 0.0], atol=1e-12)
    m_mm = read_bvh(path, unit="mm", up="z", fps=30)
    np.testing.assert_allclose(m_mm.positions, m.positions * 1e-3)
    assert m_mm.fps == 30 and m_mm.meta["fps_source"] == "given" and m_mm.meta["unit_source"] == "given"
    m_scale = read_bvh(path, unit=0.5)
    np.testing.assert_allclose(m_scale.positions, m.positions * 0.5)
    # forcing the wrong up axis rotates a Z-up file: the height ends up along -y
    m_y = read_bvh(path, up="y", unit="m")
    assert m_y.height(0) < 0.3


def test_detect_unit_boundaries() -> None:
    assert detect_unit(1.75)[0] == "m"
    assert detect_unit(172.0)[0] == "cm"
    assert detect_unit(1700.0)[0] == "mm"
    assert detect_unit(30.0)[0] == "cmu"
    assert detect_unit(67.0)[0] == "inch"


def test_several_joints_per_line_and_braces_on_one_line(tmp_path: Path) -> None:
    text = (
        "HIERARCHY\nROOT a {\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
        "JOINT b { OFFSET 1 0 0\nCHANNELS 1 Zrotation\nEnd Site { OFFSET 1 0 0 } } }\n"
        "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 90\n"
    )
    m = read_bvh(write(tmp_path, text), unit="m", up="z")
    np.testing.assert_allclose(m.joint("b_end")[0], [1, 1, 0], atol=1e-12)
    assert m.fps == pytest.approx(10.0)


# --------------------------------------------------------------------------------------------------
# malformed files


GOOD = chain_bvh("Xposition Yposition Zposition", "Zrotation", "0 1 0", ["0 0 0 0", "1 2 3 4"])


@pytest.mark.parametrize(
    ("text", "pattern", "line"),
    [
        (GOOD.replace("HIERARCHY", "HIERARCH"), "no HIERARCHY", None),
        (GOOD.split("MOTION")[0], "no MOTION", None),
        (GOOD.replace("Frames: 2", "Frames: 3"), "Frames: 3 but 2 motion lines", 17),
        (GOOD.replace("1 2 3 4", "1 2 3"), "has 3 values", 20),
        (GOOD.replace("1 2 3 4", "1 2 x 4"), "non-numeric value 'x'", 20),
        (GOOD.replace("1 2 3 4", "1 2 nan 4"), "non-finite", 20),
        (GOOD.replace("CHANNELS 1 Zrotation", "CHANNELS 1 Wrotation"), "unknown channel 'Wrotation'", 9),
        (GOOD.replace("CHANNELS 1 Zrotation", "CHANNELS 2 Zrotation"), "declares 2 channels", 9),
        (GOOD.replace("OFFSET 0 1 0\n", "OFFSET 0 1\n", 1), "OFFSET needs 3 numbers", 8),
        (GOOD.replace("Frame Time: 0.01", "Frame Tim: 0.01"), "expected 'Frames:'", 18),
        (GOOD.replace("  }\n}\n", "  }\n"), "unclosed", None),
    ],
)
def test_malformed_files_name_file_and_line(tmp_path: Path, text: str, pattern: str, line: int | None) -> None:
    path = write(tmp_path, text, "bad.bvh")
    with pytest.raises(MotionFileError, match=pattern) as info:
        read_bvh(path)
    assert "bad.bvh" in str(info.value)
    if line is not None:
        assert info.value.line == line
        assert f"line {line}" in str(info.value)
    assert isinstance(info.value, ValueError)


def test_good_file_line_numbers_are_right(tmp_path: Path) -> None:
    # guard for the parametrised line numbers above
    lines = GOOD.splitlines()
    assert lines[16].startswith("Frames:") and lines[19] == "1 2 3 4" and "CHANNELS 1" in lines[8]
    skel = parse_bvh(write(tmp_path, GOOD))
    assert skel.values.shape == (2, 4) and skel.motion_line == 19


# --------------------------------------------------------------------------------------------------
# SkeletalMotion


def test_skeletal_motion_index_and_subset() -> None:
    m = SkeletalMotion(
        names=("Hips", "LeftUpLeg", "LeftLeg"),
        parents=np.array([-1, 0, 1]),
        positions=np.arange(5 * 3 * 3, dtype=float).reshape(5, 3, 3),
        fps=30.0,
        source="mem",
    )
    assert m.index("leftleg") == 2 and m.index("HIPS") == 0
    with pytest.raises(KeyError, match="LeftLeg"):
        m.index("LeftLe")
    s = m.subset(slice(1, 4))
    assert s.num_frames == 3 and s.fps == 30.0
    np.testing.assert_array_equal(s.positions, m.positions[1:4])
    assert m.subset([0, 4]).num_frames == 2
    assert m.subset(np.arange(5) > 2).num_frames == 2
    with pytest.raises(ValueError, match="parents"):
        SkeletalMotion(names=("a", "b"), parents=np.array([1, -1]), positions=np.zeros((1, 2, 3)), fps=1.0)


def test_detect_family_from_names() -> None:
    assert detect_family(["Hips", "LHipJoint", "LeftUpLeg", "LowerBack"]) == "cmu31"
    assert detect_family(["RL_BoneRoot", "CC_Base_Hip"]) == "cc_base"
    assert detect_family(["hip", "abdomen", "chest", "lThigh", "lShin"]) == "daz"
    assert detect_family(["hip", "abdomen", "chest", "oris01", "lhip"]) == "mocapnet"
    assert detect_family(["pelvis", "spine"]) == "unknown"


# --------------------------------------------------------------------------------------------------
# real CMU-derived files (skipped when ../shared is absent)

FAMILY = {"01_01": "cmu31", "02_01": "cmu31", "05_06": "cmu31", "05_01": "mocapnet", "60_10": "daz", "61_10": "daz"}
UNIT = {"cmu31": "cmu", "cc_base": "cm", "mocapnet": "cm", "daz": "daz_scaled"}
WALKS = {"02_01", "02_02", "03_01", "03_02", "05_01", "06_01"} | {f"07_{i:02d}" for i in range(1, 13)}
FPS_OVERRIDE = {"05_01": 120.0}  # the MocapNET file's header says 25 fps; the frames are 120 fps


@functools.cache
def load_real(stem: str) -> SkeletalMotion:
    return read_bvh(CMU_DIR / f"{stem}.bvh", fps=FPS_OVERRIDE.get(stem))


@pytest.mark.skipif(not REAL_BVH, reason="shared CMU mocap data not present")
@pytest.mark.parametrize("path", REAL_BVH, ids=lambda p: p.stem)
def test_real_bvh_loads_plausibly(path: Path) -> None:
    m = load_real(path.stem)
    family = FAMILY.get(path.stem, "cc_base")
    assert m.meta["family"] == family
    assert m.meta["unit"] == UNIT[family]
    assert m.meta["up"] == "y"  # all of these files are Y-up in the world (even the iClone ones)
    assert 1.4 <= m.meta["height_m"] <= 2.1
    assert -0.1 <= m.meta["floor_z"] <= 0.25
    assert np.isfinite(m.positions).all()
    if m.meta["first_frame_prepended"]:
        m = m.subset(slice(1, None))
    # the lowest body point is a foot in nearly every frame
    body = [j for j, n in enumerate(m.names) if n != "RL_BoneRoot"]
    lowest = np.array(m.names)[body][m.positions[:, body, 2].argmin(axis=1)]
    is_foot = [any(w in n.lower() for w in ("foot", "toe")) for n in lowest]
    assert np.mean(is_foot) > 0.9
    if path.stem in WALKS:
        hip = m.positions[:, [j for j, n in enumerate(m.names) if n.lower() in ("hips", "hip", "cc_base_hip")][0]]
        horizontal = np.linalg.norm(hip[-1, :2] - hip[0, :2]) / ((m.num_frames - 1) / m.fps)
        assert 0.5 <= horizontal <= 2.5  # 07_12 "brisk walk" reaches 2.2 m/s
        assert np.ptp(hip[:, 2]) < 0.4  # roughly horizontal


@pytest.mark.skipif(not REAL_BVH, reason="shared CMU mocap data not present")
def test_real_bvh_header_quirks() -> None:
    m = read_bvh(CMU_DIR / "05_01.bvh")
    assert m.fps == pytest.approx(25.0) and m.meta["fps_suggested"] == 120.0
    first = load_real("01_01")
    assert first.num_frames == 2752 and first.num_joints == 38 and first.meta["first_frame_prepended"]
    assert first.fps == pytest.approx(120.0, rel=1e-3)
    assert not load_real("02_01").meta["first_frame_tpose"]
    assert load_real("07_05").meta["first_frame_prepended"]


def test_up_axis_fallback_without_named_head_or_feet(tmp_path: Path) -> None:
    text = chain_bvh("Xposition Yposition Zposition", "", "0 0 -0.9", ["0 0 0.95"])
    text = text.replace("OFFSET 0 1 0\n    }", "OFFSET 0 0 1.7\n    }")
    m = read_bvh(write(tmp_path, text))
    assert m.meta["up"] == "z" and m.meta["up_source"] == "detected (largest extent)"
    assert m.meta["unit"] == "m"
