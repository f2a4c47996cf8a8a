"""Acclaim ASF (skeleton) / AMC (motion) reader, the original CMU mocap format.

Semantics (Acclaim, as used by the CMU database), column-vector convention:

- Each bone has ``direction`` (unit vector, in the skeleton's global rest frame), ``length``, and
  ``axis ax ay az ORDER``: the bone's local coordinate frame ``C`` relative to the global frame,
  the three angles being about x, y and z and ``ORDER`` (e.g. ``XYZ``) the order in which they are
  applied, so ``XYZ`` gives ``C = Rz(az) @ Ry(ay) @ Rx(ax)``.
- An AMC line ``bone v1 v2 ...`` gives the values of the bone's ``dof`` list in that order. The
  rotation dofs build the motion rotation ``M`` in the same way (applied in dof order: ``rx ry rz``
  gives ``M = Rz @ Ry @ Rx``), expressed in the bone's local frame.
- The bone's rotation relative to its parent, in global-frame coordinates, is
  ``L = C @ M @ C^-1``; world rotations chain from the root: ``R_bone = R_parent @ L``.
- A bone starts where its parent ends (the root's position for the root's children) and ends at
  ``start + R_bone @ (direction * length)``: a bone's own rotation moves its distal end (the femur's
  rotation moves the knee). The root has ``order`` (e.g. ``TX TY TZ RX RY RZ``: the order of the
  root's AMC values and of its rotations), ``axis`` (the order of its ``orientation`` angles),
  ``position`` and ``orientation``; ``R_root = C_root @ M_root @ C_root^-1`` and its position is
  ``position + (TX, TY, TZ)``.
- Translation dofs on a bone (``tx ty tz``, rare) move the bone's vector in its axis frame before
  its own rotation: ``end = start + R_parent @ C @ t + R_bone @ (direction * length)``; the ``l``
  dof stretches the bone along its direction (``length + l``).

Output joints (:class:`~embodied_pose.motion.skeletal.SkeletalMotion`): ``root`` (the root's
position) and, for every bone, its DISTAL END, named by the bone (so joint ``lfemur`` is the knee,
``ltibia`` the ankle). A bone's proximal point is its parent's end (or the root), which is why the
``parents`` array doubles as the bone topology.

Units: the CMU ASF says ``:units length 0.45``, meaning lengths are in 1/0.45 inch; metres per
file unit are ``0.0254 / length``. The CMU data are Y-up; positions are rotated into Z-up with
``x -> x, y -> z, z -> -y``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from embodied_pose.body.rotations import euler_to_matrix
from embodied_pose.motion.skeletal import Y_UP_TO_Z_UP, MotionFileError, SkeletalMotion, standing_height

__all__ = ["AsfBone", "AsfSkeleton", "AmcFrames", "read_asf", "read_amc", "read_asf_amc", "euler_matrix"]

_AXES = {"x": 0, "y": 1, "z": 2}


def euler_matrix(angles_rad: np.ndarray, order: str) -> np.ndarray:
    """Rotation matrices applying elementary rotations in ``order`` (first letter first).

    Acclaim's "applied in order" is :func:`~embodied_pose.body.rotations.euler_to_matrix` with the
    order (and the angles) reversed: ``XYZ`` is ``euler_to_matrix((az, ay, ax), "zyx")``. Orders of
    one or two letters (bones with fewer rotation dofs) are padded with zero-angle rotations, which
    are exact identities.

    Args:
        angles_rad: (N, len(order)) angles in radians, column k about axis ``order[k]``.
        order: up to three axis letters, e.g. ``"XYZ"`` (gives ``Rz @ Ry @ Rx``) or ``"ZX"``.

    Returns:
        (N, 3, 3) rotation matrices.
    """
    angles_rad = np.atleast_2d(np.asarray(angles_rad, dtype=np.float64))
    letters = order.lower()
    if len(letters) > 3 or any(c not in _AXES for c in letters) or angles_rad.shape[1:] != (len(letters),):
        raise ValueError(f"euler_matrix: order {order!r} does not fit angles of shape {angles_rad.shape}")
    n_pad = 3 - len(letters)
    padded = np.concatenate([np.zeros((angles_rad.shape[0], n_pad)), angles_rad[:, ::-1]], axis=1)
    return euler_to_matrix(padded, "x" * n_pad + letters[::-1])


@dataclass
class AsfBone:
    """One ``:bonedata`` entry.

    Attributes:
        name: bone name.
        id: bone id from the file (or -1).
        direction: (3,) unit direction in the global rest frame (file axes).
        length: bone length in file length units.
        axis: (3,) angles of the local frame about x, y, z, in radians.
        axis_order: order of application of ``axis``, e.g. ``"XYZ"``.
        dof: degrees of freedom in AMC value order, lower case (``rx``, ``ry``, ``rz``, ``tx``,
            ``ty``, ``tz``, ``l``).
        limits: one ``(low, high)`` per dof (``inf`` where unbounded), as written in the file.
        line: 1-based line of the bone's ``begin``.
    """

    name: str
    id: int
    direction: np.ndarray
    length: float
    axis: np.ndarray
    axis_order: str
    dof: tuple[str, ...] = ()
    limits: list[tuple[float, float]] = field(default_factory=list)
    line: int = 0

    @property
    def local_frame(self) -> np.ndarray:
        """(3, 3) local frame of the bone: ``euler_matrix(axis, axis_order)``."""
        return euler_matrix(self.axis[None], self.axis_order)[0]


@dataclass
class AsfSkeleton:
    """A parsed ASF file.

    Attributes:
        bones: bones in topological order (parents before children; root excluded).
        parents: (B,) index into ``bones`` of each bone's parent, -1 for children of the root.
        root_order: the root's AMC value order, lower case, e.g. ``("tx", ..., "rz")``.
        root_axis_order: order of the root ``orientation`` angles, e.g. ``"XYZ"``.
        root_position: (3,) in file length units.
        root_orientation: (3,) radians, about x, y, z.
        units: the ``:units`` block (``mass``, ``length``, ``angle`` as written).
        length_scale: metres per file length unit (``0.0254 / length`` by the CMU convention).
        angle_in_degrees: whether angles are in degrees (``angle deg``).
        name: the ``:name`` value.
        path: the file.
    """

    bones: list[AsfBone]
    parents: np.ndarray
    root_order: tuple[str, ...]
    root_axis_order: str
    root_position: np.ndarray
    root_orientation: np.ndarray
    units: dict[str, str]
    length_scale: float
    angle_in_degrees: bool
    name: str = ""
    path: str = ""

    def bone_index(self, name: str) -> int:
        """Index in :attr:`bones` of the bone called ``name`` (case-insensitive)."""
        low = name.lower()
        for i, b in enumerate(self.bones):
            if b.name.lower() == low:
                return i
        raise KeyError(f"no bone named {name!r} in {self.path or 'skeleton'}")


def _strip(line: str) -> str:
    """Line without its ``#`` comment, stripped."""
    return line.split("#", 1)[0].strip()


