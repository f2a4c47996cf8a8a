"""Points on the body surface (the union of the 24 capsules of `Body.capsules`), and world capsules.

Sampling. A capsule with axis segment [a, b] (length L) and radius r is parameterised by an arc
coordinate s in [0, L + 2r] along the axis and an angle theta around it: s < r is the cap at `a`,
r <= s <= L + r the cylinder, s > L + r the cap at `b`. By Archimedes' hat-box theorem a
hemisphere's area is uniform in its axial coordinate, exactly like the cylinder's, so the area
element is ``r ds dtheta`` everywhere and the capsule's area is ``2 pi r (L + 2r)``. The m points of
one capsule form a Fibonacci lattice in (s, theta): ``s_k = (k + u) / m (L + 2r)``,
``theta_k = 2 pi (k / phi + v)`` (phi the golden ratio, (u, v) a per-capsule offset drawn from
`seed`), which is quasi-uniform over the whole surface and deterministic for a given seed.

Allocation: ``"area"`` (default) shares the 24 * n_per_capsule points between the capsules in
proportion to their areas (largest remainders), each capsule getting at least `min_per_capsule`,
so the point density is roughly the same over the whole body; ``"fixed"`` gives every capsule
exactly n_per_capsule points. Either way N = 24 * n_per_capsule and the points are grouped by body
in increasing body index.
"""

from __future__ import annotations

import numpy as np

from embodied_pose.body.kinematics import Kinematics, forward_kinematics
from embodied_pose.body.rotations import frame_with_z_axis
from embodied_pose.body.skeleton import NUM_JOINTS, Body

_GOLDEN_FRACTION = (np.sqrt(5.0) - 1.0) / 2.0  # 1 / phi
ALLOCATIONS = ("area", "fixed")


def capsule_areas(body: Body) -> np.ndarray:
    """Surface area of each body's capsule, 2 pi r (L + 2 r). -> (24,) m^2"""
    a, b, r = body.capsules
    length = np.linalg.norm(b - a, axis=-1)
    return 2.0 * np.pi * r * (length + 2.0 * r)


def _allocate(areas: np.ndarray, total: int, minimum: int) -> np.ndarray:
    """Integer counts summing to `total`, each >= minimum, the rest by area (largest remainders).
    areas (C,) -> (C,) int"""
    n = len(areas)
    counts = np.full(n, minimum, dtype=int)
    spare = total - minimum * n
    if spare <= 0:
        return counts
    share = areas / areas.sum() * spare
    base = np.floor(share).astype(int)
    left = spare - int(base.sum())
    order = np.argsort(-(share - base), kind="stable")
    base[order[:left]] += 1
    return counts + base


def _capsule_lattice(a: np.ndarray, b: np.ndarray, r: float, m: int, offset: np.ndarray) -> np.ndarray:
    """m Fibonacci-lattice points on the capsule (a (3,), b (3,), r). offset (2,) in [0, 1). -> (m, 3)"""
    axis = b - a
    length = float(np.linalg.norm(axis))
    u = axis / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    e1, e2, _ = frame_with_z_axis(u).T  # two unit vectors completing u to a right-handed frame
    k = np.arange(m)
    s = (k + offset[0]) / m * (length + 2.0 * r)
    axial = s - r  # position along the axis from a, in [-r, L + r]
    beyond = np.maximum(np.maximum(-axial, axial - length), 0.0)  # how far into a cap
    radial = np.sqrt(np.maximum(r * r - beyond * beyond, 0.0))
    theta = 2.0 * np.pi * np.mod(k * _GOLDEN_FRACTION + offset[1], 1.0)
    return (a + axial[:, None] * u + radial[:, None] * (np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2))


