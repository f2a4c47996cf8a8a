"""Landmark tables: which source-skeleton joints stand for which of our (SMPL) joints.

Retargeting (:mod:`embodied_pose.motion.retarget`) fits our skeleton to a few *landmarks*: points
that both skeletons agree on (hip, knee and ankle centres, shoulders, elbows, wrists, ...). A table
maps each landmark (one of our 24 joints) to one source joint, or to the mean of several source
joints, and gives it a weight: low for the points whose anatomical meaning differs between rigs
(pelvis, neck, head, toe base, hand). The toe base gives a direction only: how far below the ankle
a rig puts it differs from our ball-of-foot joint, so the retargeting turns it until the standing
feet are flat (:attr:`LandmarkTable.toe_calibration`).

Conventions checked on the real files in ``shared/data/mocap/cmu`` (see ``SOURCES.md`` there):

- Our hip joint is the top of the thigh bone: cgspeed ``LeftUpLeg``, ASF ``lhipjoint`` (an ASF
  joint is the distal END of the bone it is named after, so ``lhipjoint`` is the femoral head,
  ``lfemur`` the knee, ``ltibia`` the ankle, ``lfoot`` the toe base, ``lclavicle`` the shoulder,
  ``lhumerus`` the elbow, ``lradius`` the wrist), Reallusion ``CC_Base_L_Thigh``, DAZ ``lThigh``,
  MocapNET ``lhip`` (the DAZ/MocapNET ``lButtock``/``lbuttock`` joint sits 1-3 cm above it and is
  not used).
- The cgspeed BVH release of the CMU ASF skeleton drops the ``thorax`` bone (its ``Spine1`` and
  ``Neck`` coincide): everything above the mid-back is 11.6 cm lower than in the ASF of the same
  clip. Both are fine for retargeting because the torso segment scale is fitted per clip.
- Neck landmark: a joint about 2-7 cm above the shoulder line (cgspeed ``Neck1``, ASF
  ``lowerneck``, ``CC_Base_NeckTwist01``, DAZ/MocapNET ``neck``); head landmark: the skull base,
  12-16 cm above the shoulders (cgspeed ``Head``, ASF ``upperneck``, ``CC_Base_Head``, ``head``).
- Hand landmark: a point on the hand beyond the wrist (cgspeed ``LFingers``, ASF ``lwrist``, the
  middle-finger knuckle ``CC_Base_L_Mid1`` / ``lMid1`` / ``finger3-1.l``).

The pelvis has no counterpart in most rigs (the cgspeed/ASF root is ~10 cm above the hip centres,
the DAZ/MocapNET root 2-3 cm below them), so it is *derived*: see :attr:`LandmarkTable.pelvis_up`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from embodied_pose.body.skeleton import JOINT_NAMES, LEFT_RIGHT_PAIRS

__all__ = [
    "LANDMARK_JOINTS",
    "LANDMARK_NAMES",
    "LANDMARK_TABLES",
    "LANDMARK_WEIGHTS",
    "LandmarkTable",
    "find_table",
]

#: Our joints that are landmarks, in table order: pelvis, hips, knees, ankles, feet (toe base),
#: neck, head, shoulders, elbows, wrists, hands.
LANDMARK_JOINTS: tuple[int, ...] = (0, 1, 2, 4, 5, 7, 8, 10, 11, 12, 15, 16, 17, 18, 19, 20, 21, 22, 23)
#: Names of :data:`LANDMARK_JOINTS` (our joint names).
LANDMARK_NAMES: tuple[str, ...] = tuple(JOINT_NAMES[j] for j in LANDMARK_JOINTS)

#: Default weight of each landmark (by our joint index): 1 for the well-defined limb joints, less for
#: the rig-dependent ones.
LANDMARK_WEIGHTS: dict[int, float] = {
    0: 0.5, 1: 1.0, 2: 1.0, 4: 1.0, 5: 1.0, 7: 1.0, 8: 1.0, 10: 0.5, 11: 0.5, 12: 0.5, 15: 0.3,
    16: 1.0, 17: 1.0, 18: 1.0, 19: 1.0, 20: 1.0, 21: 1.0, 22: 0.3, 23: 0.3,
}  # fmt: skip


@dataclass(frozen=True)
class LandmarkTable:
    """Source joints for our landmarks, for one skeleton family.

    Attributes:
        family: the family name (``SkeletalMotion.meta['family']``).
        sources: our joint index -> source joint names; the landmark is their mean. A name may list
            alternatives separated by ``|`` (the first one present is used), e.g.
            ``"LFingers|LeftHandIndex1"`` for the two cgspeed hand namings. The pelvis (0) may be
            absent: it is then derived from the hips and :attr:`pelvis_up`.
        pelvis_up: source joints (their mean) above the hips, on the lower spine. The derived
            pelvis target is the midpoint of the two hip landmarks moved along the direction from
            that midpoint to this point (made perpendicular to the hip axis) by our body's own
            hip-to-pelvis height (0.045 H for the anthropometric skeleton, like SMPL's).
        weights: per-landmark weight overrides (our joint index -> weight).
        optional: landmarks that are simply left out when the source lacks their joints.
        toe_calibration: the toe-base landmark gives a direction only, calibrated so that the
            standing feet are flat (``retarget.calibrate_toe_targets``): a rig's toe base is not
            our ball-of-foot joint (the cgspeed CMU skeleton stands subject 02 with its toe base
            29-35 degrees below the ankle, ours is 13.7). False for our own skeleton.
    """

    family: str
    sources: dict[int, tuple[str, ...]]
    pelvis_up: tuple[str, ...] = ()
    weights: dict[int, float] | None = None
    optional: frozenset[int] = frozenset({22, 23})
    toe_calibration: bool = True

    def weight(self, joint: int) -> float:
        """Weight of the landmark on our joint ``joint``."""
        if self.weights and joint in self.weights:
            return self.weights[joint]
        return LANDMARK_WEIGHTS[joint]

    def resolve(self, names: Sequence[str]) -> tuple[dict[int, tuple[str, ...]], tuple[str, ...]]:
        """Concrete source names for a skeleton with joint ``names`` (alternatives chosen).

        -> (our joint -> source names, pelvis_up names); optional landmarks whose joints are
        missing are left out.

        Raises:
            KeyError: a required joint is missing; the message lists the missing names.
        """
        have = {n.lower() for n in names}
        missing: list[str] = []

        def pick(entry: str) -> str | None:
            if entry.lower() in have:  # a name that itself holds '|' (Blender's ``Armature|Hips``)
                return entry
            for alt in entry.split("|"):
                if alt.lower() in have:
                    return alt
            return None

        out: dict[int, tuple[str, ...]] = {}
        for j, entries in self.sources.items():
            chosen = [pick(e) for e in entries]
            if all(c is not None for c in chosen):
                out[j] = tuple(c for c in chosen if c is not None)
            elif j not in self.optional:
                missing += [e for e, c in zip(entries, chosen, strict=True) if c is None]
        up = [pick(e) for e in self.pelvis_up]
        missing += [e for e, c in zip(self.pelvis_up, up, strict=True) if c is None]
        if missing:
            raise KeyError(f"{self.family} table: missing {', '.join(sorted(set(missing)))}")
        return out, tuple(u for u in up if u is not None)


def _lr(left: dict[int, str | tuple[str, ...]], mirror: Sequence[tuple[str, str]]) -> dict[int, tuple[str, ...]]:
    """Complete a left-side table with the right side: our left joint j has right joint j + 1
    (SMPL order), and the right name is the left name with the first matching substitution."""
    out: dict[int, tuple[str, ...]] = {}
    right_of = dict(LEFT_RIGHT_PAIRS)
    for j, names in left.items():
        names = (names,) if isinstance(names, str) else tuple(names)
        out[j] = names
        if j in right_of:
            out[right_of[j]] = tuple(
                "|".join(_mirror_name(alt, mirror) for alt in n.split("|")) for n in names
            )
    return out


def _mirror_name(name: str, mirror: Sequence[tuple[str, str]]) -> str:
    for a, b in mirror:
        if a in name:
            return name.replace(a, b, 1)
    raise ValueError(f"no left/right substitution for {name!r}")  # pragma: no cover


_CMU31 = LandmarkTable(
    family="cmu31",
    sources={
        **_lr(
            {1: "LeftUpLeg", 4: "LeftLeg", 7: "LeftFoot", 10: "LeftToeBase", 16: "LeftArm",
             18: "LeftForeArm", 20: "LeftHand", 22: "LFingers|LeftHandIndex1"},
            [("Left", "Right"), ("LF", "RF")],
        ),  # fmt: skip
        12: ("Neck1",),
        15: ("Head",),
    },
    pelvis_up=("Spine",),
)

_CMU_ASF = LandmarkTable(
    family="cmu_asf",
    sources={
        **_lr(
            {1: "lhipjoint", 4: "lfemur", 7: "ltibia", 10: "lfoot", 16: "lclavicle", 18: "lhumerus",
             20: "lradius", 22: "lwrist"},
            [("l", "r")],
        ),  # fmt: skip
        12: ("lowerneck",),
        15: ("upperneck",),
    },
    pelvis_up=("lowerback",),
)

_CC_BASE = LandmarkTable(
    family="cc_base",
    sources={
        **_lr(
            {1: "CC_Base_L_Thigh", 4: "CC_Base_L_Calf", 7: "CC_Base_L_Foot", 10: "CC_Base_L_ToeBase",
             16: "CC_Base_L_Upperarm", 18: "CC_Base_L_Forearm", 20: "CC_Base_L_Hand", 22: "CC_Base_L_Mid1"},
            [("_L_", "_R_")],
        ),  # fmt: skip
        12: ("CC_Base_NeckTwist01",),
        15: ("CC_Base_Head",),
    },
    pelvis_up=("CC_Base_Waist",),
)

_MOCAPNET = LandmarkTable(
    family="mocapnet",
    sources={
        **_lr(
            {1: "lhip", 4: "lknee", 7: "lfoot",
             10: ("toe1-1.l", "toe2-1.l", "toe3-1.l", "toe4-1.l", "toe5-1.l"),
             16: "lshoulder", 18: "lelbow", 20: "lhand", 22: "finger3-1.l"},
            [(".l", ".r"), ("l", "r")],
        ),  # fmt: skip
        12: ("neck",),
        15: ("head",),
    },
    pelvis_up=("abdomen",),
)

_DAZ = LandmarkTable(
    family="daz",
    sources={
        **_lr(
            {1: "lThigh", 4: "lShin", 7: "lFoot", 10: "lFoot_end", 16: "lShldr", 18: "lForeArm",
             20: "lHand", 22: "lMid1"},
            [("l", "r")],
        ),  # fmt: skip
        12: ("neck",),
        15: ("head",),
    },
    pelvis_up=("abdomen",),
)

#: Our own skeleton written as a source (e.g. a Motion's joints): every landmark is itself.
_SMPL = LandmarkTable(
    family="smpl",
    sources={j: (JOINT_NAMES[j],) for j in LANDMARK_JOINTS},
    toe_calibration=False,
)

#: Landmark tables by skeleton family.
LANDMARK_TABLES: dict[str, LandmarkTable] = {
    t.family: t for t in (_CMU31, _CMU_ASF, _CC_BASE, _MOCAPNET, _DAZ, _SMPL)
}


def find_table(
    names: Sequence[str],
    family: str | None = None,
    parents: Sequence[int] | np.ndarray | None = None,
    positions: np.ndarray | None = None,
    landmark_map: LandmarkTable | str | Path | None = None,
) -> LandmarkTable:
    """The landmark table for a skeleton with joint ``names``.

    With ``landmark_map`` (a table or a map file, see :mod:`embodied_pose.motion.rig_map`) its
    entries are used and the missing ones filled by the automatic map. Otherwise the table of
    ``family`` when it exists and its joints are present; else the first fixed table whose joints
    are all present (so a mislabelled family still works); else, given the skeleton's ``parents``
    (J,) and optionally its ``positions`` ((J, 3) or (T, J, 3), metres, z up), the automatic table
    read from the joint tree (:func:`~embodied_pose.motion.rig_map.auto_table`, family ``"auto"``).

    Raises:
        KeyError: no table fits; one line naming the segments not found and how to name them
            (``retarget --map map.json``), or, without ``parents``, the families tried.
        ValueError: a bad map file or a map naming joints the skeleton lacks.
    """
    from embodied_pose.motion import rig_map

    if landmark_map is not None:
        manual = landmark_map if isinstance(landmark_map, LandmarkTable) else rig_map.load_landmark_map(landmark_map)
        label = str(landmark_map) if not isinstance(landmark_map, LandmarkTable) else "landmark map"
        auto = None
        if parents is not None:
            try:
                auto = rig_map.auto_table(names, parents, positions)
            except KeyError as exc:
                merged = rig_map.merge_tables(manual, None, names, label)
                try:
                    merged.resolve(names)
                except KeyError:
                    raise KeyError(f"{label} is incomplete and the rest {exc.args[0]}") from None
                return merged
        merged = rig_map.merge_tables(manual, auto, names, label)
        try:
            merged.resolve(names)
        except KeyError as exc:
            raise KeyError(f"{label} is incomplete: {exc.args[0]}") from None
        return merged
    order = ([family] if family in LANDMARK_TABLES else []) + [f for f in LANDMARK_TABLES if f != family]
    problems: list[str] = []
    for fam in order:
        table = LANDMARK_TABLES[fam]
        try:
            table.resolve(names)
        except KeyError as exc:
            problems.append(str(exc.args[0]))
            continue
        return table
    if parents is None:
        raise KeyError(f"no landmark table fits this skeleton (family {family!r}); " + "; ".join(problems))
    try:
        return rig_map.auto_table(names, parents, positions)
    except KeyError as exc:
        raise KeyError(f"no landmark table fits this skeleton: {exc.args[0]}") from None
