"""Built-in named scenes, defined in code with realistic furniture dimensions (metres).

Every built-in keeps the origin region free (nothing within 1 m of the vertical axis through
(0, 0)) so a person can start and walk there, and places its furniture within about 3 m of the
origin. The floor z = 0 is always present.

* ``empty``: the floor only.
* ``office``: a 1.4 m x 0.7 m desk (top at 0.75 m) at x = 2 m and an office chair in front of it
  (seat at 0.47 m, five-star base of capsules, gas-lift cylinder), facing the desk (+x).
* ``living_room``: a 2 m wide, 0.9 m deep sofa (seat 0.42 m, back 0.85 m, arms 0.60 m) whose
  front edge is at y = 1.9 m, facing the origin, and a 1.1 m x 0.6 m coffee table (0.45 m high)
  in front of it (y = 1.0 .. 1.6 m).
* ``library``: three 0.9 m wide, 2 m tall bookshelves against x = -2.6 m, a 1.6 m x 0.9 m
  reading table at x = 1.9 m and three chairs around it (two at the table's ends, one across).
* ``step``: a 1.0 m x 1.2 m box step, 0.18 m high, whose near edge is 1.1 m ahead (+x).
"""

from __future__ import annotations

import math

from .primitives import Box, Capsule, Cylinder, Primitive, Scene, SceneError, yaw_matrix


def _placed_box(
    origin: tuple[float, float],
    yaw: float,
    local: tuple[float, float, float],
    half: tuple[float, float, float],
    name: str,
) -> Box:
    """A box given in a piece of furniture's frame (origin on the floor, rotated by ``yaw``)."""
    R = yaw_matrix(yaw)
    dx = float(R[0, 0] * local[0] + R[0, 1] * local[1])  # (dx, dy) = R[:2, :2] @ local[:2], term by term
    dy = float(R[1, 0] * local[0] + R[1, 1] * local[1])
    return Box((origin[0] + dx, origin[1] + dy, local[2]), half, yaw=yaw, name=name)


def _dining_chair(x: float, y: float, yaw: float, name: str) -> list[Primitive]:
    """A dining chair facing ``yaw`` (its front points along (cos yaw, sin yaw)).

    Seat 0.44 m x 0.44 m, top at 0.46 m; backrest to 0.90 m; four 4 cm square legs.
    """
    o = (x, y)
    parts: list[Primitive] = [
        _placed_box(o, yaw, (0.0, 0.0, 0.44), (0.22, 0.22, 0.02), f"{name}_seat"),
        _placed_box(o, yaw, (-0.20, 0.0, 0.68), (0.02, 0.20, 0.22), f"{name}_back"),
    ]
    for k, (lx, ly) in enumerate([(0.19, 0.19), (0.19, -0.19), (-0.19, 0.19), (-0.19, -0.19)]):
        parts.append(_placed_box(o, yaw, (lx, ly, 0.21), (0.02, 0.02, 0.21), f"{name}_leg{k}"))
    return parts


def _table(x: float, y: float, length_x: float, length_y: float, height: float, name: str) -> list[Primitive]:
    """A four-legged table, axis-aligned, top ``height`` above the floor (top 3 cm thick, 5 cm legs)."""
    hx, hy = 0.5 * length_x, 0.5 * length_y
    top = Box((x, y, height - 0.015), (hx, hy, 0.015), name=f"{name}_top")
    leg_h = 0.5 * (height - 0.03)
    legs: list[Primitive] = [
        Box((x + sx * (hx - 0.05), y + sy * (hy - 0.05), leg_h), (0.025, 0.025, leg_h), name=f"{name}_leg{k}")
        for k, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    ]
    return [top, *legs]


def _office() -> Scene:
    desk = _table(2.0, 0.0, 0.7, 1.4, 0.75, "desk")
    cx, cy = 1.45, 0.0
    chair: list[Primitive] = [
        Box((cx, cy, 0.45), (0.23, 0.23, 0.025), name="chair_seat"),
        Box((cx - 0.23, cy, 0.76), (0.02, 0.21, 0.25), yaw=0.0, name="chair_back"),
        Cylinder((cx, cy, 0.25), radius=0.03, half_height=0.18, name="chair_column"),
    ]
    for k in range(5):
        ang = 2.0 * math.pi * k / 5.0 + math.pi / 10.0
        tip = (cx + 0.28 * math.cos(ang), cy + 0.28 * math.sin(ang), 0.025)
        chair.append(Capsule((cx, cy, 0.07), tip, radius=0.025, name=f"chair_base{k}"))
    return Scene(tuple(desk + chair), name="office")


def _living_room() -> Scene:
    sofa: list[Primitive] = [
        Box((0.0, 2.25, 0.21), (0.85, 0.35, 0.21), name="sofa_seat"),
        Box((0.0, 2.70, 0.425), (1.0, 0.10, 0.425), name="sofa_back"),
        Box((-0.925, 2.25, 0.30), (0.075, 0.35, 0.30), name="sofa_arm_left"),
        Box((0.925, 2.25, 0.30), (0.075, 0.35, 0.30), name="sofa_arm_right"),
    ]
    table: list[Primitive] = [Box((0.0, 1.30, 0.43), (0.55, 0.30, 0.02), name="coffee_table_top")]
    for k, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        table.append(
            Cylinder((sx * 0.50, 1.30 + sy * 0.25, 0.205), radius=0.025, half_height=0.205, name=f"coffee_table_leg{k}")
        )
    return Scene(tuple(sofa + table), name="living_room")


def _library() -> Scene:
    shelves: list[Primitive] = [
        Box((-2.6, y, 1.0), (0.15, 0.45, 1.0), name=f"bookshelf{k}") for k, y in enumerate((-0.95, 0.0, 0.95))
    ]
    table = _table(1.9, 0.0, 0.9, 1.6, 0.75, "table")
    chairs = (
        _dining_chair(1.9, 1.15, -math.pi / 2, "chair0")  # at the +y end, facing -y
        + _dining_chair(1.9, -1.15, math.pi / 2, "chair1")  # at the -y end, facing +y
        + _dining_chair(2.65, 0.0, math.pi, "chair2")  # across the table, facing -x
    )
    return Scene(tuple(shelves + table + chairs), name="library")


def _step() -> Scene:
    return Scene((Box((1.6, 0.0, 0.09), (0.5, 0.6, 0.09), name="step"),), name="step")


_BUILDERS = {
    "empty": lambda: Scene((), name="empty"),
    "office": _office,
    "living_room": _living_room,
    "library": _library,
    "step": _step,
}

#: Names accepted by :func:`builtin_scene` and by ``load_scene(name)``.
BUILTIN_SCENES: tuple[str, ...] = tuple(_BUILDERS)


def builtin_scene(name: str) -> Scene:
    """A built-in scene by name.

    Args:
        name: one of :data:`BUILTIN_SCENES`.

    Returns:
        The Scene (floor included).

    Raises:
        SceneError: for an unknown name (the message lists the valid names).
    """
    try:
        builder = _BUILDERS[name]
    except (KeyError, TypeError):
        raise SceneError(f"unknown built-in scene {name!r}; valid names: {', '.join(BUILTIN_SCENES)}") from None
    return builder()
