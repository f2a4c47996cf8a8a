"""BVH (Biovision hierarchy) reader producing world joint positions in metres, z up.

Format handled::

    HIERARCHY
    ROOT Hips
    {
        OFFSET 0 0 0
        CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
        JOINT LeftUpLeg
        {
            OFFSET ...
            CHANNELS 3 Zrotation Yrotation Xrotation
            End Site
            {
                OFFSET ...
            }
        }
    }
    MOTION
    Frames: T
    Frame Time: dt
    <T lines of numbers, one value per declared channel, in declaration order>

Forward kinematics (the BVH convention): the local transform of a joint is a translation by
``OFFSET + (its position channels)`` followed by its rotation channels applied as intrinsic
rotations in the order they are listed, i.e. ``R_local = R_c1 @ R_c2 @ R_c3`` for channels
``c1 c2 c3`` (angles in degrees). World transforms chain from the root:
``R_j = R_parent @ R_local``, ``p_j = p_parent + R_parent @ t_local``. Any number of channels
per joint is accepted (position channels on non-root joints too), as are several ROOTs. Files whose
non-root position channels merely repeat the OFFSET (Blender exports such as ReActIdle's, 6 channels
on every joint) are detected and read with the channels replacing the offset.

After FK the reader converts to the project's frame: it scales by the detected or given unit
and rotates Y-up files into Z-up with the proper rotation ``x -> x, y -> z, z -> -y``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from embodied_pose.body.rotations import elementary_rotation
from embodied_pose.motion.skeletal import (
    UNIT_SCALES,
    Y_UP_TO_Z_UP,
    MotionFileError,
    SkeletalMotion,
    body_joints,
    detect_unit,
    looks_like_tpose,
    resolve_unit,
    standing_height,
)

__all__ = [
    "BvhJoint",
    "BvhSkeleton",
    "bvh_forward_kinematics",
    "detect_family",
    "parse_bvh",
    "position_channels_replace_offset",
    "read_bvh",
]

_CHANNELS = {
    "xposition": ("pos", 0),
    "yposition": ("pos", 1),
    "zposition": ("pos", 2),
    "xrotation": ("rot", 0),
    "yrotation": ("rot", 1),
    "zrotation": ("rot", 2),
}


@dataclass
class BvhJoint:
    """One node of the BVH hierarchy (a JOINT, a ROOT or an End Site).

    Attributes:
        name: joint name (End Sites are named ``<parent>_end``).
        parent: index of the parent joint, -1 for a root.
        offset: (3,) OFFSET in file units and file axes.
        channels: channel names as written (``Xposition``, ``Zrotation``, ...).
        first_column: column of the first channel in a motion line.
        is_end_site: True for End Site nodes (no channels).
        line: 1-based line of the node's declaration.
    """

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...] = ()
    first_column: int = 0
    is_end_site: bool = False
    line: int = 0


@dataclass
class BvhSkeleton:
    """Parsed HIERARCHY plus the raw MOTION table.

    Attributes:
        joints: joints in file (depth-first) order, parents before children.
        values: (T, C) motion values, C = total channel count.
        frame_time: seconds per frame from the ``Frame Time`` header.
        path: the file.
        motion_line: 1-based line number of the first motion data line.
    """

    joints: list[BvhJoint]
    values: np.ndarray
    frame_time: float
    path: str = ""
    motion_line: int = 0
    header_frames: int = 0
    names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        self.names = tuple(j.name for j in self.joints)

    @property
    def num_channels(self) -> int:
        """Total number of channels C (values per motion line)."""
        return sum(len(j.channels) for j in self.joints)


def _tokenise(lines: list[str]) -> list[tuple[str, int, list[str]]]:
    """Split hierarchy lines into (keyword, line number, rest-of-line tokens) with braces alone."""
    out: list[tuple[str, int, list[str]]] = []
    for i, raw in enumerate(lines, start=1):
        text = raw.replace("{", " { ").replace("}", " } ")
        toks = text.split()
        # A line may hold several items, e.g. "JOINT Foo {" or "}}"; emit braces separately.
        current: list[str] = []
        for t in toks:
            if t in ("{", "}"):
                if current:
                    out.append((current[0], i, current[1:]))
                    current = []
                out.append((t, i, []))
            else:
                current.append(t)
        if current:
            out.append((current[0], i, current[1:]))
    return out


def parse_bvh(path: str | Path, text: str | None = None) -> BvhSkeleton:
    """Parse a BVH file into its hierarchy and raw motion table (no FK, no unit handling).

    Args:
        path: the file (also used in error messages).
        text: the file content; read from ``path`` if omitted.

    Returns:
        a :class:`BvhSkeleton` with ``values`` of shape (T, C).

    Raises:
        MotionFileError: missing HIERARCHY/MOTION, bad syntax, unknown channel names, frame count
            mismatch, wrong number of values or non-numeric values on a motion line (the message
            gives the line number).
    """
    path = str(path)
    if text is None:
        try:
            text = Path(path).read_text(encoding="utf-8", errors="replace")
        except OSError as exc:
            raise MotionFileError(path, f"cannot read file: {exc}") from exc
    lines = text.splitlines()

    # --- locate sections -------------------------------------------------------------------
    hier_idx = motion_idx = None
    for i, line in enumerate(lines):
        word = line.strip().split(maxsplit=1)[0].upper() if line.strip() else ""
        if word == "HIERARCHY" and hier_idx is None:
            hier_idx = i
        elif word == "MOTION":
            motion_idx = i
            break
    if hier_idx is None:
        raise MotionFileError(path, "no HIERARCHY section (is this a BVH file?)")
    if motion_idx is None:
        raise MotionFileError(path, "no MOTION section")

    joints = _parse_hierarchy(path, lines, hier_idx, motion_idx)
    n_channels = sum(len(j.channels) for j in joints)

    # --- MOTION header -----------------------------------------------------------------------
    header: dict[str, tuple[str, int]] = {}
    i = motion_idx + 1
    while i < len(lines) and len(header) < 2:
        s = lines[i].strip()
        i += 1
        if not s:
            continue
        low = s.lower()
        if low.startswith("frames:"):
            header["frames"] = (s.split(":", 1)[1].strip(), i)
        elif low.startswith("frame time:"):
            header["frame_time"] = (s.split(":", 1)[1].strip(), i)
        else:
            raise MotionFileError(path, f"expected 'Frames:' and 'Frame Time:' after MOTION, got {s!r}", line=i)
    if "frames" not in header or "frame_time" not in header:
        raise MotionFileError(path, "MOTION section lacks 'Frames:' or 'Frame Time:'", line=motion_idx + 1)
    try:
        n_frames = int(header["frames"][0])
    except ValueError:
        raise MotionFileError(path, f"bad frame count {header['frames'][0]!r}", line=header["frames"][1]) from None
    try:
        frame_time = float(header["frame_time"][0])
    except ValueError:
        raise MotionFileError(
            path, f"bad frame time {header['frame_time'][0]!r}", line=header["frame_time"][1]
        ) from None
    if n_frames < 0:
        raise MotionFileError(path, f"negative frame count {n_frames}", line=header["frames"][1])

    # --- motion table ---------------------------------------------------------------------------
    data_start = i  # 0-based index of the first line after the header
    rows: list[list[str]] = []
    row_lines: list[int] = []
    for k in range(data_start, len(lines)):
        toks = lines[k].split()
        if not toks:
            continue
        if len(toks) != n_channels:
            raise MotionFileError(
                path,
                f"motion line has {len(toks)} values, the hierarchy declares {n_channels} channels (frame {len(rows)})",
                line=k + 1,
            )
        rows.append(toks)
        row_lines.append(k + 1)
    if len(rows) != n_frames:
        raise MotionFileError(
            path,
            f"header says Frames: {n_frames} but {len(rows)} motion lines follow",
            line=header["frames"][1],
        )
    if n_frames == 0:
        raise MotionFileError(path, "the file has no frames", line=header["frames"][1])
    values = _to_float_table(path, rows, row_lines, n_channels)
    return BvhSkeleton(
        joints=joints,
        values=values,
        frame_time=frame_time,
        path=path,
        motion_line=row_lines[0],
        header_frames=n_frames,
    )


def _to_float_table(path: str, rows: list[list[str]], row_lines: list[int], n_channels: int) -> np.ndarray:
    """(T, C) float array from token rows; names the line of the first bad token."""
    try:
        flat = np.array([v for r in rows for v in r], dtype=np.float64)
    except ValueError:
        flat = None
    if flat is not None and np.isfinite(flat).all():
        return flat.reshape(len(rows), n_channels)
    for r, ln in zip(rows, row_lines, strict=True):
        for c, v in enumerate(r):
            try:
                x = float(v)
            except ValueError:
                raise MotionFileError(path, f"non-numeric value {v!r} in column {c + 1}", line=ln) from None
            if not math.isfinite(x):
                raise MotionFileError(path, f"non-finite value {v!r} in column {c + 1}", line=ln)
    raise AssertionError("unreachable")  # pragma: no cover


def _parse_hierarchy(path: str, lines: list[str], hier_idx: int, motion_idx: int) -> list[BvhJoint]:
    """Parse lines ``hier_idx + 1 .. motion_idx - 1`` into joints (depth-first order)."""
    tokens = _tokenise(lines[hier_idx + 1 : motion_idx])
    offset_line = hier_idx + 1  # token line 1 is file line hier_idx + 2 (1-based)
    joints: list[BvhJoint] = []
    stack: list[int] = []  # indices of open nodes
    pending: int | None = None  # node declared, waiting for its "{"
    column = 0
    used_names: set[str] = set()

    def unique(name: str) -> str:
        base, k = name, 2
        while name in used_names:
            name = f"{base}_{k}"
            k += 1
        used_names.add(name)
        return name

    for key, ln0, rest in tokens:
        ln = ln0 + offset_line
        kw = key.upper()
        if kw in ("ROOT", "JOINT"):
            if pending is not None:
                raise MotionFileError(path, f"expected '{{' after {joints[pending].name!r}", line=ln)
            if kw == "ROOT" and stack:
                raise MotionFileError(path, "ROOT inside another joint", line=ln)
            if kw == "JOINT" and not stack:
                raise MotionFileError(path, "JOINT outside any ROOT", line=ln)
            if not rest:
                raise MotionFileError(path, f"{key} without a name", line=ln)
            parent = stack[-1] if stack else -1
            joints.append(BvhJoint(name=unique(" ".join(rest)), parent=parent, offset=np.zeros(3), line=ln))
            pending = len(joints) - 1
        elif kw == "END":
            if not stack:
                raise MotionFileError(path, "End Site outside any joint", line=ln)
            parent = stack[-1]
            joints.append(
                BvhJoint(
                    name=unique(f"{joints[parent].name}_end"),
                    parent=parent,
                    offset=np.zeros(3),
                    is_end_site=True,
                    line=ln,
                )
            )
            pending = len(joints) - 1
        elif kw == "{":
            if pending is None:
                raise MotionFileError(path, "unexpected '{'", line=ln)
            stack.append(pending)
            pending = None
        elif kw == "}":
            if not stack:
                raise MotionFileError(path, "unbalanced '}'", line=ln)
            stack.pop()
        elif kw == "OFFSET":
            if not stack:
                raise MotionFileError(path, "OFFSET outside any joint", line=ln)
            try:
                off = np.array([float(v) for v in rest], dtype=np.float64)
            except ValueError:
                raise MotionFileError(path, f"non-numeric OFFSET {' '.join(rest)!r}", line=ln) from None
            if off.shape != (3,):
                raise MotionFileError(path, f"OFFSET needs 3 numbers, got {len(rest)}", line=ln)
            joints[stack[-1]].offset = off
        elif kw == "CHANNELS":
            if not stack:
                raise MotionFileError(path, "CHANNELS outside any joint", line=ln)
            node = joints[stack[-1]]
            if node.is_end_site:
                raise MotionFileError(path, "an End Site cannot have CHANNELS", line=ln)
            if node.channels:
                raise MotionFileError(path, f"joint {node.name!r} declares CHANNELS a second time", line=ln)
            if not rest:
                raise MotionFileError(path, "CHANNELS without a count", line=ln)
            try:
                count = int(rest[0])
            except ValueError:
                raise MotionFileError(path, f"bad channel count {rest[0]!r}", line=ln) from None
            names = tuple(rest[1:])
            if len(names) != count:
                raise MotionFileError(path, f"CHANNELS declares {count} channels but names {len(names)}", line=ln)
            for c in names:
                if c.lower() not in _CHANNELS:
                    raise MotionFileError(
                        path,
                        f"unknown channel {c!r} (expected X/Y/Z position or rotation)",
                        line=ln,
                    )
            node.channels = names
            node.first_column = column
            column += count
        else:
            raise MotionFileError(path, f"unexpected {key!r} in HIERARCHY", line=ln)
    if pending is not None or stack:
        raise MotionFileError(path, "HIERARCHY ends with unclosed joints", line=motion_idx + 1)
    if not joints:
        raise MotionFileError(path, "HIERARCHY declares no joints", line=hier_idx + 1)
    return joints


def _axis_rotations(axis: int, angles_deg: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices about x (0), y (1) or z (2) for angles (N,) in degrees."""
    return elementary_rotation("xyz"[axis], np.deg2rad(angles_deg))


