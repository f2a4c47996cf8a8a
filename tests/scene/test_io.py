"""Scene files: JSON round trip and errors, built-in names, MJCF (hand-written and real furniture)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from embodied_pose.scene import (
    BUILTIN_SCENES,
    Box,
    Capsule,
    Cylinder,
    Scene,
    SceneError,
    Sphere,
    builtin_scene,
    load_scene,
    matrix_to_quat,
    primitive_sdf,
    save_scene,
    scene_from_dict,
    scene_from_mjcf,
    scene_sdf,
    scene_to_dict,
    yaw_matrix,
)

SHARED = Path(__file__).resolve().parents[2] / ".." / "shared"
FURNITURE = SHARED / "data" / "scenes" / "furniture_mujoco_mpc"


def mixed_scene() -> Scene:
    return Scene(
        (
            Box((1.5, 0.0, 0.36), (0.4, 0.6, 0.36), yaw=0.3, name="table"),
            Box((0.0, -2.0, 0.5), (0.2, 0.3, 0.1), quat=(0.9, 0.3, 0.3, 0.1)),
            Cylinder((-1.2, 0.5, 0.225), 0.2, 0.225, name="stool"),
            Cylinder((-1.0, -1.0, 0.3), 0.1, 0.3, quat=(math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)),
            Sphere((0.0, 2.0, 0.3), 0.3, name="ball"),
            Capsule((2.0, -1.0, 0.05), (2.0, 1.0, 0.05), 0.05, name="pipe"),
        ),
        name="mixed",
    )


def write_json(tmp_path: Path, data: object, name: str = "scene.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


# --------------------------------------------------------------------------------------------
# JSON
# --------------------------------------------------------------------------------------------


def test_json_round_trip(tmp_path: Path) -> None:
    scene = mixed_scene()
    path = tmp_path / "mixed.json"
    save_scene(scene, path)
    loaded = load_scene(path)
    assert loaded == scene
    assert loaded.floor
    raw = json.loads(path.read_text())
    assert raw["name"] == "mixed"
    assert raw["primitives"][0] == {
        "type": "box",
        "name": "table",
        "center": [1.5, 0.0, 0.36],
        "half_size": [0.4, 0.6, 0.36],
        "yaw": 0.3,
    }
    assert "yaw" not in raw["primitives"][1] and len(raw["primitives"][1]["quat"]) == 4
    assert set(raw["primitives"][5]) == {"type", "name", "a", "b", "radius"}


def test_documented_example_loads(tmp_path: Path) -> None:
    data = {
        "name": "my room",
        "primitives": [
            {"type": "box", "name": "table", "center": [1.5, 0, 0.36], "half_size": [0.4, 0.6, 0.36], "yaw": 0.3},
            {"type": "cylinder", "center": [-1.2, 0.5, 0.225], "radius": 0.2, "half_height": 0.225},
            {"type": "sphere", "center": [0, 2, 0.3], "radius": 0.3},
            {"type": "capsule", "a": [2, -1, 0.05], "b": [2, 1, 0.05], "radius": 0.05},
        ],
    }
    scene = load_scene(write_json(tmp_path, data))
    assert [p.kind for p in scene.primitives] == ["box", "cylinder", "sphere", "capsule"]
    assert scene.primitives[0] == mixed_scene().primitives[0]
    # optional yaw defaults to 0, integers are accepted as numbers
    box = load_scene(
        write_json(tmp_path, {"primitives": [{"type": "box", "center": [0, 0, 1], "half_size": [1, 1, 1]}]})
    )
    assert box.primitives[0].yaw == 0.0 and box.primitives[0].quat is None


def test_empty_primitives_is_floor_only(tmp_path: Path) -> None:
    scene = load_scene(write_json(tmp_path, {"primitives": []}))
    assert scene.primitives == () and scene.floor
    assert scene_sdf(scene, np.array([3.0, 1.0, 0.4])) == pytest.approx(0.4)


@pytest.mark.parametrize(
    ("data", "pattern"),
    [
        (
            {
                "primitives": [
                    {"type": "sphere", "center": [0, 0, 1], "radius": 1},
                    {"type": "sphere", "center": [0, 0, 1]},
                ]
            },
            r"primitives\[1\]: sphere: field 'radius': missing",
        ),
        (
            {"primitives": [{"type": "box", "name": "desk", "center": [0, 0, 1], "half_size": "big"}]},
            r"primitives\[0\]: box 'desk': field 'half_size': expected a list of 3 numbers",
        ),
        (
            {"primitives": [{"type": "sphere", "center": [0, 0, 1], "radius": "1"}]},
            r"primitives\[0\]: sphere: field 'radius': expected a number",
        ),
        (
            {"primitives": [{"type": "sphere", "center": [0, 0, 1], "radius": True}]},
            r"field 'radius': expected a number",
        ),
        (
            {"primitives": [{"type": "cone", "center": [0, 0, 1]}]},
            r"primitives\[0\]: field 'type': unknown primitive type 'cone'",
        ),
        ({"primitives": [{"center": [0, 0, 1]}]}, r"primitives\[0\]: field 'type': missing"),
        (
            {"primitives": [{"type": "capsule", "a": [0, 0], "b": [1, 0, 0], "radius": 0.1}]},
            r"primitives\[0\]: capsule: field 'a': expected 3 numbers, got 2",
        ),
        (
            {"primitives": [{"type": "box", "center": [0, 0, 1], "half_size": [1, 1, 1], "quat": [1, 0, 0]}]},
            r"field 'quat': expected 4 numbers, got 3",
        ),
        (
            {"primitives": [{"type": "cylinder", "name": "c", "center": [0, 0, 1], "radius": 0.0, "half_height": 1}]},
            r"primitives\[0\]: cylinder 'c': field 'radius': must be > 0",
        ),
        (
            {"primitives": [{"type": "box", "center": [0, 0, 1], "half_size": [1, -1, 1]}]},
            r"primitives\[0\]: box: field 'half_size': every entry must be > 0",
        ),
        (
            {"primitives": [{"type": "box", "center": [0, 0, 1], "half_size": [1, 1, 1], "quat": [0, 0, 0, 0]}]},
            r"field 'quat': quaternion is zero",
        ),
        (
            {"primitives": [{"type": "sphere", "center": [0, 0, 1], "radius": 1, "colour": "red"}]},
            r"primitives\[0\]: sphere: field 'colour': unknown field",
        ),
        ({"primitives": [], "floor": False}, r"field 'floor': .*cannot be removed"),
        ({"primitive": []}, r"field 'primitive': unknown top-level field"),
        ({}, r"field 'primitives': missing"),
        ({"primitives": {"type": "sphere"}}, r"field 'primitives': expected a list"),
        ([1, 2, 3], r"expected a JSON object"),
        ({"primitives": [42]}, r"primitives\[0\]: expected an object"),
    ],
)
def test_json_errors_name_file_index_and_field(tmp_path: Path, data: object, pattern: str) -> None:
    path = write_json(tmp_path, data, "bad_scene.json")
    with pytest.raises(SceneError, match=pattern) as info:
        load_scene(path)
    assert str(info.value).startswith(str(path))


def test_not_json(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"primitives": [')
    with pytest.raises(SceneError, match=r"broken\.json: not JSON \(.* line 1"):
        load_scene(path)
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(SceneError, match=r"binary\.json: not JSON"):
        load_scene(binary)


def test_names_and_missing_files(tmp_path: Path) -> None:
    assert load_scene("office") == builtin_scene("office")
    with pytest.raises(SceneError, match=r"unknown scene 'kitchen'.*valid names: empty, office"):
        load_scene("kitchen")
    with pytest.raises(SceneError, match=r"no such scene file"):
        load_scene(tmp_path / "absent.json")
    other = tmp_path / "scene.yaml"
    other.write_text("primitives: []")
    with pytest.raises(SceneError, match=r"expected \.json or \.xml"):
        load_scene(other)
    with pytest.raises(SceneError, match=r"writes JSON"):
        save_scene(Scene(()), tmp_path / "scene.xml")
    with pytest.raises(SceneError, match=r"without the floor"):
        scene_to_dict(Scene((), floor=False))
    assert set(BUILTIN_SCENES) >= {"empty", "office", "living_room", "library", "step"}


def test_scene_from_dict_default_source() -> None:
    with pytest.raises(SceneError, match=r"^<scene>: primitives\[0\]"):
        scene_from_dict({"primitives": [{"type": "sphere"}]})


# --------------------------------------------------------------------------------------------
# MJCF
# --------------------------------------------------------------------------------------------

TINY_MJCF = """
<mujoco model="tiny">
  <compiler angle="degree"/>
  <default><geom rgba="1 0 0 1"/></default>
  <worldbody>
    <geom name="ground" type="plane" size="5 5 0.1"/>
    <body name="base" pos="1 0 0.5" euler="0 0 90">
      <freejoint/>
      <geom name="slab" type="box" size="0.3 0.1 0.05"/>
      <geom name="ball" type="sphere" pos="0 0.3 0" size="0.08"/>
      <body name="arm" pos="0.2 0 0.1" quat="0.7071068 0 0.7071068 0">
        <geom name="rod" type="capsule" fromto="0 0 0 0 0 0.4" size="0.02"/>
        <geom name="can" type="cylinder" pos="0 0 0.2" size="0.05 0.1"/>
        <geom name="spun" type="box" pos="0 0 0.3" size="0.1 0.2 0.3" euler="30 0 0"/>
        <geom name="tilted" type="box" pos="0 0 0.3" size="0.1 0.2 0.3" euler="0 30 0"/>
      </body>
    </body>
  </worldbody>
  <keyframe><key name="wrong_size" qpos="1 2 3"/></keyframe>
