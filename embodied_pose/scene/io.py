"""Scene files: JSON (read and write), MuJoCo MJCF (read), and built-in scene names.

``load_scene(x)`` accepts a built-in scene name (``"office"``, see ``BUILTIN_SCENES``), a
``.json`` scene file or an MJCF ``.xml`` file. ``save_scene(scene, path)`` writes JSON.

Scene JSON format
-----------------

A JSON object with these keys (no others are allowed, so that typos are caught):

``primitives`` (required)
    A list of primitive objects (described below), in order; a primitive's index in this list
    is its id (MuJoCo geom ``scene_<i>``). An empty list is a valid scene: the floor only.
``name`` (optional)
    A string naming the scene.

The floor, the half-space z <= 0 (world frame: right-handed, z up, metres), is always part of
a scene loaded from a file; the format has no key to remove it.

Each primitive is a JSON object with a ``type`` key, an optional ``name`` (string) and the
type's fields. All lengths are metres, sizes are half-extents (as in MuJoCo) and must be > 0,
every number must be finite, angles are radians, quaternions are ``[w, x, y, z]``, rotate the
primitive's local frame into the world frame and must have unit norm (within 1 %; they are
normalised on load). Unknown keys are errors.

``{"type": "box", "center": [x, y, z], "half_size": [hx, hy, hz], "yaw": 0.0}``
    Box centred at ``center`` with half-extents ``half_size`` along its local axes.
    ``yaw`` (optional, default 0): rotation about the world z axis. ``quat`` (optional): a
    general rotation, instead of a non-zero ``yaw``.
``{"type": "cylinder", "center": [x, y, z], "radius": r, "half_height": h}``
    Solid cylinder with flat caps; ``center`` is the midpoint of its axis, which is the world z
    axis unless ``quat`` (optional) rotates it (the local z axis is the cylinder axis).
``{"type": "sphere", "center": [x, y, z], "radius": r}``
    Solid sphere.
``{"type": "capsule", "a": [x, y, z], "b": [x, y, z], "radius": r}``
    All points within ``radius`` of the segment from ``a`` to ``b`` (``a`` != ``b``).

Example::

    {"name": "my room",
     "primitives": [
       {"type": "box", "name": "table", "center": [1.5, 0, 0.36], "half_size": [0.4, 0.6, 0.36], "yaw": 0.3},
       {"type": "cylinder", "center": [-1.2, 0.5, 0.225], "radius": 0.2, "half_height": 0.225},
       {"type": "sphere", "center": [0, 2, 0.3], "radius": 0.3},
       {"type": "capsule", "a": [2, -1, 0.05], "b": [2, 1, 0.05], "radius": 0.05}]}

Errors (missing field, wrong type, unknown type, wrong array length, non-positive size, file
that is not JSON) raise ``SceneError`` with a message naming the file, the primitive index and
the field, e.g. ``room.json: primitives[2]: box 'table': field 'half_size': every entry must
be > 0, got [0.4, 0.0, 0.36]``.

MJCF (MuJoCo XML) scenes
------------------------

An ``.xml`` file is compiled with MuJoCo itself, so nested bodies with ``pos``/``quat``/
``euler``/``axisangle``, ``fromto`` geoms, defaults and ``<freejoint/>`` all work; ``<keyframe>``
sections are removed first (scene fragments often carry keyframes sized for a humanoid that is
not in the file). World poses are read at ``qpos0`` after ``mj_forward``. Every box, cylinder,
sphere and capsule geom becomes one primitive (named after the geom), in geom order; plane geoms
are skipped (the floor is implicit); any other geom type (mesh, ellipsoid, height field, ...) is
an error.
"""

from __future__ import annotations

import json
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from .builtin import BUILTIN_SCENES, builtin_scene
from .mujoco_scene import parse_mujoco_document
from .primitives import (
    Box,
    Capsule,
    Cylinder,
    Primitive,
    Scene,
    SceneError,
    Sphere,
    matrix_to_quat,
)

_TOP_KEYS = {"primitives", "name"}
_FIELDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # type: (required fields, optional fields) besides "type" and "name"
    "box": (("center", "half_size"), ("yaw", "quat")),
    "cylinder": (("center", "radius", "half_height"), ("quat",)),
    "sphere": (("center", "radius"), ()),
    "capsule": (("a", "b", "radius"), ()),
}
_VECTOR_LENGTH = {"center": 3, "half_size": 3, "a": 3, "b": 3, "quat": 4}