def bvh_forward_kinematics(
    skel: BvhSkeleton, frames: np.ndarray | slice | None = None, *, replace_offsets: bool = False
) -> np.ndarray:
    """World joint positions of a parsed BVH, in file units and file axes.

    Args:
        skel: the parsed file.
        frames: optional selection of frames (indices, slice or mask) to evaluate.
        replace_offsets: a non-root joint's position channels REPLACE its OFFSET components
            instead of adding to them (the ReActIdle / Blender-export quirk, see
            :func:`position_channels_replace_offset`); the root always adds.

    Returns:
        (T, J, 3) positions, J = ``len(skel.joints)`` (End Sites included).
    """
    values = skel.values if frames is None else skel.values[frames]
    T = values.shape[0]
    J = len(skel.joints)
    pos = np.zeros((T, J, 3))
    rot = np.zeros((T, J, 3, 3))
    eye = np.broadcast_to(np.eye(3), (T, 3, 3))
    for j, joint in enumerate(skel.joints):
        t = np.broadcast_to(joint.offset, (T, 3)).copy()
        R: np.ndarray | None = None
        for k, ch in enumerate(joint.channels):
            kind, axis = _CHANNELS[ch.lower()]
            col = values[:, joint.first_column + k]
            if kind == "pos":
                if replace_offsets and joint.parent >= 0:
                    t[:, axis] = col
                else:
                    t[:, axis] += col
            else:
                Rk = _axis_rotations(axis, col)
                R = Rk if R is None else R @ Rk
        if R is None:
            R = eye
        p = joint.parent
        if p < 0:
            pos[:, j] = t
            rot[:, j] = R
        else:
            pos[:, j] = pos[:, p] + np.einsum("tij,tj->ti", rot[:, p], t)
            rot[:, j] = rot[:, p] @ R
    return pos


