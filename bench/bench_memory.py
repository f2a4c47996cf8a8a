"""Peak memory and time of the metrics (eval, run's plausibility figures) and of the estimator.

Every case runs in its own subprocess, so each peak is its own. The figure is the process's peak resident set
size (VmHWM, reset after the setup where the kernel allows it, so the setup's own peak does not count; "extra"
is that peak minus the resident size just before the measured call).

Cases (``--cases``, default all but the slow ones marked *):

- ``eval-T-pN``: `evaluate` (what ``embodied-pose eval`` runs) of the shipped walk tiled to T frames against
  itself, in a room of N random boxes, cylinders and spheres (seed 0) spread over 6 m x 6 m x 2 m around it;
- ``run-T-pN``: `plausibility_series` and `plausibility_metrics` (what ``run`` computes), same inputs;
- ``estimate-T``: `estimate_sequence` on T frames of synthetic keypoints of the walk (played forward and
  backward so the stream is continuous) in the office, with a given initial pose.

Usage::

    python bench/bench_memory.py [--cases eval-86-p10,run-18000-p10] [--json out/bench_memory.json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

#: the default cases, in table order
DEFAULT_CASES = (
    "eval-86-p10", "eval-86-p1000", "eval-86-p10000", "eval-18000-p10", "eval-18000-p1000",
    "run-86-p10", "run-86-p1000", "run-86-p10000", "run-18000-p10", "run-18000-p1000",
    "estimate-1800", "estimate-5400",
)
#: slow cases, only on request
SLOW_CASES = ("eval-18000-p10000", "run-18000-p10000", "estimate-18000")

#: the child's address-space limit (bytes), so a case that would need more fails with MemoryError instead of
#: swapping the machine to a halt
ADDRESS_SPACE_LIMIT = 16 * 1024**3


def random_scene(n: int, seed: int = 0):
    """n random boxes, cylinders and spheres (a third each), 5-25 cm in size, over x, y in [-3, 3] m and
    z in [0, 2] m (the walk runs along y from -1.8 to 1.8 m at x = 0). -> Scene"""
    from embodied_pose.scene.primitives import Box, Cylinder, Scene, Sphere

    rng = np.random.default_rng(seed)
    prims = []
    for i in range(n):
        c = (float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)), float(rng.uniform(0, 2)))
        kind = i % 3
        if kind == 0:
            prims.append(Box(center=c, half_size=tuple(float(v) for v in rng.uniform(0.05, 0.25, 3)),
                             yaw=float(rng.uniform(-np.pi, np.pi))))
        elif kind == 1:
            prims.append(Cylinder(center=c, radius=float(rng.uniform(0.05, 0.25)),
                                  half_height=float(rng.uniform(0.05, 0.25))))
        else:
            prims.append(Sphere(center=c, radius=float(rng.uniform(0.05, 0.25))))
    return Scene(tuple(prims), name=f"random{n}")


def _rss_mb() -> float:
    """Current resident set size, MB."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def _reset_peak() -> bool:
    """Reset the kernel's peak RSS (VmHWM) of this process; False where not allowed."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _peak_mb() -> float:
    """Peak resident set size (VmHWM, else ru_maxrss), MB."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024 / 1e6
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6


