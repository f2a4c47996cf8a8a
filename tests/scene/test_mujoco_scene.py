"""MuJoCo scene: geoms match the primitives, assembly with a humanoid document, contact with the floor."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from embodied_pose.scene import (
    BUILTIN_SCENES,
    TIMESTEP,
    Box,
    Capsule,
    Cylinder,
    Scene,
    SceneError,
    Sphere,
    assemble_model_xml,
    builtin_scene,
    scene_sdf_without_floor,
    scene_to_mjcf,
)


def mixed_scene() -> Scene:
    return Scene(
        (
            Box((1.5, 0.0, 0.36), (0.4, 0.6, 0.36), yaw=0.3),
            Box((0.0, -2.0, 0.5), (0.2, 0.3, 0.1), quat=(0.9, 0.3, 0.3, 0.1)),
            Cylinder((-1.2, 0.5, 0.225), 0.2, 0.225),
            Cylinder((-1.0, -1.0, 0.3), 0.1, 0.3, quat=(math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)),
            Sphere((0.0, 2.0, 0.3), 0.3),
            Capsule((2.0, -1.0, 0.05), (2.0, 1.0, 0.35), 0.05),
        ),
        name="mixed",
    )


def compile_forward(xml: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def geom_id(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def test_scene_to_mjcf_is_a_worldbody_fragment() -> None:
    fragment = ET.fromstring(scene_to_mjcf(mixed_scene()))
    assert fragment.tag == "worldbody"
    names = [g.get("name") for g in fragment.findall("geom")]
    assert names == ["floor"] + [f"scene_{i}" for i in range(6)]
    assert all(g.get("condim") == "3" and g.get("friction", "").split()[0] == "1" for g in fragment)
    no_floor = ET.fromstring(scene_to_mjcf(Scene(mixed_scene().primitives, floor=False)))
    assert [g.get("name") for g in no_floor][0] == "scene_0"


def test_geoms_equal_the_primitives() -> None:
    scene = mixed_scene()
    model, data = compile_forward(assemble_model_xml(scene))
    assert model.ngeom == len(scene) + 1
    assert model.opt.timestep == pytest.approx(1.0 / 450.0) == TIMESTEP
    np.testing.assert_allclose(model.opt.gravity, [0.0, 0.0, -9.81])
    assert model.nbody == 1 and model.nq == 0  # everything is static
    floor = geom_id(model, "floor")
    assert model.geom_type[floor] == mujoco.mjtGeom.mjGEOM_PLANE
    for i, prim in enumerate(scene.primitives):
        g = geom_id(model, f"scene_{i}")
        assert g >= 0
        pos = data.geom_xpos[g]
        rot = data.geom_xmat[g].reshape(3, 3)
        size = model.geom_size[g]
        assert model.geom_condim[g] == 3 and model.geom_friction[g][0] == pytest.approx(1.0)
        if isinstance(prim, Box):
            assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
            np.testing.assert_allclose(pos, prim.center, atol=1e-12)
            np.testing.assert_allclose(size, prim.half_size, atol=1e-12)
            np.testing.assert_allclose(rot, prim.rotation(), atol=1e-9)
        elif isinstance(prim, Cylinder):
            assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
            np.testing.assert_allclose(pos, prim.center, atol=1e-12)
            np.testing.assert_allclose(size[:2], [prim.radius, prim.half_height], atol=1e-12)
            np.testing.assert_allclose(rot[:, 2], prim.rotation()[:, 2], atol=1e-9)
        elif isinstance(prim, Sphere):
            assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
            np.testing.assert_allclose(pos, prim.center, atol=1e-12)
            assert size[0] == pytest.approx(prim.radius)
        else:
            assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
            np.testing.assert_allclose(pos, prim.center, atol=1e-12)
            np.testing.assert_allclose(size[:2], [prim.radius, prim.half_length], atol=1e-12)
            axis = np.subtract(prim.b, prim.a) / (2 * prim.half_length)
            assert abs(rot[:, 2] @ axis) == pytest.approx(1.0)
    # the centre of each scene geom is inside the scene
    centers = data.geom_xpos[[geom_id(model, f"scene_{i}") for i in range(len(scene))]]
    assert np.all(scene_sdf_without_floor(scene, centers) < 0)


@pytest.mark.parametrize("name", BUILTIN_SCENES)
def test_builtin_scenes_compile(name: str) -> None:
    scene = builtin_scene(name)
    model, data = compile_forward(assemble_model_xml(scene))
    assert model.ngeom == len(scene) + 1
    ids = [geom_id(model, f"scene_{i}") for i in range(len(scene))]
    if ids:
        assert np.all(scene_sdf_without_floor(scene, data.geom_xpos[ids]) < 0)


TOY_HUMANOID = """
<mujoco model="toy">
  <compiler angle="degree"/>
  <option timestep="0.01" gravity="0 0 -1" integrator="implicitfast"/>
  <default>
    <default class="limb"><geom type="capsule" size="0.05" density="1000"/></default>
  </default>
  <asset><material name="skin" rgba="0.8 0.6 0.4 1"/></asset>
  <worldbody>
    <body name="torso" pos="0 0 0.5" euler="0 0 30">
      <freejoint name="root"/>
      <geom name="torso_geom" class="limb" fromto="-0.2 0 0 0.2 0 0" material="skin"/>
      <body name="arm" pos="0.2 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1" range="-90 90" damping="0.5"/>
        <geom name="arm_geom" class="limb" fromto="0 0 0 0 0.25 0" size="0.04"/>
      </body>
    </body>
  </worldbody>
  <contact><exclude body1="torso" body2="arm"/></contact>
  <actuator><motor name="elbow_motor" joint="elbow" gear="10"/></actuator>
  <sensor><jointpos name="elbow_angle" joint="elbow"/></sensor>