def position_channels_replace_offset(skel: BvhSkeleton, frames: np.ndarray | None = None) -> bool:
    """Whether the non-root joints' position channels hold the joint's OFFSET itself, not a delta.

    Some exporters (Blender's, as in the ReActIdle rig) write 6 channels on every joint with the
    position channels equal to the OFFSET; the BVH convention (offset + channels) would then double
    every bone. True when every non-root joint with position channels has them within 5 % (plus
    2 % of the largest offset: ReActIdle's thighs translate by ~1 cm) of its OFFSET in the median
    over ``frames`` (indices; default all), and at least one such joint has a non-zero OFFSET.
    """
    values = skel.values if frames is None else skel.values[frames]
    scale = max((float(np.abs(j.offset).max()) for j in skel.joints), default=0.0)
    seen_nonzero = False
    for joint in skel.joints:
        if joint.parent < 0:
            continue
        for k, ch in enumerate(joint.channels):
            kind, axis = _CHANNELS[ch.lower()]
            if kind != "pos":
                continue
            off = float(joint.offset[axis])
            med = float(np.median(values[:, joint.first_column + k]))
            if abs(med - off) > 0.05 * abs(off) + 0.02 * scale:
                return False
            seen_nonzero = seen_nonzero or abs(off) > 1e-3 * scale
    return seen_nonzero


