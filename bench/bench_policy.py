"""Benchmark the kinematic policies on subjects never trained on: learned vs model-based vs kinematic-only.

Episodes: the motion library's validation split (`dataset.sources`: SFU / ACCAD, HDM05 subject mm,
ReActIdle 002 and 011), made exactly as training episodes are (`dataset.episodes`: augmentation, random
rooms, random cameras, the corruption of the 2D keypoints), with their own seed. The estimator gets
what a user has: the person's height alone (anthropometric proportions, not the episode's true body),
the camera, the room, and init auto (the first frames fitted) unless ``--init truth``.

Rows: ``learned`` (the learned policy with physics), ``model-based`` (target = q_t + phi_t with physics),
``kinematic`` (the model-based policy without physics: the kinematic-only baseline), with
``--learned-kinematic`` the learned policy without physics, and with ``--controller C`` both policies driven by
the humanoid controller C (the learned one) in place of the model-based controller. Metrics
(`metrics.evaluate`) are means over episodes weighted by frames (SR: the mean over episodes), FPS the mean over
episodes.

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_policy.py --library out/library --policy learned \\
        [--count 48] [--seed 1000] [--workers 2] [--json bench_policy.json]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from embodied_pose.body.rotations import axis_angle_to_matrix, heading_angle
from embodied_pose.body.skeleton import Body
from embodied_pose.dataset.episode_job import clip_weights
from embodied_pose.dataset.episodes import EpisodeConfig, generate_episodes
from embodied_pose.dataset.library import MotionLibrary
from embodied_pose.estimator import EstimatorConfig, estimate_sequence
from embodied_pose.json_output import write_json
from embodied_pose.metrics import evaluate, format_table
from embodied_pose.parallel import ExecutorConfig, ParallelExecutor, TaskFailure

COLUMNS = ("SR", "A-MPJPE", "MPJPE", "PA-MPJPE", "accel", "accel_err", "foot_skate_mm", "ground_pen_mm",
           "scene_pen_freq", "scene_pen_mm", "residual_force", "heading_err_deg", "FPS")
PER_FRAME = ("A-MPJPE", "MPJPE", "PA-MPJPE", "accel", "accel_err", "foot_skate_mm", "ground_pen_mm",
             "scene_pen_freq", "scene_pen_mm", "residual_force", "heading_err_deg")


def methods(policy: str, learned_kinematic: bool, orientation: str | None,
            warmup: float | None = None, controller: str | None = None) -> dict[str, EstimatorConfig]:
    """Row name -> estimator config (warmup: the physics warm-up seconds of every row, None: the default;
    controller: also the rows 'model-based + controller' and 'learned + controller' with this humanoid controller)."""
    base = EstimatorConfig() if warmup is None else replace(EstimatorConfig(), physics_warmup_s=warmup)
    rows = {"learned": replace(base, kinematic_policy=policy), "model-based": base,
            "kinematic": replace(base, physics=False)}
    if learned_kinematic:
        rows["learned kinematic"] = replace(base, kinematic_policy=policy, physics=False)
    if orientation:
        rows[f"model-based ({orientation})"] = replace(base, root_orientation=orientation)
        rows[f"learned ({orientation})"] = replace(base, kinematic_policy=policy, root_orientation=orientation)
    if controller:
        rows["model-based + controller"] = replace(base, humanoid_controller=controller)
        rows["learned + controller"] = replace(base, kinematic_policy=policy, humanoid_controller=controller)
    return rows


def heading_error_deg(pred_pose: np.ndarray, true_pose: np.ndarray) -> float:
    """Mean absolute heading (pelvis yaw) error in degrees over the frames. poses (T, 75)"""
    ok = np.isfinite(pred_pose).all(axis=1)
    p = heading_angle(axis_angle_to_matrix(pred_pose[ok, 3:6]))
    t = heading_angle(axis_angle_to_matrix(true_pose[ok, 3:6]))
    return float(np.degrees(np.abs(np.angle(np.exp(1j * (p - t))))).mean())


def run_episode(shared: dict, item) -> dict:
    """Worker: every method on one episode. -> {method: metrics}"""
    episode, init_mode = item
    body = Body(float(episode.body_height))  # what a user has: the height
    camera, scene = episode.camera(), episode.scene()
    truth = np.asarray(episode.joints, dtype=float)
    out = {"clip": episode.clip, "index": episode.index, "frames": len(episode)}
    for name, config in shared["methods"].items():
        init = "auto" if init_mode == "auto" else np.asarray(episode.pose[0], dtype=float)
        res = estimate_sequence(np.asarray(episode.keypoints, dtype=float), camera, scene, body, fps=episode.fps,
                                config=config, init=init)
        m = evaluate(res.joints, truth, fps=episode.fps, body=body, pred_pose=res.pose, scene_sdf=scene,
                     failed=res.failed, residual_force=res.residual_force if config.physics else None)
        m["FPS"] = res.fps
        m["heading_err_deg"] = heading_error_deg(res.pose, np.asarray(episode.pose, dtype=float))
        out[name] = {k: float(v) for k, v in m.items() if isinstance(v, (int, float, np.floating))}
    return out


def aggregate(results: list[dict], names: list[str]) -> dict[str, dict[str, float]]:
    """Means over episodes (frame-weighted for the per-frame metrics)."""
    table = {}
    for name in names:
        rows = [r[name] for r in results]
        frames = np.array([r.get("frames", 1.0) for r in rows], dtype=float)
        agg = {}
        for key in COLUMNS:
            values = np.array([r.get(key, np.nan) for r in rows], dtype=float)
            ok = np.isfinite(values)
            if not ok.any():
                agg[key] = float("nan")
            elif key in PER_FRAME:
                agg[key] = float(np.sum(values[ok] * frames[ok]) / np.sum(frames[ok]))
            else:
                agg[key] = float(values[ok].mean())
        table[name] = agg
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--library", required=True, type=Path)
    parser.add_argument("--policy", default="learned", help="'learned' or a weights .npz")
    parser.add_argument("--split", default="validation", choices=("validation", "test", "train"),
                        help="train: new episodes of the train clips (for choosing between runs, not for reporting)")
    parser.add_argument("--count", type=int, default=48)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--init", default="auto", choices=("auto", "truth"))
    parser.add_argument("--learned-kinematic", action="store_true")
    parser.add_argument("--orientation", default=None, help="also rows with this root-orientation cue in place of "
                        "the default ('travel', 'learned' or a TCN weights .npz), named 'model-based (CUE)' etc.")
    parser.add_argument("--controller", default=None, help="also rows with this humanoid controller ('learned' or a "
                        "weights .npz): 'model-based + controller', 'learned + controller'")
    parser.add_argument("--methods", default=None, help="comma-separated rows to run (default: all)")
    parser.add_argument("--warmup", type=float, default=None,
                        help="seconds run kinematically after the start (EstimatorConfig.physics_warmup_s)")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()

    library = MotionLibrary(args.library)
    entries = library.clips(args.split)
    clips = [(e["id"], library.load(e)) for e in entries]
    config = replace(EpisodeConfig(), frames=args.frames)
    episodes = list(generate_episodes(clips, args.count, args.seed, config, library.bodies("train"),
                                      weights=clip_weights(entries, "category")))
    rows = methods(args.policy, args.learned_kinematic, args.orientation, args.warmup, args.controller)
    if args.methods:
        rows = {k: v for k, v in rows.items() if k in args.methods.split(",")}
    t0 = time.perf_counter()
    results, skipped = [], []
    with ParallelExecutor(ExecutorConfig(workers=args.workers)) as ex, \
            tqdm(total=len(episodes), unit="episode", desc=f"bench policy ({args.split})") as bar:
        for i, r in ex.map_unordered(run_episode, [(e, args.init) for e in episodes], shared={"methods": rows}):
            bar.update(1)
            if isinstance(r, TaskFailure):
                skipped.append({"episode": episodes[i].index, "clip": episodes[i].clip, "reason": r.line()})
                print(f"episode {episodes[i].index} ({episodes[i].clip}) skipped: {r.line()}")
                continue
            results.append(r)
    table = aggregate(results, list(rows))
    print(f"{len(results)} {args.split} episodes ({sum(r['frames'] for r in results)} frames, height-only bodies, "
          f"init {args.init}) in {time.perf_counter() - t0:.0f} s")
    print(format_table(table, COLUMNS))
    if "learned" in table and "model-based" in table:
        lm, mb = table["learned"], table["model-based"]
        for key in ("MPJPE", "PA-MPJPE", "A-MPJPE"):
            print(f"learned vs model-based {key}: {100.0 * (lm[key] / mb[key] - 1.0):+.1f} %")
    if args.json:
        write_json(args.json, {"table": table, "episodes": results, "skipped": skipped,
                               "args": json.loads(json.dumps(vars(args), default=str))})


if __name__ == "__main__":
    main()
