"""Benchmark the 16^3 occupancy grid (budget: <= 1 ms per call on one CPU core).

For each built-in scene, and for two random 20-primitive scenes, time ``occupancy_grid`` over
1000 calls at pelvis poses cycling through 1000 precomputed (center, heading) pairs, and print
the mean per call in milliseconds:

* built-in scenes: pelvis anywhere within 3 m of the origin at 0.9 m height, any heading;
* ``random20_spread``: 20 random primitives (5 of each type) within 3 m of the origin, same poses;
* ``random20_dense``: 20 random primitives all within reach of the grid (worst case: nothing can
  be skipped), pelvis at the origin.

Also times ``scene_sdf`` on 4096 random points (float64 and float32) for the dense scene.

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_occupancy.py [--calls 1000] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from embodied_pose.scene import (
    BUILTIN_SCENES,
    Box,
    Capsule,
    Cylinder,
    Primitive,
    Scene,
    Sphere,
    builtin_scene,
    compile_scene,
    occupancy_grid,
    scene_sdf,
)


def random_scene(rng: np.random.Generator, radius: float, n: int = 20) -> Scene:
    """``n`` random primitives (cycling box, cylinder, sphere, capsule) with centres within ``radius``."""
    prims: list[Primitive] = []
    for i in range(n):
        r, ang = radius * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
        c = (r * math.cos(ang), r * math.sin(ang), rng.uniform(0.1, 1.5))
        kind = i % 4
        if kind == 0:
            prims.append(Box(c, tuple(rng.uniform(0.05, 0.4, 3)), yaw=float(rng.uniform(-math.pi, math.pi))))
        elif kind == 1:
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            prims.append(Cylinder(c, float(rng.uniform(0.05, 0.3)), float(rng.uniform(0.05, 0.4)), quat=tuple(q)))
        elif kind == 2:
            prims.append(Sphere(c, float(rng.uniform(0.05, 0.3))))
        else:
            b = np.add(c, rng.uniform(-0.5, 0.5, 3))
            prims.append(Capsule(c, tuple(b), float(rng.uniform(0.03, 0.15))))
    return Scene(tuple(prims), name=f"random{n}")


def time_occupancy(scene: Scene, centers: np.ndarray, headings: np.ndarray, calls: int) -> float:
    """Mean milliseconds per ``occupancy_grid`` call."""
    compiled = compile_scene(scene)
    for k in range(20):  # warm-up
        occupancy_grid(compiled, centers[k % len(centers)], float(headings[k % len(headings)]))
    start = time.perf_counter()
    for k in range(calls):
        occupancy_grid(compiled, centers[k % len(centers)], float(headings[k % len(headings)]))
    return (time.perf_counter() - start) / calls * 1e3


def time_sdf(scene: Scene, points: np.ndarray, calls: int) -> float:
    """Mean milliseconds per ``scene_sdf`` call on ``points`` (N, 3)."""
    compiled = compile_scene(scene)
    scene_sdf(compiled, points)
    start = time.perf_counter()
    for _ in range(calls):
        scene_sdf(compiled, points)
    return (time.perf_counter() - start) / calls * 1e3


def main() -> None:
    """Run the benchmark and print (optionally write) the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=1000, help="calls per scene (default 1000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="write the figures to this JSON file")
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    n_poses = 1000
    r = 3.0 * np.sqrt(rng.uniform(size=n_poses))
    ang = rng.uniform(0.0, 2.0 * math.pi, n_poses)
    centers = np.stack([r * np.cos(ang), r * np.sin(ang), np.full(n_poses, 0.9)], axis=1)
    headings = rng.uniform(-math.pi, math.pi, n_poses)

    results: dict[str, dict[str, float]] = {}
    for name in BUILTIN_SCENES:
        scene = builtin_scene(name)
        results[name] = {"primitives": len(scene), "occupancy_ms": time_occupancy(scene, centers, headings, args.calls)}
    spread = random_scene(rng, radius=3.0)
    results["random20_spread"] = {
        "primitives": len(spread),
        "occupancy_ms": time_occupancy(spread, centers, headings, args.calls),
    }
    dense = random_scene(rng, radius=0.6)
    origin = np.array([[0.0, 0.0, 0.9]])
    results["random20_dense"] = {
        "primitives": len(dense),
        "occupancy_ms": time_occupancy(dense, origin, headings, args.calls),
    }
    points = rng.uniform(-0.9, 0.9, (4096, 3)) + origin
    results["random20_dense"]["sdf_4096_f64_ms"] = time_sdf(dense, points, args.calls)
    results["random20_dense"]["sdf_4096_f32_ms"] = time_sdf(dense, points.astype(np.float32), args.calls)

    print(f"occupancy_grid 16^3, mean over {args.calls} calls")
    for name, row in results.items():
        extra = "".join(f"  {k}={v:.3f}" for k, v in row.items() if k.startswith("sdf"))
        print(f"  {name:16s} {int(row['primitives']):3d} primitives  {row['occupancy_ms']:.3f} ms{extra}")
    if args.json is not None:
        args.json.write_text(json.dumps({"calls": args.calls, "results": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()
