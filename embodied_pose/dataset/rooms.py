"""Procedural furnished rooms built from primitives, kept clear of a person's path.

A room is a handful of furniture pieces (dining chairs, armchairs, sofas, tables, coffee tables,
stools, benches, beds, boxes, shelves) with random sizes in realistic ranges (the MuJoCo MPC
furniture and the built-in scenes give the order of magnitude), random positions and yaw, and no
two pieces closer than ``RoomConfig.gap``. Why: the kinematic policy's occupancy branch and the
scene-occlusion corruption need many different rooms, and a person in the training data must never
walk through furniture (the mocap was recorded in an empty studio).

Instead of moving the motion until it clears a fixed room (``motion.placement.place_in_scene``
tries up to 4,624 rigid placements, each a forward-kinematics pass), the room is built around the
motion: every piece is rejected when its floor rectangle comes within ``clearance`` of the
:class:`Footprint` (the horizontal positions the body's joints and bone midpoints sweep, each
widened by the body's largest capsule radius). So every joint of every frame stays outside the
furniture, whatever its height (a hand over a table top is kept out as well).

There are no walls: the sampled cameras stand 2-10 m away and a wall would hide the person.
Every piece stands on the floor; its local frame has the origin on the floor at its centre and
its front along +x (a chair's seat faces +x, its back is at -x).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from embodied_pose.body.skeleton import PARENTS
from embodied_pose.motion.motion import Motion
from embodied_pose.scene.primitives import Box, Cylinder, Primitive, Scene, yaw_matrix

__all__ = [
    "FURNITURE",
    "Footprint",
    "Piece",
    "RoomConfig",
    "build_piece",
    "furniture_json",
    "motion_footprint",
    "place_furniture",
    "random_room",
]


@dataclass(frozen=True)
class RoomConfig:
    """Every number of the room sampler.

    pieces: (min, max) number of pieces tried; kinds: which furniture kinds may appear (names in
    :data:`FURNITURE`), weights: their relative frequency (None: equal); gap: minimum distance
    between two pieces' floor rectangles (m); clearance: minimum distance between a piece and the
    person's footprint beyond the body radius (m); spread: (min, max) distance of a piece from a
    random point of the person's path (m), so the furniture is where the person is; tries: random
    placements tried per piece before it is left out; extent: half-size of the square around the
    origin where pieces go when there is no footprint (m); furniture: furniture read from files
    (scene JSON texts, :func:`furniture_json`: e.g. the MuJoCo MPC chairs and tables), drawn like one
    more kind each (``weights``, when given, has one entry per kind and then per file).
    """

    pieces: tuple[int, int] = (2, 6)
    furniture: tuple[str, ...] = ()
    kinds: tuple[str, ...] = (
        "dining_chair", "armchair", "sofa", "table", "coffee_table", "stool", "bench", "bed", "box", "shelf",
    )
    weights: tuple[float, ...] | None = None
    gap: float = 0.25
    clearance: float = 0.10
    spread: tuple[float, float] = (0.0, 2.0)
    tries: int = 40
    extent: float = 3.0


@dataclass(frozen=True, eq=False)
class Footprint:
    """Horizontal positions a body sweeps: points (N, 2) metres, each with radius (N,) metres."""

    points: np.ndarray
    radius: np.ndarray


@dataclass(frozen=True)
class Piece:
    """One piece of furniture: its primitives and its floor rectangle (centre (2,), half-extents
    (2,) along its local x and y, yaw) used for the overlap and clearance tests."""

    kind: str
    primitives: tuple[Primitive, ...]
    center: tuple[float, float]
    half: tuple[float, float]
    yaw: float


def motion_footprint(motion: Motion, stride: int = 2, joints: np.ndarray | None = None) -> Footprint:
    """The footprint of a clip: the xy of its 24 joints and of the midpoints of its 23 bones in every
    `stride`-th frame (and the last), each with the body's largest capsule radius.

    The bone midpoints close the gaps between joints of a long horizontal bone (a lying body).
    joints: the clip's (T, 24, 3) joint positions when already computed.
    -> Footprint with N = 47 * frames used
    """
    joints = motion.joints() if joints is None else joints
    idx = np.unique(np.r_[np.arange(0, len(joints), max(1, stride)), len(joints) - 1])
    j = joints[idx]
    mid = 0.5 * (j[:, 1:] + j[:, PARENTS[1:]])
    pts = np.concatenate([j, mid], axis=1)[..., :2].reshape(-1, 2)
    radius = float(np.max(motion.body.capsules[2]))
    return Footprint(pts, np.full(len(pts), radius))


# ---------------------------------------------------------------------------------------------
# furniture: each builder takes rng and returns (primitives in the local frame, half-extents)
# ---------------------------------------------------------------------------------------------

_Local = list[tuple[str, tuple[float, float, float], tuple[float, float, float]]]  # (name, centre, half)


def _legs(hx: float, hy: float, height: float, leg: float, inset: float) -> _Local:
    """Four square legs of half-width `leg` under a top of half-extents (hx, hy) at `height`."""
    return [
        (f"leg{k}", (sx * (hx - inset), sy * (hy - inset), 0.5 * height), (leg, leg, 0.5 * height))
        for k, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    ]


def _dining_chair(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """Seat 0.40-0.50 m square, 0.42-0.48 m high; backrest up to 0.80-1.00 m; four legs."""
    hx, hy = rng.uniform(0.20, 0.25), rng.uniform(0.20, 0.25)
    seat, top = rng.uniform(0.42, 0.48), rng.uniform(0.80, 1.00)
    parts = [("seat", (0.0, 0.0, seat - 0.02), (hx, hy, 0.02)),
             ("back", (-hx + 0.02, 0.0, 0.5 * (seat + top)), (0.02, hy, 0.5 * (top - seat)))]
    parts += _legs(hx, hy, seat - 0.04, 0.02, 0.03)
    return parts, (hx, hy)


def _upholstered(rng: np.random.Generator, half_width: tuple[float, float]) -> tuple[_Local, tuple[float, float]]:
    """Armchair or sofa: block seat 0.38-0.46 m high, back to 0.75-0.95 m, arms to 0.55-0.65 m."""
    hx, hy = rng.uniform(0.38, 0.48), rng.uniform(*half_width)
    seat, back, arm = rng.uniform(0.38, 0.46), rng.uniform(0.75, 0.95), rng.uniform(0.55, 0.65)
    bx, ax = rng.uniform(0.08, 0.12), rng.uniform(0.07, 0.12)
    parts = [
        ("seat", (bx, 0.0, 0.5 * seat), (hx - bx, hy - 2 * ax, 0.5 * seat)),
        ("back", (-hx + bx, 0.0, 0.5 * back), (bx, hy, 0.5 * back)),
        ("arm_left", (bx, hy - ax, 0.5 * arm), (hx - bx, ax, 0.5 * arm)),
        ("arm_right", (bx, -hy + ax, 0.5 * arm), (hx - bx, ax, 0.5 * arm)),
    ]
    return parts, (hx, hy)


def _armchair(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """One-seat armchair, 0.7-0.95 m wide."""
    return _upholstered(rng, (0.35, 0.48))


def _sofa(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """Two- or three-seat sofa, 1.4-2.3 m wide."""
    return _upholstered(rng, (0.70, 1.15))


def _table(rng: np.random.Generator, size: tuple[float, float, float, float],
           height: tuple[float, float]) -> tuple[_Local, tuple[float, float]]:
    """A four-legged table: top 3 cm thick, 5 cm legs; size = (hx min, hx max, hy min, hy max)."""
    hx, hy = rng.uniform(size[0], size[1]), rng.uniform(size[2], size[3])
    h = rng.uniform(*height)
    parts = [("top", (0.0, 0.0, h - 0.015), (hx, hy, 0.015))] + _legs(hx, hy, h - 0.03, 0.025, 0.05)
    return parts, (hx, hy)


def _dining_table(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """0.7-1.8 m x 0.6-1.0 m, 0.70-0.78 m high (desks, dining and reading tables)."""
    return _table(rng, (0.35, 0.90, 0.30, 0.50), (0.70, 0.78))


def _coffee_table(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """0.6-1.2 m x 0.4-0.7 m, 0.35-0.50 m high."""
    return _table(rng, (0.30, 0.60, 0.20, 0.35), (0.35, 0.50))


def _bench(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """1.0-2.0 m long, 0.3-0.5 m deep, 0.42-0.48 m high; a backrest half of the time."""
    hx, hy = rng.uniform(0.15, 0.25), rng.uniform(0.50, 1.00)
    h = rng.uniform(0.42, 0.48)
    parts = [("seat", (0.0, 0.0, h - 0.025), (hx, hy, 0.025)),
             ("end_left", (0.0, hy - 0.03, 0.5 * (h - 0.05)), (hx, 0.03, 0.5 * (h - 0.05))),
             ("end_right", (0.0, -hy + 0.03, 0.5 * (h - 0.05)), (hx, 0.03, 0.5 * (h - 0.05)))]
    if rng.random() < 0.5:
        top = rng.uniform(0.75, 0.90)
        parts.append(("back", (-hx - 0.03, 0.0, 0.5 * top), (0.03, hy, 0.5 * top)))
        hx += 0.03
        parts = [(n, (c[0] + 0.03, c[1], c[2]), s) for n, c, s in parts]
    return parts, (hx, hy)


def _bed(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """1.9-2.1 m long, 0.9-1.8 m wide, mattress top 0.45-0.60 m, headboard 0.8-1.1 m."""
    hx, hy = rng.uniform(0.95, 1.05), rng.uniform(0.45, 0.90)
    h, head = rng.uniform(0.45, 0.60), rng.uniform(0.80, 1.10)
    parts = [("frame", (0.03, 0.0, 0.5 * (h - 0.2)), (hx - 0.03, hy, 0.5 * (h - 0.2))),
             ("mattress", (0.03, 0.0, h - 0.1), (hx - 0.03, hy - 0.02, 0.1)),
             ("headboard", (-hx + 0.03, 0.0, 0.5 * head), (0.03, hy, 0.5 * head))]
    return parts, (hx, hy)


def _box(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """A crate, cabinet or chest: 0.3-1.0 m a side, 0.2-1.0 m high."""
    hx, hy, hz = rng.uniform(0.15, 0.50), rng.uniform(0.15, 0.50), rng.uniform(0.10, 0.50)
    return [("body", (0.0, 0.0, hz), (hx, hy, hz))], (hx, hy)


def _shelf(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """A bookshelf or wardrobe: 0.3-0.6 m deep, 0.6-1.2 m wide, 1.2-2.0 m tall (good occluders)."""
    hx, hy, hz = rng.uniform(0.15, 0.30), rng.uniform(0.30, 0.60), rng.uniform(0.60, 1.00)
    return [("body", (0.0, 0.0, hz), (hx, hy, hz))], (hx, hy)


def _stool(rng: np.random.Generator) -> tuple[_Local, tuple[float, float]]:
    """Round stool: radius 0.15-0.30 m, 0.40-0.80 m high (the part named "cylinder" becomes a Cylinder)."""
    r, hz = rng.uniform(0.15, 0.30), rng.uniform(0.20, 0.40)
    return [("cylinder", (0.0, 0.0, hz), (r, r, hz))], (r, r)


#: furniture kind -> builder (rng -> local parts and floor half-extents)
FURNITURE: dict[str, Callable[[np.random.Generator], tuple[_Local, tuple[float, float]]]] = {
    "dining_chair": _dining_chair, "armchair": _armchair, "sofa": _sofa, "table": _dining_table,
    "coffee_table": _coffee_table, "stool": _stool, "bench": _bench, "bed": _bed, "box": _box, "shelf": _shelf,
}


def _assemble(kind: str, parts: _Local, half: tuple[float, float], center: tuple[float, float], yaw: float,
              index: int) -> Piece:
    """World primitives of local `parts` with the floor centre at `center` turned by `yaw`."""
    R = yaw_matrix(yaw)[:2, :2]
    prims: list[Primitive] = []
    for name, c, s in parts:
        xy = R @ np.array(c[:2]) + np.asarray(center, dtype=float)
        world = (float(xy[0]), float(xy[1]), float(c[2]))
        label = f"{kind}{index}_{name}"
        if name == "cylinder":
            prims.append(Cylinder(world, radius=float(s[0]), half_height=float(s[2]), name=label))
        else:
            prims.append(Box(world, tuple(float(v) for v in s), yaw=float(yaw), name=label))
    return Piece(kind, tuple(prims), (float(center[0]), float(center[1])), (float(half[0]), float(half[1])),
                 float(yaw))


def build_piece(kind: str, rng: np.random.Generator, center: tuple[float, float], yaw: float,
                index: int = 0) -> Piece:
    """A random piece of furniture of `kind` with its floor centre at `center` (2,) m, turned by
    `yaw` (rad about z). Primitive names are ``"{kind}{index}_{part}"``."""
    if kind not in FURNITURE:
        raise ValueError(f"unknown furniture kind {kind!r}; known: {', '.join(FURNITURE)}")
    parts, half = FURNITURE[kind](rng)
    return _assemble(kind, parts, half, center, yaw, index)


def furniture_json(scene: Scene) -> str:
    """A furniture file's scene as the JSON text :class:`RoomConfig` keeps, moved so the centre of its floor
    rectangle is the origin and its lowest point stands on the floor (the MuJoCo MPC stool is sunk 0.4 m).
    Raises ValueError for a scene without primitives."""
    import json

    from embodied_pose.scene.io import scene_to_dict

    if not scene.primitives:
        raise ValueError(f"furniture {scene.name!r} has no primitives")
    lo, hi = scene.bounds()
    shift = np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    moved = Scene(tuple(_moved(p, np.eye(3), shift) for p in scene.primitives), name=scene.name)
    return json.dumps(scene_to_dict(moved), separators=(",", ":"), sort_keys=True)


def _moved(prim: Primitive, R: np.ndarray, shift: np.ndarray) -> Primitive:
    """A primitive turned by R (3, 3) about the origin, then moved by shift (3,)."""
    from embodied_pose.scene.primitives import Capsule, Sphere, matrix_to_quat

    if isinstance(prim, Capsule):
        return Capsule(tuple(R @ np.asarray(prim.a) + shift), tuple(R @ np.asarray(prim.b) + shift), prim.radius,
                       name=prim.name)
    centre = tuple(float(v) for v in R @ np.asarray(prim.center) + shift)
    if isinstance(prim, Sphere):
        return Sphere(centre, prim.radius, name=prim.name)
    quat = tuple(float(v) for v in matrix_to_quat(R @ prim.rotation()))
    if isinstance(prim, Box):
        return Box(centre, prim.half_size, quat=quat, name=prim.name)
    return Cylinder(centre, radius=prim.radius, half_height=prim.half_height, quat=quat, name=prim.name)


def place_furniture(text: str, center: tuple[float, float], yaw: float, index: int = 0) -> Piece:
    """A furniture file's piece (:func:`furniture_json` text) with its floor centre at `center` (2,) m, turned
    by `yaw`; primitive names ``"{name}{index}_{k}"``."""
    import json

    from embodied_pose.scene.io import scene_from_dict

    scene = scene_from_dict(json.loads(text), "furniture")
    lo, hi = scene.bounds()
    R = yaw_matrix(yaw)
    shift = np.array([center[0], center[1], 0.0])
    name = re.sub(r"[^A-Za-z0-9_]+", "_", scene.name or "furniture")
    prims = []
    for k, prim in enumerate(scene.primitives):
        moved = _moved(prim, R, shift)
        prims.append(dataclasses.replace(moved, name=f"{name}{index}_{k}"))
    half = (float(max(hi[0], -lo[0])), float(max(hi[1], -lo[1])))
    return Piece(name, tuple(prims), (float(center[0]), float(center[1])), half, float(yaw))


def _rect_corners(center: tuple[float, float], half: tuple[float, float], yaw: float) -> np.ndarray:
    """Corners of an oriented rectangle. -> (4, 2)"""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * np.asarray(half)
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(center)


def _rects_apart(a: Piece, b: Piece, gap: float) -> bool:
    """Whether two floor rectangles are at least `gap` apart along one of their four axes
    (separating-axis test; a sufficient condition for their distance to be >= gap)."""
    ca, cb = _rect_corners(a.center, a.half, a.yaw), _rect_corners(b.center, b.half, b.yaw)
    for yaw in (a.yaw, b.yaw):
        for axis in (np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])):
            pa, pb = ca @ axis, cb @ axis
            if pa.min() - pb.max() >= gap or pb.min() - pa.max() >= gap:
                return True
    return False


def _clearance(piece: Piece, footprint: Footprint) -> float:
    """Smallest distance from the piece's floor rectangle to the footprint disks (m; < 0: overlap)."""
    if not len(footprint.points):
        return math.inf
    c, s = math.cos(piece.yaw), math.sin(piece.yaw)
    d = footprint.points - np.asarray(piece.center)
    local = np.abs(np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1))
    outside = np.linalg.norm(np.maximum(local - np.asarray(piece.half), 0.0), axis=1)
    return float(np.min(outside - footprint.radius))


