"""The SMPL-topology skeleton and the `Body`: limb lengths, masses, inertias and capsules from height.

Frame of the rest pose (all joint rotations zero): the person stands in a T-pose with the feet flat on
the floor z = 0, facing +x, left = +y, up = +z. Every body frame then coincides with the world axes,
so a joint's rest offset is simply the difference of two rest positions.

Anthropometric sources (facts carried over, numbers typed in here):
- Segment lengths and landmark heights as fractions of stature: D. A. Winter, *Biomechanics and Motor
  Control of Human Movement*, 4th ed. (2009), Fig. 4.1, after Drillis & Contini (1966); arm segments
  shortened a little so the arm span is about 1.04 x height, as measured in adults.
- Trunk joint structure (pelvis / spine1-3 / neck / collar spacing): the SMPL rest skeleton
  (Loper et al. 2015), expressed as fractions of its ~1.7 m template height.
- Segment masses (% of body mass), centre-of-mass location (% of segment length from the proximal
  end) and radii of gyration (% of segment length): P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's
  segment inertia parameters", J. Biomech. 29(9), 1996, Table 4 (male). The trunk is split into
  de Leva's lower (LPT), middle (MPT) and upper (UPT) parts; head+neck is split 1.2 / 5.74.
The table values are plausible for adults of 1.45-2.05 m (`Body` refuses heights outside 1.0-2.5 m).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "L_hip", "R_hip", "spine1", "L_knee", "R_knee", "spine2", "L_ankle", "R_ankle",
    "spine3", "L_foot", "R_foot", "neck", "L_collar", "R_collar", "head", "L_shoulder",
    "R_shoulder", "L_elbow", "R_elbow", "L_wrist", "R_wrist", "L_hand", "R_hand",
)
NUM_JOINTS = 24
POSE_DIM = 75  # root translation (3) + root axis-angle (3) + 23 local axis-angles (69)

#: parent joint index for each of the 24 SMPL joints (-1 for the pelvis)
PARENTS: np.ndarray = np.array(
    [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21], dtype=int
)

#: (left, right) joint pairs: hip, knee, ankle, foot, collar, shoulder, elbow, wrist, hand (SMPL puts a
#: right joint right after its left one)
LEFT_RIGHT_PAIRS: tuple[tuple[int, int], ...] = tuple((j, j + 1) for j in (1, 4, 7, 10, 13, 16, 18, 20, 22))
#: joint j of the mirrored skeleton is joint MIRROR_PERMUTATION[j]: each pair swapped, (24,) int
MIRROR_PERMUTATION: np.ndarray = np.arange(NUM_JOINTS)
for _left, _right in LEFT_RIGHT_PAIRS:
    MIRROR_PERMUTATION[_left], MIRROR_PERMUTATION[_right] = _right, _left
MIRROR_PERMUTATION.setflags(write=False)

# Rest joint positions as fractions of height H, (x forward, y left, z up), feet on the floor.
_REST_FRACTIONS = np.array(
    [
        [0.000, 0.000, 0.570],  # 0 pelvis (SMPL: ~0.045 H above the hip centres)
        [0.000, 0.045, 0.525],  # 1 L_hip (hip joint centre, just below the greater trochanter 0.530 H)
        [0.000, -0.045, 0.525],  # 2 R_hip
        [-0.005, 0.000, 0.630],  # 3 spine1
        [0.000, 0.045, 0.285],  # 4 L_knee (Winter: knee height 0.285 H)
        [0.000, -0.045, 0.285],  # 5 R_knee
        [-0.005, 0.000, 0.700],  # 6 spine2
        [0.000, 0.045, 0.039],  # 7 L_ankle (Winter: ankle height 0.039 H)
        [0.000, -0.045, 0.039],  # 8 R_ankle
        [-0.005, 0.000, 0.730],  # 9 spine3
        [0.070, 0.045, 0.022],  # 10 L_foot (ball of the foot)
        [0.070, -0.045, 0.022],  # 11 R_foot
        [0.000, 0.000, 0.850],  # 12 neck
        [-0.005, 0.040, 0.805],  # 13 L_collar
        [-0.005, -0.040, 0.805],  # 14 R_collar
        [0.010, 0.000, 0.910],  # 15 head
        [-0.005, 0.095, 0.810],  # 16 L_shoulder (glenohumeral centre, shoulder height 0.818 H)
        [-0.005, -0.095, 0.810],  # 17 R_shoulder
        [-0.005, 0.267, 0.810],  # 18 L_elbow (upper arm 0.172 H)
        [-0.005, -0.267, 0.810],  # 19 R_elbow
        [-0.005, 0.417, 0.810],  # 20 L_wrist (forearm 0.150 H)
        [-0.005, -0.417, 0.810],  # 21 R_wrist
        [-0.005, 0.472, 0.810],  # 22 L_hand (knuckles, 0.055 H beyond the wrist)
        [-0.005, -0.472, 0.810],  # 23 R_hand
    ]
)

# Capsule of each body in its own frame (origin at the joint), as fractions of H:
# (from_xyz, to_xyz, radius). Lateral capsules for the pelvis and the trunk.
_CAPSULE_FRACTIONS = {
    0: ((0.0, -0.035, -0.020), (0.0, 0.035, -0.020), 0.065),
    1: ("joint", 4, 0.045),
    2: ("joint", 5, 0.045),
    3: ((-0.005, -0.040, 0.035), (-0.005, 0.040, 0.035), 0.060),
    4: ("joint", 7, 0.030),
    5: ("joint", 8, 0.030),
    6: ((-0.005, -0.045, 0.015), (-0.005, 0.045, 0.015), 0.062),
    7: ((-0.020, 0.0, -0.017), "joint10", 0.022),
    8: ((-0.020, 0.0, -0.017), "joint11", 0.022),
    9: ((-0.010, -0.055, 0.045), (-0.010, 0.055, 0.045), 0.065),
    10: ((0.0, 0.0, 0.0), (0.025, 0.0, -0.002), 0.020),
    11: ((0.0, 0.0, 0.0), (0.025, 0.0, -0.002), 0.020),
    12: ("joint", 15, 0.030),
    13: ("joint", 16, 0.030),
    14: ("joint", 17, 0.030),
    15: ((0.0, 0.0, 0.0), (0.0, 0.0, 0.040), 0.050),
    16: ("joint", 18, 0.024),
    17: ("joint", 19, 0.024),
    18: ("joint", 20, 0.019),
    19: ("joint", 21, 0.019),
    20: ("joint", 22, 0.016),
    21: ("joint", 23, 0.016),
    22: ((0.0, 0.0, 0.0), (0.0, 0.045, 0.0), 0.012),
    23: ((0.0, 0.0, 0.0), (0.0, -0.045, 0.0), 0.012),
}

# de Leva (1996) Table 4, male: (mass % of body, CoM % from proximal end, r_sagittal %, r_transverse %,
# r_longitudinal %) with the share of the segment assigned to this SMPL body.
_DE_LEVA = {
    "LPT": (11.17, 61.15, 61.5, 55.1, 58.7),
    "MPT": (16.33, 45.02, 48.2, 38.3, 46.8),
    "UPT": (15.96, 50.66, 50.5, 32.0, 46.5),
    "head": (6.94, 50.02, 30.3, 31.5, 26.1),
    "upper_arm": (2.71, 57.72, 28.5, 26.9, 15.8),
    "forearm": (1.62, 45.74, 27.6, 26.5, 12.1),
    "hand": (0.61, 79.00, 62.8, 51.3, 40.1),
    "thigh": (14.16, 40.95, 32.9, 32.9, 14.9),
    "shank": (4.33, 44.59, 25.5, 24.9, 10.3),
    "foot": (1.37, 44.15, 25.7, 24.5, 12.4),
}
# SMPL body -> (de Leva segment, share of its mass)
_BODY_SEGMENT = {
    0: ("LPT", 1.0), 1: ("thigh", 1.0), 2: ("thigh", 1.0), 3: ("MPT", 0.5), 4: ("shank", 1.0),
    5: ("shank", 1.0), 6: ("MPT", 0.5), 7: ("foot", 0.8), 8: ("foot", 0.8),
    9: ("UPT", 13.96 / 15.96), 10: ("foot", 0.2), 11: ("foot", 0.2), 12: ("head", 1.2 / 6.94),
    13: ("UPT", 1.0 / 15.96), 14: ("UPT", 1.0 / 15.96), 15: ("head", 5.74 / 6.94),
    16: ("upper_arm", 1.0), 17: ("upper_arm", 1.0), 18: ("forearm", 1.0), 19: ("forearm", 1.0),
    20: ("hand", 0.6), 21: ("hand", 0.6), 22: ("hand", 0.4), 23: ("hand", 0.4),
}
_TRUNK_BODIES = (0, 3, 6, 9, 12, 13, 14, 15)
_FOOT_BODIES = (7, 8, 10, 11)
_LEFT_FOOT_CHAIN = (1, 4, 7, 10)
_RIGHT_FOOT_CHAIN = (2, 5, 8, 11)

MIN_HEIGHT, MAX_HEIGHT = 1.0, 2.5
REFERENCE_BMI = 22.5  # kg / m^2, the body mass used when none is given


class BodyError(ValueError):
    """A body parameter is out of range or malformed."""


def _children(parents: np.ndarray) -> list[list[int]]:
    kids: list[list[int]] = [[] for _ in parents]
    for j, p in enumerate(parents):
        if p >= 0:
            kids[p].append(j)
    return kids


CHILDREN: tuple[tuple[int, ...], ...] = tuple(tuple(c) for c in _children(PARENTS))


def ancestor_mask(parents: np.ndarray = PARENTS) -> np.ndarray:
    """mask[d, i] is True when joint i is joint d or one of its ancestors. -> (24, 24) bool"""
    n = len(parents)
    mask = np.zeros((n, n), dtype=bool)
    for d in range(n):
        j = d
        while j >= 0:
            mask[d, j] = True
            j = parents[j]
    return mask


@dataclass(frozen=True, eq=False)
class Body:
    """A person's shape: height (m), mass (kg) and optional per-segment length scales.

    segment_scale: (24,) multiplies the offset of joint j from its parent (index 0 unused), e.g. to
    lengthen the thighs (indices 4, 5) of a long-legged subject. joint_offsets: (24, 3) rest offsets
    that replace the anthropometric ones (e.g. derived from an SMPL model, see `body.smpl`).
    """

    height: float = 1.75
    mass: float | None = None
    segment_scale: np.ndarray | None = field(default=None, repr=False)
    joint_offsets: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        h = float(self.height)
        if not np.isfinite(h) or not MIN_HEIGHT <= h <= MAX_HEIGHT:
            raise BodyError(f"Body.height must be between {MIN_HEIGHT} and {MAX_HEIGHT} m, got {self.height}")
        object.__setattr__(self, "height", h)
        if self.mass is None:
            object.__setattr__(self, "mass", REFERENCE_BMI * h * h)
        m = float(self.mass)
        if not np.isfinite(m) or not 20.0 <= m <= 300.0:
            raise BodyError(f"Body.mass must be between 20 and 300 kg, got {self.mass}")
        object.__setattr__(self, "mass", m)
        if self.segment_scale is not None:
            s = np.asarray(self.segment_scale, dtype=float)
            if s.shape != (NUM_JOINTS,) or not np.all(np.isfinite(s)) or np.any(s[1:] <= 0):
                raise BodyError(f"Body.segment_scale must be 24 positive numbers, got shape {s.shape}")
            object.__setattr__(self, "segment_scale", s)
        if self.joint_offsets is not None:
            o = np.asarray(self.joint_offsets, dtype=float)
            if o.shape != (NUM_JOINTS, 3) or not np.all(np.isfinite(o)):
                raise BodyError(f"Body.joint_offsets must be a finite (24, 3) array, got shape {o.shape}")
            object.__setattr__(self, "joint_offsets", o)

    # ----------------------------------------------------------------- skeleton
    @cached_property
    def offsets(self) -> np.ndarray:
        """Rest offset of each joint from its parent in the parent's frame; row 0 is the pelvis'
        rest position above the floor (with the feet on the floor). -> (24, 3) metres"""
        if self.joint_offsets is not None:
            off = self.joint_offsets.copy()
        else:
            rest = _REST_FRACTIONS * self.height
            off = rest.copy()
            off[1:] = rest[1:] - rest[PARENTS[1:]]
        if self.segment_scale is not None:
            unscaled_foot = self._chain_height(off, _LEFT_FOOT_CHAIN), self._chain_height(off, _RIGHT_FOOT_CHAIN)
            off[1:] *= self.segment_scale[1:, None]
            # keep the lower foot joint at its unscaled height, so the rest pose still stands on the floor
            scaled_foot = self._chain_height(off, _LEFT_FOOT_CHAIN), self._chain_height(off, _RIGHT_FOOT_CHAIN)
            off[0, 2] += min(unscaled_foot) - min(scaled_foot)
        return off

    @staticmethod
    def _chain_height(off: np.ndarray, chain: tuple[int, ...]) -> float:
        """Height of the last joint of a chain from the pelvis, given rest offsets (24, 3)."""
        return float(off[0, 2] + sum(off[j, 2] for j in chain))

    @cached_property
    def rest_joints(self) -> np.ndarray:
        """Joint positions in the rest pose, pelvis at `offsets[0]`. -> (24, 3)"""
        pos = np.zeros((NUM_JOINTS, 3))
        pos[0] = self.offsets[0]
        for j in range(1, NUM_JOINTS):
            pos[j] = pos[PARENTS[j]] + self.offsets[j]
        return pos

    @cached_property
    def _width_scale(self) -> float:
        """Capsule radii grow with height and with the square root of mass relative to BMI 22.5."""
        ref_mass = REFERENCE_BMI * self.height**2
        return self.height * float(np.sqrt(self.mass / ref_mass))

    @cached_property
    def capsules(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Collision/surface capsule of each body in its own frame (origin at the joint).

        -> (from (24, 3), to (24, 3), radius (24,)) metres
        """
        rest = self.rest_joints
        length_scale = self.height
        a = np.zeros((NUM_JOINTS, 3))
        b = np.zeros((NUM_JOINTS, 3))
        r = np.zeros(NUM_JOINTS)
        for j, (p, q, rad) in _CAPSULE_FRACTIONS.items():
            if p == "joint":
                a[j] = 0.0
                b[j] = rest[q] - rest[j]
            else:
                a[j] = np.asarray(p) * length_scale
                b[j] = (rest[int(q[5:])] - rest[j]) if isinstance(q, str) else np.asarray(q) * length_scale
            # feet keep their height-only radius so a heavy body's soles stay on the floor at rest
            r[j] = rad * (self.height if j in _FOOT_BODIES else self._width_scale)
        return a, b, r

    # ----------------------------------------------------------------- mass properties
    @cached_property
    def segment_masses(self) -> np.ndarray:
        """Mass of each body (de Leva 1996). -> (24,) kg, sums to `mass`"""
        m = np.array([_DE_LEVA[seg][0] * share for seg, share in (_BODY_SEGMENT[j] for j in range(24))])
        return m / m.sum() * self.mass

    @cached_property
    def segment_coms(self) -> np.ndarray:
        """Centre of mass of each body in its own frame, along its capsule axis at de Leva's
        proximal fraction (trunk bodies: the capsule centre). -> (24, 3)"""
        a, b, _ = self.capsules
        frac = np.array([_DE_LEVA[_BODY_SEGMENT[j][0]][1] / 100.0 for j in range(24)])
        frac[list(_TRUNK_BODIES)] = 0.5
        return a + frac[:, None] * (b - a)

    @cached_property
    def segment_inertias(self) -> np.ndarray:
        """Inertia tensor of each body about its CoM, in its own frame, from de Leva's radii of
        gyration: I = m L^2 (r_long^2 u u^T + r_perp^2 (I - u u^T)), u the segment's long axis
        (vertical for trunk bodies), r_perp the mean of the sagittal and transverse radii. -> (24, 3, 3)"""
        a, b, rad = self.capsules
        out = np.zeros((NUM_JOINTS, 3, 3))
        for j in range(NUM_JOINTS):
            seg = _DE_LEVA[_BODY_SEGMENT[j][0]]
            r_perp = 0.5 * (seg[2] + seg[3]) / 100.0
            r_long = seg[4] / 100.0
            if j in _TRUNK_BODIES:
                u = np.array([0.0, 0.0, 1.0])
                kids = CHILDREN[j]
                length = max(np.linalg.norm(self.offsets[kids[0]]) if kids else 0.0, 2 * rad[j])
            else:
                axis = b[j] - a[j]
                length = float(np.linalg.norm(axis)) + 2 * rad[j]
                u = axis / max(np.linalg.norm(axis), 1e-9)
            uu = np.outer(u, u)
            out[j] = self.segment_masses[j] * length**2 * (r_long**2 * uu + r_perp**2 * (np.eye(3) - uu))
        return out

    def describe(self) -> dict[str, float]:
        """A few derived figures for display: heights, arm span (m), mass (kg)."""
        a, b, r = self.capsules
        rest = self.rest_joints
        head_top = rest[15, 2] + b[15, 2] + r[15]
        span = 2 * (rest[22, 1] + b[22, 1] + r[22])
        return {
            "height": self.height,
            "mass": self.mass,
            "head_top": float(head_top),
            "arm_span": float(span),
            "hip_height": float(rest[1, 2]),
            "pelvis_height": float(rest[0, 2]),
        }


ARM_HANG = np.deg2rad(80.0)  # shoulder rotation about x that lowers the T-pose arms to the sides


def neutral_pose(body: Body, heading: float = 0.0) -> np.ndarray:
    """Standing pose with the arms hanging, facing `heading` (rad about z), pelvis above the origin.
    -> (75,)"""
    pose = np.zeros(POSE_DIM)
    pose[2] = body.offsets[0, 2]
    pose[5] = heading
    pose[6 + 3 * (16 - 1)] = -ARM_HANG  # L_shoulder about x
    pose[6 + 3 * (17 - 1)] = ARM_HANG  # R_shoulder about x
    return pose
