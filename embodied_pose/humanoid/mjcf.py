"""MJCF document of the simulated humanoid for one `Body`, and index maps of the compiled model.

Model layout (see docs/DESIGN.md for the frame conventions):

- 24 nested bodies named by ``JOINT_NAMES`` in depth-first SMPL tree order. Body ``pos`` is
  ``body.offsets[j]`` in the parent frame; the root body ``pelvis`` starts at the rest pelvis position
  (feet on z = 0) with a free joint named ``root``. No body carries a ``quat``: every body frame is
  aligned with the world in the rest pose, so MuJoCo's kinematics equal `forward_kinematics`.
- 3 hinges per non-root body named ``<joint>_x``, ``<joint>_y``, ``<joint>_z`` about the body's own
  x, y and z axes, all at the joint (the body origin). MuJoCo composes the hinges of one body in
  document order, R = R_a(q_a) R_b(q_b) R_c(q_c) (intrinsic), so the hinge order of a joint is an
  Euler order. Arm joints use ``xyz`` (R = Rx Ry Rz; the humerus/forearm long axis y sits in the middle);
  trunk and leg joints use ``yxz`` (flexion about the lateral y axis first, then ab/adduction, then
  axial rotation: the Grood-Suntay / ISB joint-coordinate order). With ``xyz`` the 90-degree flexed hip
  of a sitting person is a gimbal lock and "knees apart while sitting" decomposes into x = z = +-90 deg
  hinge angles, outside any anatomical range; with ``yxz`` it is (flexion -90, abduction phi, 0).
  ``HumanoidIndices.hinge_order`` records the order read back from the compiled model; `qpos.py` uses it.
- Anatomical hinge ranges (degrees, `JOINT_RANGES_DEG`), capsule geoms from ``body.capsules``,
  explicit inertials from ``body.segment_masses / segment_coms / segment_inertias`` (``fullinertia``),
  collision exclusions, one ``<motor>`` per hinge (gear 1). Stable PD (`stable_pd.py`) writes generalized
  forces directly and does not need the motors; they are there for policies that drive ``ctrl``.

Merging into a scene: the document is complete and compiles alone (no floor). Everything the humanoid
needs sits in the ``<default class="{name}">`` class (the root body has ``childclass``, every motor has
``class``), the ``<worldbody>`` body tree, ``<contact>`` and ``<actuator>``; copy those into the scene's
document. Joint ranges are written in degrees (MuJoCo's default ``<compiler angle="degree">``): the scene
document must not switch to radians. ``<option>`` (timestep 1/450 s, gravity -9.81 z) is advisory: the
scene's option wins when merging, so set ``timestep=TIMESTEP`` there.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from embodied_pose.body.skeleton import CHILDREN, JOINT_NAMES, NUM_JOINTS, PARENTS, Body

TIMESTEP = 1.0 / 450.0  # physics step (s): 15 substeps per 30 Hz video frame
GRAVITY = (0.0, 0.0, -9.81)
AXES = "xyz"

# ------------------------------------------------------------------ joint ranges
# Degrees, in the joint's local frame (world-aligned at rest: x forward, y left, z up). Left side and
# centre joints; the right side mirrors them (reflection y -> -y maps hinge angles (x, y, z) to
# (-x, y, -z)). The rest pose (all zeros) lies strictly inside every range.
#
# Signs (left side), derived from the frame:
#   hip      y < 0 flexes the thigh forward (sitting: y = -90); x > 0 abducts (leg out to +y);
#            z < 0 rotates the knee inward.
#   knee     y > 0 flexes (the shank rotates backwards: R_y(q) (0, 0, -1) = (-sin q, 0, -cos q)), so the
#            knee bends one way only: y in [-5, 150], i.e. 5 deg hyperextension allowed.
#   ankle    y < 0 dorsiflexes (toes up); x < 0 inverts (sole turns inward); z > 0 turns the toes out.
#   foot     (toes) y < 0 extends the toes upwards.
#   spine/neck/head  y > 0 bends forward, x bends sideways, z twists about the vertical axis.
#   collar   x > 0 elevates (shrug), z < 0 protracts (shoulder forward).
#   shoulder T-pose arms lie along +-y at 90 deg abduction, so the arm hanging at the side is x = -90
#            (left; +90 right) and the arm straight up is x = +90; z < 0 swings the arm forward
#            (horizontal flexion in the T-pose, forward swing when hanging); y twists about the humerus.
#   elbow    palms face down in the T-pose, so flexion is about the vertical axis: z < 0 (left) moves the
#            forearm forward, z in [-150, 5]; y is forearm twist (pronation / supination).
#   wrist    x < 0 flexes the palm down, z < 0 is radial deviation (thumb, +x, side), y twist.
#   hand     x < 0 curls the fingers.
# Middle hinges of each order stay within (-90, 90): the Euler decomposition with the middle angle in
# [-90, 90] is then the only one that can be inside the ranges, so `pose_to_qpos` needs no branch choice.
JOINT_RANGES_DEG: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[float, float]]] = {
    #            x range         y range         z range
    "L_hip": ((-35.0, 80.0), (-140.0, 30.0), (-45.0, 60.0)),
    "L_knee": ((-15.0, 15.0), (-5.0, 150.0), (-35.0, 35.0)),
    "L_ankle": ((-35.0, 25.0), (-30.0, 55.0), (-25.0, 35.0)),
    "L_foot": ((-15.0, 15.0), (-60.0, 40.0), (-15.0, 15.0)),
    "spine1": ((-30.0, 30.0), (-30.0, 50.0), (-25.0, 25.0)),
    "spine2": ((-30.0, 30.0), (-30.0, 45.0), (-35.0, 35.0)),
    "spine3": ((-25.0, 25.0), (-25.0, 40.0), (-35.0, 35.0)),
    "neck": ((-40.0, 40.0), (-50.0, 60.0), (-60.0, 60.0)),
    "head": ((-35.0, 35.0), (-45.0, 45.0), (-60.0, 60.0)),
    "L_collar": ((-20.0, 45.0), (-30.0, 30.0), (-35.0, 25.0)),
    "L_shoulder": ((-130.0, 100.0), (-90.0, 90.0), (-140.0, 60.0)),
    "L_elbow": ((-20.0, 20.0), (-90.0, 90.0), (-150.0, 5.0)),
    "L_wrist": ((-80.0, 70.0), (-90.0, 90.0), (-25.0, 40.0)),
    "L_hand": ((-90.0, 30.0), (-20.0, 20.0), (-20.0, 20.0)),
}

#: Euler (hinge) order of each joint, see the module docstring.
_ARM_JOINTS = ("collar", "shoulder", "elbow", "wrist", "hand")
HINGE_ORDER: dict[str, str] = {
    n: ("xyz" if any(n.endswith(a) for a in _ARM_JOINTS) else "yxz") for n in JOINT_NAMES[1:]
}


def joint_ranges_deg(joint: str) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    """Hinge ranges (x, y, z) of one joint in degrees, mirroring the left-side table for ``R_`` joints."""
    if joint.startswith("R_"):
        (xl, xh), yr, (zl, zh) = JOINT_RANGES_DEG["L_" + joint[2:]]
        return (-xh, -xl), yr, (-zh, -zl)
    return JOINT_RANGES_DEG[joint]


# ------------------------------------------------------------------ collision exclusions
# Pairs (besides parent-child) whose capsules touch or overlap in ordinary poses: the trunk capsules
# model one continuous torso; the wide chest/pelvis capsules overlap the upper arms and forearms when the
# arms hang at the sides. A foot and its shank never collide anyway (limb bits, `LIMB_BODIES`). Pairs found
# touching in the canonical poses of a particular body (T-pose, arms down) are excluded on top of these
# (see `build_humanoid_xml`): the thighs where they touch at rest (the default 1.75 m body, the shipped
# 02_01 walk), not where they stand apart (17 of the 18 fitted CMU bodies of the accuracy bench).
_TRUNK = ("pelvis", "spine1", "spine2", "spine3")
_GIRDLE = ("spine2", "spine3", "neck", "L_collar", "R_collar")


def _fixed_exclusions() -> list[tuple[str, str]]:
    pairs: list[tuple[str, str]] = []
    for group in (_TRUNK, _GIRDLE):
        pairs += [(a, b) for i, a in enumerate(group) for b in group[i + 1:]]
    pairs += [("L_hip", "spine1"), ("R_hip", "spine1"), ("head", "spine3")]
    for side in "LR":
        pairs += [(f"{side}_shoulder", t) for t in _TRUNK + ("neck",)]
        pairs += [(f"{side}_elbow", t) for t in _TRUNK]
    return pairs


# ------------------------------------------------------------------ limb self-collision
# The capsules are sized for the body's surface where it meets the world (a thigh 7.9 cm, a shank 5.2 cm
# in radius for 1.75 m) and are uniform along each segment, so where limbs meet each other they are too
# fat: posed with the real CMU walks of ../shared/data/mocap/cmu (865 frames), the two shanks overlap in
# 5 % of the frames by 17 mm on average (up to 44 mm), a shank and the other foot by 14-18 mm (up to
# 47 mm), a hand and its thigh by 19 mm (up to 63 mm). Colliding, the simulated swing foot catches on
# the stance shank (~15 % of the frames of an estimated walk, whose legs cross more than the truth's) and
# lands short; capsules of half the radius, or frictionless ones, catch it as often (bench/RESULTS.md).
# The limb bodies therefore do not collide with each other: their geoms have contype 2 and conaffinity 1,
# so they collide with the world and the trunk (contype = conaffinity = 1, as the scene's geoms) but not
# with another limb geom.
LIMB_BODIES = tuple(f"{side}_{part}" for side in "LR" for part in ("hip", "knee", "ankle", "foot", "elbow", "wrist",
                                                                  "hand"))
# ... except the thighs and shanks of the two legs (`LEG_CROSSING_BODIES`, contype 6 / conaffinity 5: the
# limb bits plus bit 4, which only they share): a knee or shank cannot pass through the other leg's thigh or
# shank. Without it the simulated shanks crossed more often than the targets' (estimated walks: a left and
# a right limb capsule > 50 mm into each other in 5.3 % of the frames, 2.9 % with it; the Sports2D video
# 13 % -> 3 %), for 0.2-0.3 mm of MPJPE (bench/RESULTS.md). The two thighs collide as well unless they
# touch at rest (then the canonical-pose exclusions leave them out, see above); the feet still pass the
# other shank (colliding, the swing foot caught on it).
LEG_CROSSING_BODIES = ("L_hip", "L_knee", "R_hip", "R_knee")


# ------------------------------------------------------------------ builder
def _fmt(v: np.ndarray | list[float] | tuple[float, ...] | float) -> str:
    return " ".join(f"{float(x):.6g}" for x in np.atleast_1d(np.asarray(v, dtype=float)))


def _canonical_arms_down_qpos(model: mujoco.MjModel) -> np.ndarray:
    """qpos of the rest pose with the arms hanging at the sides, 10 deg abducted (shoulder x = -+80 deg)."""
    q = model.qpos0.copy()
    for side, sign in (("L", -1.0), ("R", 1.0)):
        adr = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{side}_shoulder_x")]
        q[adr] = sign * np.deg2rad(80.0)
    return q


def _touching_pairs(xml: str, margin: float = 0.005) -> set[tuple[str, str]]:
    """Body-name pairs closer than `margin` (m) in the canonical poses (rest T-pose, arms down) of a
    humanoid document; the geom default of its class gets the margin for this check only."""
    root = ET.fromstring(xml)
    for geom_default in root.findall("./default/default/geom"):
        geom_default.set("margin", f"{margin:.6g}")
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    data = mujoco.MjData(model)
    found: set[tuple[str, str]] = set()
    for q in (model.qpos0.copy(), _canonical_arms_down_qpos(model)):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        for c in data.contact[: data.ncon]:
            b1, b2 = (model.body(model.geom_bodyid[g]).name for g in (c.geom1, c.geom2))
            if c.dist < margin:
                found.add((b1, b2))
    return found


def build_humanoid_xml(
    body: Body,
    *,
    name: str = "humanoid",
    free_root: bool = True,
    motors: bool = True,
    armature: float = 0.01,
    damping: float = 0.5,
    friction: float = 1.0,
) -> str:
    """A complete MJCF document of the humanoid alone (no floor).

    body: the person's shape; name: model name and the default class every humanoid element uses;
    free_root: False welds the pelvis to the world at its rest position (no ``root`` joint; for tests
    and debugging); motors: add one ``<motor>`` per hinge (gear 1, ctrlrange +-1000 N m);
    armature (kg m^2) and damping (N m s / rad) of every hinge: 0.01 and 0.5 keep the light distal
    segments (hand ~4e-4 kg m^2) well conditioned at 450 Hz; friction: sliding friction coefficient.
    -> the XML text.
    """
    offsets = body.offsets
    a, b, r = body.capsules
    masses, coms, inertias = body.segment_masses, body.segment_coms, body.segment_inertias
    kids = CHILDREN

    mj = ET.Element("mujoco", model=name)
    ET.SubElement(mj, "compiler", angle="degree", autolimits="true")
    ET.SubElement(mj, "option", timestep=f"{TIMESTEP:.10g}", gravity=_fmt(GRAVITY))
    default = ET.SubElement(ET.SubElement(mj, "default"), "default", attrib={"class": name})
    ET.SubElement(default, "joint", type="hinge", limited="true", armature=_fmt(armature),
                  damping=_fmt(damping), stiffness="0", frictionloss="0")
    # solref time constant 0.01 s (>= 2 timesteps), stiff impedance: feet sink < 1 cm under body weight
    ET.SubElement(default, "geom", type="capsule", condim="3", friction=f"{friction:.6g} 0.005 0.0001",
                  solref="0.01 1", solimp="0.95 0.99 0.001", rgba="0.75 0.6 0.5 1")
    ET.SubElement(default, "motor", gear="1", ctrlrange="-1000 1000")
    world = ET.SubElement(mj, "worldbody")

    def add_body(parent: ET.Element, j: int) -> None:
        jn = JOINT_NAMES[j]
        attrib = {"name": jn, "pos": _fmt(offsets[j])}
        if j == 0:
            attrib["childclass"] = name
        el = ET.SubElement(parent, "body", attrib=attrib)
        if j == 0:
            if free_root:
                ET.SubElement(el, "freejoint", name="root")
        else:
            ranges = joint_ranges_deg(jn)
            for axis in HINGE_ORDER[jn]:
                k = AXES.index(axis)
                ET.SubElement(el, "joint", name=f"{jn}_{axis}", axis=_fmt(np.eye(3)[k]), range=_fmt(ranges[k]))
        inertia = inertias[j]
        full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        ET.SubElement(el, "inertial", pos=_fmt(coms[j]), mass=_fmt(masses[j]), fullinertia=_fmt(full))
        bits = ({"contype": "6", "conaffinity": "5"} if jn in LEG_CROSSING_BODIES
                else {"contype": "2", "conaffinity": "1"} if jn in LIMB_BODIES else {})
        ET.SubElement(el, "geom", name=jn, fromto=_fmt(np.concatenate([a[j], b[j]])), size=_fmt(r[j]), **bits)
        for c in kids[j]:
            add_body(el, c)

    add_body(world, 0)

    contact = ET.SubElement(mj, "contact")
    excluded: set[frozenset[str]] = set()

    def exclude(pairs: list[tuple[str, str]]) -> None:
        for p, c in pairs:
            if frozenset((p, c)) not in excluded:
                excluded.add(frozenset((p, c)))
                ET.SubElement(contact, "exclude", body1=p, body2=c)

    exclude([(JOINT_NAMES[PARENTS[j]], JOINT_NAMES[j]) for j in range(1, NUM_JOINTS)] + _fixed_exclusions())
    if motors:
        act = ET.SubElement(mj, "actuator")
        for jn in JOINT_NAMES[1:]:
            for axis in HINGE_ORDER[jn]:
                ET.SubElement(act, "motor", attrib={"class": name, "name": f"{jn}_{axis}", "joint": f"{jn}_{axis}"})

    # shape-specific extra exclusions: whatever still touches in the canonical poses
    exclude(sorted(_touching_pairs(ET.tostring(mj, encoding="unicode"))))
    ET.indent(mj)
    return ET.tostring(mj, encoding="unicode")


def add_floor(xml: str, *, friction: float = 1.0) -> str:
    """The document with a floor plane z = 0 added to its worldbody (for tests and benchmarks; the
    scene module builds real scenes). xml: an MJCF document -> the new document."""
    root = ET.fromstring(xml)
    world = root.find("worldbody")
    if world is None:
        raise ValueError("document has no <worldbody>")
    floor = ET.Element("geom", name="floor", type="plane", size="0 0 1", condim="3",
                       friction=f"{friction:.6g} 0.005 0.0001", solref="0.01 1", solimp="0.95 0.99 0.001")
    world.insert(0, floor)
    return ET.tostring(root, encoding="unicode")


# ------------------------------------------------------------------ index maps
@dataclass(frozen=True, eq=False)
class HumanoidIndices:
    """Addresses of the humanoid inside a compiled model (alone or merged into a scene).

    nq, nv: sizes of the whole model. root_qpos / root_dof: first qpos (7: pos, quat w x y z) and dof
    (6: world linear velocity, body-frame angular velocity) address of the free joint ``root``, or -1 when
    the root is welded. hinge_qpos / hinge_dof: (23, 3) addresses of joint j = 1..23's hinge about axis
    x, y, z (columns in axis order, whatever the hinge order). hinge_order: (23,) Euler order per joint,
    e.g. "xyz" or "yxz". body_ids: (24,) MuJoCo body ids in SMPL order. actuator_ids: (23, 3) motor ids
    per hinge (axis order), -1 without motors. qpos0: (nq,) the model's reference configuration (fills the
    entries that do not belong to the humanoid). pelvis_pos0: (3,) the pelvis body's position in its parent
    frame in the model (the rest pelvis position; where a welded root stays).
    """

    nq: int
    nv: int
    root_qpos: int
    root_dof: int
    hinge_qpos: np.ndarray
    hinge_dof: np.ndarray
    hinge_order: tuple[str, ...]
    body_ids: np.ndarray
    actuator_ids: np.ndarray
    qpos0: np.ndarray
    pelvis_pos0: np.ndarray

    @property
    def has_root(self) -> bool:
        """True when the pelvis has a free joint."""
        return self.root_qpos >= 0

    @property
    def root_dofs(self) -> np.ndarray:
        """The 6 dof addresses of the free joint (empty when welded). -> (6,) or (0,) int"""
        return np.arange(self.root_dof, self.root_dof + 6) if self.has_root else np.zeros(0, dtype=int)

    @property
    def hinge_dofs(self) -> np.ndarray:
        """Dof addresses of the 69 hinges, SMPL joint order then axis x, y, z. -> (69,) int"""
        return self.hinge_dof.reshape(-1)

    def actuated_mask(self) -> np.ndarray:
        """True on the humanoid's hinge dofs, False on the root and on dofs of other objects. -> (nv,) bool"""
        mask = np.zeros(self.nv, dtype=bool)
        mask[self.hinge_dofs] = True
        return mask


