"""Landmark tables for any rig: found from the joint tree and names, or written by hand.

The fixed tables of :mod:`embodied_pose.motion.landmarks` know a few skeleton families by their
names; :func:`auto_table` reads any other rig (Mixamo ``mixamorig:*``, MotionBuilder / HumanIK,
Unreal ``thigh_l``, Blender / Rigify ``thigh.L``, Rokoko, Xsens, Vicon, SMPL names, 3ds Max Biped
``Bip01 L Thigh``, or joints called ``joint1..joint20``) from its *structure*:

- helper bones (``*Twist*``, ``*Roll*``, ``*Share*``, IK / pole / control bones, face bones) and
  fingers are set aside (a finger may still give the hand landmark);
- the legs are the two child chains of the joint where the lowest points (the feet) diverge; on
  each leg the thigh and the shank are the two consecutive long bones, which gives the hip (top of
  the thigh), knee and ankle, and the next joint (a toe base, or the foot's End Site) the toe base;
- the arms are the two upper-body chains that reach farthest along the tree; on each the upper arm
  and the forearm are the two consecutive long bones, so our shoulder landmark is the joint whose
  child is the elbow whose child is the wrist, whatever the joints are called (in Mixamo,
  MotionBuilder and Rokoko ``LeftShoulder`` is the clavicle and ``LeftArm`` our shoulder; in SMPL
  ``left_shoulder`` is ours; an ASF joint is the distal end of its bone, so ``lfemur`` is the knee:
  positions decide, not names);
- the neck and head landmarks are the joints of the chain above the arms' branch point nearest to
  2.5 % and 8.5 % of the stature above the shoulder line; ``pelvis_up`` the first spine joint more
  than 5 % of the stature above the legs' branch point;
- left and right come from the names (``Left/Right``, ``L_/R_``, ``l``/``r`` before a body word as
  in ``lThigh``, ``.L/.R``, ``_l/_r``, ``left_/right_``, `` L `` as in ``Bip01 L Thigh``,
  ``CC_Base_L_``; case-insensitive, namespaces such as ``mixamorig:`` or ``Armature|`` stripped),
  else from the geometry: left = up x forward, forward from the heels to the toes.

Without positions (:func:`auto_table` with ``positions=None``) the segments are found from name
synonyms alone (hip/thigh/upleg/upperleg/femur; knee/shin/calf/leg/lowerleg/tibia; ankle/foot;
toe/toebase/ball; arm/upperarm/shldr/humerus; elbow/forearm/lowerarm/radius; wrist/hand; neck;
head; spine/abdomen/waist/lowerback), the chain order deciding the shoulder as above.

**Map file** (``retarget --map map.json``): a JSON object keyed by our joint names
(``embodied_pose.body.skeleton.JOINT_NAMES``: ``L_hip``, ``R_knee``, ...; SMPL's spelled-out
``left_hip``, ``right_knee``, ... are accepted too) for the landmarks, plus ``pelvis_up``::

    {
      "left_hip": "thigh_L", "right_hip": "thigh_R",
      "left_knee": "shin_L", "right_knee": "shin_R",
      "left_ankle": "foot_L", "right_ankle": "foot_R",
      "left_foot": "toe_L", "right_foot": "toe_R",
      "neck": "neck_01", "head": "head",
      "left_shoulder": "upperarm_L", "right_shoulder": "upperarm_R",
      "left_elbow": "lowerarm_L", "right_elbow": "lowerarm_R",
      "left_wrist": "hand_L", "right_wrist": "hand_R",
      "left_hand": "middle_01_L", "right_hand": ["middle_01_R", "ring_01_R"],
      "pelvis_up": ["spine_01"]
    }

Keys: ``pelvis`` (optional: without it the pelvis is derived from the hips and ``pelvis_up``),
``L_hip`` / ``R_hip`` (top of the thigh bone), ``L_knee`` / ``R_knee``, ``L_ankle`` / ``R_ankle``,
``L_foot`` / ``R_foot`` (the toe base), ``neck`` (2-7 cm above the shoulder line), ``head`` (the
skull base), ``L_shoulder`` / ``R_shoulder`` (the top of the upper arm, not the clavicle),
``L_elbow`` / ``R_elbow``, ``L_wrist`` / ``R_wrist``, ``L_hand`` / ``R_hand`` (a point beyond the
wrist, optional), ``pelvis_up`` (a joint on the lower spine). A value is a source joint name or a
list of names (their mean). Entries left out are filled by :func:`auto_table`. A key that is not
one of these, a value that is not a name or a list of names, or a name the skeleton lacks is an
error naming the file and the key.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from embodied_pose.body.skeleton import JOINT_NAMES
from embodied_pose.motion.landmarks import LANDMARK_JOINTS, LandmarkTable

__all__ = [
    "MAP_KEYS",
    "auto_table",
    "landmark_sources",
    "load_landmark_map",
    "merge_tables",
    "name_side",
    "table_from_sources",
]

#: Keys a map file may use: our landmark joint names plus ``pelvis_up``.
MAP_KEYS: tuple[str, ...] = tuple(JOINT_NAMES[j] for j in LANDMARK_JOINTS) + ("pelvis_up",)

#: Human names of the segments, for the "could not find" line.
_SEGMENT = {
    1: "left hip", 2: "right hip", 4: "left knee", 5: "right knee", 7: "left ankle", 8: "right ankle",
    10: "left toe base", 11: "right toe base", 12: "neck", 15: "head", 16: "left shoulder",
    17: "right shoulder", 18: "left elbow", 19: "right elbow", 20: "left wrist", 21: "right wrist",
}  # fmt: skip

_NAMESPACE = re.compile(r"^.*[:|]")
_SEPARATORS = re.compile(r"[\s_.\-]+")
_HELPER = re.compile(
    r"twist|roll|share|(^|[_.\-\s])ik([_.\-\s]|$)|pole|ctrl|control|mch|prop|weapon|camera|"
    r"eye|jaw|brow|lip|tongue|teeth|cheek|nose|oris|levator|orbicularis|temporalis|mouth|lid|ear\b|breast|"
    r"buttock|facial"
)
_KNEE_STEMS = r"(knee|shin|calf|lowerleg|lowleg|leg)\d*"
_ELBOW_STEMS = r"(elbow|forearm|lowerarm|lowarm)\d*"
_END = re.compile(r"end$|nub$|top|tip$")
_FINGER = re.compile(r"thumb|index|middle|mid\d|mid$|ring|pinky|pinkie|little|finger|metacarpal|carpal|palm")
#: Words that may follow a one-letter side prefix (``lThigh``, ``rhip``, ``LFemur``).
_BODY_WORDS = (
    "thigh", "shin", "foot", "toe", "hip", "knee", "ankle", "shoulder", "shldr", "elbow", "forearm", "arm",
    "hand", "wrist", "collar", "clavicle", "humerus", "radius", "femur", "tibia", "buttock", "finger",
    "thumb", "index", "mid", "ring", "pinky", "leg", "upleg", "uparm", "lowleg", "calf", "heel", "ball",
    "up", "low", "pectoral", "scap",
)  # fmt: skip
_PREFIXES = ("ccbase", "bip001", "bip01", "def", "org")


def name_side(name: str) -> tuple[str | None, str]:
    """Side ('l', 'r' or None) and side-free stem (lowercase, no separators) of a joint name.

    ``mixamorig:LeftUpLeg`` -> ('l', 'upleg'); ``thigh.L`` -> ('l', 'thigh'); ``Bip01 R Calf`` ->
    ('r', 'calf'); ``lThigh`` -> ('l', 'thigh'); ``upperarm_l`` -> ('l', 'upperarm'); ``Spine1`` ->
    (None, 'spine1').
    """
    low = _NAMESPACE.sub("", name).lower()
    side: str | None = None
    for word, s in (("left", "l"), ("right", "r")):
        if word in low:
            side, low = s, low.replace(word, " ", 1)
            break
    tokens = [t for t in _SEPARATORS.split(low) if t]
    if side is None:
        for s in ("l", "r"):
            if s in tokens:
                side = s
                tokens.remove(s)
                break
    stem = "".join(tokens)
    for p in _PREFIXES:
        if stem.startswith(p) and len(stem) > len(p):
            stem = stem[len(p) :]
    if side is None and len(stem) > 1 and stem[0] in "lr" and stem[1:].startswith(_BODY_WORDS):
        side, stem = stem[0], stem[1:]
    return side, stem


def _is_helper(name: str) -> bool:
    return bool(_HELPER.search(name_side(name)[1]))


def _is_finger(name: str) -> bool:
    return bool(_FINGER.search(name_side(name)[1]))


class _Tree:
    """The joint tree without helper bones: effective parents, children, depths."""

    def __init__(self, names: Sequence[str], parents: np.ndarray, drop: np.ndarray) -> None:
        self.names = list(names)
        J = len(names)
        self.keep = ~drop
        self.parent = np.full(J, -1, dtype=np.int64)
        for j in range(J):
            p = int(parents[j])
            while p >= 0 and drop[p]:
                p = int(parents[p])
            self.parent[j] = p
        self.children: list[list[int]] = [[] for _ in range(J)]
        for j in range(J):
            if self.keep[j] and self.parent[j] >= 0:
                self.children[self.parent[j]].append(j)
        self.depth = np.zeros(J, dtype=np.int64)
        for j in range(J):
            if self.parent[j] >= 0:
                self.depth[j] = self.depth[self.parent[j]] + 1

    def subtree(self, j: int) -> list[int]:
        out, stack = [], [j]
        while stack:
            k = stack.pop()
            out.append(k)
            stack.extend(self.children[k])
        return out

    def path_up(self, j: int) -> list[int]:
        out = [j]
        while self.parent[out[-1]] >= 0:
            out.append(int(self.parent[out[-1]]))
        return out

    def lca(self, a: int, b: int) -> int:
        up = set(self.path_up(a))
        for k in self.path_up(b):
            if k in up:
                return k
        return -1

    def path(self, a: int, b: int) -> list[int]:
        """Joints from a to b along the tree (both included)."""
        c = self.lca(a, b)
        pa = self.path_up(a)
        pb = self.path_up(b)
        return pa[: pa.index(c) + 1] + pb[: pb.index(c)][::-1]


def _rest_frame(positions: np.ndarray) -> np.ndarray:
    """(J, 3) the most stretched of some sampled frames of (T, J, 3) (or the (J, 3) given)."""
    P = np.asarray(positions, dtype=float)
    if P.ndim == 2:
        return P
    idx = np.unique(np.linspace(0, len(P) - 1, min(len(P), 32)).round().astype(int))
    ext = np.ptp(P[idx, :, 2], axis=1)
    return P[idx[int(np.argmax(ext))]]


def _dedup(path: list[int], P: np.ndarray, tol: float) -> list[int]:
    """Drop path joints that coincide with the previous kept one (the first of a coincident pair
    stays: a zero-length End Site or a clavicle starting at its spine joint adds no point)."""
    out = [path[0]]
    for j in path[1:]:
        if np.linalg.norm(P[j] - P[out[-1]]) >= tol:
            out.append(j)
    return out


def _long_pair(
    path: list[int], P: np.ndarray, min_len: float, names: Sequence[str] = (), middle: str = ""
) -> int | None:
    """Index a in ``path`` of the limb's top joint: a -> a+1 -> a+2 are the two long bones.

    A joint whose name alone says it is the middle joint (``middle``: a regex on the side-free
    stem, e.g. forearm / lowerarm / elbow) decides when it is unique and both its bones are longer
    than ``min_len``. Otherwise the last pair of consecutive bones whose shorter one is at least
    3/4 of the best pair's: the upper arm and forearm rather than a long clavicle and the upper arm
    (the cgspeed CMU clavicle is longer than its forearm), the thigh and shank rather than the shank
    and a long foot.
    """
    seg = np.linalg.norm(np.diff(P[path], axis=0), axis=1)
    if len(seg) < 2:
        return None
    pair = np.minimum(seg[:-1], seg[1:])  # pair[a]: bones a -> a+1 and a+1 -> a+2
    if middle:
        named = [
            i for i, j in enumerate(path) if 0 < i < len(path) - 1 and re.fullmatch(middle, name_side(names[j])[1])
        ]
        if len(named) == 1 and pair[named[0] - 1] > min_len:
            return named[0] - 1
    best = float(pair.max())
    if best <= min_len:
        return None
    return int(np.nonzero(pair >= 0.75 * best)[0][-1])


def _side_vote(names: Sequence[str], joints: Sequence[int]) -> str | None:
    sides = [name_side(names[j])[0] for j in joints]
    n_l, n_r = sides.count("l"), sides.count("r")
    return "l" if n_l > n_r else "r" if n_r > n_l else None


def _assign_sides(names: Sequence[str], chains: list[list[int]], offsets: list[float]) -> list[str]:
    """'l' / 'r' for two chains: from names when they tell them apart, else from ``offsets``
    (each chain's signed offset along the body's left direction)."""
    votes = [_side_vote(names, c) for c in chains]
    if votes[0] and votes[1] and votes[0] != votes[1]:
        return [votes[0], votes[1]]
    if votes[0] and not votes[1]:
        return [votes[0], "r" if votes[0] == "l" else "l"]
    if votes[1] and not votes[0]:
        return ["r" if votes[1] == "l" else "l", votes[1]]
    return ["l", "r"] if offsets[0] >= offsets[1] else ["r", "l"]


def _fail(missing: Sequence[str]) -> KeyError:
    return KeyError(
        f"could not find: {', '.join(missing)}; name them by hand in a map file "
        "(retarget --map map.json, keys such as 'left_knee': see embodied_pose.motion.rig_map)"
    )


def auto_table(
    names: Sequence[str],
    parents: Sequence[int] | np.ndarray,
    positions: np.ndarray | None = None,
    *,
    family: str = "auto",
) -> LandmarkTable:
    """A landmark table read from a rig's joint tree (see the module docstring for the rules).

    names: (J,) joint names; parents: (J,) parent indices (-1 for a root, parents first);
    positions: (J, 3) or (T, J, 3) world positions, metres, z up (the most stretched of a few
    sampled frames is used); None: names alone decide. -> LandmarkTable (hand landmarks optional).

    Raises:
        KeyError: one line naming the segments that could not be found and how to name them.
    """
    parents = np.asarray(parents, dtype=np.int64)
    if positions is None:
        return _table_from_names(names, parents, family)
    P = _rest_frame(positions)
    J = len(names)
    helper = np.array([_is_helper(n) for n in names])
    finger = np.array([_is_finger(n) for n in names])
    tree = _Tree(names, parents, helper)
    body = [j for j in range(J) if not helper[j] and not finger[j]]
    z = P[:, 2]
    H = float(np.ptp(z[body])) if body else 0.0
    if not H > 0:
        raise _fail(["any segment (the skeleton has no vertical extent)"])
    tol = 0.005 * H

    def main_children(j: int) -> list[int]:
        return [c for c in tree.children[j] if not finger[c]]

    # --- legs: the two child chains of the deepest joint where two low subtrees diverge
    low_of = {j: min(z[k] for k in tree.subtree(j) if not finger[k]) for j in body}
    branch, legs, best = -1, [], (np.inf, 0)
    for j in body:
        low = sorted((c for c in main_children(j) if low_of[c] < z[j] - 0.25 * H), key=lambda c: low_of[c])
        if len(low) >= 2:  # the pair reaching lowest (hanging arms reach ~0.45 H), then the deepest joint
            key = (round(float(low_of[low[1]]) / (0.05 * H)), -int(tree.depth[j]))
            if key < best:
                branch, legs, best = j, low[:2], key
    if branch < 0:
        raise _fail(["left hip", "right hip", "left knee", "right knee", "left ankle", "right ankle"])
    leg_info = []
    missing: list[str] = []
    for c in legs:
        sub = [k for k in tree.subtree(c) if not finger[k]]
        leaves = [k for k in sub if not main_children(k)]
        floor = min(z[k] for k in sub)
        tip = max((k for k in leaves if z[k] < floor + 0.1 * H), key=lambda k: (tree.depth[k], -z[k]))
        path = _dedup(tree.path(branch, tip), P, tol)
        a = _long_pair(path, P, 0.12 * H, names, _KNEE_STEMS)
        leg_info.append((path, a))
    leg_sides = _assign_sides(names, [p[1:] for p, _ in leg_info], [0.0, 0.0])
    # geometric sides need the forward direction: heels to toes
    if all(a is not None and len(p) > a + 3 for p, a in leg_info):
        hips = [P[p[a]] for p, a in leg_info]
        fwd = np.mean([P[p[a + 3]] - P[p[a + 2]] for p, a in leg_info], axis=0)
    else:
        hips, fwd = [], np.zeros(3)

    # --- arms: the two upper-body leaves farthest along the tree from the branch point
    in_leg = set(k for c in legs for k in tree.subtree(c))
    upper = [j for j in body if j not in in_leg]
    seg_len = np.zeros(J)
    for j in range(J):
        if tree.parent[j] >= 0:
            seg_len[j] = np.linalg.norm(P[j] - P[tree.parent[j]])

    def along(a: int, b: int) -> float:
        p = tree.path(a, b)
        return float(sum(np.linalg.norm(P[x] - P[y]) for x, y in zip(p[:-1], p[1:], strict=True)))

    up_leaves = [j for j in upper if not [c for c in main_children(j) if c not in in_leg]]
    reach = {j: along(branch, j) for j in up_leaves}
    arm_tips: list[int] = []
    if up_leaves:
        first = max(up_leaves, key=lambda j: reach[j])
        others = [j for j in up_leaves if along(first, tree.lca(first, j)) >= 0.2 * H]
        if others:
            arm_tips = [first, max(others, key=lambda j: reach[j])]
    arm_info = []
    chest = -1
    if len(arm_tips) == 2:
        chest = tree.lca(*arm_tips)
        for tip in arm_tips:
            path = _dedup(tree.path(chest, tip), P, tol)
            arm_info.append((path, _long_pair(path, P, 0.08 * H, names, _ELBOW_STEMS)))

    # --- up and left directions, then sides
    shoulders = [P[p[a]] for p, a in arm_info if a is not None]
    if hips and len(shoulders) == 2:
        up = np.mean(shoulders, axis=0) - np.mean(hips, axis=0)
    else:
        up = np.array([0.0, 0.0, 1.0])
    up = up / (np.linalg.norm(up) or 1.0)
    fwd = fwd - up * float(fwd @ up)
    left = np.cross(up, fwd)
    left = left / (np.linalg.norm(left) or 1.0)
    if hips:
        mid = np.mean(hips, axis=0)
        leg_sides = _assign_sides(names, [p[1:] for p, _ in leg_info], [float((h - mid) @ left) for h in hips])
    sources: dict[int, tuple[str, ...]] = {}
    for (path, a), side in zip(leg_info, leg_sides, strict=True):
        base = 1 if side == "l" else 2
        js = (base, base + 3, base + 6, base + 9)  # hip, knee, ankle, toe base
        for k, j in enumerate(js):
            if a is not None and a + k < len(path):
                sources[j] = (names[path[a + k]],)
            else:
                missing.append(_SEGMENT[j])
    if len(arm_info) == 2:
        offs = []
        for path, a in arm_info:
            offs.append(float((P[path[a]] - np.mean(shoulders, axis=0)) @ left) if a is not None and shoulders else 0.0)
        arm_sides = _assign_sides(names, [p[1:] for p, _ in arm_info], offs)
        for (path, a), side in zip(arm_info, arm_sides, strict=True):
            base = 16 if side == "l" else 17
            for k, j in enumerate((base, base + 2, base + 4)):
                if a is not None and a + k < len(path):
                    sources[j] = (names[path[a + k]],)
                else:
                    missing.append(_SEGMENT[j])
            hand = _hand_point(tree, names, finger, path, a)
            if hand is not None:
                sources[base + 6] = (names[hand],)
    else:
        missing += [_SEGMENT[j] for j in (16, 17, 18, 19, 20, 21)]

    # --- neck and head: the chain above the arms' branch point
    if chest >= 0 and len(shoulders) == 2:
        arm_branches = {tree.path(chest, t)[1] for t in arm_tips if len(tree.path(chest, t)) > 1}
        tops = [j for j in up_leaves if j != chest and tree.lca(chest, j) == chest]
        tops = [j for j in tops if tree.path(chest, j)[1] not in arm_branches] if tops else []
        smid = np.mean(shoulders, axis=0)
        if tops:
            top = max(tops, key=lambda j: along(chest, j))
            path = _dedup(tree.path(chest, top), P, tol)
            elev = {j: float((P[j] - smid) @ up) for j in path}
            ends = path[:-1] if len(path) > 2 and _END.search(names[path[-1]].lower()) else path
            cand = [j for j in ends[1:] if elev[j] >= -0.03 * H]
            named = [j for j in cand if re.fullmatch(r"head\d*", name_side(names[j])[1])]
            if cand:
                head = named[0] if named else min(cand, key=lambda j: abs(elev[j] - 0.085 * H))
                before = ends[: ends.index(head)]
                necks = [j for j in before if re.fullmatch(r"neck\d*", name_side(names[j])[1])]
                neck = min(necks or before, key=lambda j: abs(elev[j] - 0.025 * H))
                sources[12], sources[15] = (names[neck],), (names[head],)
            elif len(path) >= 2 and path[-1] != chest:
                sources[12], sources[15] = (names[path[-2]],), (names[path[-1]],)
        if 12 not in sources:
            missing += ["neck", "head"]
    else:
        missing += ["neck", "head"]

    # --- pelvis_up: the first spine joint clearly above the legs' branch point
    pelvis_up: tuple[str, ...] = ()
    if chest >= 0:
        spine = tree.path(branch, chest)
        far = [j for j in spine[1:] if np.linalg.norm(P[j] - P[branch]) > 0.05 * H]
        pelvis_up = (names[far[0] if far else chest],)
    elif 0 not in sources:
        missing.append("spine")
    if missing:
        raise _fail(list(dict.fromkeys(missing)))
    return LandmarkTable(family=family, sources=sources, pelvis_up=pelvis_up)


def _hand_point(tree: _Tree, names: Sequence[str], finger: np.ndarray, path: list[int], a: int | None) -> int | None:
    """A point beyond the wrist: the next non-finger joint of the arm chain, else the base of
    the middle finger (or the one finger chain) under the wrist; None if there is none."""
    if a is None or a + 2 >= len(path):
        return None
    if a + 3 < len(path):
        return path[a + 3]
    wrist = path[a + 2]
    fingers = [k for k in tree.subtree(wrist) if finger[k] and k != wrist]
    if not fingers:
        return None
    middle = [k for k in fingers if re.search(r"middle|mid|fingers?\d?$|finger[23]", name_side(names[k])[1])]
    pool = middle or fingers
    return min(pool, key=lambda k: (tree.depth[k], names[k]))


# ----------------------------------------------------------------------------- names only

_SYNONYMS: dict[str, tuple[str, ...]] = {
    "knee": ("knee", "shin", "calf", "lowerleg", "lowleg", "tibia", "leg"),
    "ankle": ("ankle", "foot"),
    "elbow": ("elbow", "forearm", "lowerarm", "radius"),
    "wrist": ("wrist", "hand"),
}


def _table_from_names(names: Sequence[str], parents: np.ndarray, family: str) -> LandmarkTable:
    """Landmarks from name synonyms: the knee, ankle, elbow and wrist by name, the hip and the
    shoulder as the knee's and the elbow's parents (chain position, not name), the toe base as the
    ankle's child."""
    helper = np.array([_is_helper(n) or _is_finger(n) for n in names])
    tree = _Tree(names, parents, helper)
    parsed = [name_side(n) for n in names]

    def find(side: str | None, words: tuple[str, ...]) -> int | None:
        for w in words:
            hits = [j for j, (s, stem) in enumerate(parsed) if not helper[j] and s == side and re.fullmatch(
                rf"{w}\d*|{w}end", stem.removeprefix("upper").removeprefix("lower") if w == "leg" else stem)]
            hits = [j for j in hits if not stem_is_upper(parsed[j][1], w)]
            if hits:
                return min(hits, key=lambda j: (len(names[j]), j))
        return None

    def stem_is_upper(stem: str, w: str) -> bool:
        return w == "leg" and stem.startswith(("up", "upper"))

    sources: dict[int, tuple[str, ...]] = {}
    missing: list[str] = []
    for side, base_leg, base_arm in (("l", 1, 16), ("r", 2, 17)):
        knee, ankle = find(side, _SYNONYMS["knee"]), find(side, _SYNONYMS["ankle"])
        elbow, wrist = find(side, _SYNONYMS["elbow"]), find(side, _SYNONYMS["wrist"])
        if knee is not None and ankle is not None and tree.parent[knee] >= 0:
            sources[base_leg], sources[base_leg + 3] = (names[tree.parent[knee]],), (names[knee],)
            sources[base_leg + 6] = (names[ankle],)
            toes = tree.children[ankle]
            if toes:
                sources[base_leg + 9] = (names[toes[0]],)
            else:
                missing.append(_SEGMENT[base_leg + 9])
        else:
            missing += [_SEGMENT[base_leg + 3 * k] for k in range(3)]
        if elbow is not None and wrist is not None and tree.parent[elbow] >= 0:
            sources[base_arm] = (names[tree.parent[elbow]],)
            sources[base_arm + 2], sources[base_arm + 4] = (names[elbow],), (names[wrist],)
        else:
            missing += [_SEGMENT[base_arm + 2 * k] for k in range(3)]
    neck, head = find(None, ("neck",)), find(None, ("head",))
    if neck is None or head is None:
        missing += ["neck", "head"]
    else:
        sources[12], sources[15] = (names[neck],), (names[head],)
    spine = find(None, ("spine", "abdomen", "waist", "lowerback", "torso", "l5", "l3", "t12"))
    if spine is None:
        missing.append("spine")
    if missing:
        raise _fail(list(dict.fromkeys(missing)))
    return LandmarkTable(family=family, sources=sources, pelvis_up=(names[spine],) if spine is not None else ())


