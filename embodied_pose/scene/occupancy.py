"""Heading-aligned occupancy grid around the pelvis (the kinematic policy's scene input).

Grid definition (docs/DESIGN.md): ``n``^3 points (default 16^3) over a cube of edge ``size``
(default 1.8 m) centred on ``center`` (the pelvis), rotated by ``heading`` (radians about world z)
so that the grid's x axis is the person's facing direction.

Index order of the returned ``(n, n, n)`` array ``o[i, j, k]``:

* ``i`` along the heading direction ``f = (cos h, sin h, 0)`` (back -> front),
* ``j`` along the person's left ``l = (-sin h, cos h, 0)`` (right -> left),
* ``k`` along world up ``u = (0, 0, 1)`` (down -> up).

Point coordinates are cell centres: with ``s = size / n`` and ``offset(m) = (m + 0.5) * s - size / 2``,

    p[i, j, k] = center + offset(i) * f + offset(j) * l + offset(k) * u.

Value from the scene signed distance d (floor included, so a pelvis at 0.9 m sees the floor
as occupied in the lowest layers): ``o = 1`` if ``d <= 0``, ``o = 0`` if ``d >= sigma``,
``o = 1 - d / sigma`` in between.

With the defaults the lowest layer's centres lie 0.84375 m below the pelvis, so the floor shows
up once the pelvis is lower than 0.89375 m (pelvis at 0.85 m: lowest layer o = 0.875; at 0.80 m:
o = 1); a pelvis at exactly 0.9 m sees the floor just outside the 5 cm band.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .primitives import Scene, yaw_matrix
from .sdf import CompiledScene, _evaluate, compile_scene

DEFAULT_N = 16
DEFAULT_SIZE = 1.8
DEFAULT_SIGMA = 0.05


def _check_grid(n: int, size: float) -> None:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if not (math.isfinite(size) and size > 0.0):
        raise ValueError(f"size must be a positive number, got {size!r}")


def grid_offsets(n: int = DEFAULT_N, size: float = DEFAULT_SIZE) -> np.ndarray:
    """Cell-centre offsets of the grid in its own (heading-aligned) frame.

    Args:
        n: cells per edge.
        size: cube edge (m).

    Returns:
        (n, n, n, 3) float64 offsets; ``[i, j, k] = (offset(i), offset(j), offset(k))``.
    """
    _check_grid(n, size)
    ax = (np.arange(n) + 0.5) * (size / n) - 0.5 * size
    return np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1)


@lru_cache(maxsize=16)
def _homogeneous_offsets(n: int, size: float) -> np.ndarray:
    """(4, n^3) float32 homogeneous local grid points in C (i, j, k) order; read-only."""
    g = grid_offsets(n, size).reshape(-1, 3)
    h = np.ones((4, g.shape[0]), dtype=np.float32)
    h[:3] = g.T
    h.setflags(write=False)
    return h


def heading_rotation(heading: float) -> np.ndarray:
    """Rotation from grid frame to world frame.

    Args:
        heading: facing direction, radians about world z (0 = facing +x).

    Returns:
        (3, 3) matrix whose columns are the grid's x (front), y (left), z (up) axes in world: the
        yaw rotation :func:`~embodied_pose.scene.primitives.yaw_matrix` by ``heading``.
    """
    return yaw_matrix(heading)


def grid_points(center: np.ndarray, heading: float, n: int = DEFAULT_N, size: float = DEFAULT_SIZE) -> np.ndarray:
    """World coordinates of the grid's cell centres.

    Args:
        center: (3,) grid centre (the pelvis), world metres.
        heading: radians about world z.
        n: cells per edge.
        size: cube edge (m).

    Returns:
        (n, n, n, 3) world points, indexed like :func:`occupancy_grid`.
    """
    c = np.asarray(center, dtype=np.float64).reshape(3)
    return grid_offsets(n, size) @ heading_rotation(heading).T + c


def occupancy_from_sdf(sdf: np.ndarray, sigma: float = DEFAULT_SIGMA) -> np.ndarray:
    """Map signed distances to occupancy values.

    Args:
        sdf: (...) signed distances (m).
        sigma: band width (m) > 0.

    Returns:
        (...) ``clip(1 - sdf / sigma, 0, 1)``, same dtype as ``sdf`` for float input.
    """
    d = np.asarray(sdf)
    return np.clip(1.0 - d / sigma, 0.0, 1.0).astype(d.dtype if d.dtype.kind == "f" else np.float64)


def occupancy_grid(
    scene: CompiledScene | Scene,
    center: np.ndarray,
    heading: float,
    n: int = DEFAULT_N,
    size: float = DEFAULT_SIZE,
    sigma: float = DEFAULT_SIGMA,
) -> np.ndarray:
    """Heading-aligned occupancy grid around ``center`` (see the module docstring for layout).

    Args:
        scene: a CompiledScene (or a Scene, compiled once and cached).
        center: (3,) grid centre (the pelvis), world metres.
        heading: radians about world z; the grid's x axis points along it.
        n: cells per edge (default 16).
        size: cube edge in metres (default 1.8).
        sigma: occupancy band in metres (default 0.05).

    Returns:
        (n, n, n) float32 occupancy in [0, 1], ``[i, j, k]`` = (front, left, up).
    """
    _check_grid(n, size)
    if not (math.isfinite(sigma) and sigma > 0.0):
        raise ValueError(f"sigma must be a positive number, got {sigma!r}")
    compiled = compile_scene(scene)
    c = np.asarray(center, dtype=np.float64).reshape(3)
    rot = heading_rotation(float(heading))
    local_grid = _homogeneous_offsets(int(n), float(size))

    # Compose world->primitive rows with grid->world: rows @ [R c; 0 1].
    lin = compiled.f64.linear
    eff = np.empty(lin.shape, dtype=np.float32)
    eff[:, :3] = lin[:, :3] @ rot
    eff[:, 3] = lin[:, :3] @ c + lin[:, 3]
    z = local_grid[2] + np.float32(c[2])

    d = _evaluate(
        compiled,
        eff,
        local_grid,
        z,
        floor=compiled.floor,
        clip=float(sigma),
        query_center=c,
        query_radius=0.5 * math.sqrt(3.0) * size,
    )
    d *= np.float32(-1.0 / sigma)
    d += np.float32(1.0)
    np.minimum(d, np.float32(1.0), out=d)
    return d.reshape(n, n, n)