def read_asf(path: str | Path, *, unit_scale: float | None = None) -> AsfSkeleton:
    """Read an ASF skeleton file.

    Args:
        path: the .asf file.
        unit_scale: metres per file length unit, overriding ``0.0254 / :units length``.

    Returns:
        :class:`AsfSkeleton` (lengths in file units, angles converted to radians).

    Raises:
        MotionFileError: missing ``:bonedata`` or ``:hierarchy``, bad numbers, unknown bones or dofs,
            bones not connected to the root (the message names the line).
    """
    path = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise MotionFileError(path, f"cannot read file: {exc}") from exc

    sections: dict[str, list[tuple[int, str]]] = {}
    current: str | None = None
    for i, raw in enumerate(lines, start=1):
        s = _strip(raw)
        if not s:
            continue
        if s.startswith(":"):
            key, _, rest = s[1:].partition(" ")
            current = key.lower()
            sections.setdefault(current, [])
            if rest.strip():
                sections[current].append((i, rest.strip()))
            continue
        if current is None:
            raise MotionFileError(path, f"text before the first ':' section: {s!r}", line=i)
        sections[current].append((i, s))
    for required in ("bonedata", "hierarchy"):
        if required not in sections:
            raise MotionFileError(path, f"no :{required} section (is this an ASF file?)")

    def num(tok: str, ln: int) -> float:
        try:
            value = float(tok)
        except ValueError:
            raise MotionFileError(path, f"non-numeric value {tok!r}", line=ln) from None
        if not math.isfinite(value):
            raise MotionFileError(path, f"non-finite value {tok!r}", line=ln)
        return value

    # --- units ---------------------------------------------------------------------------------
    units = {"mass": "1.0", "length": "1.0", "angle": "deg"}
    for _ln, s in sections.get("units", []):
        toks = s.split()
        if len(toks) >= 2:
            units[toks[0].lower()] = toks[1]
    angle_unit = units["angle"].lower()
    if angle_unit not in ("deg", "rad", "degree", "degrees", "radian", "radians"):
        raise MotionFileError(path, f"unknown angle unit {units['angle']!r}")
    in_degrees = angle_unit.startswith("deg")
    to_rad = math.pi / 180.0 if in_degrees else 1.0
    length_value = num(units["length"], 0)
    if not length_value > 0:
        raise MotionFileError(path, f":units length must be positive, got {length_value}")
    scale = unit_scale if unit_scale is not None else 0.0254 / length_value

    # --- root --------------------------------------------------------------------------------------
    root_order: tuple[str, ...] = ("tx", "ty", "tz", "rx", "ry", "rz")
    root_axis = "XYZ"
    root_position = np.zeros(3)
    root_orientation = np.zeros(3)
    for ln, s in sections.get("root", []):
        toks = s.split()
        key = toks[0].lower()
        if key == "order":
            root_order = tuple(t.lower() for t in toks[1:])
            for t in root_order:
                if t not in ("tx", "ty", "tz", "rx", "ry", "rz"):
                    raise MotionFileError(path, f"unknown root order entry {t!r}", line=ln)
        elif key == "axis":
            root_axis = _check_order(path, toks[1] if len(toks) > 1 else "", ln)
        elif key == "position":
            root_position = np.array([num(t, ln) for t in toks[1:4]])
        elif key == "orientation":
            root_orientation = np.array([num(t, ln) for t in toks[1:4]]) * to_rad

    # --- bones -------------------------------------------------------------------------------------
    bones_by_name: dict[str, AsfBone] = {}
    entries = sections["bonedata"]
    k = 0
    while k < len(entries):
        ln, s = entries[k]
        if s.lower() != "begin":
            raise MotionFileError(path, f"expected 'begin' in :bonedata, got {s!r}", line=ln)
        begin_line = ln
        fields: dict[str, Any] = {"limits": []}
        k += 1
        in_limits = False
        while True:
            if k >= len(entries):
                raise MotionFileError(path, "bone without 'end'", line=begin_line)
            ln, s = entries[k]
            k += 1
            toks = s.split()
            key = toks[0].lower()
            if key == "end":
                break
            if key == "limits":
                in_limits = True
                toks = toks[1:]
            elif not s.startswith("("):
                in_limits = False
            if in_limits:
                text = " ".join(toks).replace("(", " ").replace(")", " ").split()
                vals = [_limit(path, t, ln) for t in text]
                if len(vals) % 2:
                    raise MotionFileError(path, "limits need (low high) pairs", line=ln)
                fields["limits"] += list(zip(vals[::2], vals[1::2], strict=True))
                continue
            if key == "id":
                fields["id"] = int(num(toks[1], ln))
            elif key == "name":
                if len(toks) < 2:
                    raise MotionFileError(path, "bone 'name' without a value", line=ln)
                fields["name"] = toks[1]
            elif key == "direction":
                fields["direction"] = np.array([num(t, ln) for t in toks[1:4]])
            elif key == "length":
                fields["length"] = num(toks[1], ln)
            elif key == "axis":
                if len(toks) < 4:
                    raise MotionFileError(path, "axis needs three angles and an order", line=ln)
                fields["axis"] = np.array([num(t, ln) for t in toks[1:4]]) * to_rad
                fields["axis_order"] = _check_order(path, toks[4] if len(toks) > 4 else "XYZ", ln)
            elif key == "dof":
                dof = tuple(t.lower() for t in toks[1:])
                for d in dof:
                    if d not in ("rx", "ry", "rz", "tx", "ty", "tz", "l"):
                        raise MotionFileError(path, f"unknown dof {d!r}", line=ln)
                fields["dof"] = dof
            elif key == "bodymass" or key == "cofmass":
                pass
            else:
                raise MotionFileError(path, f"unknown bone field {toks[0]!r}", line=ln)
        for required in ("name", "direction", "length"):
            if required not in fields:
                raise MotionFileError(path, f"bone lacks '{required}'", line=begin_line)
        direction = fields["direction"]
        if direction.shape != (3,):
            raise MotionFileError(path, "direction needs 3 numbers", line=begin_line)
        norm = float(np.linalg.norm(direction))
        bone = AsfBone(
            name=fields["name"],
            id=fields.get("id", -1),
            direction=direction / norm if norm > 0 else direction,
            length=fields["length"],
            axis=fields.get("axis", np.zeros(3)),
            axis_order=fields.get("axis_order", "XYZ"),
            dof=fields.get("dof", ()),
            limits=fields["limits"],
            line=begin_line,
        )
        if bone.name.lower() in bones_by_name or bone.name.lower() == "root":
            raise MotionFileError(path, f"duplicate bone name {bone.name!r}", line=begin_line)
        bones_by_name[bone.name.lower()] = bone

    # --- hierarchy ---------------------------------------------------------------------------------
    children: dict[str, list[str]] = {}
    for ln, s in sections["hierarchy"]:
        toks = s.split()
        if toks[0].lower() in ("begin", "end"):
            continue
        parent = toks[0].lower()
        if parent != "root" and parent not in bones_by_name:
            raise MotionFileError(path, f"unknown bone {toks[0]!r} in :hierarchy", line=ln)
        for child in toks[1:]:
            if child.lower() not in bones_by_name:
                raise MotionFileError(path, f"unknown bone {child!r} in :hierarchy", line=ln)
            children.setdefault(parent, []).append(child.lower())

    ordered: list[AsfBone] = []
    parents: list[int] = []
    index: dict[str, int] = {}
    stack = [(c, -1) for c in reversed(children.get("root", []))]
    while stack:  # depth-first, keeping the file's child order
        name, parent = stack.pop()
        if name in index:
            raise MotionFileError(path, f"bone {name!r} appears twice in :hierarchy")
        index[name] = len(ordered)
        ordered.append(bones_by_name[name])
        parents.append(parent)
        stack += [(c, index[name]) for c in reversed(children.get(name, []))]
    missing = [b.name for n, b in bones_by_name.items() if n not in index]
    if missing:
        raise MotionFileError(path, f"bones not connected to the root: {', '.join(missing)}")

    return AsfSkeleton(
        bones=ordered,
        parents=np.array(parents, dtype=np.int64),
        root_order=root_order,
        root_axis_order=root_axis,
        root_position=root_position,
        root_orientation=root_orientation,
        units=units,
        length_scale=scale,
        angle_in_degrees=in_degrees,
        name=" ".join(v for _, v in sections.get("name", [])),
        path=path,
    )