# ----------------------------------------------------------------------------- map files


def _alias(key: str) -> str:
    """Our joint name for a map key: ``left_hip`` -> ``L_hip``, ``right_collar`` -> ``R_collar``."""
    for long, short in (("left_", "L_"), ("right_", "R_")):
        if key.startswith(long):
            return short + key[len(long) :]
    return key


def load_landmark_map(path: str | Path) -> LandmarkTable:
    """Read a hand-written map file (format in the module docstring) as a partial table.

    -> LandmarkTable of family ``"map"`` holding only the entries the file gives (complete it with
    :func:`merge_tables`). Raises ValueError with one line naming the file and the bad key or value.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the map file ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a map file is a JSON object keyed by our joint names (e.g. 'left_knee')")
    sources: dict[int, tuple[str, ...]] = {}
    pelvis_up: tuple[str, ...] = ()
    for key, value in data.items():
        ours = _alias(key)
        if ours not in MAP_KEYS:
            raise ValueError(f"{path}: unknown key {key!r} (expected one of {', '.join(MAP_KEYS)})")
        vals = [value] if isinstance(value, str) else value
        if not isinstance(vals, list) or not vals or not all(isinstance(v, str) and v for v in vals):
            raise ValueError(f"{path}: {key!r} must be a joint name or a non-empty list of joint names")
        if ours == "pelvis_up":
            pelvis_up = tuple(vals)
        else:
            sources[JOINT_NAMES.index(ours)] = tuple(vals)
    return LandmarkTable(family="map", sources=sources, pelvis_up=pelvis_up)


def merge_tables(
    manual: LandmarkTable, auto: LandmarkTable | None, names: Sequence[str], source: str = "map"
) -> LandmarkTable:
    """``manual``'s entries, the rest from ``auto`` (None: the manual table must be complete).

    Checks that every joint the manual table names exists in ``names`` (ValueError naming the key
    and the joint) -> LandmarkTable of family ``"map"`` (``"map+auto"`` when ``auto`` filled some).
    """
    have = {n.lower() for n in names}
    for j, vals in list(manual.sources.items()) + [(-1, manual.pelvis_up)]:
        for v in vals:
            if v.lower() not in have:
                key = JOINT_NAMES[j] if j >= 0 else "pelvis_up"
                raise ValueError(f"{source}: {key!r} names joint {v!r}, which this skeleton lacks")
    sources = dict(auto.sources) if auto is not None else {}
    filled = bool(auto) and any(j not in manual.sources for j in auto.sources)
    sources.update(manual.sources)
    pelvis_up = manual.pelvis_up or (auto.pelvis_up if auto is not None else ())
    filled = filled or (bool(auto) and not manual.pelvis_up)
    return LandmarkTable(family="map+auto" if filled else "map", sources=sources, pelvis_up=pelvis_up)


def landmark_sources(table: LandmarkTable, names: Sequence[str]) -> dict[str, list[str]]:
    """Our joint name -> the source joints a table resolves to for ``names`` (plus ``pelvis_up``),
    for ``Motion.meta['landmark_sources']`` (what was matched, and enough to rebuild the table)."""
    sources, up = table.resolve(names)
    out = {JOINT_NAMES[j]: list(v) for j, v in sorted(sources.items())}
    out["pelvis_up"] = list(up)
    return out


def table_from_sources(mapping: dict[str, Sequence[str]], family: str) -> LandmarkTable:
    """Rebuild a table from :func:`landmark_sources` output (as stored in a motion's meta)."""
    sources = {JOINT_NAMES.index(k): tuple(v) for k, v in mapping.items() if k != "pelvis_up"}
    return LandmarkTable(family=family, sources=sources, pelvis_up=tuple(mapping.get("pelvis_up", ())))