def humanoid_indices(model: mujoco.MjModel, *, prefix: str = "") -> HumanoidIndices:
    """Index maps of the humanoid in a compiled model; `prefix` is prepended to every name (for a
    humanoid attached to a scene with a name prefix). Raises ValueError if a body or joint is missing."""

    def find(obj: mujoco.mjtObj, n: str) -> int:
        i = mujoco.mj_name2id(model, obj, prefix + n)
        if i < 0:
            raise ValueError(f"model has no {obj.name[6:].lower()} named {prefix + n!r}")
        return i

    body_ids = np.array([find(mujoco.mjtObj.mjOBJ_BODY, n) for n in JOINT_NAMES], dtype=int)
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, prefix + "root")
    if root >= 0 and model.jnt_type[root] != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError("joint 'root' is not a free joint")
    hq = np.zeros((NUM_JOINTS - 1, 3), dtype=int)
    hd = np.zeros((NUM_JOINTS - 1, 3), dtype=int)
    acts = -np.ones((NUM_JOINTS - 1, 3), dtype=int)
    orders = []
    for j, jn in enumerate(JOINT_NAMES[1:]):
        bid = body_ids[j + 1]
        adr, num = model.body_jntadr[bid], model.body_jntnum[bid]
        if num != 3:
            raise ValueError(f"body {jn!r} must have 3 hinges, has {num} joints")
        order = ""
        for jid in range(adr, adr + 3):
            axis = np.asarray(model.jnt_axis[jid])
            k = int(np.argmax(np.abs(axis)))
            if model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE or not np.allclose(axis, np.eye(3)[k]):
                raise ValueError(f"joint {model.joint(jid).name!r} is not a hinge about a positive body axis")
            order += AXES[k]
            hq[j, k] = model.jnt_qposadr[jid]
            hd[j, k] = model.jnt_dofadr[jid]
        if sorted(order) != list(AXES):
            raise ValueError(f"body {jn!r} needs one hinge about each of x, y, z, got {order!r}")
        orders.append(order)
    for i in range(model.nu):
        if model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT:
            hit = np.argwhere(hq == model.jnt_qposadr[model.actuator_trnid[i, 0]])
            if len(hit):
                acts[hit[0, 0], hit[0, 1]] = i
    return HumanoidIndices(
        nq=int(model.nq),
        nv=int(model.nv),
        root_qpos=int(model.jnt_qposadr[root]) if root >= 0 else -1,
        root_dof=int(model.jnt_dofadr[root]) if root >= 0 else -1,
        hinge_qpos=hq,
        hinge_dof=hd,
        hinge_order=tuple(orders),
        body_ids=body_ids,
        actuator_ids=acts,
        qpos0=np.array(model.qpos0),
        pelvis_pos0=np.array(model.body_pos[body_ids[0]]),
    )


@dataclass(frozen=True, eq=False)
class Humanoid:
    """A body with its MJCF text, compiled model and index maps."""

    body: Body
    xml: str
    model: mujoco.MjModel
    indices: HumanoidIndices


def make_humanoid(
    body: Body,
    *,
    floor: bool = False,
    name: str = "humanoid",
    free_root: bool = True,
    motors: bool = True,
    armature: float = 0.01,
    damping: float = 0.5,
    friction: float = 1.0,
) -> Humanoid:
    """Build, compile and index the humanoid of `body`, with a floor plane z = 0 when `floor`; the other
    arguments are those of `build_humanoid_xml`."""
    xml = build_humanoid_xml(body, name=name, free_root=free_root, motors=motors, armature=armature,
                             damping=damping, friction=friction)
    if floor:
        xml = add_floor(xml)
    model = mujoco.MjModel.from_xml_string(xml)
    return Humanoid(body=body, xml=xml, model=model, indices=humanoid_indices(model))