def _check_order(path: str, order: str, ln: int) -> str:
    """Validate an axis order string such as ``XYZ`` (a permutation of x, y, z)."""
    if sorted(order.lower()) != ["x", "y", "z"]:
        raise MotionFileError(path, f"bad axis order {order!r}", line=ln)
    return order.upper()


def _limit(path: str, tok: str, ln: int) -> float:
    """A limits value, accepting ``inf``/``-inf``."""
    try:
        return float(tok)
    except ValueError:
        raise MotionFileError(path, f"bad limit {tok!r}", line=ln) from None


@dataclass
class AmcFrames:
    """Raw AMC content.

    Attributes:
        root: (T, len(root_order)) root values (file units, angles as written).
        bones: bone name (lower case) -> (T, len(dof)) values.
        frame_numbers: (T,) the frame numbers written in the file.
        in_degrees: angle unit of the values.
    """

    root: np.ndarray
    bones: dict[str, np.ndarray]
    frame_numbers: np.ndarray
    in_degrees: bool


def parse_amc(path: str | Path, skeleton: AsfSkeleton) -> AmcFrames:
    """Parse an AMC file against its skeleton (no FK).

    Raises:
        MotionFileError: unknown bones, wrong value counts, non-numeric or non-finite (``nan``,
            ``inf``) values, a bone missing from a frame, values before the first frame number.
            The message names the file, the line and the frame by the number the AMC file gives
            it (``AMC frame 1`` for the first frame of a CMU file); ``frame`` holds the 0-based
            index.
    """
    path = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise MotionFileError(path, f"cannot read file: {exc}") from exc
    dof_count = {b.name.lower(): len(b.dof) for b in skeleton.bones}
    dof_count["root"] = len(skeleton.root_order)
    expected = {n for n, c in dof_count.items() if c > 0}
    in_degrees = skeleton.angle_in_degrees
    values: dict[str, list[list[str]]] = {n: [] for n in expected}
    frame_numbers: list[int] = []
    frame_start_line = 0
    seen: set[str] = set()

    def error(message: str, line: int, number: int | None = None) -> MotionFileError:
        """Error at ``line`` in AMC frame ``number`` (default: the current frame)."""
        index = len(frame_numbers) - 1 if number is None else len(frame_numbers)
        number = frame_numbers[-1] if number is None else number
        return MotionFileError(path, message, line=line, frame=index, frame_label=f"AMC frame {number}")

    def close_frame() -> None:
        if frame_numbers and seen != expected:
            missing = sorted(expected - seen)
            raise error(f"the frame lacks bone(s) {', '.join(missing)}", frame_start_line)

    for i, raw in enumerate(lines, start=1):
        s = _strip(raw)
        if not s:
            continue
        if s.startswith(":"):
            key = s[1:].split()[0].upper() if s[1:].split() else ""
            if key == "DEGREES":
                in_degrees = True
            elif key == "RADIANS":
                in_degrees = False
            continue
        toks = s.split()
        if len(toks) == 1 and toks[0].lstrip("-").isdigit():
            close_frame()
            n = int(toks[0])
            if frame_numbers and n != frame_numbers[-1] + 1:
                raise error(f"frame number {n} follows {frame_numbers[-1]}", i, number=n)
            frame_numbers.append(n)
            frame_start_line = i
            seen = set()
            continue
        if not frame_numbers:
            raise MotionFileError(path, f"values before the first frame number: {s!r}", line=i)
        bone = toks[0].lower()
        if bone not in dof_count:
            raise error(f"unknown bone {toks[0]!r}", i)
        if len(toks) - 1 != dof_count[bone]:
            raise error(f"bone {toks[0]!r} has {len(toks) - 1} values, the ASF declares {dof_count[bone]} dofs", i)
        if bone in seen:
            raise error(f"bone {toks[0]!r} given twice", i)
        if bone in values:
            seen.add(bone)
            values[bone].append(toks[1:])
            for t in toks[1:]:
                try:
                    value = float(t)
                except ValueError:
                    raise error(f"non-numeric value {t!r} for bone {toks[0]!r}", i) from None
                if not math.isfinite(value):
                    raise error(f"non-finite value {t!r} for bone {toks[0]!r}", i)
    close_frame()
    if not frame_numbers:
        raise MotionFileError(path, "no frames (is this an AMC file?)")
    T = len(frame_numbers)
    arrays = {n: np.array(v, dtype=np.float64).reshape(T, dof_count[n]) for n, v in values.items()}
    root = arrays.pop("root", np.zeros((T, 0)))
    return AmcFrames(root=root, bones=arrays, frame_numbers=np.array(frame_numbers), in_degrees=in_degrees)