def detect_family(names: tuple[str, ...] | list[str]) -> str:
    """Guess the skeleton family from joint names.

    Returns:
        ``'cmu31'`` (cgspeed MotionBuilder-friendly CMU: Hips, LHipJoint, LeftUpLeg, ...),
        ``'cc_base'`` (Reallusion iClone/Character Creator: CC_Base_*), ``'mocapnet'`` (DAZ body
        merged with MakeHuman face/hands: hip, abdomen, ... plus oris/levator/metacarpal joints),
        ``'daz'`` (cgspeed DAZ-friendly: hip, abdomen, chest, lThigh, lShin, ...) or ``'unknown'``.
    """
    low = {n.lower().removesuffix("_end") for n in names}
    if any(n.startswith("cc_base_") for n in low):
        return "cc_base"
    if {"hips", "lhipjoint", "leftupleg", "lowerback"} <= low:
        return "cmu31"
    if {"hip", "abdomen", "chest"} <= low:
        face = ("oris", "levator", "orbicularis", "metacarpal", "temporalis")
        if any(any(f in n for f in face) for n in low):
            return "mocapnet"
        if {"lthigh", "lshin"} <= low or {"rthigh", "rshin"} <= low:
            return "daz"
    return "unknown"


def _find(names: tuple[str, ...], words: tuple[str, ...], exclude: tuple[str, ...] = ()) -> list[int]:
    """Indices of joints whose lowercase name contains one of ``words`` and none of ``exclude``."""
    out = []
    for j, n in enumerate(names):
        low = n.lower()
        if any(w in low for w in words) and not any(e in low for e in exclude):
            out.append(j)
    return out


