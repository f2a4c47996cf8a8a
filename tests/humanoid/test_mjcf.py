"""The humanoid MJCF: structure, hinge composition, joint ranges, mass properties, contacts, merging."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from embodied_pose.body import JOINT_NAMES, PARENTS, Body
from embodied_pose.body.rotations import euler_to_matrix
from embodied_pose.humanoid import (
    HINGE_ORDER,
    JOINT_RANGES_DEG,
    LEG_CROSSING_BODIES,
    LIMB_BODIES,
    TIMESTEP,
    add_floor,
    build_humanoid_xml,
    humanoid_indices,
    joint_ranges_deg,
    make_humanoid,
)

SHAPES = [(1.75, None), (1.5, 45.0), (1.95, 110.0), (1.6, 95.0), (2.05, 80.0)]


@pytest.fixture(scope="module")
def hum():
    return make_humanoid(Body(1.75))


def _dfs_order() -> list[int]:
    kids: list[list[int]] = [[] for _ in JOINT_NAMES]
    for j in range(1, len(JOINT_NAMES)):
        kids[PARENTS[j]].append(j)
    out: list[int] = []

    def visit(j: int) -> None:
        out.append(j)
        for c in kids[j]:
            visit(c)

    visit(0)
    return out


def test_structure(hum):
    m, body = hum.model, hum.body
    assert (m.nbody, m.njnt, m.nq, m.nv, m.nu) == (25, 70, 76, 75, 69)
    assert [m.body(i).name for i in range(1, 25)] == [JOINT_NAMES[j] for j in _dfs_order()]
    idx = hum.indices
    for j, bid in enumerate(idx.body_ids):
        assert m.body(bid).name == JOINT_NAMES[j]
        np.testing.assert_allclose(m.body_pos[bid], body.offsets[j], atol=1e-9)
        np.testing.assert_allclose(m.body_quat[bid], [1, 0, 0, 0])
        parent = m.body_parentid[bid]
        assert parent == (0 if j == 0 else idx.body_ids[PARENTS[j]])
    assert m.joint("root").type == mujoco.mjtJoint.mjJNT_FREE
    assert idx.root_qpos == 0 and idx.root_dof == 0
    np.testing.assert_allclose(m.qpos0[:3], body.offsets[0])
    for jn in JOINT_NAMES[1:]:
        for axis in "xyz":
            jnt = m.joint(f"{jn}_{axis}")
            assert jnt.type == mujoco.mjtJoint.mjJNT_HINGE
            np.testing.assert_allclose(m.jnt_axis[jnt.id], np.eye(3)["xyz".index(axis)])
            np.testing.assert_allclose(m.jnt_pos[jnt.id], 0.0)
            assert m.jnt_limited[jnt.id]
    assert m.opt.timestep == pytest.approx(TIMESTEP)
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])


def test_hinges_compose_as_intrinsic_euler(hum):
    """MuJoCo composes a body's hinges in document order: R = R_a(q_a) R_b(q_b) R_c(q_c)."""
    m, idx = hum.model, hum.indices
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for order in ("xyz", "yxz"):
        j = next(k for k, o in enumerate(idx.hinge_order) if o == order)
        joint = JOINT_NAMES[j + 1]
        assert HINGE_ORDER[joint] == order
        angles = rng.uniform(-1.2, 1.2, 3)  # in order position
        d.qpos[:] = m.qpos0
        for a, axis in zip(angles, order, strict=True):
            d.qpos[m.jnt_qposadr[m.joint(f"{joint}_{axis}").id]] = a
        mujoco.mj_kinematics(m, d)
        R = d.xmat[idx.body_ids[j + 1]].reshape(3, 3)
        np.testing.assert_allclose(R, euler_to_matrix(angles, order), atol=1e-12)
    # the arms use exactly R = Rx(qx) Ry(qy) Rz(qz)
    assert HINGE_ORDER["L_shoulder"] == HINGE_ORDER["R_elbow"] == "xyz"


