"""Geometric primitives that make up a scene, and the :class:`Scene` container.

Conventions (docs/DESIGN.md): world frame right-handed, z up, metres, floor plane z = 0.
Quaternions are (w, x, y, z) and rotate a primitive's local frame into the world frame.
Sizes are half-extents, as in MuJoCo.

Every primitive is an immutable (frozen) dataclass whose numeric fields are stored as plain
Python floats / tuples of floats, so primitives and scenes are hashable and compare by value.
Invalid input raises :class:`SceneError` (a ``ValueError``) whose message names the primitive
(its type and, when given, its name) and the offending field.

The floor is not a primitive: it is the half-space z <= 0 and is part of every scene loaded from
a file (``Scene.floor`` is ``True``); only code may build a floor-less ``Scene(floor=False)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Real
from typing import ClassVar

import numpy as np

from embodied_pose.body.rotations import (
    elementary_rotation,
    frame_with_z_axis,  # re-exported: the frame of a capsule's axis
    matrix_to_quaternion,
    quaternion_to_matrix,
)

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

#: A quaternion whose norm is within this relative tolerance of 1 is normalised; others are rejected.
QUAT_NORM_TOLERANCE = 1e-2


class SceneError(ValueError):
    """Invalid scene description (bad primitive field, malformed file, unknown scene name)."""


# --------------------------------------------------------------------------------------------
# rotation math (pure functions)
# --------------------------------------------------------------------------------------------


def quat_to_matrix(quat: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """(4,) unit quaternion (w, x, y, z) -> (3, 3) rotation with ``x_world = R @ x_local``."""
    return quaternion_to_matrix(np.asarray(quat, dtype=np.float64))


def matrix_to_quat(rot: np.ndarray) -> np.ndarray:
    """(3, 3) rotation -> (4,) unit quaternion (w, x, y, z) with w >= 0."""
    return matrix_to_quaternion(rot)


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation by `yaw` radians about the world z axis (counter-clockwise seen from above). -> (3, 3)"""
    return elementary_rotation("z", np.asarray(float(yaw)))


# --------------------------------------------------------------------------------------------
# field validation (raise SceneError naming primitive and field)
# --------------------------------------------------------------------------------------------


def _label(kind: str, name: str | None) -> str:
    return f"{kind} {name!r}" if name else kind


def _fail(label: str, field_name: str, problem: str) -> SceneError:
    return SceneError(f"{label}: field '{field_name}': {problem}")


def _check_name(kind: str, name: object) -> None:
    if name is not None and not isinstance(name, str):
        raise _fail(kind, "name", f"expected a string or None, got {type(name).__name__}")


