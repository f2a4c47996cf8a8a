"""A glTF 2.0 binary (.glb) of an estimate: the skinned capsule body, its animation, the scene and the camera.

Layout of the file (node tree of its one scene):

- ``z_up_to_y_up`` root node, rotation `Z_UP_TO_Y_UP` (-90 deg about x): everything below it stays in the
  project's z-up metres. Its children:
  - ``pelvis``: the 24 joint nodes (`JOINT_NAMES`, hierarchy `PARENTS`, rest translation `Body.offsets`),
    animated by the one animation (pelvis translation, every joint's rotation);
  - one node and mesh per scene primitive (named after the primitive, or kind + index), placed by its TRS;
    ``floor``, a thin box whose top is z = 0 under the trajectory and the primitives (plus a margin);
  - ``camera``: a perspective camera at the camera's pose.
- ``body``: the skinned mesh of the body's capsules (rest pose, every vertex bound with weight 1 to its joint).
  A skinned mesh is placed by its joints alone, so its node sits at the scene root, untransformed (the
  validator's NODE_SKINNED_MESH_NON_ROOT / _LOCAL_TRANSFORMS warn about anything else).

One buffer, the GLB's BIN chunk; every bufferView starts 4-byte aligned. The animation's ``extras`` list the
frames the observations did not steer (``coasted_frames``, ``failed_frames``), with ``fps`` and ``init_frame``.
Quaternions here are (w, x, y, z) as everywhere in the package; glTF's (x, y, z, w) only at the file boundary.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from embodied_pose.atomic_io import write_bytes_atomic
from embodied_pose.body.rotations import axis_angle_to_quaternion, frame_with_z_axis, matrix_to_quaternion
from embodied_pose.body.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS, POSE_DIM
from embodied_pose.export.axes import Z_UP_TO_Y_UP, frame_ranges, unobserved_frames
from embodied_pose.motion.motion import MotionError

if TYPE_CHECKING:
    from embodied_pose.camera import Camera
    from embodied_pose.result import SequenceResult
    from embodied_pose.scene.primitives import Primitive, Scene

__all__ = ["Mesh", "box_mesh", "capsule_mesh", "cylinder_mesh", "glb_bytes", "sphere_mesh", "write_glb"]

ZNEAR, ZFAR = 0.05, 100.0  # camera clipping planes (m)
FLOOR_MARGIN = 1.0  # m of floor beyond the trajectory and the primitives
FLOOR_THICKNESS = 0.02  # m; the floor box's top face is z = 0
SEGMENTS = 16  # vertices around a body capsule (scene primitives get twice as many)
RINGS = 4  # latitude rows of a body capsule's hemisphere, equator included

_FLOAT, _UBYTE, _USHORT, _UINT = 5126, 5121, 5123, 5125  # accessor componentType
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963  # bufferView target
_GLB_MAGIC, _GLB_JSON, _GLB_BIN = 0x46546C67, 0x4E4F534A, 0x004E4942  # 'glTF', 'JSON', 'BIN\0'

_BODY_COLOR = [0.80, 0.56, 0.42, 1.0]
_FURNITURE_COLOR = [0.55, 0.55, 0.55, 1.0]
_FLOOR_COLOR = [0.78, 0.78, 0.76, 1.0]


# --------------------------------------------------------------------------------------------
# geometry (pure functions): closed triangle meshes with outward normals, counter-clockwise faces
# --------------------------------------------------------------------------------------------


class Mesh(NamedTuple):
    """A triangle mesh: positions (V, 3), unit normals (V, 3), indices (F, 3) counter-clockwise seen
    from outside (glTF's front face)."""

    positions: np.ndarray
    normals: np.ndarray
    indices: np.ndarray


def _lathe(rows: list[tuple[float, float, float, float]], segments: int) -> Mesh:
    """Surface of revolution about z from a profile of rows (r, z, normal_r, normal_z), listed so that
    d(angle) x d(profile) points outwards (e.g. bottom to top for a sphere). A first or last row with r == 0
    is a pole (one vertex); every other row is a ring of `segments` vertices. -> Mesh"""
    angle = 2.0 * np.pi * np.arange(segments) / segments
    cos, sin = np.cos(angle), np.sin(angle)
    pos, nrm, tris, starts = [], [], [], []
    for k, (r, z, nr, nz) in enumerate(rows):
        starts.append(sum(len(p) for p in pos))
        if r == 0.0 and k in (0, len(rows) - 1):
            pos.append(np.array([[0.0, 0.0, z]]))
            nrm.append(np.array([[0.0, 0.0, np.sign(nz)]]))
        else:
            pos.append(np.stack([r * cos, r * sin, np.full(segments, z)], axis=1))
            nrm.append(np.stack([nr * cos, nr * sin, np.full(segments, nz)], axis=1))
    i = np.arange(segments)
    j = (i + 1) % segments
    for k in range(len(rows) - 1):
        lo, hi = starts[k], starts[k + 1]
        if len(pos[k]) == 1:  # fan from the bottom pole
            tris.append(np.stack([np.full(segments, lo), hi + j, hi + i], axis=1))
        elif len(pos[k + 1]) == 1:  # fan to the top pole
            tris.append(np.stack([lo + i, lo + j, np.full(segments, hi)], axis=1))
        else:  # band of quads
            tris.append(np.stack([lo + i, lo + j, hi + j], axis=1))
            tris.append(np.stack([lo + i, hi + j, hi + i], axis=1))
    normals = np.concatenate(nrm)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return Mesh(np.concatenate(pos), normals, np.concatenate(tris).astype(np.int64))


def _hemisphere_rows(radius: float, z0: float, sign: float, rings: int) -> list[tuple[float, float, float, float]]:
    """Profile rows of a hemisphere of `radius` centred at z0: the lower one (sign -1) pole to equator, the
    upper one (sign +1) equator to pole. -> rings + 1 rows (r, z, normal_r, normal_z)"""
    polar = np.linspace(0.0, 0.5 * np.pi, rings + 1)  # angle from the pole
    rows = [(radius * np.sin(a) if k else 0.0, z0 + sign * radius * np.cos(a), np.sin(a), sign * np.cos(a))
            for k, a in enumerate(polar)]
    return rows if sign < 0 else rows[::-1]


def sphere_mesh(radius: float, segments: int = 32, rings: int = 8) -> Mesh:
    """Sphere about the origin; `rings` latitude rows per hemisphere (equator included). -> Mesh"""
    return capsule_mesh(0.0, radius, segments, rings)


def capsule_mesh(half_length: float, radius: float, segments: int = SEGMENTS, rings: int = RINGS) -> Mesh:
    """Capsule about the origin along z: the points within `radius` of the segment z in [-h, h]. -> Mesh"""
    lower = _hemisphere_rows(radius, -half_length, -1.0, rings)
    upper = _hemisphere_rows(radius, half_length, 1.0, rings)
    if half_length <= 1e-9:  # a sphere: one equator, no cylinder band of zero height
        upper = upper[1:]
    return _lathe(lower + upper, segments)


def cylinder_mesh(radius: float, half_height: float, segments: int = 32) -> Mesh:
    """Cylinder about the origin along z with flat caps (sharp edges: caps and side have their own
    vertices). -> Mesh"""
    h = half_height
    bottom = _lathe([(0.0, -h, 0.0, -1.0), (radius, -h, 0.0, -1.0)], segments)
    side = _lathe([(radius, -h, 1.0, 0.0), (radius, h, 1.0, 0.0)], segments)
    top = _lathe([(radius, h, 0.0, 1.0), (0.0, h, 0.0, 1.0)], segments)
    return merge_meshes([bottom, side, top])


def box_mesh(half_size: np.ndarray) -> Mesh:
    """Box about the origin with half-extents (3,) along x, y, z; 4 vertices per face. -> Mesh"""
    h = np.asarray(half_size, dtype=float)
    eye = np.eye(3)
    pos, nrm, tris = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            u, v = eye[(axis + 1) % 3], eye[(axis + 2) % 3]
            if sign < 0:
                u, v = v, u  # keep u x v = the outward normal
            corners = np.array([-u - v, u - v, u + v, -u + v]) + sign * eye[axis]
            base = 4 * len(pos)
            pos.append(corners * h)
            nrm.append(np.tile(sign * eye[axis], (4, 1)))
            tris.append(base + np.array([[0, 1, 2], [0, 2, 3]]))
    return Mesh(np.concatenate(pos), np.concatenate(nrm), np.concatenate(tris))


def transform_mesh(mesh: Mesh, rotation: np.ndarray, translation: np.ndarray) -> Mesh:
    """The mesh moved by x -> rotation (3, 3) @ x + translation (3,). -> Mesh"""
    return Mesh(mesh.positions @ rotation.T + translation, mesh.normals @ rotation.T, mesh.indices)


def merge_meshes(meshes: list[Mesh]) -> Mesh:
    """One mesh of several (indices renumbered). -> Mesh"""
    offsets = np.cumsum([0] + [len(m.positions) for m in meshes[:-1]])
    return Mesh(np.concatenate([m.positions for m in meshes]), np.concatenate([m.normals for m in meshes]),
                np.concatenate([m.indices + o for m, o in zip(meshes, offsets, strict=True)]))


def body_capsule_meshes(rest_joints: np.ndarray, capsules: tuple[np.ndarray, np.ndarray, np.ndarray],
                        segments: int = SEGMENTS, rings: int = RINGS) -> list[Mesh]:
    """Each body's capsule in rest-pose world coordinates (rest body frames are the world axes).
    rest_joints (24, 3), capsules = Body.capsules (from (24, 3), to (24, 3), radius (24,)) -> 24 Meshes"""
    a, b, radius = capsules
    meshes = []
    for j in range(len(rest_joints)):
        axis = b[j] - a[j]
        length = float(np.linalg.norm(axis))
        rotation = frame_with_z_axis(axis) if length > 1e-9 else np.eye(3)
        local = capsule_mesh(0.5 * length, float(radius[j]), segments, rings)
        meshes.append(transform_mesh(local, rotation, rest_joints[j] + 0.5 * (a[j] + b[j])))
    return meshes


def primitive_mesh(prim: Primitive) -> tuple[Mesh, np.ndarray, np.ndarray]:
    """A scene primitive's mesh in its own frame and that frame's pose.
    -> (Mesh, rotation (3, 3) local -> world, translation (3,))"""
    kind = prim.kind
    if kind == "box":
        mesh = box_mesh(np.array(prim.half_size))
    elif kind == "cylinder":
        mesh = cylinder_mesh(prim.radius, prim.half_height)
    elif kind == "sphere":
        return sphere_mesh(prim.radius), np.eye(3), np.array(prim.center)
    elif kind == "capsule":
        mesh = capsule_mesh(prim.half_length, prim.radius, 2 * SEGMENTS, 2 * RINGS)
    else:
        raise ValueError(f"unknown primitive kind {kind!r}")
    return mesh, prim.rotation(), np.array(prim.center)


def floor_box(joints: np.ndarray, scene: Scene, margin: float = FLOOR_MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """Centre (3,) and half-size (3,) of a thin floor box with its top at z = 0, covering the joints'
    trajectory (T, 24, 3) and the scene's primitives in x and y, plus `margin` metres."""
    points = joints.reshape(-1, 3)[:, :2]
    if scene.primitives:
        lo, hi = scene.bounds()
        points = np.concatenate([points, lo[None, :2], hi[None, :2]])
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    half = 0.5 * FLOOR_THICKNESS
    return np.r_[0.5 * (lo + hi), -half], np.r_[0.5 * (hi - lo), half]


# --------------------------------------------------------------------------------------------
# rotations and the animation's samples
# --------------------------------------------------------------------------------------------


def _xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) from the package's (w, x, y, z) to glTF's (x, y, z, w)."""
    return np.concatenate([q_wxyz[..., 1:], q_wxyz[..., :1]], axis=-1)


def _node_rotation(R: np.ndarray) -> list[float]:
    """A node's glTF rotation (x, y, z, w) of the rotation matrix (3, 3)."""
    return [float(v) for v in _xyzw(matrix_to_quaternion(R))]


def sign_continuous(q: np.ndarray) -> np.ndarray:
    """Quaternions (T, ..., 4) with signs flipped so that consecutive ones have a non-negative dot product
    (each is the same rotation; linear interpolation then takes the short way). -> (T, ..., 4)"""
    if len(q) < 2:
        return q.copy()
    step = np.where(np.sum(q[1:] * q[:-1], axis=-1) < 0.0, -1.0, 1.0)
    flips = np.concatenate([np.ones((1,) + step.shape[1:]), np.cumprod(step, axis=0)])
    return q * flips[..., None]


def joint_rotations(pose: np.ndarray) -> np.ndarray:
    """Local joint rotations of poses (T, 75) as sign-continuous glTF quaternions (x, y, z, w). -> (T, 24, 4)"""
    aa = pose[:, 3:].reshape(len(pose), NUM_JOINTS, 3)
    q = axis_angle_to_quaternion(aa)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return sign_continuous(_xyzw(q))


def check_result(result: SequenceResult) -> None:
    """Raise MotionError (one line naming the field and frame) unless the result can be exported."""
    pose = np.asarray(result.pose)
    if pose.ndim != 2 or pose.shape[1] != POSE_DIM:
        raise MotionError(f"result field 'pose' must have shape (T, {POSE_DIM}), got {pose.shape}")
    if len(pose) == 0:
        raise MotionError("result field 'pose' has zero frames: nothing to export")
    bad = np.argwhere(~np.isfinite(pose))
    if len(bad):
        t, c = (int(v) for v in bad[0])
        raise MotionError(f"result field 'pose' is not finite at frame {t} (column {c}: {pose[t, c]})")
    for name in ("joints", "coasted", "failed"):
        if len(getattr(result, name)) != len(pose):
            raise MotionError(f"result field {name!r} has {len(getattr(result, name))} frames, 'pose' {len(pose)}")
    fps = float(result.fps_input)
    if not np.isfinite(fps) or fps <= 0:
        raise MotionError(f"result field 'fps_input' must be a positive frame rate, got {result.fps_input}")


# --------------------------------------------------------------------------------------------
# the glTF document
# --------------------------------------------------------------------------------------------


class _Document:
    """The glTF JSON being built and its binary buffer."""

    def __init__(self) -> None:
        self.gltf: dict = {"nodes": [], "meshes": [], "materials": [], "accessors": [], "bufferViews": []}
        self.bin = bytearray()

    def add(self, kind: str, item: dict) -> int:
        """Append `item` to the top-level list `kind`. -> its index"""
        self.gltf.setdefault(kind, []).append(item)
        return len(self.gltf[kind]) - 1

    def accessor(self, data: np.ndarray, component: int, kind: str, target: int | None = None,
                 bounds: bool = False) -> int:
        """A tightly packed bufferView of `data` (N, ...) and its accessor (min/max when `bounds`). -> index"""
        dtype = {_FLOAT: "<f4", _UBYTE: "u1", _USHORT: "<u2", _UINT: "<u4"}[component]
        array = np.ascontiguousarray(data, dtype=dtype)
        view = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": array.nbytes}
        if target is not None:
            view["target"] = target
        self.bin += array.tobytes()
        self.bin += bytes(-len(self.bin) % 4)
        acc = {"bufferView": self.add("bufferViews", view), "componentType": component,
               "count": len(array), "type": kind}
        if bounds:
            flat = array.reshape(len(array), -1)
            acc["min"] = [float(v) for v in flat.min(axis=0)]
            acc["max"] = [float(v) for v in flat.max(axis=0)]
        return self.add("accessors", acc)

    def material(self, name: str, color: list[float], roughness: float) -> int:
        """A PBR metallic-roughness material (non-metal). -> index"""
        pbr = {"baseColorFactor": color, "metallicFactor": 0.0, "roughnessFactor": roughness}
        return self.add("materials", {"name": name, "pbrMetallicRoughness": pbr})

    def mesh(self, name: str, mesh: Mesh, material: int, extra: dict[str, int] | None = None) -> int:
        """A one-primitive triangle mesh (positions, normals, indices, + `extra` attribute accessors). -> index"""
        index_type = _USHORT if len(mesh.positions) <= 0xFFFF else _UINT
        attributes = {
            "POSITION": self.accessor(mesh.positions, _FLOAT, "VEC3", _ARRAY_BUFFER, bounds=True),
            "NORMAL": self.accessor(mesh.normals, _FLOAT, "VEC3", _ARRAY_BUFFER),
            **(extra or {}),
        }
        indices = self.accessor(mesh.indices.reshape(-1), index_type, "SCALAR", _ELEMENT_ARRAY_BUFFER)
        primitive = {"attributes": attributes, "indices": indices, "material": material, "mode": 4}
        return self.add("meshes", {"name": name, "primitives": [primitive]})

    def glb(self) -> bytes:
        """The GLB container: header, JSON chunk (padded with spaces), BIN chunk (padded with zeros)."""
        self.gltf["buffers"] = [{"byteLength": len(self.bin)}]
        text = json.dumps(self.gltf, separators=(",", ":"), allow_nan=False).encode("utf-8")
        text += b" " * (-len(text) % 4)
        binary = bytes(self.bin) + bytes(-len(self.bin) % 4)
        total = 12 + 8 + len(text) + 8 + len(binary)
        return (struct.pack("<III", _GLB_MAGIC, 2, total) + struct.pack("<II", len(text), _GLB_JSON) + text
                + struct.pack("<II", len(binary), _GLB_BIN) + binary)


def _add_skeleton(doc: _Document, result: SequenceResult) -> tuple[list[int], int]:
    """The 24 joint nodes (rest pose) and the skinned body mesh with its skin. -> (joint nodes, body mesh node)"""
    body = result.body
    first = len(doc.gltf["nodes"])
    nodes = [first + j for j in range(NUM_JOINTS)]
    for j, name in enumerate(JOINT_NAMES):
        node: dict = {"name": name, "translation": [float(v) for v in body.offsets[j]]}
        children = [nodes[c] for c in range(NUM_JOINTS) if PARENTS[c] == j]
        if children:
            node["children"] = children
        doc.add("nodes", node)
    ibm = np.tile(np.eye(4), (NUM_JOINTS, 1, 1))
    ibm[:, :3, 3] = -body.rest_joints  # rest globals are pure translations
    ibm_accessor = doc.accessor(np.swapaxes(ibm, 1, 2).reshape(NUM_JOINTS, 16), _FLOAT, "MAT4")  # column-major
    skin = doc.add("skins", {"name": "body", "joints": nodes, "skeleton": nodes[0],
                             "inverseBindMatrices": ibm_accessor})
    parts = body_capsule_meshes(body.rest_joints, body.capsules)
    owner = np.concatenate([np.full(len(m.positions), j) for j, m in enumerate(parts)])
    joints = np.zeros((len(owner), 4), dtype=np.uint8)  # unused slots: joint 0 with weight 0, as the spec asks
    joints[:, 0] = owner
    weights = np.zeros((len(owner), 4))
    weights[:, 0] = 1.0
    extra = {"JOINTS_0": doc.accessor(joints, _UBYTE, "VEC4", _ARRAY_BUFFER),
             "WEIGHTS_0": doc.accessor(weights, _FLOAT, "VEC4", _ARRAY_BUFFER)}
    material = doc.material("body", _BODY_COLOR, 0.6)
    mesh = doc.mesh("body", merge_meshes(parts), material, extra)
    return nodes, doc.add("nodes", {"name": "body", "mesh": mesh, "skin": skin})


def _add_animation(doc: _Document, result: SequenceResult, joint_nodes: list[int]) -> None:
    """The pelvis translation and every joint's rotation, one key per frame, and the unobserved frames."""
    T = len(result.pose)
    times = doc.accessor(np.arange(T) / float(result.fps_input), _FLOAT, "SCALAR", bounds=True)
    outputs = [(joint_nodes[0], "translation", doc.accessor(result.pose[:, :3], _FLOAT, "VEC3"))]
    rotations = joint_rotations(np.asarray(result.pose, dtype=float))
    outputs += [(node, "rotation", doc.accessor(rotations[:, j], _FLOAT, "VEC4")) for j, node in enumerate(joint_nodes)]
    samplers = [{"input": times, "output": out, "interpolation": "LINEAR"} for _, _, out in outputs]
    channels = [{"sampler": s, "target": {"node": node, "path": path}} for s, (node, path, _) in enumerate(outputs)]
    extras = {"coasted_frames": np.flatnonzero(result.coasted).tolist(),
              "failed_frames": np.flatnonzero(result.failed).tolist(),
              "fps": float(result.fps_input), "init_frame": int(result.init_frame)}
    doc.add("animations", {"name": "estimate", "samplers": samplers, "channels": channels, "extras": extras})


def _add_scene(doc: _Document, scene: Scene, joints: np.ndarray) -> list[int]:
    """One node and mesh per primitive, and the floor. -> node indices"""
    nodes = []
    if scene.primitives:
        grey = doc.material("furniture", _FURNITURE_COLOR, 0.8)
    for i, prim in enumerate(scene.primitives):
        name = prim.name or f"{prim.kind}_{i}"
        mesh, rotation, translation = primitive_mesh(prim)
        node = {"name": name, "mesh": doc.mesh(name, mesh, grey), "translation": [float(v) for v in translation]}
        if not np.allclose(rotation, np.eye(3)):
            node["rotation"] = _node_rotation(rotation)
        nodes.append(doc.add("nodes", node))
    if scene.floor:
        center, half = floor_box(joints, scene)
        mesh = doc.mesh("floor", box_mesh(half), doc.material("floor", _FLOOR_COLOR, 0.9))
        nodes.append(doc.add("nodes", {"name": "floor", "mesh": mesh, "translation": [float(v) for v in center]}))
    return nodes


def _add_camera(doc: _Document, camera: Camera) -> int:
    """A perspective camera on a node at the camera's pose (glTF looks along local -z, +y up). -> node index"""
    perspective = {"yfov": camera.fov_y, "aspectRatio": camera.width / camera.height, "znear": ZNEAR, "zfar": ZFAR}
    extras = {"K": camera.K.tolist(), "width": camera.width, "height": camera.height,
              "dist": None if camera.dist is None else camera.dist.tolist()}
    index = doc.add("cameras", {"name": "camera", "type": "perspective", "perspective": perspective,
                                "extras": extras})
    rotation = camera.R.T @ np.diag([1.0, -1.0, -1.0])  # OpenCV x right, y down, z forward -> glTF axes
    return doc.add("nodes", {"name": "camera", "camera": index, "rotation": _node_rotation(rotation),
                             "translation": [float(v) for v in camera.center]})


def glb_bytes(result: SequenceResult, *, scene: Scene | None = None, camera: Camera | None = None) -> bytes:
    """The .glb file of an estimate (see the module docstring); raises MotionError for an empty result or a
    non-finite pose. -> bytes"""
    from embodied_pose import __version__

    check_result(result)
    doc = _Document()
    doc.gltf["asset"] = {"version": "2.0", "generator": f"embodied-pose {__version__}"}
    root = doc.add("nodes", {"name": "z_up_to_y_up", "rotation": _node_rotation(Z_UP_TO_Y_UP)})
    joint_nodes, body_node = _add_skeleton(doc, result)
    children = [joint_nodes[0]]
    if scene is not None:
        children += _add_scene(doc, scene, np.asarray(result.joints, dtype=float))
    if camera is not None:
        children.append(_add_camera(doc, camera))
    doc.gltf["nodes"][root]["children"] = children
    _add_animation(doc, result, joint_nodes)
    doc.gltf["scenes"] = [{"name": "estimate", "nodes": [root, body_node]}]
    doc.gltf["scene"] = 0
    return doc.glb()


def unobserved_notes(result: SequenceResult) -> list[str]:
    """One-line notes on the frames the animation marks as unobserved (none when all were observed)."""
    T = len(result.pose)
    coasted, failed = np.asarray(result.coasted, bool), np.asarray(result.failed, bool)
    if not unobserved_frames(coasted, failed).any():
        return []
    notes = []
    if coasted.any():
        notes.append(f"glTF: {int(coasted.sum())} of {T} frames coasted (too few keypoints, or before init frame "
                     f"{result.init_frame}): {frame_ranges(coasted)}; listed in the animation's extras.coasted_frames")
    if failed.any():
        notes.append(f"glTF: {int(failed.sum())} of {T} frames failed (balance lost, simulation reset): "
                     f"{frame_ranges(failed)}; listed in the animation's extras.failed_frames")
    return notes


def write_glb(result: SequenceResult, path: str | Path, *, scene: Scene | None = None,
              camera: Camera | None = None) -> list[str]:
    """Write the .glb of an estimate to `path`, whole or not at all (see `glb_bytes`).
    -> notes (one-line strings: which frames are marked unobserved, a camera distortion glTF cannot show)"""
    write_bytes_atomic(path, glb_bytes(result, scene=scene, camera=camera))
    notes = unobserved_notes(result)
    if camera is not None and camera.dist is not None:
        notes.append("glTF: the camera is a pinhole there; its lens distortion is only in the camera's extras.dist")
    return notes