def surface_points_local(
    body: Body,
    n_per_capsule: int = 64,
    seed: int = 0,
    *,
    allocation: str = "area",
    min_per_capsule: int = 8,
) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic quasi-uniform points on every capsule surface, each in its body's own frame.

    body: the shape; n_per_capsule: points per capsule on average (N = 24 * n_per_capsule in all);
    seed: picks the lattice offsets (same seed, same points); allocation: "area" or "fixed" (see the
    module docstring); min_per_capsule: the least any capsule gets under "area".
    -> (points (N, 3) metres in the frame of body body_index[i] with origin at its joint,
        body_index (N,) int, non-decreasing)
    """
    if int(n_per_capsule) < 1:
        raise ValueError(f"n_per_capsule must be at least 1, got {n_per_capsule}")
    if allocation not in ALLOCATIONS:
        raise ValueError(f"allocation must be one of {ALLOCATIONS}, got {allocation!r}")
    n_per_capsule = int(n_per_capsule)
    total = NUM_JOINTS * n_per_capsule
    if allocation == "fixed":
        counts = np.full(NUM_JOINTS, n_per_capsule, dtype=int)
    else:
        counts = _allocate(capsule_areas(body), total, min(int(min_per_capsule), n_per_capsule))
    offsets = np.random.default_rng(seed).random((NUM_JOINTS, 2))
    a, b, r = body.capsules
    points = np.concatenate(
        [_capsule_lattice(a[j], b[j], float(r[j]), int(counts[j]), offsets[j]) for j in range(NUM_JOINTS)]
    )
    body_index = np.repeat(np.arange(NUM_JOINTS), counts)
    return points, body_index


def _kinematics(body: Body, kin: Kinematics | np.ndarray) -> Kinematics:
    return kin if isinstance(kin, Kinematics) else forward_kinematics(body, kin)


def surface_points_world(
    body: Body, kin: Kinematics | np.ndarray, local: np.ndarray, body_index: np.ndarray
) -> np.ndarray:
    """Move body-frame points into the world: world_i = joints[b_i] + rotations[b_i] @ local_i.

    body: the shape (used only when `kin` is a pose array); kin: `forward_kinematics(body, pose)`
    with joints (..., 24, 3) and rotations (..., 24, 3, 3), or a pose array (..., 75);
    local (N, 3), body_index (N,) as from `surface_points_local`. -> (..., N, 3) metres
    """
    kin = _kinematics(body, kin)
    local = np.asarray(local, dtype=float)
    body_index = np.asarray(body_index)
    if local.ndim != 2 or local.shape[1] != 3 or body_index.shape != local.shape[:1]:
        raise ValueError(f"local must be (N, 3) and body_index (N,), got {local.shape} and {body_index.shape}")
    n = len(local)
    # One matrix product for all points: out[..., i, n] = sum_(b, k) R[..., b, i, k] W[(b, k), n]
    # + joints[..., b_n, i], with W holding each point's local coordinates in its body's rows.
    W = np.zeros((NUM_JOINTS, 4, n))
    W[body_index, :3, np.arange(n)] = local
    W[body_index, 3, np.arange(n)] = 1.0
    batch = kin.joints.shape[:-2]
    affine = np.concatenate([kin.rotations, kin.joints[..., None]], axis=-1)  # (..., 24, 3, 4)
    affine = np.swapaxes(affine, -3, -2).reshape(batch + (3, NUM_JOINTS * 4))
    out = affine @ W.reshape(NUM_JOINTS * 4, n)  # (..., 3, N)
    return np.ascontiguousarray(np.swapaxes(out, -1, -2))


def capsules_world(body: Body, kin: Kinematics | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 24 capsules in the world frame.

    kin: Kinematics with joints (..., 24, 3), rotations (..., 24, 3, 3), or a pose array (..., 75).
    -> (from (..., 24, 3), to (..., 24, 3), radius (24,)) metres
    """
    kin = _kinematics(body, kin)
    a, b, r = body.capsules
    a_w = kin.joints + np.einsum("...jik,jk->...ji", kin.rotations, a)
    b_w = kin.joints + np.einsum("...jik,jk->...ji", kin.rotations, b)
    return a_w, b_w, r.copy()