def _estimate_inputs(frames: int):
    """(keypoints (T, 12, 3), camera, scene, body, fps, init pose) for `frames` frames of the walk played
    forward and backward."""
    from embodied_pose.demo import demo_clip_path
    from embodied_pose.motion.motion import Motion
    from embodied_pose.motion.placement import place_in_scene
    from embodied_pose.motion.retarget import retarget_file
    from embodied_pose.observe.synthetic import sample_camera, synthesize
    from embodied_pose.scene import builtin_scene

    scene = builtin_scene("office")
    motion = place_in_scene(retarget_file(demo_clip_path(), progress=False), scene)
    there_and_back = np.concatenate([motion.pose, motion.pose[::-1]])
    reps = -(-frames // len(there_and_back))
    pose = np.tile(there_and_back, (reps, 1))[:frames]
    long = Motion(pose, motion.fps, motion.body, "walk, forward and back")
    camera, _ = sample_camera(long, np.random.default_rng(2), scene)
    kp = synthesize(long, camera, scene, seed=2).keypoints.ep12()
    return kp, camera, scene, motion.body, motion.fps, pose[0]


def run_case(name: str, trace: bool = False) -> dict:
    """Set one case up, measure it in this process (trace: also the peak of the Python and numpy allocations
    the call makes, by tracemalloc, which slows it). -> {case, peak_mb, extra_mb, seconds, ...}"""
    kind, *rest = name.split("-")
    frames = int(rest[0])
    if kind == "estimate":
        from embodied_pose.estimator import estimate_sequence

        kp, camera, scene, body, fps, init = _estimate_inputs(frames)

        def call():
            return estimate_sequence(kp, camera, scene, body, fps=fps, init=init)
    else:
        from bench_export import long_result

        from embodied_pose.metrics import evaluate
        from embodied_pose.metrics.plausibility import plausibility_metrics, plausibility_series

        n_prims = int(rest[1].removeprefix("p"))
        result, _, _ = long_result(frames)
        scene = random_scene(n_prims)
        if kind == "eval":
            def call():
                return evaluate(result.joints, result.joints.copy(), fps=result.fps_input, body=result.body,
                                pred_pose=result.pose, scene_sdf=scene, failed=result.failed)
        elif kind == "run":
            def call():
                series = plausibility_series(result, scene)
                return plausibility_metrics(result, scene, series=series)
        else:
            raise SystemExit(f"unknown case {name!r}")
    before = _rss_mb()
    reset = _reset_peak()
    if trace:
        tracemalloc.start()
    t0 = time.perf_counter()
    error = None
    try:
        out = call()
    except MemoryError as exc:
        out, error = None, f"MemoryError: {exc}"
    seconds = time.perf_counter() - t0
    peak = _peak_mb()
    row = {"case": name, "peak_mb": peak, "extra_mb": peak - before, "seconds": seconds, "peak_reset": reset,
           "error": error}
    if trace:
        row["traced_kept_mb"], row["traced_peak_mb"] = (v / 1e6 for v in tracemalloc.get_traced_memory())
        tracemalloc.stop()
    if out is not None and kind != "estimate":
        row["scene_pen_mm"] = float(out["scene_pen_mm"])
        row["ground_pen_mm"] = float(out["ground_pen_mm"])
    if out is not None and kind == "estimate":
        row["frames_per_s"] = frames / seconds
    return row


def _child(name: str, timeout: float, trace: bool = False) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE_LIMIT, ADDRESS_SPACE_LIMIT))

    try:
        proc = subprocess.run([sys.executable, __file__, "--child", name] + (["--trace"] if trace else []),
                              capture_output=True, text=True, env=env, timeout=timeout, preexec_fn=limit)
    except subprocess.TimeoutExpired:
        return {"case": name, "peak_mb": float("nan"), "extra_mb": float("nan"), "seconds": float("nan"),
                "error": f"timed out after {timeout:.0f} s"}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {"case": name, "peak_mb": float("nan"), "extra_mb": float("nan"), "seconds": float("nan"),
                "error": f"exit {proc.returncode}: {tail}"}
    return json.loads(lines[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", help="comma-separated case names (default: " + ",".join(DEFAULT_CASES) + ")")
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds per case")
    parser.add_argument("--trace", action="store_true",
                        help="also trace the call's allocations (tracemalloc: exact, but slower)")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(run_case(args.child, args.trace)))
        return
    cases = args.cases.split(",") if args.cases else list(DEFAULT_CASES)
    rows = []
    traced = " traced MB" if args.trace else ""
    print(f"{'case':<20} {'peak MB':>9} {'extra MB':>9}{traced} {'seconds':>8}  note", flush=True)
    for name in cases:
        row = _child(name, args.timeout, args.trace)
        rows.append(row)
        note = row.get("error") or ""
        if "frames_per_s" in row:
            note = f"{row['frames_per_s']:.0f} frames/s"
        if "traced_peak_mb" in row:
            note += f" (traced peak, {row['traced_kept_mb']:.0f} MB kept after the call)"
        cell = f" {row.get('traced_peak_mb', float('nan')):10.1f}" if args.trace else ""
        print(f"{name:<20} {row['peak_mb']:9.0f} {row['extra_mb']:9.0f}{cell} {row['seconds']:8.2f}  {note}",
              flush=True)
    est = {int(r["case"].split("-")[1]): r for r in rows if r["case"].startswith("estimate") and not r.get("error")}
    if len(est) >= 2:
        (t0, r0), (t1, r1) = sorted(est.items())[0], sorted(est.items())[-1]
        key = "traced_peak_mb" if args.trace else "peak_mb"
        per_frame_kb = (r1[key] - r0[key]) / (t1 - t0) * 1e3
        print(f"estimate: {per_frame_kb:.1f} kB of {'traced ' if args.trace else ''}peak memory per frame "
              f"({t0} -> {t1} frames)")
    if args.json:
        from embodied_pose.json_output import write_json

        write_json(args.json, {"cases": rows})


if __name__ == "__main__":
    main()