def _rotation_from_dofs(values: np.ndarray, dofs: tuple[str, ...], to_rad: float) -> np.ndarray:
    """(T, 3, 3) motion rotation from the rotation dofs (applied in dof order) of (T, D) values."""
    order = "".join(d[1] for d in dofs if d in ("rx", "ry", "rz"))
    cols = [k for k, d in enumerate(dofs) if d in ("rx", "ry", "rz")]
    T = values.shape[0]
    if not cols:
        return np.broadcast_to(np.eye(3), (T, 3, 3)).copy()
    return euler_matrix(values[:, cols] * to_rad, order)


def _translation_from_dofs(values: np.ndarray, dofs: tuple[str, ...]) -> np.ndarray:
    """(T, 3) translation from the tx/ty/tz dofs of (T, D) values (zeros when there are none)."""
    t = np.zeros((values.shape[0], 3))
    for k, d in enumerate(dofs):
        if d in ("tx", "ty", "tz"):
            t[:, _AXES[d[1]]] += values[:, k]
    return t


def amc_forward_kinematics(skeleton: AsfSkeleton, frames: AmcFrames) -> np.ndarray:
    """World positions of the root and every bone's distal end, file units and file axes.

    Returns:
        (T, 1 + B, 3): index 0 the root, index 1 + b the end of ``skeleton.bones[b]``.
    """
    to_rad = math.pi / 180.0 if frames.in_degrees else 1.0
    T = frames.frame_numbers.shape[0]
    B = len(skeleton.bones)
    pos = np.zeros((T, 1 + B, 3))
    rot = np.zeros((T, 1 + B, 3, 3))

    C_root = euler_matrix(skeleton.root_orientation[None], skeleton.root_axis_order)[0]
    M_root = _rotation_from_dofs(frames.root, skeleton.root_order, to_rad)
    rot[:, 0] = C_root @ M_root @ C_root.T
    pos[:, 0] = skeleton.root_position + _translation_from_dofs(frames.root, skeleton.root_order)

    for b, bone in enumerate(skeleton.bones):
        j = 1 + b
        p = 1 + int(skeleton.parents[b])  # 0 = root
        C = bone.local_frame
        vals = frames.bones.get(bone.name.lower(), np.zeros((T, 0)))
        if len(bone.dof):
            M = _rotation_from_dofs(vals, bone.dof, to_rad)
            rot[:, j] = rot[:, p] @ (C @ M @ C.T)
        else:
            rot[:, j] = rot[:, p]
        length = np.full(T, bone.length)
        if "l" in bone.dof:
            length = length + vals[:, bone.dof.index("l")]
        vec = length[:, None] * bone.direction  # (T, 3)
        end = pos[:, p] + np.einsum("tij,tj->ti", rot[:, j], vec)
        if any(d in ("tx", "ty", "tz") for d in bone.dof):
            t_local = _translation_from_dofs(vals, bone.dof) @ C.T  # (T, 3) in global rest axes
            end = end + np.einsum("tij,tj->ti", rot[:, p], t_local)
        pos[:, j] = end
    return pos