</mujoco>
"""


def lowest_capsule_point(model: mujoco.MjModel, data: mujoco.MjData, names: list[str]) -> float:
    lows = []
    for name in names:
        g = geom_id(model, name)
        axis = data.geom_xmat[g].reshape(3, 3)[:, 2] * model.geom_size[g][1]
        ends = np.stack([data.geom_xpos[g] + axis, data.geom_xpos[g] - axis])
        lows.append(ends[:, 2].min() - model.geom_size[g][0])
    return float(min(lows))


@pytest.mark.parametrize(("scene_name", "start_xy", "rest_z"), [("empty", (0.0, 0.0), 0.0), ("step", (1.6, 0.0), 0.18)])
def test_humanoid_drops_and_rests(scene_name: str, start_xy: tuple[float, float], rest_z: float) -> None:
    model = mujoco.MjModel.from_xml_string(assemble_model_xml(builtin_scene(scene_name), TOY_HUMANOID))
    # merged sections
    assert model.opt.timestep == pytest.approx(TIMESTEP)  # the scene owns timestep and gravity
    np.testing.assert_allclose(model.opt.gravity, [0.0, 0.0, -9.81])
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # other options are kept
    assert model.nu == 1 and model.nsensor == 1 and model.nexclude == 1 and model.nmat == 1
    assert model.nq == 8  # free joint + hinge
    assert model.jnt_range[1] == pytest.approx(np.radians([-90.0, 90.0]))  # humanoid's compiler kept
    g = geom_id(model, "torso_geom")
    assert model.geom_size[g][0] == pytest.approx(0.05)  # default class merged
    data = mujoco.MjData(model)
    data.qpos[:2] = start_xy
    steps = round(1.0 / model.opt.timestep)
    for _ in range(steps):
        mujoco.mj_step(model, data)
    low = lowest_capsule_point(model, data, ["torso_geom", "arm_geom"])
    assert low == pytest.approx(rest_z, abs=0.01)
    assert np.linalg.norm(data.qvel[:3]) < 0.05  # at rest


def test_assemble_without_humanoid_has_light_and_floor() -> None:
    root = ET.fromstring(assemble_model_xml(Scene(())))
    assert root.tag == "mujoco"
    assert root.find("option").get("timestep") is not None
    world = root.find("worldbody")
    assert world.find("light") is not None
    assert [g.get("name") for g in world.findall("geom")] == ["floor"]


def test_bad_humanoid_document() -> None:
    with pytest.raises(SceneError, match="not valid XML"):
        assemble_model_xml(Scene(()), "<mujoco>")
    with pytest.raises(SceneError, match="expected a <mujoco> document"):
        assemble_model_xml(Scene(()), "<robot/>")
