"""Benchmark the humanoid controllers on clean motion capture never trained on: learned vs model-based.

Clips: the motion library's validation split (SFU / ACCAD runs and walks, HDM05 subject mm, ReActIdle 002 and
011), each on its own fitted body in the empty scene. Each controller follows the clip frame by frame from its
second frame (the simulation starts at the clip's pose with its velocity); a frame whose simulated joints are
on average more than 0.3 m from the clip's is a balance failure: the simulation restarts at the clip's pose.

Figures per controller: ``SR`` (share of clips followed to the end without a failure: the imitation success
rate), ``failures_per_min``, ``joint_error_mm`` (mean distance of the 24 joints to the clip's, over the frames,
failures excluded), ``residual_force`` (root residual force, fraction of m g, mean over frames),
``residual_torque_nm``, ``ms_per_frame`` (controller + physics). Also per motion category.

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_imitation.py --library out/library --controller learned \\
        [--split validation] [--max-frames 900] [--workers 2] [--json bench_imitation.json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from embodied_pose.body.kinematics import joint_positions  # noqa: E402
from embodied_pose.control.learned import make_controller  # noqa: E402
from embodied_pose.control.simulation import Simulation, SimulationError  # noqa: E402
from embodied_pose.dataset.library import MotionLibrary  # noqa: E402
from embodied_pose.json_output import write_json  # noqa: E402
from embodied_pose.metrics import format_table  # noqa: E402
from embodied_pose.parallel import ExecutorConfig, ParallelExecutor, TaskFailure  # noqa: E402
from embodied_pose.scene import builtin_scene  # noqa: E402

COLUMNS = ("SR", "failures_per_min", "joint_error_mm", "residual_force", "residual_torque_nm", "ms_per_frame")
FAIL_DISTANCE = 0.3


def imitate(controller_name: str, pose: np.ndarray, body, fps: float) -> dict:
    """Follow pose (T, 75) with one controller. -> per-clip figures"""
    sim = Simulation(body, builtin_scene("empty"), fps=fps)
    controller = make_controller(controller_name)
    truth = joint_positions(body, pose)
    sim.reset(pose[1], previous_pose=pose[0])
    controller.reset()
    errors, forces, torques, failures = [], [], [], 0
    seconds = 0.0
    for t in range(2, len(pose)):
        t0 = time.perf_counter()
        try:
            info = controller.act(sim, pose[t], body)
            force, torque = info.residual_force, info.residual_torque
        except SimulationError:
            force = torque = float("nan")
        seconds += time.perf_counter() - t0
        distance = float(np.mean(np.linalg.norm(sim.joints() - truth[t], axis=-1))) if np.isfinite(force) else np.inf
        if distance > FAIL_DISTANCE:
            failures += 1
            sim.reset(pose[t], previous_pose=pose[t - 1])
            controller.reset()
            continue
        errors.append(distance)
        forces.append(force)
        torques.append(torque)
    frames = len(pose) - 2
    return {"frames": frames, "failures": failures, "success": float(failures == 0),
            "joint_error_mm": 1e3 * float(np.mean(errors)) if errors else float("nan"),
            "residual_force": float(np.mean(forces)) if forces else float("nan"),
            "residual_torque_nm": float(np.mean(torques)) if torques else float("nan"),
            "ms_per_frame": 1e3 * seconds / max(frames, 1)}


def run_clip(shared: dict, item: dict) -> dict:
    """Worker: every controller on one clip."""
    library = MotionLibrary(shared["library"])
    motion = library.load(item)
    pose = motion.pose[: shared["max_frames"] + 2]
    out = {"clip": item["id"], "category": item["category"], "frames": len(pose) - 2, "fps": motion.fps}
    for name, controller in shared["controllers"].items():
        out[name] = imitate(controller, pose, motion.body, motion.fps)
    return out


def aggregate(results: list[dict], name: str) -> dict[str, float]:
    """Means over clips (SR), per minute (failures) and over frames (the rest)."""
    rows = [r[name] for r in results]
    frames = np.array([r["frames"] for r in rows], dtype=float)
    minutes = float(sum(r["frames"] / res["fps"] for r, res in zip(rows, results, strict=True))) / 60.0
    out = {"SR": float(np.mean([r["success"] for r in rows])),
           "failures_per_min": float(sum(r["failures"] for r in rows)) / max(minutes, 1e-9)}
    for key in ("joint_error_mm", "residual_force", "residual_torque_nm", "ms_per_frame"):
        v = np.array([r[key] for r in rows], dtype=float)
        ok = np.isfinite(v)
        out[key] = float(np.sum(v[ok] * frames[ok]) / np.sum(frames[ok])) if ok.any() else float("nan")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--library", required=True, type=Path)
    parser.add_argument("--controller", default="learned",
                        help="'learned' or a weights .npz, compared with model-based ('model-based': that row alone)")
    parser.add_argument("--split", default="validation", choices=("validation", "test", "train"))
    parser.add_argument("--max-frames", type=int, default=900, help="frames followed per clip at most")
    parser.add_argument("--limit", type=int, default=None, help="only the first N clips (a quick look)")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()

    library = MotionLibrary(args.library)
    entries = [e for e in library.clips(args.split) if int(e["frames"]) >= 3][: args.limit]
    controllers = {"model-based": "model-based"}
    if args.controller != "model-based":
        controllers["learned"] = args.controller
    shared = {"library": str(args.library), "controllers": controllers, "max_frames": args.max_frames}
    results, skipped = [], []
    t0 = time.perf_counter()
    with ParallelExecutor(ExecutorConfig(workers=args.workers)) as ex, \
            tqdm(total=len(entries), unit="clip", desc=f"bench imitation ({args.split})") as bar:
        for i, r in ex.map_unordered(run_clip, entries, shared=shared):
            bar.update(1)
            if isinstance(r, TaskFailure):
                skipped.append({"clip": entries[i]["id"], "reason": r.line()})
                print(f"clip {entries[i]['id']} skipped: {r.line()}")
                continue
            results.append(r)
    table = {name: aggregate(results, name) for name in controllers}
    print(f"{len(results)} {args.split} clips ({sum(r['frames'] for r in results)} frames, own bodies) in "
          f"{time.perf_counter() - t0:.0f} s; controller {args.controller}")
    print(format_table(table, COLUMNS))
    by_category = {}
    for category in sorted({r["category"] for r in results}):
        subset = [r for r in results if r["category"] == category]
        by_category[category] = {name: aggregate(subset, name) for name in controllers}
        row = {f"{name} ({category}, {len(subset)})": v for name, v in by_category[category].items()}
        print(format_table(row, COLUMNS))
    if args.json:
        write_json(args.json, {"table": table, "by_category": by_category, "clips": results, "skipped": skipped,
                               "args": json.loads(json.dumps(vars(args), default=str))})


if __name__ == "__main__":
    main()