def test_ranges_contain_rest_and_mirror(hum):
    m = hum.model
    for jn in JOINT_NAMES[1:]:
        ranges = joint_ranges_deg(jn)
        for k, axis in enumerate("xyz"):
            lo, hi = ranges[k]
            assert lo < 0 < hi, (jn, axis)
            np.testing.assert_allclose(m.jnt_range[m.joint(f"{jn}_{axis}").id], np.deg2rad([lo, hi]), atol=1e-6)
        middle = HINGE_ORDER[jn][1]
        lo, hi = ranges["xyz".index(middle)]
        assert -90 <= lo and hi <= 90, jn  # the principal Euler branch is the only one in range
        if jn.startswith("L_"):
            (xl, xh), yr, (zl, zh) = ranges
            assert joint_ranges_deg("R_" + jn[2:]) == ((-xh, -xl), yr, (-zh, -zl))
        elif not jn.startswith("R_"):
            assert ranges[0][0] == -ranges[0][1] and ranges[2][0] == -ranges[2][1], jn  # centre: symmetric
    mirrored = {"R_" + n[2:] for n in JOINT_RANGES_DEG if n.startswith("L_")}
    assert set(JOINT_RANGES_DEG) | mirrored == set(JOINT_NAMES[1:])


def _joint_positions_after(hum, settings: dict[str, float]) -> np.ndarray:
    m, idx = hum.model, hum.indices
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    for name, deg in settings.items():
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = np.deg2rad(deg)
    mujoco.mj_kinematics(m, d)
    return d.xpos[idx.body_ids].copy()


def test_anatomical_directions(hum):
    rest = _joint_positions_after(hum, {})
    # knees: positive y flexes (ankle moves backwards, -x); only 5 deg the other way
    for side in "LR":
        flexed = _joint_positions_after(hum, {f"{side}_knee_y": 90.0})
        knee, ankle = JOINT_NAMES.index(f"{side}_knee"), JOINT_NAMES.index(f"{side}_ankle")
        assert flexed[ankle, 0] - flexed[knee, 0] < -0.3
        assert joint_ranges_deg(f"{side}_knee")[1] == (-5.0, 150.0)
        # hips: negative y swings the thigh forward
        hip_flex = _joint_positions_after(hum, {f"{side}_hip_y": -90.0})
        assert hip_flex[knee, 0] - hip_flex[knee - 3, 0] > 0.3
    # elbows: flexion moves the wrist forward (+x): z < 0 on the left, z > 0 on the right
    for side, sign in (("L", -1.0), ("R", 1.0)):
        wrist = JOINT_NAMES.index(f"{side}_wrist")
        bent = _joint_positions_after(hum, {f"{side}_elbow_z": sign * 90.0})
        assert bent[wrist, 0] - rest[wrist, 0] > 0.2
        lo, hi = joint_ranges_deg(f"{side}_elbow")[2]
        assert (lo, hi) == ((-150.0, 5.0) if side == "L" else (-5.0, 150.0))
        # shoulders: the T-pose arm hangs at the side at x = -90 (left) / +90 (right), inside the range
        hanging = _joint_positions_after(hum, {f"{side}_shoulder_x": sign * 90.0})
        shoulder = JOINT_NAMES.index(f"{side}_shoulder")
        assert hanging[wrist, 2] < hanging[shoulder, 2] - 0.4
        lo, hi = joint_ranges_deg(f"{side}_shoulder")[0]
        assert lo < sign * 90.0 < hi


def test_mass_properties_and_capsules():
    for height, mass in SHAPES:
        body = Body(height, mass)
        hum = make_humanoid(body)
        m, idx = hum.model, hum.indices
        ids = idx.body_ids
        np.testing.assert_allclose(m.body_mass[ids], body.segment_masses, rtol=1e-5)
        assert m.body_subtreemass[ids[0]] == pytest.approx(body.mass, rel=1e-5)
        np.testing.assert_allclose(m.body_ipos[ids], body.segment_coms, atol=1e-6)
        for j, bid in enumerate(ids):
            eig = np.sort(np.linalg.eigvalsh(body.segment_inertias[j]))
            np.testing.assert_allclose(np.sort(m.body_inertia[bid]), eig, rtol=1e-4, atol=1e-9)
        a, b, r = body.capsules
        for j in range(24):
            g = m.geom(JOINT_NAMES[j])
            assert g.type == mujoco.mjtGeom.mjGEOM_CAPSULE and g.bodyid == ids[j]
            assert g.size[0] == pytest.approx(r[j], rel=1e-5)
            assert 2 * g.size[1] == pytest.approx(np.linalg.norm(b[j] - a[j]), rel=1e-5, abs=1e-6)
            assert g.condim == 3 and g.friction[0] == pytest.approx(1.0)