def _detect_up(names: tuple[str, ...], raw: np.ndarray) -> tuple[str, str, list[str]]:
    """Up axis ('y' or 'z') of raw FK positions (S, J, 3), how it was decided, and notes.

    Preferred cue: the direction from the feet to the head (joints found by name), averaged over
    the sampled frames. Fallback: the axis with the largest median per-frame extent.
    """
    notes: list[str] = []
    head = _find(names, ("head",), exclude=("end", "twist", "neck"))
    feet = _find(names, ("foot", "toe", "ankle", "heel"), exclude=("end",))
    if head and feet:
        d = (raw[:, head].mean(axis=1) - raw[:, feet].mean(axis=1)).mean(axis=0)
        axis = int(np.argmax(np.abs(d)))
        if axis in (1, 2) and abs(d[axis]) > 0.5 * np.linalg.norm(d):
            if d[axis] < 0:
                notes.append("the head is below the feet along the up axis: skeleton may be upside down")
            return "yz"[axis - 1], "feet-to-head direction", notes
        notes.append(f"feet-to-head direction {np.round(d, 3).tolist()} is not along y or z")
    extent = np.median(np.ptp(raw, axis=1), axis=0)  # (3,)
    axis = 1 if extent[1] >= extent[2] else 2
    if extent[0] > extent[axis]:
        notes.append("the skeleton extends most along x; up axis guessed among y/z only")
    return "yz"[axis - 1], "largest extent", notes


