"""Tests for the automatic landmark map (any rig), map files and the replace-offset BVH quirk."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from embodied_pose.body import Body, joint_positions
from embodied_pose.body.skeleton import JOINT_NAMES, PARENTS, POSE_DIM
from embodied_pose.motion.bvh import read_bvh
from embodied_pose.motion.landmarks import find_table
from embodied_pose.motion.retarget import RetargetError, retarget, retarget_error
from embodied_pose.motion.rig_map import auto_table, load_landmark_map, merge_tables, name_side
from embodied_pose.motion.skeletal import SkeletalMotion

MOCAP = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "mocap"

#: The landmarks every convention must find (our joint index), the hands checked where named.
MAIN = (1, 2, 4, 5, 7, 8, 10, 11, 12, 15, 16, 17, 18, 19, 20, 21)


def _mirror(left: dict[int, str], swap: tuple[str, str]) -> dict[int, str]:
    right = {1: 2, 4: 5, 7: 8, 10: 11, 13: 14, 16: 17, 18: 19, 20: 21, 22: 23}
    out = dict(left)
    for j, r in right.items():
        if j in left:
            out[r] = left[j].replace(swap[0], swap[1], 1)
    return out


CENTRE = ("pelvis", "spine1", "spine2", "spine3", "neck", "head")


def _names(centre: tuple[str, ...], left: tuple[str, ...], swap: tuple[str, str]) -> dict[int, str]:
    """Our joint -> rig name: centre (pelvis, spine1-3, neck, head) and left (hip, knee, ankle, toe,
    collar, shoulder, elbow, wrist, hand) names, the right side by ``swap``."""
    c = dict(zip((0, 3, 6, 9, 12, 15), centre, strict=True))
    lf = dict(zip((1, 4, 7, 10, 13, 16, 18, 20, 22), left, strict=True))
    return {**c, **_mirror(lf, swap)}


RIGS: dict[str, dict[int, str]] = {
    "mixamo": _names(
        tuple(f"mixamorig:{n}" for n in ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head")),
        tuple(
            f"mixamorig:{n}"
            for n in ("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LeftShoulder", "LeftArm",
                      "LeftForeArm", "LeftHand", "LeftHandMiddle1")
        ),  # fmt: skip
        ("Left", "Right"),
    ),
    "motionbuilder": _names(
        ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head"),
        ("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
         "LeftHandMiddle1"),
        ("Left", "Right"),
    ),  # fmt: skip
    "unreal": _names(
        ("pelvis", "spine_01", "spine_02", "spine_03", "neck_01", "head"),
        ("thigh_l", "calf_l", "foot_l", "ball_l", "clavicle_l", "upperarm_l", "lowerarm_l", "hand_l", "middle_01_l"),
        ("_l", "_r"),
    ),
    "rigify": _names(
        ("hips", "spine", "spine.001", "spine.002", "neck", "head"),
        ("thigh.L", "shin.L", "foot.L", "toe.L", "shoulder.L", "upper_arm.L", "forearm.L", "hand.L", "f_middle.01.L"),
        (".L", ".R"),
    ),
    "rokoko": _names(
        ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head"),
        ("LeftThigh", "LeftShin", "LeftFoot", "LeftToe", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
         "LeftFinger3Proximal"),
        ("Left", "Right"),
    ),  # fmt: skip
    "xsens": _names(
        ("Pelvis", "L5", "L3", "T8", "Neck", "Head"),
        ("LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe", "LeftShoulder", "LeftUpperArm", "LeftForeArm",
         "LeftHand", "LeftHandMiddle1"),
        ("Left", "Right"),
    ),  # fmt: skip
    "vicon": _names(
        ("Root", "LowerBack", "Spine", "Thorax", "Neck", "Head"),
        ("LFemur", "LTibia", "LFoot", "LToe", "LClavicle", "LHumerus", "LRadius", "LHand", "LFingers"),
        ("L", "R"),
    ),
    "smpl": _names(
        ("pelvis", "spine1", "spine2", "spine3", "neck", "head"),
        ("left_hip", "left_knee", "left_ankle", "left_foot", "left_collar", "left_shoulder", "left_elbow",
         "left_wrist", "left_hand"),
        ("left", "right"),
    ),  # fmt: skip
    "biped": _names(
        ("Bip01 Pelvis", "Bip01 Spine", "Bip01 Spine1", "Bip01 Spine2", "Bip01 Neck", "Bip01 Head"),
        ("Bip01 L Thigh", "Bip01 L Calf", "Bip01 L Foot", "Bip01 L Toe0", "Bip01 L Clavicle", "Bip01 L UpperArm",
         "Bip01 L Forearm", "Bip01 L Hand", "Bip01 L Finger2"),
        (" L ", " R "),
    ),  # fmt: skip
    "daz_like": _names(
        ("hip", "abdomenLower", "abdomenUpper", "chestUpper", "neckLower", "head"),
        ("lThigh", "lShin", "lFoot", "lToe", "lCollar", "lShldr", "lForeArm", "lHand", "lMid1"),
        ("l", "r"),
    ),
}


def _rest(yaw_deg: float = 0.0, height: float = 1.75) -> np.ndarray:
    """(24, 3) our body's rest joints, arms lowered a bit, turned by ``yaw_deg`` about z."""
    pose = np.zeros(POSE_DIM)
    pose[6 + 3 * 16 + 0] = -1.0  # lower the left upper arm (about x)
    pose[6 + 3 * 17 + 0] = 1.0
    pose[6 + 3 * 4 + 1] = 0.3  # a little knee flexion
    pose[6 + 3 * 5 + 1] = 0.3
    P = joint_positions(Body(height), pose)
    a = np.deg2rad(yaw_deg)
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    return P @ R.T