def _self_contacts(m: mujoco.MjModel, qpos: np.ndarray) -> list[tuple[str, str]]:
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    return [(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[: d.ncon]]


@pytest.mark.parametrize(("height", "mass"), SHAPES)
def test_no_self_contact_at_rest(height, mass):
    body = Body(height, mass)
    hum = make_humanoid(body)
    m = hum.model
    assert _self_contacts(m, m.qpos0) == []
    arms_down = m.qpos0.copy()
    arms_down[m.jnt_qposadr[m.joint("L_shoulder_x").id]] = np.deg2rad(-80)
    arms_down[m.jnt_qposadr[m.joint("R_shoulder_x").id]] = np.deg2rad(80)
    assert _self_contacts(m, arms_down) == []
    # every parent-child pair is excluded explicitly
    excluded = {frozenset((e.get("body1"), e.get("body2"))) for e in ET.fromstring(hum.xml).iter("exclude")}
    for j in range(1, 24):
        assert frozenset((JOINT_NAMES[PARENTS[j]], JOINT_NAMES[j])) in excluded
    # limbs meet each other without colliding, but still meet the trunk: no body-level exclusion needed
    for pair in (("L_knee", "R_knee"), ("L_wrist", "L_hip"), ("L_ankle", "R_ankle"), ("L_wrist", "pelvis")):
        assert frozenset(pair) not in excluded


def _posed(m: mujoco.MjModel, hinges: dict[str, float]) -> np.ndarray:
    q = m.qpos0.copy()
    for name, deg in hinges.items():
        q[m.jnt_qposadr[m.joint(name).id]] = np.deg2rad(deg)
    return q


def test_limbs_collide_with_the_trunk_and_the_world_not_with_each_other(hum):
    """A foot crossed into the other shank overlaps without a contact (the capsules are fatter than the
    real legs, see mjcf.py), crossed shanks do collide (LEG_CROSSING_BODIES); a hand pressed into the pelvis
    and a foot in the floor make contacts."""
    m = hum.model
    limb, crossing = set(LIMB_BODIES), set(LEG_CROSSING_BODIES)
    for g in range(m.ngeom):
        name = m.geom(g).name
        bits = (6, 5) if name in crossing else (2, 1) if name in limb else (1, 1)
        assert (m.geom_contype[g], m.geom_conaffinity[g]) == bits, name
    # legs crossed: each hip adducted 12 deg swings the shanks into each other
    crossed = _posed(m, {"L_hip_x": -12.0, "R_hip_x": 12.0})
    d = mujoco.MjData(m)
    d.qpos[:] = crossed
    mujoco.mj_kinematics(m, d)
    shank_l, shank_r = (d.xpos[m.body(n).id] for n in ("L_knee", "R_knee"))
    assert shank_l[1] < shank_r[1]  # the left knee has crossed over to the right of the right one
    assert ("L_knee", "R_knee") in {tuple(sorted(c)) for c in _self_contacts(m, crossed)}
    # the left foot swung into the right shank (left hip adducted and flexed, knee bent): no contact, but a
    # geom without the limb bits at the same place would collide: the overlap is real
    foot_in = _posed(m, {"L_hip_x": -20.0, "L_hip_y": -30.0, "L_knee_y": 60.0})
    pairs = {frozenset(c) for c in _self_contacts(m, foot_in)}
    assert not any(pair & {"L_ankle", "L_foot"} and pair & {"R_hip", "R_knee", "R_ankle"} for pair in pairs)
    full = ET.fromstring(hum.xml)
    for geom in full.iter("geom"):
        geom.attrib.pop("contype", None)
        geom.attrib.pop("conaffinity", None)
    pairs = {frozenset(c) for c in _self_contacts(mujoco.MjModel.from_xml_string(ET.tostring(full, encoding="unicode")),
                                                  foot_in)}
    assert any(pair & {"L_ankle", "L_foot"} and pair & {"R_hip", "R_knee", "R_ankle"} for pair in pairs)
    # the arm down and rotated in, the elbow flexed 130 deg: the hand meets the belly
    hand_in = _posed(m, {"L_shoulder_x": -80.0, "L_shoulder_y": 60.0, "L_shoulder_z": 45.0, "L_elbow_z": -130.0})
    contacts = {frozenset(c) for c in _self_contacts(m, hand_in)}
    assert any(pair & {"L_wrist", "L_hand", "L_elbow"} and pair & {"pelvis", "spine1", "spine2"} for pair in contacts)
    # a foot below the floor: the limb geoms collide with the world
    floor = mujoco.MjModel.from_xml_string(add_floor(hum.xml))
    d = mujoco.MjData(floor)
    d.qpos[:] = floor.qpos0
    d.qpos[2] -= 0.01
    mujoco.mj_forward(floor, d)
    names = [(floor.geom(c.geom1).name, floor.geom(c.geom2).name) for c in d.contact[: d.ncon]]
    touching = {b if a == "floor" else a for a, b in names}
    assert {"L_ankle", "R_ankle", "L_foot", "R_foot"} <= touching


def test_rest_pose_stands_on_the_floor():
    """Feet capsules touch z = 0 in the rest pose, nothing else is near the floor."""
    hum = make_humanoid(Body(1.75))
    m = hum.model
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    lowest = {}
    for g in range(m.ngeom):
        axis = d.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g, 1]
        lowest[m.geom(g).name] = min(d.geom_xpos[g, 2] + axis[2], d.geom_xpos[g, 2] - axis[2]) - m.geom_size[g, 0]
    feet = ("L_ankle", "R_ankle", "L_foot", "R_foot")
    assert min(lowest[n] for n in feet) == pytest.approx(0.0, abs=1e-9)
    assert all(lowest[n] > -1e-9 for n in feet)
    assert min(v for n, v in lowest.items() if n not in feet) > 0.01  # the shanks end 1.6 cm up