def random_room(rng: np.random.Generator, config: RoomConfig | None = None,
                keep_out: Footprint | None = None, name: str = "random_room") -> Scene:
    """A random furnished room (see the module docstring), deterministic given the rng state.

    With `keep_out`, each piece is placed `spread` metres from a random footprint point and kept
    `clearance` metres beyond the footprint's radii; without it, uniformly in the square of
    half-size `extent` around the origin. A piece that finds no free spot in `tries` is left out,
    so a crowded path can get fewer pieces (or none). -> Scene with the floor
    """
    cfg = config or RoomConfig()
    kinds = list(cfg.kinds)
    unknown = [k for k in kinds if k not in FURNITURE]
    if unknown:
        raise ValueError(f"unknown furniture kind(s) {', '.join(map(repr, unknown))}; known: {', '.join(FURNITURE)}")
    choices: list[str | int] = [*kinds, *range(len(cfg.furniture))]  # a kind's name, or a furniture file's index
    if not choices:
        return Scene((), name=name)
    p = None
    if cfg.weights is not None:
        w = np.asarray(cfg.weights, dtype=float)
        if w.shape != (len(choices),):
            raise ValueError(f"RoomConfig.weights needs {len(choices)} entries (kinds, then furniture files)")
        p = w / w.sum()
    files = [place_furniture(text, (0.0, 0.0), 0.0) for text in cfg.furniture]  # their floor rectangles
    count = int(rng.integers(cfg.pieces[0], cfg.pieces[1] + 1))
    placed: list[Piece] = []
    for k in range(count):
        kind = choices[int(rng.choice(len(choices), p=p))]
        for _ in range(cfg.tries):
            if isinstance(kind, int):
                parts, half = (), files[kind].half
            else:
                parts, half = FURNITURE[kind](rng)
            yaw = float(rng.uniform(-math.pi, math.pi))
            if keep_out is not None and len(keep_out.points):
                # the piece's near side (not its centre) about `spread` from a point of the path
                anchor = keep_out.points[int(rng.integers(len(keep_out.points)))]
                angle = rng.uniform(0.0, 2.0 * math.pi)
                dist = rng.uniform(*cfg.spread) + float(keep_out.radius.max()) + cfg.clearance + min(half)
                centre = anchor + dist * np.array([math.cos(angle), math.sin(angle)])
            else:
                centre = rng.uniform(-cfg.extent, cfg.extent, size=2)
            rect = Piece(str(kind), (), (float(centre[0]), float(centre[1])), (float(half[0]), float(half[1])), yaw)
            if keep_out is not None and _clearance(rect, keep_out) < cfg.clearance:
                continue
            if all(_rects_apart(rect, other, cfg.gap) for other in placed):
                if isinstance(kind, int):
                    placed.append(place_furniture(cfg.furniture[kind], rect.center, yaw, k))
                else:
                    placed.append(_assemble(kind, parts, half, rect.center, yaw, k))
                break
    prims = tuple(prim for piece in placed for prim in piece.primitives)
    return Scene(prims, name=name)