def build_rig(
    names: dict[int, str], *, yaw_deg: float = 0.0, extras: bool = True, frames: int = 1
) -> tuple[SkeletalMotion, dict[int, str]]:
    """A SkeletalMotion with our tree renamed (plus twist bones, fingers, end sites) and the rig
    name each landmark should map to."""
    P = _rest(yaw_deg)
    rows: list[tuple[str, int, np.ndarray]] = []
    index: dict[int, int] = {}
    for j in range(24):
        parent = -1 if PARENTS[j] < 0 else index[int(PARENTS[j])]
        if j in (22, 23) and not extras:
            continue
        index[j] = len(rows)
        rows.append((names[j], parent, P[j]))
        if extras and j in (1, 2, 16, 17):  # a twist bone at mid-limb, a leaf
            child = {1: 4, 2: 5, 16: 18, 17: 19}[j]
            rows.append((f"{names[j]}Twist", index[j], 0.5 * (P[j] + P[child])))
        if extras and j in (20, 21):  # an index and a thumb besides the middle finger (22/23)
            rows.append((f"{names[j]}Index1", index[j], P[j + 2] + 0.02 * np.array([0, 0, 1.0])))
            rows.append((f"{names[j]}Thumb1", index[j], P[j] + 0.03 * np.array([1.0, 0, 0])))
        if extras and j == 15:
            rows.append((f"{names[j]}_end", index[j], P[15] + np.array([0, 0, 0.2])))
    expected = {j: names[j] for j in MAIN}
    if extras:
        expected[22], expected[23] = names[22], names[23]
    pos = np.array([r[2] for r in rows])[None].repeat(frames, axis=0)
    sk = SkeletalMotion(
        names=tuple(r[0] for r in rows), parents=np.array([r[1] for r in rows]), positions=pos, fps=30.0, source="rig"
    )
    return sk, expected


@pytest.mark.parametrize("rig", sorted(RIGS))
def test_every_naming_convention_maps_to_the_right_landmarks(rig: str) -> None:
    sk, expected = build_rig(RIGS[rig], yaw_deg=37.0)
    table = find_table(sk.names, None, sk.parents, sk.positions)
    got = {j: v[0] for j, v in table.sources.items()}
    for j, name in expected.items():
        assert got.get(j) == name, f"{rig}: {JOINT_NAMES[j]} -> {got.get(j)}, expected {name}"
    assert table.pelvis_up and table.pelvis_up[0] in sk.names