def test_motors_and_variants(hum):
    m, idx = hum.model, hum.indices
    assert (idx.actuator_ids >= 0).all() and len(np.unique(idx.actuator_ids)) == 69
    for j, jn in enumerate(JOINT_NAMES[1:]):
        for k, axis in enumerate("xyz"):
            act = m.actuator(idx.actuator_ids[j, k])
            assert act.name == f"{jn}_{axis}"
            assert m.actuator_trnid[act.id, 0] == m.joint(f"{jn}_{axis}").id
            assert act.gear[0] == 1.0 and m.actuator_ctrllimited[act.id]
    bare = mujoco.MjModel.from_xml_string(build_humanoid_xml(Body(1.7), motors=False))
    assert bare.nu == 0 and (humanoid_indices(bare).actuator_ids == -1).all()
    welded = make_humanoid(Body(1.7), free_root=False)
    assert welded.model.nq == welded.model.nv == 69
    assert not welded.indices.has_root and welded.indices.root_dofs.size == 0
    np.testing.assert_allclose(welded.indices.pelvis_pos0, Body(1.7).offsets[0])


def test_merges_into_a_scene():
    """The worldbody children, default, contact and actuator sections copy into another document."""
    body = Body(1.8, 85.0)
    src = ET.fromstring(build_humanoid_xml(body))
    scene = ET.fromstring(
        """<mujoco model="scene"><default><geom rgba="0.5 0.5 0.5 1"/></default>
        <worldbody><geom name="floor" type="plane" size="0 0 1"/>
        <body name="box" pos="2 0 0.2"><freejoint name="box_free"/><geom type="box" size="0.2 0.2 0.2"/></body>
        </worldbody></mujoco>"""
    )
    scene.find("default").extend(list(src.find("default")))
    scene.find("worldbody").extend(list(src.find("worldbody")))
    for tag in ("contact", "actuator"):
        scene.append(src.find(tag))
    m = mujoco.MjModel.from_xml_string(ET.tostring(scene, encoding="unicode"))
    idx = humanoid_indices(m)
    assert idx.root_qpos == 7 and idx.root_dof == 6 and idx.nq == 83
    assert m.geom("L_knee").condim == 3 and m.joint("L_hip_y").armature == pytest.approx(0.01)
    assert m.jnt_range[m.joint("L_knee_y").id][1] == pytest.approx(np.deg2rad(150.0))
    with pytest.raises(ValueError, match="no body"):
        humanoid_indices(m, prefix="other/")


def test_add_floor_requires_worldbody():
    with pytest.raises(ValueError):
        add_floor("<mujoco/>")
