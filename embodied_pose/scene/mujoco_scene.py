"""The scene as MuJoCo MJCF, and assembly of one full model (scene + humanoid).

``scene_to_mjcf(scene)`` returns a ``<worldbody>`` element (as text) holding static geoms: the
floor plane ``floor`` (when ``scene.floor``) and one geom ``scene_<i>`` per primitive ``i``, all
with the same contact settings (:data:`CONTACT`).

``assemble_model_xml(scene, humanoid_xml)`` returns one complete ``<mujoco>`` document:
``<option>`` with timestep 1/450 s and gravity (0, 0, -9.81), a light, the floor, the scene geoms
and, when given, the humanoid.

Humanoid contract: ``humanoid_xml`` is a full ``<mujoco>`` document. Merged into the scene
document are

* the children of its ``<worldbody>`` (bodies, sites, cameras; it should not add a floor),
* the content of its ``<default>``, ``<asset>``, ``<contact>``, ``<equality>``, ``<tendon>``,
  ``<actuator>``, ``<sensor>`` and ``<keyframe>`` sections (the scene adds no degrees of
  freedom, so the humanoid's keyframes stay valid),
* the attributes of its ``<compiler>`` and ``<size>`` elements, and of its ``<option>``
  except ``timestep`` and ``gravity``, which the scene owns (its ``<flag>`` child is kept too).

Everything else (``<visual>``, ``<statistic>``, ...) is dropped. Names the scene uses, which the
humanoid must not reuse: geoms ``floor`` and ``scene_<i>``, light ``scene_light``. Scene geoms use
explicit attributes only, so the humanoid's defaults do not change their contact behaviour.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET

import numpy as np

from .primitives import Box, Capsule, Cylinder, Scene, SceneError, Sphere, matrix_to_quat

#: Physics timestep of the assembled model (s): 450 Hz, 15 substeps per 30 Hz control frame.
TIMESTEP = 1.0 / 450.0
GRAVITY = (0.0, 0.0, -9.81)

#: Contact attributes shared by the floor and every scene geom.
CONTACT: dict[str, str] = {
    "contype": "1",
    "conaffinity": "1",
    "condim": "3",
    "friction": "1 0.005 0.0001",
    "solref": "0.02 1",
    "solimp": "0.9 0.95 0.001 0.5 2",
}
FLOOR_RGBA = "0.85 0.85 0.85 1"
SCENE_RGBA = "0.55 0.42 0.3 1"

_MERGED_SECTIONS = ("default", "asset", "contact", "equality", "tendon", "actuator", "sensor", "keyframe")
_SCENE_OPTION_KEYS = ("timestep", "gravity")


def _fmt(values: object) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(np.asarray(values, dtype=np.float64)))


def _quat_attr(rot: np.ndarray) -> str:
    return _fmt(matrix_to_quat(rot))


def scene_worldbody_element(scene: Scene) -> ET.Element:
    """The ``<worldbody>`` element with the floor plane and one static geom per primitive.

    Args:
        scene: the scene.

    Returns:
        An ``xml.etree.ElementTree.Element`` ``<worldbody>``.
    """
    body = ET.Element("worldbody")
    if scene.floor:
        ET.SubElement(
            body, "geom", name="floor", type="plane", pos="0 0 0", size="0 0 0.05", rgba=FLOOR_RGBA, **CONTACT
        )
    for i, prim in enumerate(scene.primitives):
        attrs: dict[str, str] = {"name": f"scene_{i}"}
        if isinstance(prim, Box):
            attrs |= {"type": "box", "pos": _fmt(prim.center), "size": _fmt(prim.half_size)}
            attrs["quat"] = _quat_attr(prim.rotation())
        elif isinstance(prim, Cylinder):
            attrs |= {"type": "cylinder", "pos": _fmt(prim.center), "size": _fmt([prim.radius, prim.half_height])}
            attrs["quat"] = _quat_attr(prim.rotation())
        elif isinstance(prim, Sphere):
            attrs |= {"type": "sphere", "pos": _fmt(prim.center), "size": _fmt([prim.radius])}
        elif isinstance(prim, Capsule):
            attrs |= {"type": "capsule", "fromto": _fmt(list(prim.a) + list(prim.b)), "size": _fmt([prim.radius])}
        else:  # pragma: no cover - Scene validates its primitives
            raise SceneError(f"primitives[{i}]: not a primitive")
        ET.SubElement(body, "geom", attrs | {"rgba": SCENE_RGBA} | CONTACT)
    return body


def scene_to_mjcf(scene: Scene) -> str:
    """MJCF text of the scene's static geoms.

    Args:
        scene: the scene.

    Returns:
        A ``<worldbody>...</worldbody>`` fragment: geom ``floor`` (a plane at z = 0, when the
        scene has the floor) and geoms ``scene_<i>``, with condim 3, friction 1.0 and the
        solref/solimp of :data:`CONTACT`.
    """
    element = scene_worldbody_element(scene)
    ET.indent(element)
    return ET.tostring(element, encoding="unicode")


def parse_mujoco_document(xml: str, source: str) -> ET.Element:
    """Parse an MJCF document; SceneError naming `source` when it is not XML or not <mujoco>."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise SceneError(f"{source}: not valid XML: {exc}") from None
    if root.tag != "mujoco":
        raise SceneError(f"{source}: expected a <mujoco> document, got <{root.tag}>")
    return root


def assemble_model_xml(scene: Scene, humanoid_xml: str | None = None) -> str:
    """One complete MJCF document: physics options, light, floor, scene geoms (+ humanoid).

    Args:
        scene: the scene.
        humanoid_xml: optional full ``<mujoco>`` document of the humanoid, merged as described
            in the module docstring.

    Returns:
        MJCF text, loadable with ``mujoco.MjModel.from_xml_string``.
    """
    human = parse_mujoco_document(humanoid_xml, "humanoid_xml") if humanoid_xml is not None else None
    root = ET.Element("mujoco", model=f"embodied_pose_{scene.name or 'scene'}")
    compiler = ET.SubElement(root, "compiler")
    size = ET.Element("size")
    option = ET.SubElement(root, "option", timestep=repr(TIMESTEP), gravity=_fmt(GRAVITY))
    sections = {tag: ET.Element(tag) for tag in _MERGED_SECTIONS}

    worldbody = scene_worldbody_element(scene)
    light = ET.Element(
        "light", name="scene_light", pos="0 0 4", dir="0 0 -1", type="directional", diffuse="0.8 0.8 0.8"
    )
    worldbody.insert(0, light)

    if human is not None:
        for el in human.findall("compiler"):
            compiler.attrib.update(el.attrib)
        for el in human.findall("size"):
            size.attrib.update(el.attrib)
        for el in human.findall("option"):
            option.attrib.update({k: v for k, v in el.attrib.items() if k not in _SCENE_OPTION_KEYS})
            for child in el:
                option.append(copy.deepcopy(child))
        for tag in _MERGED_SECTIONS:
            for el in human.findall(tag):
                if tag == "default":
                    sections[tag].attrib.update(el.attrib)
                for child in el:
                    sections[tag].append(copy.deepcopy(child))
        for el in human.findall("worldbody"):
            for child in el:
                worldbody.append(copy.deepcopy(child))

    if size.attrib:
        root.append(size)
    for tag in ("default", "asset"):
        if len(sections[tag]):
            root.append(sections[tag])
    root.append(worldbody)
    for tag in _MERGED_SECTIONS[2:]:
        if len(sections[tag]):
            root.append(sections[tag])
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")