@pytest.mark.parametrize("rig", ["mixamo", "unreal", "biped", "smpl"])
def test_names_only_map_without_positions(rig: str) -> None:
    sk, expected = build_rig(RIGS[rig])
    table = auto_table(sk.names, sk.parents, None)
    for j in (1, 2, 4, 5, 7, 8, 16, 17, 18, 19, 20, 21):
        assert table.sources[j] == (expected[j],), (rig, JOINT_NAMES[j])


@pytest.mark.parametrize("yaw", [0.0, 90.0, 200.0])
def test_meaningless_names_are_mapped_by_chain_structure_and_geometry(yaw: float) -> None:
    sk, expected = build_rig({j: f"joint{j + 1}" for j in range(24)}, yaw_deg=yaw, extras=False)
    table = auto_table(sk.names, sk.parents, sk.positions)
    for j in (1, 2, 4, 5, 7, 8, 10, 11, 16, 17, 18, 19, 20, 21):
        assert table.sources[j] == (f"joint{j + 1}",), JOINT_NAMES[j]
    assert table.sources[15] == ("joint16",)  # head


def test_unreadable_skeleton_fails_with_one_line() -> None:
    line = np.array([[[0, 0, 1.0], [0, 0, 0.5], [0, 0, 0]]])
    sk = SkeletalMotion(names=("a", "b", "c"), parents=np.array([-1, 0, 1]), positions=line, fps=30.0, source="x.bvh")
    with pytest.raises(RetargetError) as exc:
        retarget(sk)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("x.bvh: no landmark table fits this skeleton: could not find: left hip")
    assert "--map map.json" in msg
    with pytest.raises(KeyError, match="could not find: left hip, left knee, left ankle"):
        auto_table(["hips", "spine", "head"], [-1, 0, 1], None)


def test_name_side_conventions() -> None:
    cases = {
        "mixamorig:LeftUpLeg": ("l", "upleg"), "thigh.L": ("l", "thigh"), "Bip01 R Calf": ("r", "calf"),
        "lThigh": ("l", "thigh"), "upperarm_l": ("l", "upperarm"), "CC_Base_R_Forearm": ("r", "forearm"),
        "left_shoulder": ("l", "shoulder"), "Armature|RightHand": ("r", "hand"), "LFemur": ("l", "femur"),
        "lowerback": (None, "lowerback"), "Spine1": (None, "spine1"), "radius": (None, "radius"),
        "L_Wrist_End": ("l", "wristend"), "thigh_twist_01_R": ("r", "thightwist01"),
    }  # fmt: skip
    for name, want in cases.items():
        assert name_side(name) == want, name


def test_fixed_tables_come_first() -> None:
    sk, _ = build_rig({j: n for j, n in enumerate(JOINT_NAMES)}, extras=False)
    assert find_table(sk.names, None, sk.parents, sk.positions).family == "smpl"


def _write_map(tmp_path: Path, data: object, name: str = "map.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(data))
    return p


def test_map_file_overrides_and_fills_the_rest(tmp_path: Path) -> None:
    sk, expected = build_rig(RIGS["unreal"])
    path = _write_map(tmp_path, {"left_knee": ["calf_l", "thigh_l"], "neck": "spine_03", "pelvis_up": "spine_02"})
    manual = load_landmark_map(path)
    assert manual.sources[4] == ("calf_l", "thigh_l") and manual.pelvis_up == ("spine_02",)
    table = find_table(sk.names, None, sk.parents, sk.positions, landmark_map=path)
    assert table.family == "map+auto"
    assert table.sources[4] == ("calf_l", "thigh_l") and table.sources[12] == ("spine_03",)
    assert table.sources[5] == (expected[5],) and table.pelvis_up == ("spine_02",)
    full = {JOINT_NAMES[j]: expected[j] for j in MAIN} | {"pelvis_up": "spine_01"}
    complete = merge_tables(load_landmark_map(_write_map(tmp_path, full, "full.json")), None, sk.names)
    assert complete.family == "map" and complete.resolve(sk.names)[0][16] == ("upperarm_l",)


def test_map_file_errors_name_the_file_and_key(tmp_path: Path) -> None:
    sk, _ = build_rig(RIGS["unreal"])
    with pytest.raises(ValueError, match=r"bad\.json: unknown key 'left_kne'"):
        load_landmark_map(_write_map(tmp_path, {"left_kne": "calf_l"}, "bad.json"))
    with pytest.raises(ValueError, match=r"v\.json: 'L_knee' must be a joint name"):
        load_landmark_map(_write_map(tmp_path, {"L_knee": 3}, "v.json"))
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"broken\.json: not valid JSON \(line 1"):
        load_landmark_map(tmp_path / "broken.json")
    with pytest.raises(ValueError, match="cannot read the map file"):
        load_landmark_map(tmp_path / "missing.json")
    path = _write_map(tmp_path, {"left_knee": "calf_left"}, "lack.json")
    with pytest.raises(RetargetError, match=r"lack\.json: 'L_knee' names joint 'calf_left', which this skeleton lacks"):
        retarget(sk, landmark_map=path)