# --------------------------------------------------------------------------------------------
# JSON <-> Scene
# --------------------------------------------------------------------------------------------


def _is_number(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _parse_primitive(item: object, index: int, source: str) -> Primitive:
    where = f"{source}: primitives[{index}]"
    if not isinstance(item, dict):
        raise SceneError(f"{where}: expected an object, got {type(item).__name__}")
    kind = item.get("type")
    if kind is None:
        raise SceneError(f"{where}: field 'type': missing (one of {', '.join(_FIELDS)})")
    if not isinstance(kind, str):
        raise SceneError(f"{where}: field 'type': expected a string, got {type(kind).__name__}")
    if kind not in _FIELDS:
        raise SceneError(f"{where}: field 'type': unknown primitive type {kind!r} (one of {', '.join(_FIELDS)})")
    name = item.get("name")
    if name is not None and not isinstance(name, str):
        raise SceneError(f"{where}: {kind}: field 'name': expected a string, got {type(name).__name__}")
    label = f"{where}: {kind} {name!r}" if name else f"{where}: {kind}"

    required, optional = _FIELDS[kind]
    unknown = sorted(set(item) - set(required) - set(optional) - {"type", "name"})
    if unknown:
        allowed = ", ".join(("type", "name") + required + optional)
        raise SceneError(f"{label}: field '{unknown[0]}': unknown field for a {kind} (allowed: {allowed})")
    values: dict[str, Any] = {}
    for key in required + optional:
        if key not in item:
            if key in required:
                raise SceneError(f"{label}: field '{key}': missing")
            continue
        value = item[key]
        if key in _VECTOR_LENGTH:
            n = _VECTOR_LENGTH[key]
            if not isinstance(value, list) or not all(_is_number(v) for v in value):
                raise SceneError(f"{label}: field '{key}': expected a list of {n} numbers, got {json.dumps(value)}")
            if len(value) != n:
                raise SceneError(f"{label}: field '{key}': expected {n} numbers, got {len(value)}")
        elif not _is_number(value):
            raise SceneError(f"{label}: field '{key}': expected a number, got {json.dumps(value)}")
        values[key] = value

    cls = {"box": Box, "cylinder": Cylinder, "sphere": Sphere, "capsule": Capsule}[kind]
    try:
        return cls(**values, name=name)
    except SceneError as exc:  # value errors (non-positive size, non-unit quaternion, ...)
        raise SceneError(f"{where}: {exc}") from None


def scene_from_dict(data: object, source: str = "<scene>") -> Scene:
    """Build a Scene from the parsed JSON object (see the module docstring for the format).

    Args:
        data: the decoded JSON value.
        source: label used in error messages (normally the file name).

    Returns:
        The Scene (floor included).
    """
    if not isinstance(data, dict):
        raise SceneError(f"{source}: expected a JSON object with a 'primitives' list, got {type(data).__name__}")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        hint = " (the floor is always present and cannot be removed)" if "floor" in unknown else ""
        raise SceneError(f"{source}: field '{unknown[0]}': unknown top-level field{hint}; allowed: primitives, name")
    if "primitives" not in data:
        raise SceneError(f"{source}: field 'primitives': missing")
    items = data["primitives"]
    if not isinstance(items, list):
        raise SceneError(f"{source}: field 'primitives': expected a list, got {type(items).__name__}")
    name = data.get("name")
    if name is not None and not isinstance(name, str):
        raise SceneError(f"{source}: field 'name': expected a string, got {type(name).__name__}")
    prims = tuple(_parse_primitive(item, i, source) for i, item in enumerate(items))
    return Scene(prims, name=name)


def _primitive_to_dict(prim: Primitive) -> dict[str, Any]:
    out: dict[str, Any] = {"type": prim.kind}
    if prim.name is not None:
        out["name"] = prim.name
    if isinstance(prim, Box):
        out["center"] = list(prim.center)
        out["half_size"] = list(prim.half_size)
        if prim.quat is not None:
            out["quat"] = list(prim.quat)
        else:
            out["yaw"] = prim.yaw
    elif isinstance(prim, Cylinder):
        out["center"] = list(prim.center)
        out["radius"] = prim.radius
        out["half_height"] = prim.half_height
        if prim.quat is not None:
            out["quat"] = list(prim.quat)
    elif isinstance(prim, Sphere):
        out["center"] = list(prim.center)
        out["radius"] = prim.radius
    else:
        out["a"] = list(prim.a)
        out["b"] = list(prim.b)
        out["radius"] = prim.radius
    return out


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """The JSON-ready dict of a scene (inverse of :func:`scene_from_dict`).

    Args:
        scene: a scene with the floor (the file format cannot express a floor-less scene).

    Returns:
        ``{"name": ..., "primitives": [...]}`` (``name`` only when set).
    """
    if not scene.floor:
        raise SceneError("a scene without the floor cannot be written: the file format always has the floor")
    out: dict[str, Any] = {}
    if scene.name is not None:
        out["name"] = scene.name
    out["primitives"] = [_primitive_to_dict(p) for p in scene.primitives]
    return out


def save_scene(scene: Scene, path: str | os.PathLike[str]) -> None:
    """Write a scene as JSON (format in the module docstring).

    Args:
        scene: the scene (must have the floor).
        path: destination file; a ``.xml`` suffix is refused (MJCF is produced by
            ``assemble_model_xml``).
    """
    p = Path(path)
    if p.suffix.lower() == ".xml":
        raise SceneError(f"{p}: save_scene writes JSON; use a .json name (MJCF comes from assemble_model_xml)")
    text = json.dumps(scene_to_dict(scene), indent=2)
    from embodied_pose.atomic_io import write_text_atomic

    write_text_atomic(p, text + "\n")


def _load_json(path: Path) -> Scene:
    try:
        text = path.read_text(encoding="utf-8")
        data = json.loads(text)
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: not JSON (not UTF-8 text: {exc.reason})") from None
    except json.JSONDecodeError as exc:
        raise SceneError(f"{path}: not JSON ({exc.msg}: line {exc.lineno}, column {exc.colno})") from None
    return scene_from_dict(data, source=str(path))


# --------------------------------------------------------------------------------------------
# MJCF -> Scene
# --------------------------------------------------------------------------------------------

_AXIS_TOL = 1e-7


def _box_from_pose(center: np.ndarray, half: np.ndarray, rot: np.ndarray, name: str | None) -> Box:
    """A Box for a MuJoCo box pose; a box with a vertical local axis becomes a yaw box."""
    vertical = np.flatnonzero(np.abs(np.abs(rot[2]) - 1.0) < _AXIS_TOL)
    if vertical.size:
        k = int(vertical[0])
        i, j = [a for a in range(3) if a != k]
        yaw = math.atan2(rot[1, i], rot[0, i])
        yaw = (yaw + 0.5 * math.pi) % math.pi - 0.5 * math.pi  # a box is symmetric under a half turn
        if abs(yaw) < 1e-12:
            yaw = 0.0
        return Box(tuple(center), (half[i], half[j], half[k]), yaw=yaw, name=name)
    return Box(tuple(center), tuple(half), quat=tuple(matrix_to_quat(rot)), name=name)


def _geom_to_primitive(model: mujoco.MjModel, data: mujoco.MjData, g: int, source: str) -> Primitive | None:
    gtype = int(model.geom_type[g])
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or None
    pos = np.array(data.geom_xpos[g], dtype=np.float64)
    rot = np.array(data.geom_xmat[g], dtype=np.float64).reshape(3, 3)
    size = np.array(model.geom_size[g], dtype=np.float64)
    geom = mujoco.mjtGeom
    if gtype == geom.mjGEOM_PLANE:
        return None
    if gtype == geom.mjGEOM_BOX:
        return _box_from_pose(pos, size, rot, name)
    if gtype == geom.mjGEOM_SPHERE:
        return Sphere(tuple(pos), size[0], name=name)
    if gtype == geom.mjGEOM_CAPSULE:
        axis = rot[:, 2] * size[1]
        return Capsule(tuple(pos - axis), tuple(pos + axis), size[0], name=name)
    if gtype == geom.mjGEOM_CYLINDER:
        quat = None if abs(abs(rot[2, 2]) - 1.0) < _AXIS_TOL else tuple(matrix_to_quat(rot))
        return Cylinder(tuple(pos), size[0], size[1], quat=quat, name=name)
    type_name = mujoco.mjtGeom(gtype).name.removeprefix("mjGEOM_").lower()
    label = f"geom {g} ({name!r})" if name else f"geom {g}"
    raise SceneError(
        f"{source}: {label}: unsupported geom type '{type_name}' (box, cylinder, sphere, capsule and plane only)"
    )


def _prepare_mjcf(xml: str, source: str, base_dir: Path | None) -> tuple[str, str | None]:
    """Strip keyframes and anchor relative asset directories; returns (xml, model name)."""
    root = parse_mujoco_document(xml, source)
    for keyframe in root.findall("keyframe"):
        root.remove(keyframe)
    if base_dir is not None:
        compiler = root.find("compiler")
        if compiler is None:
            compiler = ET.Element("compiler")
            root.insert(0, compiler)
        dirs = [a for a in ("assetdir", "meshdir", "texturedir") if a in compiler.attrib]
        for attr in dirs:
            if not os.path.isabs(compiler.attrib[attr]):
                compiler.set(attr, str((base_dir / compiler.attrib[attr]).resolve()))
        if not dirs:
            compiler.set("assetdir", str(base_dir.resolve()))
    return ET.tostring(root, encoding="unicode"), root.get("model")


def scene_from_mjcf(xml: str, source: str = "<mjcf>", base_dir: str | os.PathLike[str] | None = None) -> Scene:
    """Convert the box/cylinder/sphere/capsule geoms of an MJCF document into a Scene.

    Args:
        xml: MJCF text (a ``<mujoco>`` document; a floor is optional, plane geoms are skipped).
        source: label for error messages.
        base_dir: directory that relative asset paths refer to (the file's directory).

    Returns:
        The Scene (floor included), primitives in MuJoCo geom order, world poses at qpos0.
    """
    text, model_name = _prepare_mjcf(xml, source, Path(base_dir) if base_dir is not None else None)
    try:
        model = mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        raise SceneError(f"{source}: MuJoCo could not compile the model: {exc}") from None
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    prims = []
    for g in range(model.ngeom):
        try:
            prim = _geom_to_primitive(model, data, g, source)
        except SceneError as exc:
            if str(exc).startswith(source):
                raise
            raise SceneError(f"{source}: geom {g}: {exc}") from None
        if prim is not None:
            prims.append(prim)
    return Scene(tuple(prims), name=model_name)


def load_mjcf_scene(path: str | os.PathLike[str]) -> Scene:
    """Read an MJCF file as a Scene (see :func:`scene_from_mjcf`).

    Args:
        path: the ``.xml`` file.

    Returns:
        The Scene, named after the file stem (model names are often generic, e.g. "chair").
    """
    p = Path(path)
    try:
        xml = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{p}: cannot read: {exc.strerror}") from None
    scene = scene_from_mjcf(xml, source=str(p), base_dir=p.parent)
    return Scene(scene.primitives, name=p.stem)


# --------------------------------------------------------------------------------------------
# entry point
# --------------------------------------------------------------------------------------------


def load_scene(path_or_name: str | os.PathLike[str]) -> Scene:
    """Load a scene from a built-in name, a JSON file or an MJCF file.

    Args:
        path_or_name: a name in ``BUILTIN_SCENES`` (e.g. ``"office"``), or a path ending in
            ``.json`` (scene JSON) or ``.xml`` (MJCF).

    Returns:
        The Scene (floor always included).

    Raises:
        SceneError: unknown name (lists the built-ins), missing file, or invalid content.
    """
    if isinstance(path_or_name, str) and path_or_name in BUILTIN_SCENES:
        return builtin_scene(path_or_name)
    path = Path(path_or_name)
    if not path.is_file():
        if isinstance(path_or_name, str) and not path.suffix and os.sep not in path_or_name and "/" not in path_or_name:
            raise SceneError(
                f"unknown scene {path_or_name!r}: not a file and not a built-in scene; "
                f"valid names: {', '.join(BUILTIN_SCENES)}"
            )
        raise SceneError(f"{path}: no such scene file")
    suffix = path.suffix.lower()
    if suffix == ".json":
        return _load_json(path)
    if suffix == ".xml":
        return load_mjcf_scene(path)
    raise SceneError(f"{path}: unsupported scene file type {suffix or '(none)'!r}; expected .json or .xml")