</mujoco>
"""


def test_tiny_mjcf_poses() -> None:
    scene = scene_from_mjcf(TINY_MJCF, source="tiny.xml")
    assert scene.name == "tiny" and scene.floor
    assert [(p.kind, p.name) for p in scene.primitives] == [
        ("box", "slab"),
        ("sphere", "ball"),
        ("capsule", "rod"),
        ("cylinder", "can"),
        ("box", "spun"),
        ("box", "tilted"),
    ]
    slab, ball, rod, can, spun, tilted = scene.primitives
    # base: pos (1, 0, 0.5), rotated +90 deg about z: local x -> world y
    assert slab.quat is None and slab.center == pytest.approx((1.0, 0.0, 0.5))
    assert slab.half_size == pytest.approx((0.3, 0.1, 0.05))
    assert abs(math.cos(slab.yaw)) == pytest.approx(0.0, abs=1e-6)  # yaw = +-90 deg (same box)
    assert ball.center == pytest.approx((0.7, 0.0, 0.5)) and ball.radius == pytest.approx(0.08)
    # arm: origin (1, 0.2, 0.6), Rz(90) Ry(90): local z -> world +y
    ends = sorted([rod.a, rod.b], key=lambda e: e[1])  # MuJoCo may orient the segment either way
    assert ends[0] == pytest.approx((1.0, 0.2, 0.6), abs=1e-6) and ends[1] == pytest.approx((1.0, 0.6, 0.6), abs=1e-6)
    assert rod.radius == pytest.approx(0.02)
    assert can.center == pytest.approx((1.0, 0.4, 0.6), abs=1e-6)
    assert can.quat is not None and can.rotation()[:, 2] == pytest.approx([0.0, 1.0, 0.0], abs=1e-6)
    # "spun" turns about the arm's local x = world -z: still a yaw box, half sizes reordered
    assert spun.quat is None and spun.half_size == pytest.approx((0.2, 0.3, 0.1))
    assert spun.center == pytest.approx((1.0, 0.5, 0.6), abs=1e-6)
    assert tilted.quat is not None  # a general rotation is kept as a quaternion
    c, s = math.cos(math.radians(120)), math.sin(math.radians(120))
    tilt_rot = yaw_matrix(math.pi / 2) @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])  # Rz(90) Ry(90 + 30)
    np.testing.assert_allclose(tilted.rotation(), tilt_rot, atol=1e-6)
    rng = np.random.default_rng(0)
    pts = rng.uniform([0.5, -0.2, 0.1], [1.5, 1.0, 1.1], size=(500, 3))
    reference = Scene(
        (
            Box((1.0, 0.0, 0.5), (0.3, 0.1, 0.05), yaw=math.pi / 2),
            Sphere((0.7, 0.0, 0.5), 0.08),
            Capsule((1.0, 0.2, 0.6), (1.0, 0.6, 0.6), 0.02),
            Cylinder((1.0, 0.4, 0.6), 0.05, 0.1, quat=(math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)),
            Box((1.0, 0.5, 0.6), (0.3, 0.2, 0.1), yaw=math.pi / 2 - math.pi / 6),
            Box((1.0, 0.5, 0.6), (0.1, 0.2, 0.3), quat=tuple(matrix_to_quat(tilt_rot))),
        )
    )
    for prim, ref in zip(scene.primitives, reference.primitives, strict=True):
        np.testing.assert_allclose(primitive_sdf(prim, pts), primitive_sdf(ref, pts), atol=1e-6, err_msg=prim.name)


def test_mjcf_file_load_and_errors(tmp_path: Path) -> None:
    path = tmp_path / "tiny_scene.xml"
    path.write_text(TINY_MJCF)
    scene = load_scene(path)
    assert scene.name == "tiny_scene" and len(scene) == 6
    bad = tmp_path / "blob.xml"
    bad.write_text('<mujoco><worldbody><geom name="egg" type="ellipsoid" size="0.1 0.2 0.3"/></worldbody></mujoco>')
    with pytest.raises(SceneError, match=r"blob\.xml: geom 0 \('egg'\): unsupported geom type 'ellipsoid'"):
        load_scene(bad)
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody>")
    with pytest.raises(SceneError, match=r"broken\.xml: not valid XML"):
        load_scene(broken)
    invalid = tmp_path / "invalid.xml"
    invalid.write_text('<mujoco><worldbody><geom type="box" size="1"/><geom type="dodecahedron"/></worldbody></mujoco>')
    with pytest.raises(SceneError, match=r"invalid\.xml: MuJoCo could not compile"):
        load_scene(invalid)


FURNITURE_FILES = ["armchair", "bed", "bench", "dining_chair", "stool", "table"]


@pytest.fixture(scope="module")
def furniture() -> dict[str, Scene]:
    if not FURNITURE.is_dir():
        pytest.skip(f"shared furniture scenes not found at {FURNITURE}")
    return {name: load_scene(FURNITURE / f"{name}.xml") for name in FURNITURE_FILES}


def test_every_furniture_file_loads(furniture: dict[str, Scene]) -> None:
    counts = {name: len(scene) for name, scene in furniture.items()}
    assert counts == {"armchair": 5, "bed": 3, "bench": 4, "dining_chair": 6, "stool": 1, "table": 5}
    for name, scene in furniture.items():
        assert scene.name == name and scene.floor
        for prim in scene.primitives:
            lo, hi = prim.aabb()
            if name == "stool":
                # the file's stool is a cylinder centred on the floor: half of it is below z = 0
                assert lo[2] == pytest.approx(-0.4) and hi[2] == pytest.approx(0.4)
                continue
            assert lo[2] >= -0.01, f"{name}/{prim.name} reaches z = {lo[2]:.3f}"
            assert hi[2] <= 1.2


def test_table_is_upright(furniture: dict[str, Scene]) -> None:
    table = furniture["table"]
    top = next(p for p in table.primitives if p.name == "top")
    assert isinstance(top, Box)
    # the body is rotated 180 deg about y, so the top (local z = -0.6) ends up above the legs
    assert top.center[2] == pytest.approx(0.65, abs=1e-6)
    assert top.quat is None and top.half_size == pytest.approx((0.35, 0.55, 0.05))
    legs = [p for p in table.primitives if p.name and p.name.startswith("table_leg")]
    assert len(legs) == 4
    for leg in legs:
        lo, hi = leg.aabb()
        assert lo[2] == pytest.approx(0.0, abs=1e-6) and hi[2] == pytest.approx(0.64, abs=1e-6)


def test_armchair_back_is_tilted(furniture: dict[str, Scene]) -> None:
    back = next(p for p in furniture["armchair"].primitives if p.name == "back")
    assert isinstance(back, Box) and back.quat is not None
    # tilted back by about 20.5 degrees about y (file quat 0.984 0 -0.178 0, normalised)
    tilt = math.degrees(2 * math.acos(back.quat[0]))
    assert tilt == pytest.approx(20.5, abs=0.2)