def read_bvh(
    path: str | Path,
    *,
    unit: str | float | None = None,
    up: str | None = None,
    fps: float | None = None,
    end_sites: bool = True,
) -> SkeletalMotion:
    """Read a BVH file into world joint positions in metres, z up.

    Args:
        path: the .bvh file.
        unit: file length unit: ``'m'``, ``'cm'``, ``'mm'``, ``'inch'``, ``'cmu'`` (0.0254/0.45 m,
            the cgspeed CMU release), ``'daz_scaled'`` (1.28 m) or a float (metres per file unit).
            ``None``: detected from the body height (the unit bringing the 90th percentile of the
            per-frame vertical extent of the non-arm joints closest to 1.7 m, see
            :func:`~embodied_pose.motion.skeletal.standing_height`; scaled DAZ files get
            ``'daz_scaled'``).
        up: the file's up axis, ``'y'`` or ``'z'``; ``None``: detected (feet-to-head direction
            from joint names, else the axis of largest extent).
        fps: frame rate overriding the header's ``Frame Time`` (some files have wrong headers).
        end_sites: keep End Sites as joints named ``<parent>_end``.

    Returns:
        :class:`SkeletalMotion` with positions (T, J, 3). ``meta`` holds ``family``
        (:func:`detect_family`), ``unit``, ``unit_scale`` (metres per file unit), ``unit_source``,
        ``raw_height`` (file units), ``height_m``, ``floor_z`` (5th percentile of the per-frame
        lowest body point, metres), ``up`` (the file's up axis), ``up_source``, ``frame_time``,
        ``fps_source``, ``fps_suggested`` (only when the family is known to carry a wrong header),
        ``position_channels`` (``'replace offset'`` or ``'add to offset'``, see
        :func:`position_channels_replace_offset`), ``first_frame_tpose`` (arms out in frame 0),
        ``first_frame_prepended`` (T-pose that also jumps to frame 1: a rest frame prepended by the
        exporter), ``channels`` and ``notes``.

    Raises:
        MotionFileError: malformed file (the message names the line).
    """
    skel = parse_bvh(path)
    path_str = str(path)
    notes: list[str] = []
    meta: dict[str, Any] = {"format": "bvh", "header_frames": skel.header_frames}
    T = skel.values.shape[0]
    probe = np.unique(np.linspace(0, T - 1, min(T, 256)).round().astype(int))
    replace = position_channels_replace_offset(skel, probe)
    meta["position_channels"] = "replace offset" if replace else "add to offset"
    if replace:
        notes.append(
            "non-root position channels equal the joints' OFFSETs: read as the local translation "
            "(replacing the offset) instead of added to it"
        )
    raw = bvh_forward_kinematics(skel, replace_offsets=replace)  # (T, J, 3) file units, file axes
    names = skel.names

    family = detect_family(names)
    meta["family"] = family

    sample = np.unique(np.linspace(0, T - 1, min(T, 64)).round().astype(int))
    # --- up axis ------------------------------------------------------------------------------
    if up is None:
        up_axis, how, up_notes = _detect_up(names, raw[sample])
        notes += up_notes
        meta["up_source"] = f"detected ({how})"
    else:
        up_axis = up.lower()
        if up_axis not in ("y", "z"):
            raise ValueError(f"up must be 'y', 'z' or None, got {up!r}")
        meta["up_source"] = "given"
    meta["up"] = up_axis
    axis_index = 1 if up_axis == "y" else 2

    # --- units ----------------------------------------------------------------------------------
    raw_height = standing_height(names, raw[sample], axis_index)
    meta["raw_height"] = raw_height
    given = resolve_unit(unit)
    if given is None:
        unit_name, scale = detect_unit(raw_height)
        meta["unit_source"] = "detected from body height"
        if family == "daz" and unit_name == "m" and raw_height < 1.35:
            unit_name, scale = "daz_scaled", UNIT_SCALES["daz_scaled"]
            meta["unit_source"] = "DAZ template rule"
            notes.append(
                "scaled cgspeed DAZ-friendly file: OFFSETs are the DAZ template / 128 of MocapNET's cm "
                "files, so 1 unit = 1.28 m (inferred from the template, unverified)"
            )
    else:
        unit_name, scale = given
        meta["unit_source"] = "given"
    meta["unit"] = unit_name
    meta["unit_scale"] = scale

    positions = raw * scale
    if up_axis == "y":
        positions = positions @ Y_UP_TO_Z_UP.T
    meta["height_m"] = raw_height * scale
    lowest = positions[sample][:, body_joints(names), 2].min(axis=1)
    meta["floor_z"] = float(np.percentile(lowest, 5))
    if not 1.2 <= meta["height_m"] <= 2.3:
        notes.append(f"body height {meta['height_m']:.2f} m is outside the usual adult range")

    # --- frame rate ----------------------------------------------------------------------------
    meta["frame_time"] = skel.frame_time
    if fps is not None:
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps}")
        rate = float(fps)
        meta["fps_source"] = "given"
    else:
        if not skel.frame_time > 0:
            raise MotionFileError(path_str, f"Frame Time {skel.frame_time} is not positive; pass fps")
        rate = 1.0 / skel.frame_time
        meta["fps_source"] = "Frame Time header"
    header_fps = 1.0 / skel.frame_time if skel.frame_time > 0 else float("nan")
    if family == "mocapnet" and abs(header_fps - 25.0) < 0.5:
        meta["fps_suggested"] = 120.0
        notes.append("MocapNET CMU export: the header says 25 fps but CMU frames are 120 fps (pass fps=120)")
    if family == "daz" and abs(header_fps - 120.0) < 1.0:
        notes.append("cgspeed DAZ-friendly CMU file: check the frame rate (CMU lists some subjects at 60 fps)")

    # --- bookkeeping ---------------------------------------------------------------------------
    parents = np.array([jt.parent for jt in skel.joints], dtype=np.int64)
    meta["channels"] = {jt.name: jt.channels for jt in skel.joints if jt.channels}
    motion = SkeletalMotion(names=names, parents=parents, positions=positions, fps=rate, source=path_str)
    if not end_sites:
        motion = _drop_end_sites(motion, [jt.is_end_site for jt in skel.joints])
    meta["first_frame_tpose"] = looks_like_tpose(motion, 0)
    meta["first_frame_prepended"] = meta["first_frame_tpose"] and _first_frame_jumps(motion.positions)
    if meta["first_frame_prepended"]:
        notes.append(
            "first frame looks like a T-pose and jumps to the next one: probably a prepended rest "
            "frame (drop it with .subset(slice(1, None)))"
        )
    elif meta["first_frame_tpose"]:
        notes.append("first frame looks like a T-pose (arms out), continuous with the motion")
    meta["notes"] = notes
    motion.meta = meta
    return motion


def _first_frame_jumps(positions: np.ndarray) -> bool:
    """Whether frame 0 -> 1 moves some joint far more than the following frames do.

    Args:
        positions: (T, J, 3) metres.
    """
    T = positions.shape[0]
    if T < 3:
        return False
    step = np.linalg.norm(np.diff(positions[: min(T, 21)], axis=0), axis=-1).max(axis=1)  # (<=20,)
    typical = float(np.median(step[1:]))
    return bool(step[0] > max(5.0 * typical, 0.05))


def _drop_end_sites(motion: SkeletalMotion, is_end: list[bool]) -> SkeletalMotion:
    """Copy of ``motion`` without End Site joints (they are leaves, so parents just reindex)."""
    keep = [j for j, e in enumerate(is_end) if not e]
    remap = {old: new for new, old in enumerate(keep)}
    parents = np.array([remap.get(int(motion.parents[j]), -1) for j in keep], dtype=np.int64)
    return SkeletalMotion(
        names=tuple(motion.names[j] for j in keep),
        parents=parents,
        positions=motion.positions[:, keep],
        fps=motion.fps,
        source=motion.source,
        meta=motion.meta,
    )