def _vector(value: object, length: int, label: str, field_name: str) -> tuple[float, ...]:
    if isinstance(value, str | bytes):
        raise _fail(label, field_name, f"expected {length} numbers, got a string")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested sequences
        raise _fail(label, field_name, f"expected {length} numbers, got {value!r}") from exc
    if raw.dtype.kind not in "iuf":
        raise _fail(label, field_name, f"expected {length} numbers, got {value!r}")
    if raw.shape != (length,):
        raise _fail(label, field_name, f"expected {length} numbers, got shape {raw.shape}")
    arr = raw.astype(np.float64)
    if not np.all(np.isfinite(arr)):
        raise _fail(label, field_name, f"must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


def _scalar(value: object, label: str, field_name: str, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, Real | np.integer | np.floating):
        raise _fail(label, field_name, f"expected a number, got {type(value).__name__}")
    x = float(value)
    if not math.isfinite(x):
        raise _fail(label, field_name, f"must be finite, got {x}")
    if positive and x <= 0.0:
        raise _fail(label, field_name, f"must be > 0, got {x}")
    return x


def _positive_vector(value: object, length: int, label: str, field_name: str) -> tuple[float, ...]:
    vec = _vector(value, length, label, field_name)
    if min(vec) <= 0.0:
        raise _fail(label, field_name, f"every entry must be > 0, got {list(vec)}")
    return vec


def _unit_quat(value: object, label: str, field_name: str) -> Quat:
    q = np.asarray(_vector(value, 4, label, field_name))
    norm = float(np.linalg.norm(q))
    if norm == 0.0:
        raise _fail(label, field_name, "quaternion is zero")
    if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
        raise _fail(label, field_name, f"quaternion (w, x, y, z) must have unit norm, got norm {norm:.6g}")
    if abs(norm - 1.0) > 1e-12:  # leave (numerically) unit quaternions untouched: exact round trips
        q = q / norm
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _set(obj: object, attr: str, value: object) -> None:
    object.__setattr__(obj, attr, value)


# --------------------------------------------------------------------------------------------
# primitives
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Box:
    """Oriented box.

    Attributes:
        center: (3,) centre in world coordinates (m).
        half_size: (3,) half-extents along the box's local x, y, z axes (m), all > 0.
        yaw: rotation about the world z axis (radians); used when ``quat`` is None.
        quat: optional (4,) unit quaternion (w, x, y, z) local -> world; exclusive with ``yaw``.
        name: optional label.
    """

    center: Vec3
    half_size: Vec3
    yaw: float = 0.0
    quat: Quat | None = None
    name: str | None = None
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        _check_name(self.kind, self.name)
        label = _label(self.kind, self.name)
        _set(self, "center", _vector(self.center, 3, label, "center"))
        _set(self, "half_size", _positive_vector(self.half_size, 3, label, "half_size"))
        _set(self, "yaw", _scalar(self.yaw, label, "yaw", positive=False))
        if self.quat is not None:
            if self.yaw != 0.0:
                raise _fail(label, "quat", "give either 'yaw' or 'quat', not both")
            _set(self, "quat", _unit_quat(self.quat, label, "quat"))

    def rotation(self) -> np.ndarray:
        """(3, 3) rotation local -> world."""
        return quat_to_matrix(self.quat) if self.quat is not None else yaw_matrix(self.yaw)

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Centre (3,) and radius of a sphere containing the box."""
        return np.array(self.center), float(np.linalg.norm(self.half_size))

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """World axis-aligned bounds: (lo (3,), hi (3,))."""
        extent = np.abs(self.rotation()) @ np.array(self.half_size)
        c = np.array(self.center)
        return c - extent, c + extent


@dataclass(frozen=True)
class Cylinder:
    """Solid cylinder (flat caps) whose axis is the local z axis.

    Attributes:
        center: (3,) centre (midpoint of the axis) in world coordinates (m).
        radius: radius (m) > 0.
        half_height: half the length along the axis (m) > 0.
        quat: optional (4,) unit quaternion local -> world; None means the axis is world z.
        name: optional label.
    """

    center: Vec3
    radius: float
    half_height: float
    quat: Quat | None = None
    name: str | None = None
    kind: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        _check_name(self.kind, self.name)
        label = _label(self.kind, self.name)
        _set(self, "center", _vector(self.center, 3, label, "center"))
        _set(self, "radius", _scalar(self.radius, label, "radius", positive=True))
        _set(self, "half_height", _scalar(self.half_height, label, "half_height", positive=True))
        if self.quat is not None:
            _set(self, "quat", _unit_quat(self.quat, label, "quat"))

    def rotation(self) -> np.ndarray:
        """(3, 3) rotation local -> world."""
        return quat_to_matrix(self.quat) if self.quat is not None else np.eye(3)

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Centre (3,) and radius of a sphere containing the cylinder."""
        return np.array(self.center), math.hypot(self.radius, self.half_height)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """World axis-aligned bounds: (lo (3,), hi (3,))."""
        u = self.rotation()[:, 2]
        extent = self.half_height * np.abs(u) + self.radius * np.sqrt(np.clip(1.0 - u * u, 0.0, 1.0))
        c = np.array(self.center)
        return c - extent, c + extent


@dataclass(frozen=True)
class Sphere:
    """Solid sphere.

    Attributes:
        center: (3,) centre in world coordinates (m).
        radius: radius (m) > 0.
        name: optional label.
    """

    center: Vec3
    radius: float
    name: str | None = None
    kind: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        _check_name(self.kind, self.name)
        label = _label(self.kind, self.name)
        _set(self, "center", _vector(self.center, 3, label, "center"))
        _set(self, "radius", _scalar(self.radius, label, "radius", positive=True))

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Centre (3,) and radius of the sphere itself."""
        return np.array(self.center), self.radius

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """World axis-aligned bounds: (lo (3,), hi (3,))."""
        c = np.array(self.center)
        return c - self.radius, c + self.radius


@dataclass(frozen=True)
class Capsule:
    """Capsule: all points within ``radius`` of the segment from ``a`` to ``b``.

    Attributes:
        a: (3,) first segment end in world coordinates (m).
        b: (3,) second segment end (m); must differ from ``a`` (use a Sphere otherwise).
        radius: radius (m) > 0.
        name: optional label.
    """

    a: Vec3
    b: Vec3
    radius: float
    name: str | None = None
    kind: ClassVar[str] = "capsule"

    def __post_init__(self) -> None:
        _check_name(self.kind, self.name)
        label = _label(self.kind, self.name)
        _set(self, "a", _vector(self.a, 3, label, "a"))
        _set(self, "b", _vector(self.b, 3, label, "b"))
        _set(self, "radius", _scalar(self.radius, label, "radius", positive=True))
        if self.half_length <= 1e-9:
            raise _fail(label, "b", "segment ends 'a' and 'b' coincide (use a sphere)")

    @property
    def center(self) -> Vec3:
        """Midpoint of the segment, (3,)."""
        a, b = self.a, self.b
        return (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]))

    @property
    def half_length(self) -> float:
        """Half the segment length (m)."""
        return 0.5 * math.dist(self.a, self.b)

    def rotation(self) -> np.ndarray:
        """(3, 3) a local -> world rotation whose z axis points from ``a`` to ``b``."""
        return frame_with_z_axis(np.subtract(self.b, self.a))

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Centre (3,) and radius of a sphere containing the capsule."""
        return np.array(self.center), self.half_length + self.radius

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """World axis-aligned bounds: (lo (3,), hi (3,))."""
        a, b = np.array(self.a), np.array(self.b)
        return np.minimum(a, b) - self.radius, np.maximum(a, b) + self.radius


Primitive = Box | Cylinder | Sphere | Capsule
PRIMITIVE_TYPES: tuple[type, ...] = (Box, Cylinder, Sphere, Capsule)


@dataclass(frozen=True)
class Scene:
    """A static scene: primitives plus (normally) the floor half-space z <= 0.

    Attributes:
        primitives: the obstacles, in order (their index is their id, e.g. MuJoCo geom ``scene_<i>``).
        name: optional label.
        floor: whether the floor half-space z <= 0 is part of the scene. Always ``True`` for
            scenes loaded from files or built-ins; the file format has no way to remove it.
    """

    primitives: tuple[Primitive, ...] = field(default=())
    name: str | None = None
    floor: bool = True

    def __post_init__(self) -> None:
        prims = tuple(self.primitives)
        for i, prim in enumerate(prims):
            if not isinstance(prim, PRIMITIVE_TYPES):
                raise SceneError(
                    f"scene: primitives[{i}]: expected Box, Cylinder, Sphere or Capsule, got {type(prim).__name__}"
                )
        if self.name is not None and not isinstance(self.name, str):
            raise SceneError(f"scene: field 'name': expected a string or None, got {type(self.name).__name__}")
        if not isinstance(self.floor, bool):
            raise SceneError(f"scene: field 'floor': expected a bool, got {type(self.floor).__name__}")
        _set(self, "primitives", prims)

    def __len__(self) -> int:
        return len(self.primitives)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds of the primitives (the infinite floor is not included).

        Returns:
            (lo (3,), hi (3,)) in metres; both zero for a scene without primitives.
        """
        if not self.primitives:
            return np.zeros(3), np.zeros(3)
        boxes = [p.aabb() for p in self.primitives]
        lo = np.min([b[0] for b in boxes], axis=0)
        hi = np.max([b[1] for b in boxes], axis=0)
        return lo, hi