def read_amc(path: str | Path, asf_skeleton: AsfSkeleton, fps: float = 120.0, *, up: str = "y") -> SkeletalMotion:
    """Read an AMC motion for a parsed ASF skeleton into world positions, metres, z up.

    Args:
        path: the .amc file.
        asf_skeleton: from :func:`read_asf`.
        fps: frame rate (AMC files do not store it; CMU captures are 120 fps).
        up: the data's up axis, ``'y'`` (CMU) or ``'z'``.

    Returns:
        :class:`SkeletalMotion` with joints ``root`` + one per bone, positions (T, 1 + B, 3).
        Joint ``j`` of a bone is the bone's DISTAL end; its proximal point is
        ``positions[:, parents[j]]`` (the parent bone's end, or the root).
    """
    if up not in ("y", "z"):
        raise ValueError(f"up must be 'y' or 'z', got {up!r}")
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    frames = parse_amc(path, asf_skeleton)
    raw = amc_forward_kinematics(asf_skeleton, frames)
    positions = raw * asf_skeleton.length_scale
    if up == "y":
        positions = positions @ Y_UP_TO_Z_UP.T
    names = ("root", *(b.name for b in asf_skeleton.bones))
    parents = np.concatenate([[-1], asf_skeleton.parents + 1])
    T = positions.shape[0]
    sample = np.unique(np.linspace(0, T - 1, min(T, 64)).round().astype(int))
    height = standing_height(names, positions[sample], 2)
    notes: list[str] = []
    if not 1.2 <= height <= 2.3:
        notes.append(f"body height {height:.2f} m is outside the usual adult range")
    meta: dict[str, Any] = {
        "format": "asf/amc",
        "asf": asf_skeleton.path,
        "family": "cmu_asf",
        "unit": f"{asf_skeleton.length_scale:.6g} m per unit (:units length {asf_skeleton.units['length']})",
        "unit_scale": asf_skeleton.length_scale,
        "unit_source": "ASF :units",
        "up": up,
        "up_source": "given",
        "fps_source": "given",
        "height_m": height,
        "floor_z": float(np.percentile(positions[sample][:, :, 2].min(axis=1), 5)),
        "angles": "degrees" if frames.in_degrees else "radians",
        "first_frame_number": int(frames.frame_numbers[0]),
        "first_frame_tpose": False,
        "first_frame_prepended": False,
        "notes": notes,
    }
    return SkeletalMotion(
        names=names, parents=parents, positions=positions, fps=float(fps), source=str(path), meta=meta
    )


def read_asf_amc(asf_path: str | Path, amc_path: str | Path, fps: float = 120.0) -> SkeletalMotion:
    """Read an ASF skeleton and an AMC motion; see :func:`read_amc`.

    Returns:
        :class:`SkeletalMotion`, positions (T, 1 + B, 3) in metres, z up.
    """
    return read_amc(amc_path, read_asf(asf_path), fps=fps)