def test_auto_mapped_rig_retargets_and_retarget_error_rebuilds_the_table() -> None:
    sk, _ = build_rig(RIGS["mixamo"], yaw_deg=120.0, frames=4)
    motion = retarget(sk, fps_out=30.0)
    assert motion.meta["family"] == "auto"
    assert motion.meta["landmark_sources"]["L_shoulder"] == ["mixamorig:LeftArm"]
    assert motion.meta["landmark_error_mean"] < 0.02
    err = retarget_error(sk, motion)
    assert err["landmark_error_mean"] == pytest.approx(motion.meta["landmark_error_mean"], abs=1e-9)


REPLACE_BVH = """HIERARCHY
ROOT pelvis
{
  OFFSET 0 1.0 0
  CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
  JOINT thigh.L
  {
    OFFSET 0.1 0 0
    CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
    JOINT shin.L
    {
      OFFSET 0 -0.45 0
      CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
      End Site
      {
        OFFSET 0 -0.42 0
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.041667
0 0 0 0 0 0 0.1 0 0 0 0 0 0 -0.45 0 10 0 0
0.1 0 0 0 0 0 0.1 0.002 0 0 0 0 0 -0.45 0 20 0 0
0.2 0 0 0 0 0 0.1 0 0 0 0 0 0 -0.45 0 30 0 0
"""


def test_bvh_position_channels_that_replace_the_offset(tmp_path: Path) -> None:
    p = tmp_path / "rigify.bvh"
    p.write_text(REPLACE_BVH)
    m = read_bvh(p, unit="m", up="y")
    assert m.meta["position_channels"] == "replace offset"
    assert any("replacing the offset" in n for n in m.meta["notes"])
    thigh = np.linalg.norm(m.joint("shin.L") - m.joint("thigh.L"), axis=1)
    shin = np.linalg.norm(m.joint("shin.L_end") - m.joint("shin.L"), axis=1)
    np.testing.assert_allclose(thigh, 0.45, atol=1e-12)  # not 0.9: the channels are the translation
    np.testing.assert_allclose(shin, 0.42, atol=1e-12)
    np.testing.assert_allclose(m.joint("pelvis")[:, 2], 1.0, atol=1e-12)  # the root still adds
    # a conventional file (channels are deltas) is read as before
    q = tmp_path / "plain.bvh"
    q.write_text(REPLACE_BVH.replace("0 -0.45 0 10", "0 0 0 10").replace("0 -0.45 0 20", "0 0 0 20")
                 .replace("0 -0.45 0 30", "0 0 0 30"))  # fmt: skip
    assert read_bvh(q, unit="m", up="y").meta["position_channels"] == "add to offset"


needs_data = pytest.mark.skipif(not MOCAP.is_dir(), reason="../shared/data/mocap is absent")


@needs_data
@pytest.mark.parametrize("rel", ["sfu_accad/0005_Walking001.bvh", "reactidle/000_genuine.bvh"])
def test_real_rigs_retarget_within_3_cm(rel: str) -> None:
    path = MOCAP / rel
    if not path.is_file():
        pytest.skip(f"{rel} is absent")
    sk = read_bvh(path)
    sk = sk.subset(slice(0, int(round(2 * sk.fps))))
    motion = retarget(sk, fps_out=30.0)
    assert motion.meta["family"] == "auto"
    assert motion.meta["landmark_error_mean"] < 0.03
    assert 1.2 < motion.meta["height"] < 2.1
