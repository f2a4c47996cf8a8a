"""Signed distance functions (SDFs) of primitives and scenes.

Sign convention: negative inside a solid, zero on its surface, positive outside; metres.

* Per-primitive SDFs (:func:`box_sdf`, :func:`cylinder_sdf`, :func:`sphere_sdf`,
  :func:`capsule_sdf`) are exact Euclidean signed distances.
* The floor is the half-space z <= 0 with signed distance ``z``.
* A scene's SDF is the minimum over its primitives and the floor. Outside every solid this is
  the exact distance to the union; inside a region where solids overlap it is the depth below
  the deepest single solid (a lower bound on the true depth magnitude); the sign is always right.

Speed: :func:`compile_scene` packs a scene once (primitives grouped by type, every world->local
transform stacked into one (K, 4) affine matrix), so a query is one small matrix product plus a
handful of vectorised numpy passes. The compiled form is cached on the (immutable) ``Scene``.
Queries run in float32 when the points are float32 and in float64 otherwise.
Memory: a query works through its points in blocks sized so that its temporaries stay near 64 MB
whatever the numbers of primitives and points (the values are those of a single pass).

``clip`` option: ``scene_sdf(..., clip=c)`` returns ``min(sdf, c)`` exactly, and skips the
primitives whose bounding sphere is farther than ``c`` from every query point; the occupancy
grid uses this with ``c = sigma``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from embodied_pose.geometry import floor_distance, point_segment_distance

from .primitives import Box, Capsule, Cylinder, Primitive, Scene, SceneError, Sphere

# --------------------------------------------------------------------------------------------
# per-primitive SDFs (reference implementations, float64)
# --------------------------------------------------------------------------------------------


def _as_points(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3), got {p.shape}")
    return p


def _local(points: np.ndarray, center: tuple[float, ...], rot: np.ndarray) -> np.ndarray:
    """World points (..., 3) -> primitive-local coordinates (..., 3) (x_local = R^T (x - c))."""
    return (points - np.asarray(center)) @ rot


def box_sdf(box: Box, points: np.ndarray) -> np.ndarray:
    """Exact signed distance to an oriented box.

    Args:
        box: the box.
        points: (..., 3) world points.

    Returns:
        (...) signed distances (m).
    """
    q = np.abs(_local(_as_points(points), box.center, box.rotation())) - np.asarray(box.half_size)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside


def cylinder_sdf(cylinder: Cylinder, points: np.ndarray) -> np.ndarray:
    """Exact signed distance to a solid cylinder with flat caps.

    Args:
        cylinder: the cylinder.
        points: (..., 3) world points.

    Returns:
        (...) signed distances (m).
    """
    p = _local(_as_points(points), cylinder.center, cylinder.rotation())
    radial = np.hypot(p[..., 0], p[..., 1]) - cylinder.radius
    axial = np.abs(p[..., 2]) - cylinder.half_height
    outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
    inside = np.minimum(np.maximum(radial, axial), 0.0)
    return outside + inside


def sphere_sdf(sphere: Sphere, points: np.ndarray) -> np.ndarray:
    """Exact signed distance to a sphere.

    Args:
        sphere: the sphere.
        points: (..., 3) world points.

    Returns:
        (...) signed distances (m).
    """
    return np.linalg.norm(_as_points(points) - np.asarray(sphere.center), axis=-1) - sphere.radius


def capsule_sdf(capsule: Capsule, points: np.ndarray) -> np.ndarray:
    """Exact signed distance to a capsule (distance to the segment minus the radius).

    Args:
        capsule: the capsule.
        points: (..., 3) world points.

    Returns:
        (...) signed distances (m).
    """
    return point_segment_distance(_as_points(points), capsule.a, capsule.b) - capsule.radius


#: Signed distance to the floor half-space z <= 0: points (..., 3) -> (...) their z coordinates
#: (a new array). The same function as the metrics' ``floor_distance``.
floor_sdf = floor_distance


def primitive_sdf(primitive: Primitive, points: np.ndarray) -> np.ndarray:
    """Exact signed distance to any primitive.

    Args:
        primitive: a Box, Cylinder, Sphere or Capsule.
        points: (..., 3) world points.

    Returns:
        (...) signed distances (m).
    """
    if isinstance(primitive, Box):
        return box_sdf(primitive, points)
    if isinstance(primitive, Cylinder):
        return cylinder_sdf(primitive, points)
    if isinstance(primitive, Sphere):
        return sphere_sdf(primitive, points)
    if isinstance(primitive, Capsule):
        return capsule_sdf(primitive, points)
    raise SceneError(f"not a primitive: {type(primitive).__name__}")


# --------------------------------------------------------------------------------------------
# compiled scene
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Packed:
    """Packed arrays of one dtype.

    Row layout of ``linear`` (K = 3 * (nb + nc + nr)): the boxes' local x rows (nb), their y
    rows, their z rows, then the same three blocks for cylinders, then for round primitives
    (spheres and capsules, local z along the capsule axis, origin at the segment midpoint).
    """

    linear: np.ndarray  # (K, 4): local = linear[:, :3] @ p + linear[:, 3]
    box_half: np.ndarray  # (3, nb, 1)
    cyl_radius: np.ndarray  # (nc, 1)
    cyl_half_height: np.ndarray  # (nc, 1)
    round_radius: np.ndarray  # (nr, 1)
    round_half_length: np.ndarray  # (nr, 1)
    bound_center: np.ndarray  # (P, 3) bounding spheres, packed order
    bound_radius: np.ndarray  # (P,)


@dataclass(frozen=True, eq=False)
class CompiledScene:
    """A scene packed for fast SDF queries (see :func:`compile_scene`).

    Attributes:
        scene: the source scene.
        n_box, n_cylinder, n_round: group sizes (round = spheres and capsules).
        order: (P,) index into ``scene.primitives`` of each packed slot
            (boxes, then cylinders, then spheres and capsules).
    """

    scene: Scene
    n_box: int
    n_cylinder: int
    n_round: int
    order: np.ndarray
    f64: _Packed
    f32: _Packed

    @property
    def floor(self) -> bool:
        """Whether the floor half-space is part of the scene."""
        return self.scene.floor

    @property
    def n_primitives(self) -> int:
        """Number of primitives."""
        return self.n_box + self.n_cylinder + self.n_round

    def packed(self, dtype: np.dtype) -> _Packed:
        """The packed arrays in ``dtype`` (float32 or float64)."""
        return self.f32 if dtype == np.float32 else self.f64


def _affine_rows(rot: np.ndarray, center: np.ndarray) -> np.ndarray:
    """(3, 4) rows mapping a homogeneous world point to local coordinates: R^T (p - c)."""
    rt = rot.T
    return np.concatenate([rt, -(rt @ center)[:, None]], axis=1)


def _build_compiled(scene: Scene) -> CompiledScene:
    boxes = [(i, p) for i, p in enumerate(scene.primitives) if isinstance(p, Box)]
    cyls = [(i, p) for i, p in enumerate(scene.primitives) if isinstance(p, Cylinder)]
    rounds = [(i, p) for i, p in enumerate(scene.primitives) if isinstance(p, Sphere | Capsule)]

    def group_rows(items: list[tuple[int, Primitive]]) -> np.ndarray:
        if not items:
            return np.zeros((0, 4))
        per = []
        for _, prim in items:
            rot = np.eye(3) if isinstance(prim, Sphere) else prim.rotation()
            per.append(_affine_rows(rot, np.asarray(prim.center)))
        stacked = np.stack(per)  # (n, 3, 4)
        return stacked.transpose(1, 0, 2).reshape(-1, 4)  # axis-major: (3n, 4)

    linear = np.concatenate([group_rows(boxes), group_rows(cyls), group_rows(rounds)], axis=0)
    box_half = np.array([p.half_size for _, p in boxes]).reshape(-1, 3).T[:, :, None]
    cyl_radius = np.array([p.radius for _, p in cyls]).reshape(-1, 1)
    cyl_half_height = np.array([p.half_height for _, p in cyls]).reshape(-1, 1)
    round_radius = np.array([p.radius for _, p in rounds]).reshape(-1, 1)
    round_half_length = np.array([p.half_length if isinstance(p, Capsule) else 0.0 for _, p in rounds]).reshape(-1, 1)
    spheres = [p.bounding_sphere() for _, p in boxes + cyls + rounds]
    bound_center = np.array([s[0] for s in spheres]).reshape(-1, 3)
    bound_radius = np.array([s[1] for s in spheres])
    order = np.array([i for i, _ in boxes + cyls + rounds], dtype=np.int64)

    def packed(dtype: type) -> _Packed:
        arrays = [linear, box_half, cyl_radius, cyl_half_height, round_radius, round_half_length]
        cast = [np.ascontiguousarray(a, dtype=dtype) for a in arrays]
        for a in cast:
            a.setflags(write=False)
        return _Packed(*cast, bound_center=bound_center, bound_radius=bound_radius)

    return CompiledScene(
        scene=scene,
        n_box=len(boxes),
        n_cylinder=len(cyls),
        n_round=len(rounds),
        order=order,
        f64=packed(np.float64),
        f32=packed(np.float32),
    )


_CACHE_ATTR = "_compiled_scene_cache"


def compile_scene(scene: Scene | CompiledScene) -> CompiledScene:
    """Pack a scene for fast SDF queries; cached on the scene object (scenes are immutable).

    Args:
        scene: a Scene (or an already compiled scene, returned as is).

    Returns:
        The CompiledScene.
    """
    if isinstance(scene, CompiledScene):
        return scene
    if not isinstance(scene, Scene):
        raise TypeError(f"expected a Scene, got {type(scene).__name__}")
    cached = scene.__dict__.get(_CACHE_ATTR)
    if cached is None:
        cached = _build_compiled(scene)
        object.__setattr__(scene, _CACHE_ATTR, cached)  # cache only; not a dataclass field
    return cached


# --------------------------------------------------------------------------------------------
# evaluation core
# --------------------------------------------------------------------------------------------

#: bytes of the (3 * primitives, points) local coordinates one block of a query holds; the block's other
#: temporaries are about as large again, so a query's working memory stays near 2 x this
_LOCAL_BYTES = 1 << 25


def _min_over_groups(
    local: np.ndarray, nb: int, nc: int, nr: int, params: tuple[np.ndarray, ...], result: np.ndarray
) -> None:
    """Fold the primitive SDFs into ``result`` (N,) with a running minimum.

    ``local`` is the (3 * (nb + nc + nr), N) array of local coordinates (overwritten).
    """
    box_half, cyl_r, cyl_h, rnd_r, rnd_h = params
    n = local.shape[1]
    row = 0
    if nb:
        q = local[row : row + 3 * nb].reshape(3, nb, n)
        row += 3 * nb
        np.abs(q, out=q)
        q -= box_half
        inside = np.maximum(q[0], q[1])
        np.maximum(inside, q[2], out=inside)
        np.minimum(inside, 0.0, out=inside)
        np.maximum(q, 0.0, out=q)
        np.square(q, out=q)
        d = q[0] + q[1]
        d += q[2]
        np.sqrt(d, out=d)
        d += inside
        np.minimum(result, d.min(axis=0), out=result)
    if nc:
        q = local[row : row + 3 * nc].reshape(3, nc, n)
        row += 3 * nc
        np.square(q[:2], out=q[:2])
        radial = q[0] + q[1]
        np.sqrt(radial, out=radial)
        radial -= cyl_r
        axial = q[2]
        np.abs(axial, out=axial)
        axial -= cyl_h
        inside = np.maximum(radial, axial)
        np.minimum(inside, 0.0, out=inside)
        np.maximum(radial, 0.0, out=radial)
        np.maximum(axial, 0.0, out=axial)
        np.square(radial, out=radial)
        np.square(axial, out=axial)
        radial += axial
        np.sqrt(radial, out=radial)
        radial += inside
        np.minimum(result, radial.min(axis=0), out=result)
    if nr:
        q = local[row : row + 3 * nr].reshape(3, nr, n)
        z = q[2]
        np.abs(z, out=z)
        z -= rnd_h
        np.maximum(z, 0.0, out=z)
        np.square(q, out=q)
        d = q[0] + q[1]
        d += q[2]
        np.sqrt(d, out=d)
        d -= rnd_r
        np.minimum(result, d.min(axis=0), out=result)


def _evaluate(
    compiled: CompiledScene,
    linear: np.ndarray,
    homogeneous: np.ndarray,
    z: np.ndarray,
    floor: bool,
    clip: float | None,
    query_center: np.ndarray | None,
    query_radius: float,
) -> np.ndarray:
    """Scene SDF at points given in some frame.

    Args:
        compiled: compiled scene.
        linear: (K, 4) world->primitive-local rows already composed with the points' frame.
        homogeneous: (4, N) homogeneous point coordinates in that frame.
        z: (N,) world z of the points.
        floor: include the floor half-space.
        clip: optional upper clamp; primitives provably farther than it are skipped.
        query_center, query_radius: a sphere containing every query point (world), used with clip.

    Returns:
        (N,) signed distances in the points' dtype.
    """
    dtype = homogeneous.dtype
    pk = compiled.packed(dtype)
    n_pts = homogeneous.shape[1]
    result = z.astype(dtype, copy=True) if floor else np.full(n_pts, np.inf, dtype=dtype)
    nb, nc, nr = compiled.n_box, compiled.n_cylinder, compiled.n_round
    params = (pk.box_half, pk.cyl_radius, pk.cyl_half_height, pk.round_radius, pk.round_half_length)
    if nb + nc + nr:
        if clip is not None and query_center is not None:
            gap = np.linalg.norm(pk.bound_center - query_center, axis=1) - pk.bound_radius - query_radius
            active = gap <= clip
            if not active.all():
                linear, (nb, nc, nr), params = _select(compiled, pk, linear, active)
        if nb + nc + nr:
            # points in blocks, so the (3 * primitives, points) temporaries stay near _LOCAL_BYTES whatever the
            # number of primitives and points (each point's value is the same as in one pass)
            step = max(1, _LOCAL_BYTES // (3 * (nb + nc + nr) * homogeneous.itemsize))
            for j in range(0, n_pts, step):
                local = linear @ homogeneous[:, j : j + step]
                _min_over_groups(local, nb, nc, nr, params, result[j : j + step])
    if clip is not None:
        np.minimum(result, clip, out=result)
    return result


def _select(
    compiled: CompiledScene, pk: _Packed, linear: np.ndarray, active: np.ndarray
) -> tuple[np.ndarray, tuple[int, int, int], tuple[np.ndarray, ...]]:
    """Restrict the packed rows and parameters to the ``active`` (P,) primitives."""
    sizes = (compiled.n_box, compiled.n_cylinder, compiled.n_round)
    rows: list[np.ndarray] = []
    counts: list[int] = []
    idx_groups: list[np.ndarray] = []
    slot = 0
    row0 = 0
    for size in sizes:
        idx = np.flatnonzero(active[slot : slot + size])
        idx_groups.append(idx)
        counts.append(idx.size)
        for axis in range(3):
            rows.append(row0 + axis * size + idx)
        slot += size
        row0 += 3 * size
    sel = linear[np.concatenate(rows)]
    ib, ic, ir = idx_groups
    params = (
        pk.box_half[:, ib],
        pk.cyl_radius[ic],
        pk.cyl_half_height[ic],
        pk.round_radius[ir],
        pk.round_half_length[ir],
    )
    return sel, (counts[0], counts[1], counts[2]), params


def _query(scene: Scene | CompiledScene, points: np.ndarray, floor: bool, clip: float | None) -> np.ndarray:
    compiled = compile_scene(scene)
    p = np.asarray(points)
    if p.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3), got {p.shape}")
    dtype = np.float32 if p.dtype == np.float32 else np.float64
    flat = p.reshape(-1, 3).astype(dtype, copy=False)
    homogeneous = np.empty((4, flat.shape[0]), dtype=dtype)
    homogeneous[:3] = flat.T
    homogeneous[3] = 1.0
    center: np.ndarray | None = None
    radius = 0.0
    if clip is not None and flat.shape[0] and compiled.n_primitives:
        coords = homogeneous[:3]  # (3, N): row-wise reductions are much faster than column-wise
        lo, hi = coords.min(axis=1).astype(np.float64), coords.max(axis=1).astype(np.float64)
        center = 0.5 * (lo + hi)
        radius = float(np.linalg.norm(hi - lo)) * 0.5
    linear = compiled.packed(dtype).linear
    out = _evaluate(compiled, linear, homogeneous, flat[:, 2], floor, clip, center, radius)
    return out.reshape(p.shape[:-1])


def scene_sdf(scene: Scene | CompiledScene, points: np.ndarray, clip: float | None = None) -> np.ndarray:
    """Signed distance to the scene: minimum over the primitives and the floor (if present).

    Args:
        scene: a Scene or CompiledScene (a Scene is compiled once and cached).
        points: (..., 3) world points; float32 input is evaluated in float32, anything else in float64.
        clip: if given, return ``min(sdf, clip)`` (faster: far primitives are skipped).

    Returns:
        (...) signed distances (m). ``+inf`` where nothing is present (no floor, no primitives).
    """
    return _query(scene, points, compile_scene(scene).floor, clip)


def scene_sdf_without_floor(scene: Scene | CompiledScene, points: np.ndarray, clip: float | None = None) -> np.ndarray:
    """Signed distance to the scene's primitives only (the floor ignored).

    Args:
        scene: a Scene or CompiledScene.
        points: (..., 3) world points.
        clip: as in :func:`scene_sdf`.

    Returns:
        (...) signed distances (m); ``+inf`` (or ``clip``) for a scene without primitives.
    """
    return _query(scene, points, False, clip)


def primitive_sdfs(scene: Scene | CompiledScene, points: np.ndarray) -> np.ndarray:
    """Signed distance to every primitive separately (reference path, no packing).

    Args:
        scene: a Scene or CompiledScene.
        points: (..., 3) world points.

    Returns:
        (P, ...) one row per primitive, in scene order.
    """
    sc = scene.scene if isinstance(scene, CompiledScene) else scene
    p = _as_points(points)
    if not sc.primitives:
        return np.zeros((0,) + p.shape[:-1])
    return np.stack([primitive_sdf(prim, p) for prim in sc.primitives])
