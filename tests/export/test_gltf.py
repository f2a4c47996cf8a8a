"""The .glb export: the Khronos validator's verdict, and the file read back by pygltflib (an independent reader)
with the node hierarchy evaluated here against the result's joints."""

from __future__ import annotations

import dataclasses
import json
import struct
import subprocess

import numpy as np
import pytest

from embodied_pose.body.kinematics import forward_kinematics
from embodied_pose.body.rotations import axis_angle_to_matrix
from embodied_pose.export.axes import Z_UP_TO_Y_UP
from embodied_pose.export.gltf import (
    box_mesh,
    capsule_mesh,
    cylinder_mesh,
    glb_bytes,
    joint_rotations,
    sphere_mesh,
    write_glb,
)
from embodied_pose.motion.motion import MotionError

_VALIDATE_JS = """
const validator = require(process.argv[2]);
const bytes = new Uint8Array(require("fs").readFileSync(process.argv[3]));
validator.validateBytes(bytes, {maxIssues: 0})
    .then((report) => console.log(JSON.stringify(report)))
    .catch((error) => { console.error(String(error)); process.exit(2); });
"""

_COMPONENT_DTYPES = {5120: "i1", 5121: "u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def _validate(gltf_validator, data: bytes, tmp_path) -> dict:
    """The Khronos validator's report on a .glb's bytes. -> the report (dict)"""
    node, package = gltf_validator
    script, glb = tmp_path / "validate.js", tmp_path / "export.glb"
    script.write_text(_VALIDATE_JS)
    glb.write_bytes(data)
    run = subprocess.run([node, str(script), str(package), str(glb)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


def _issue_lines(report: dict) -> str:
    return "\n".join(f"{m['severity']} {m['code']} {m.get('pointer', '')}: {m['message']}"
                     for m in report["issues"]["messages"])


def _load(data: bytes):
    from pygltflib import GLTF2

    return GLTF2.load_from_bytes(data)


def _read_accessor(gltf, blob: bytes, index: int) -> np.ndarray:
    """Accessor `index` as an array (count, components) (no byteStride in these files)."""
    acc = gltf.accessors[index]
    view = gltf.bufferViews[acc.bufferView]
    assert view.byteStride is None
    width = _TYPE_SIZES[acc.type]
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    dtype = np.dtype(_COMPONENT_DTYPES[acc.componentType])
    return np.frombuffer(blob, dtype=dtype, count=acc.count * width, offset=start).reshape(acc.count, width)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    """glTF quaternion (x, y, z, w) -> (3, 3), written out here independently of the package."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _node_local(node, overrides: dict) -> np.ndarray:
    """A node's local 4x4 matrix from its TRS, with animated values from `overrides` {path: value}."""
    M = np.eye(4)
    if node.matrix is not None:
        return np.array(node.matrix, dtype=float).reshape(4, 4).T
    t = overrides.get("translation", node.translation)
    r = overrides.get("rotation", node.rotation)
    if r is not None:
        M[:3, :3] = _quat_matrix(r)
    if node.scale is not None:
        M[:3, :3] = M[:3, :3] @ np.diag(node.scale)
    if t is not None:
        M[:3, 3] = t
    return M


def _globals(gltf, blob: bytes, frame: int | None) -> dict[int, np.ndarray]:
    """World 4x4 matrix of every node of the scene, at keyframe `frame` of the first animation (None: the
    nodes' static TRS)."""
    overrides: dict[int, dict] = {}
    if frame is not None:
        animation = gltf.animations[0]
        for channel in animation.channels:
            sampler = animation.samplers[channel.sampler]
            values = _read_accessor(gltf, blob, sampler.output)
            overrides.setdefault(channel.target.node, {})[channel.target.path] = values[frame]
    world: dict[int, np.ndarray] = {}

    def visit(index: int, parent: np.ndarray) -> None:
        world[index] = parent @ _node_local(gltf.nodes[index], overrides.get(index, {}))
        for child in gltf.nodes[index].children or []:
            visit(child, world[index])

    for index in gltf.scenes[gltf.scene].nodes:
        visit(index, np.eye(4))
    return world


def _named(gltf, name: str) -> int:
    return next(i for i, n in enumerate(gltf.nodes) if n.name == name)


@pytest.fixture(scope="module")
def office_glb(office_result):
    scene, camera, result = office_result
    return glb_bytes(result, scene=scene, camera=camera)


def test_khronos_validator_finds_no_errors_or_warnings_in_the_office_export(office_glb, gltf_validator, tmp_path):
    report = _validate(gltf_validator, office_glb, tmp_path)
    issues = report["issues"]
    assert issues["numErrors"] == 0, _issue_lines(report)
    assert issues["numWarnings"] == 0, _issue_lines(report)
    info = report["info"]
    assert info["animationCount"] == 1 and info["hasSkins"] and info["materialCount"] == 3


def test_export_without_scene_or_camera_validates(office_result, gltf_validator, tmp_path):
    _, _, result = office_result
    data = glb_bytes(result)
    report = _validate(gltf_validator, data, tmp_path)
    assert report["issues"]["numErrors"] == 0, _issue_lines(report)
    assert report["issues"]["numWarnings"] == 0, _issue_lines(report)
    gltf = _load(data)
    assert not gltf.cameras and [n.name for n in gltf.nodes if n.mesh is not None] == ["body"]


def test_one_frame_and_every_primitive_kind_validate(office_result, gltf_validator, tmp_path):
    from embodied_pose.scene.primitives import Box, Capsule, Cylinder, Scene, Sphere

    _, camera, result = office_result
    one = dataclasses.replace(result, **{f: getattr(result, f)[:1] for f in ("pose", "joints", "coasted", "failed")})
    tilt = (np.cos(0.2), np.sin(0.2), 0.0, 0.0)
    scene = Scene((Box((1.0, 0.0, 0.5), (0.2, 0.3, 0.5), quat=tilt), Sphere((0.0, 1.0, 0.3), 0.3, name="ball"),
                   Cylinder((2.0, 0.0, 0.4), 0.2, 0.4, quat=tilt), Capsule((0.0, -1.0, 0.2), (0.5, -1.0, 0.9), 0.1)),
                  floor=False)
    data = glb_bytes(one, scene=scene, camera=camera)
    report = _validate(gltf_validator, data, tmp_path)
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0, _issue_lines(report)
    gltf = _load(data)
    blob = gltf.binary_blob()
    nodes = [n for n in gltf.nodes if n.mesh is not None]
    assert [n.name for n in nodes] == ["body", "box_0", "ball", "cylinder_2", "capsule_3"]  # no floor
    box, ball, cylinder, capsule = scene.primitives
    world = {}
    for node in nodes[1:]:  # the primitives' vertices in z-up world coordinates, by their nodes' TRS
        local = _read_accessor(gltf, blob, gltf.meshes[node.mesh].primitives[0].attributes.POSITION)
        world[node.name] = local @ _node_local(node, {})[:3, :3].T + node.translation
    np.testing.assert_allclose(np.abs((world["box_0"] - box.center) @ box.rotation()), np.tile(box.half_size, (24, 1)),
                               atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(world["ball"] - ball.center, axis=1), ball.radius, atol=1e-6)
    along = (world["cylinder_2"] - cylinder.center) @ cylinder.rotation()
    assert np.abs(along[:, 2]).max() == pytest.approx(cylinder.half_height, abs=1e-6)
    assert np.linalg.norm(along[:, :2], axis=1).max() == pytest.approx(cylinder.radius, abs=1e-6)
    a, u = np.array(capsule.a), np.subtract(capsule.b, capsule.a)
    s = np.clip((world["capsule_3"] - a) @ u / (u @ u), 0.0, 1.0)
    dist = np.linalg.norm(world["capsule_3"] - (a + s[:, None] * u), axis=1)
    np.testing.assert_allclose(dist, capsule.radius, atol=1e-6)


def test_glb_container_is_aligned_and_the_json_names_the_generator(office_glb):
    import embodied_pose

    magic, version, length = struct.unpack_from("<III", office_glb, 0)
    assert (magic, version, length) == (0x46546C67, 2, len(office_glb))
    json_length, json_type = struct.unpack_from("<II", office_glb, 12)
    bin_length, bin_type = struct.unpack_from("<II", office_glb, 20 + json_length)
    assert json_type == 0x4E4F534A and bin_type == 0x004E4942
    assert json_length % 4 == 0 and bin_length % 4 == 0 and 28 + json_length + bin_length == len(office_glb)
    doc = json.loads(office_glb[20:20 + json_length])
    assert doc["asset"] == {"version": "2.0", "generator": f"embodied-pose {embodied_pose.__version__}"}
    assert all(view["byteOffset"] % 4 == 0 for view in doc["bufferViews"])
    assert doc["buffers"] == [{"byteLength": bin_length}]


def test_node_hierarchy_reproduces_the_result_joints_in_y_up(office_result, office_glb):
    _, _, result = office_result
    gltf = _load(office_glb)
    blob = gltf.binary_blob()
    skin = gltf.skins[0]
    assert [gltf.nodes[i].name for i in skin.joints][:3] == ["pelvis", "L_hip", "R_hip"]
    assert skin.skeleton == skin.joints[0]
    root = gltf.nodes[gltf.scenes[gltf.scene].nodes[0]]
    assert root.name == "z_up_to_y_up"
    np.testing.assert_allclose(_quat_matrix(root.rotation), Z_UP_TO_Y_UP, atol=1e-12)

    sampler = gltf.animations[0].samplers[0]
    times = _read_accessor(gltf, blob, sampler.input)[:, 0]
    np.testing.assert_allclose(times, np.arange(len(result)) / result.fps_input, atol=1e-5)
    assert sampler.interpolation == "LINEAR"
    kin = forward_kinematics(result.body, result.pose)
    T = len(result)
    for t in sorted({0, 1, T // 3, T // 2, T - 1}):
        world = _globals(gltf, blob, t)
        got = np.array([world[i][:3, 3] for i in skin.joints])
        np.testing.assert_allclose(got, result.joints[t] @ Z_UP_TO_Y_UP.T, atol=1e-3)
        rot = np.array([world[i][:3, :3] for i in skin.joints])
        np.testing.assert_allclose(rot, Z_UP_TO_Y_UP @ kin.rotations[t], atol=1e-5)

    rotations = [ch for ch in gltf.animations[0].channels if ch.target.path == "rotation"]
    assert len(rotations) == 24
    for channel in rotations:
        q = _read_accessor(gltf, blob, gltf.animations[0].samplers[channel.sampler].output)
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
        assert np.all(np.sum(q[1:] * q[:-1], axis=1) >= 0.0), "consecutive quaternions flip sign"


def test_skin_binds_the_rest_pose_and_every_vertex_to_one_joint(office_result, office_glb):
    _, _, result = office_result
    gltf = _load(office_glb)
    blob = gltf.binary_blob()
    skin = gltf.skins[0]
    ibm = _read_accessor(gltf, blob, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    root = _globals(gltf, blob, None)[gltf.scenes[gltf.scene].nodes[0]]
    rest = {i: np.linalg.inv(root) @ m for i, m in _globals(gltf, blob, None).items()}  # inside the root node
    for k, joint in enumerate(skin.joints):
        np.testing.assert_allclose(ibm[k] @ rest[joint], np.eye(4), atol=1e-6)

    body = gltf.nodes[_named(gltf, "body")]
    assert body.skin == 0 and body.translation is None and body.rotation is None and body.matrix is None
    attributes = gltf.meshes[body.mesh].primitives[0].attributes
    positions = _read_accessor(gltf, blob, attributes.POSITION)
    weights = _read_accessor(gltf, blob, attributes.WEIGHTS_0)
    joints = _read_accessor(gltf, blob, attributes.JOINTS_0)
    assert len(positions) > 0 and len(weights) == len(joints) == len(positions)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-6)
    assert joints.max() < 24 and len(np.unique(joints[:, 0])) == 24
    # each joint's vertices lie on its capsule: within the radius (plus tessellation slack) of its axis
    a, b, r = result.body.capsules
    for j in (0, 4, 15, 22):
        p = positions[joints[:, 0] == j] - result.body.rest_joints[j]
        u = b[j] - a[j]
        s = np.clip((p - a[j]) @ u / (u @ u), 0.0, 1.0)
        dist = np.linalg.norm(p - (a[j] + s[:, None] * u), axis=1)
        assert np.all(dist <= r[j] * 1.0001) and np.all(dist >= r[j] * 0.95)


def test_camera_node_looks_along_the_camera_axis(office_result, office_glb):
    scene, camera, _ = office_result
    gltf = _load(office_glb)
    blob = gltf.binary_blob()
    index = _named(gltf, "camera")
    node = gltf.nodes[index]
    perspective = gltf.cameras[node.camera].perspective
    assert perspective.yfov == pytest.approx(camera.fov_y)
    assert perspective.aspectRatio == pytest.approx(camera.width / camera.height)
    inner = _quat_matrix(node.rotation)  # z-up, below the root
    np.testing.assert_allclose(inner @ [0.0, 0.0, -1.0], camera.forward, atol=1e-9)
    np.testing.assert_allclose(inner @ [0.0, -1.0, 0.0], camera.R[1], atol=1e-9)  # glTF -y = image down
    np.testing.assert_allclose(node.translation, camera.center, atol=1e-9)
    world = _globals(gltf, blob, 0)[index]
    np.testing.assert_allclose(world[:3, 3], Z_UP_TO_Y_UP @ camera.center, atol=1e-9)

    names = {n.name for n in gltf.nodes}
    assert len([n for n in gltf.nodes if n.mesh is not None]) == len(scene.primitives) + 2  # + floor + body
    assert all((p.name or f"{p.kind}_{i}") in names for i, p in enumerate(scene.primitives))


def test_notes_say_when_the_camera_distortion_cannot_be_shown(office_result, tmp_path):
    _, camera, result = office_result
    result = dataclasses.replace(result, coasted=np.zeros(len(result), bool), failed=np.zeros(len(result), bool))
    distorted = dataclasses.replace(camera, dist=np.array([-0.1, 0.01, 0.0, 0.0, 0.0]))
    notes = write_glb(result, tmp_path / "distorted.glb", camera=distorted)
    assert len(notes) == 1 and "distortion" in notes[0]
    extras = _load((tmp_path / "distorted.glb").read_bytes()).cameras[0].extras
    assert extras["dist"] == pytest.approx([-0.1, 0.01, 0.0, 0.0, 0.0]) and extras["width"] == camera.width
    assert write_glb(result, tmp_path / "pinhole.glb", camera=dataclasses.replace(camera, dist=None)) == []


def test_floor_top_is_z0_and_covers_the_trajectory(office_result, office_glb):
    _, _, result = office_result
    gltf = _load(office_glb)
    blob = gltf.binary_blob()
    node = gltf.nodes[_named(gltf, "floor")]
    positions = _read_accessor(gltf, blob, gltf.meshes[node.mesh].primitives[0].attributes.POSITION)
    world = positions + node.translation
    assert world[:, 2].max() == pytest.approx(0.0, abs=1e-6)
    xy = result.joints[..., :2].reshape(-1, 2)
    assert np.all(world[:, :2].min(axis=0) < xy.min(axis=0) - 0.5)
    assert np.all(world[:, :2].max(axis=0) > xy.max(axis=0) + 0.5)


def test_unobserved_frames_are_in_the_animation_extras_and_the_notes(office_result, tmp_path):
    _, _, result = office_result
    coasted = np.zeros(len(result), bool)
    coasted[[3, 4, 5, 40]] = True
    failed = np.zeros(len(result), bool)
    failed[[20, 21]] = True
    marked = dataclasses.replace(result, coasted=coasted, failed=failed, init_frame=3)
    path = tmp_path / "out" / "estimate.glb"
    notes = write_glb(marked, path)
    data = path.read_bytes()
    assert data == glb_bytes(marked)  # deterministic, and the file is the whole export
    extras = _load(data).animations[0].extras
    assert extras["coasted_frames"] == [3, 4, 5, 40] and extras["failed_frames"] == [20, 21]
    assert extras["init_frame"] == 3 and extras["fps"] == pytest.approx(result.fps_input)
    assert any("coasted" in n and "3-5, 40" in n for n in notes), notes
    assert any("failed" in n and "20-21" in n for n in notes), notes
    assert all("\n" not in n for n in notes)

    clean = dataclasses.replace(result, coasted=np.zeros(len(result), bool), failed=np.zeros(len(result), bool))
    assert write_glb(clean, tmp_path / "clean.glb") == []
    extras = _load((tmp_path / "clean.glb").read_bytes()).animations[0].extras
    assert extras["coasted_frames"] == [] and extras["failed_frames"] == []


def test_bad_results_raise_a_motion_error_naming_field_and_frame(office_result, tmp_path):
    _, _, result = office_result
    empty = dataclasses.replace(result, pose=result.pose[:0], joints=result.joints[:0],
                                coasted=result.coasted[:0], failed=result.failed[:0])
    with pytest.raises(MotionError, match="'pose' has zero frames"):
        glb_bytes(empty)
    pose = result.pose.copy()
    pose[7, 12] = np.nan
    with pytest.raises(MotionError, match=r"'pose' is not finite at frame 7 \(column 12"):
        write_glb(dataclasses.replace(result, pose=pose), tmp_path / "bad.glb")
    assert not (tmp_path / "bad.glb").exists()
    with pytest.raises(MotionError, match="'fps_input'"):
        glb_bytes(dataclasses.replace(result, fps_input=0.0))


@pytest.mark.parametrize("mesh", [box_mesh(np.array([0.3, 0.2, 0.1])), capsule_mesh(0.4, 0.1), capsule_mesh(0.0, 0.1),
                                  sphere_mesh(0.5), cylinder_mesh(0.2, 0.6)], ids=["box", "capsule", "ball", "sphere",
                                                                                  "cylinder"])
def test_primitive_meshes_are_closed_with_outward_unit_normals(mesh):
    tri = mesh.positions[mesh.indices]
    face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(np.linalg.norm(face, axis=1) > 1e-9), "degenerate triangles"
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-12)
    assert np.all(np.einsum("fc,fc->f", face, mesh.normals[mesh.indices].mean(axis=1)) > 0), "faces wound inwards"
    # closed: the signed volumes of the faces' cones about any two points agree (a hole would change it)
    volume = [np.einsum("fc,fc->f", tri[:, 0] - o, np.cross(tri[:, 1] - o, tri[:, 2] - o)).sum() / 6
              for o in (np.zeros(3), np.array([5.0, -3.0, 2.0]))]
    assert volume[0] > 0 and volume[0] == pytest.approx(volume[1], rel=1e-9)


def test_joint_rotations_keep_quaternion_signs_continuous_through_half_turns():
    yaw = np.deg2rad(np.linspace(150.0, 330.0, 13))  # the pelvis turns on; its axis-angle wraps at 180 deg
    wrapped = (yaw + np.pi) % (2 * np.pi) - np.pi
    pose = np.zeros((len(yaw), 75))
    pose[:, 5] = wrapped
    pose[:, 6 + 3 * 14] = 0.3 * np.sin(yaw)  # L_shoulder wobbles
    q = joint_rotations(pose)
    assert q.shape == (len(yaw), 24, 4)
    assert np.all(np.sum(q[1:] * q[:-1], axis=-1) >= 0.0)
    assert np.any(q[:, 0, 3] < 0), "the test should cross a sign flip"
    rotations = np.array([[_quat_matrix(qj) for qj in qt] for qt in q])
    np.testing.assert_allclose(rotations, axis_angle_to_matrix(pose[:, 3:].reshape(-1, 24, 3)), atol=1e-12)
