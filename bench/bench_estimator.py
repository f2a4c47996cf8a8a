"""Benchmark the causal estimator: speed on a 30 s clip and accuracy on the CMU walking clips.

Speed (`--speed`): the shipped CMU walk played forwards and backwards until it lasts 30 s (900 frames
at 30 fps, continuous), in the office, observed by a sampled camera with the default corruption;
frames per second (detector excluded) and milliseconds per stage, physics on and off.

Accuracy (`--accuracy`): every walking clip of ../shared/data/mocap/cmu, placed in a built-in scene,
3 seeds of camera and noise, init auto, the true body shape given; the embodied estimator (physics)
side by side with the kinematic-only baseline (the same MPG loop without physics). Also how often the
automatic initialisation lands within 0.3 m (mean joint distance) of the truth. The shipped pose
prior is fitted to the non-walk clips and the walks of every subject but 02 (scripts/train_pose_prior.py);
each clip whose subject the configured prior saw (any clip of it, from the prior's `clips`) is estimated
with a prior fitted the same way without any clip of its subject (leave one subject out).

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_estimator.py --speed --accuracy [--seeds 3] [--json PATH]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from embodied_pose.body import joint_positions
from embodied_pose.contact_cue import ContactCueConfig
from embodied_pose.control.controller import ControllerConfig
from embodied_pose.demo import demo_clip_path
from embodied_pose.estimator import EstimatorConfig, estimate_sequence
from embodied_pose.heading_cue import HeadingCueConfig
from embodied_pose.initialisation import InitConfig
from embodied_pose.json_output import write_json
from embodied_pose.metrics import METRIC_UNITS, evaluate, format_table
from embodied_pose.metrics.evaluate import format_metric_value
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.placement import place_in_scene
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.motion.support_terrain import on_support_terrain
from embodied_pose.mpg import MPGConfig
from embodied_pose.observe.synthetic import sample_camera, synthesize
from embodied_pose.policy import PolicyConfig
from embodied_pose.policy.foot_lock import FootLockConfig
from embodied_pose.policy.swing_clearance import SwingClearanceConfig
from embodied_pose.pose_prior import load_pose_prior
from embodied_pose.root_kalman import RootKalmanConfig
from embodied_pose.scene import Scene, builtin_scene

SHARED = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "mocap" / "cmu"
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
from train_pose_prior import WALKS, fit_prior_to, subject  # noqa: E402

# CMU subject 03 walks on uneven terrain: its feet stand at several heights (its scenes get boxes under them)
UNEVEN_TERRAIN = ("03_01", "03_02")
COLUMNS = ("SR", "SR_frames", "A-MPJPE", "MPJPE", "PA-MPJPE", "accel", "accel_err", "ground_pen_freq",
           "ground_pen_mm", "scene_pen_freq", "scene_pen_mm", "limb_overlap_freq", "limb_overlap_mm", "foot_skate_mm",
           "residual_force", "FPS")


def thirty_second_walk() -> Motion:
    """The shipped walk played forwards, backwards, forwards ... until 900 frames (continuous)."""
    walk = retarget_file(demo_clip_path())
    chunks, forward = [], True
    while sum(len(c) for c in chunks) < 900:
        chunks.append(walk.pose if forward else walk.pose[::-1])
        forward = not forward
    return Motion(np.concatenate(chunks)[:900], walk.fps, walk.body, "walk_30s")


def run(motion: Motion, scene: Scene, seed: int, physics: bool, base: EstimatorConfig | None = None,
        ) -> tuple[dict, object]:
    """One synthetic observation + estimate + evaluation. -> (metrics, result)"""
    camera, _ = sample_camera(motion, np.random.default_rng(seed), scene)
    kp = synthesize(motion, camera, scene, seed=seed).keypoints.ep12()
    config = replace(base or EstimatorConfig(), physics=physics)
    res = estimate_sequence(kp, camera, scene, motion.body, fps=motion.fps, config=config)
    m = evaluate(res.joints, motion.joints(), fps=motion.fps, body=motion.body, pred_pose=res.pose, scene_sdf=scene,
                 failed=res.failed, residual_force=res.residual_force if physics else None)
    m["FPS"] = res.fps
    truth0 = joint_positions(motion.body, motion.pose[res.init_frame])
    m["init_error_m"] = float(np.linalg.norm(res.joints[res.init_frame] - truth0, axis=-1).mean())
    return m, res


def speed(base: EstimatorConfig | None = None) -> dict:
    """Frames per second and ms per stage on the 30 s clip, physics on and off."""
    walk = place_in_scene(thirty_second_walk(), builtin_scene("office"))
    out = {}
    for physics in (True, False):
        start = time.perf_counter()
        m, res = run(walk, builtin_scene("office"), 0, physics, base)
        name = "physics" if physics else "kinematic"
        out[name] = {"fps": res.fps, "frames": len(res), "wall_s": time.perf_counter() - start,
                     "ms_per_stage": res.timings_ms, "A-MPJPE": m["A-MPJPE"], "MPJPE": m["MPJPE"]}
        stages = ", ".join(f"{k} {v:.2f}" for k, v in res.timings_ms.items())
        print(f"{name:>10}: {res.fps:6.1f} frames/s over {len(res)} frames; ms per frame: {stages}")
    return out


def _mean(values: list[float]) -> float:
    """Mean of the finite values (NaN where none is: a figure the method does not have)."""
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    return float(finite.mean()) if len(finite) else float("nan")


def accuracy(seeds: int, scenes: tuple[str, ...], base: EstimatorConfig, only: tuple[str, ...] = (),
             terrain: bool = True) -> dict:
    """Mean metrics over the walking clips x seeds (only: clip name prefixes, e.g. "07_"), physics vs
    kinematic baseline. terrain: each clip's scene gets boxes under its raised stances (`on_support_terrain`:
    subject 03 walks on uneven ground); False leaves every floor flat."""
    if not SHARED.is_dir():
        raise SystemExit(f"accuracy needs the shared mocap clips in {SHARED}")
    clips = [c for c in WALKS if (SHARED / f"{c}.bvh").is_file() and (not only or c.startswith(only))]
    rows: dict[str, list[dict]] = {"embodied (physics)": [], "kinematic baseline": []}
    per_clip = []
    jobs = [(c, s) for c in clips for s in range(seeds)]
    motions = {}
    held_out_priors: dict[str, str] = {}  # subject -> npz of a prior that never saw it
    prior_subjects = set()  # the subjects the configured prior was fitted to (any of their clips)
    if base.pose_prior:
        prior = load_pose_prior() if base.pose_prior == "default" else load_pose_prior(base.pose_prior)
        prior_subjects = {subject(c) for c in prior.clips}
    scratch = tempfile.TemporaryDirectory()
    with tqdm(total=len(jobs), unit="run", desc="accuracy") as bar:
        for clip, seed in jobs:
            config = base
            if subject(clip) in prior_subjects:
                # the prior saw this subject move: use one fitted the same way without any of its clips
                if subject(clip) not in held_out_priors:
                    others = sorted({subject(c) for c in clips} - {subject(clip)})
                    path = Path(scratch.name) / f"prior_without_{subject(clip)}.npz"
                    fit_prior_to(others, progress=False, without_subject=subject(clip)).save(path)
                    held_out_priors[subject(clip)] = str(path)
                config = replace(base, pose_prior=held_out_priors[subject(clip)])
            scene_name = scenes[seed % len(scenes)]
            key = (clip, scene_name)
            if key not in motions:
                placed = place_in_scene(retarget_file(SHARED / f"{clip}.bvh"), builtin_scene(scene_name))
                motions[key] = (on_support_terrain(placed, builtin_scene(scene_name)) if terrain
                                else (placed, builtin_scene(scene_name)))
            motion, scene = motions[key]
            for physics, name in ((True, "embodied (physics)"), (False, "kinematic baseline")):
                m, _ = run(motion, scene, seed, physics, config)
                rows[name].append(m)
                per_clip.append({"clip": clip, "seed": seed, "scene": scene.name, "method": name,
                                 **{k: m[k] for k in (*COLUMNS, "init_error_m")}})
            bar.update(1)
    means = {name: {k: _mean([r[k] for r in rs]) for k in rs[0]} for name, rs in rows.items()}
    init_ok = float(np.mean([r["init_error_m"] < 0.3 for r in rows["kinematic baseline"]]))
    print(format_table(means, COLUMNS, transpose=True))
    flat = {name: {k: _mean([r[k] for r, (c, _) in zip(rs, jobs, strict=True) if c not in UNEVEN_TERRAIN])
                   for k in ("SR", "SR_frames", "A-MPJPE", "MPJPE", "PA-MPJPE")} for name, rs in rows.items()}
    n_flat = sum(c not in UNEVEN_TERRAIN for c, _ in jobs)
    for name, m in flat.items():
        print(f"{name}, the {n_flat} runs of the clips on flat ground (all but {', '.join(UNEVEN_TERRAIN)}): "
              + ", ".join(f"{k} {format_metric_value(v, METRIC_UNITS[k])}" for k, v in m.items()))
    print(f"auto-init within 0.3 m of the truth: {init_ok:.0%} of {len(jobs)} runs "
          f"({len(clips)} clips x {seeds} seeds)")
    scratch.cleanup()
    return {"means": means, "means_flat_ground": flat, "init_within_0.3m": init_ok, "runs": per_clip, "clips": clips,
            "seeds": seeds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speed", action="store_true")
    parser.add_argument("--accuracy", action="store_true")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--scenes", default="office,living_room,library", help="comma-separated built-in scenes")
    parser.add_argument("--smoothing", type=float, default=PolicyConfig().smoothing,
                        help="model-based policy smoothing of the MPG increment")
    parser.add_argument("--root-smoothing", type=float, default=PolicyConfig().root_smoothing,
                        help="model-based policy smoothing of the root translation increment")
    parser.add_argument("--root-alpha", type=float, default=PolicyConfig().root_alpha,
                        help="alpha-beta filter on the root target: alpha (0 = off)")
    parser.add_argument("--root-beta", type=float, default=PolicyConfig().root_beta)
    parser.add_argument("--max-force", type=float, default=ControllerConfig().max_force,
                        help="bound of the residual root force (fraction of body weight)")
    parser.add_argument("--max-torque", type=float, default=ControllerConfig().max_torque,
                        help="bound of the residual root torque (fraction of m g h)")
    parser.add_argument("--max-sag", type=float, default=ControllerConfig().joint_max_sag,
                        help="rad a hinge may sag under its gravity load (sets the joint gains)")
    parser.add_argument("--root-rot-omega", type=float, default=ControllerConfig().root_rot_omega,
                        help="rad/s of the residual root-orientation PD")
    parser.add_argument("--no-root-filter", action="store_true", help="switch off the root Kalman filter")
    parser.add_argument("--keypoint-sigma", type=float, default=RootKalmanConfig().keypoint_sigma_px,
                        help="root filter: 2D error of one keypoint (px)")
    parser.add_argument("--acceleration-sigma", type=float, default=RootKalmanConfig().acceleration_sigma,
                        help="root filter: white acceleration per axis (m/s^2)")
    parser.add_argument("--warmup", type=float, default=EstimatorConfig().physics_warmup_s,
                        help="seconds after the start that run kinematically before the simulation starts")
    parser.add_argument("--no-lift-targets", action="store_true", help="leave sunk targets in the floor")
    parser.add_argument("--no-flat-feet", action="store_true", help="leave the unobserved ankles to the MPG")
    parser.add_argument("--no-foot-lock", action="store_true", help="let the targets' stance feet slide")
    parser.add_argument("--no-ray-fusion", action="store_true",
                        help="foot locks stay where the target touched down (no floor points of the ankle rays)")
    parser.add_argument("--still-height", type=float, default=FootLockConfig().still_height,
                        help="m above rest up to which an ankle still in the image is locked (0: contact height)")
    parser.add_argument("--stance-sigma", type=float, default=MPGConfig().stance_sigma,
                        help="MPG stance-ankle anchor (m per px; 0 = off)")
    parser.add_argument("--posture", type=float, default=MPGConfig().posture_weight,
                        help="MPG pull of the observed joints towards the neutral standing pose (per rad^2)")
    parser.add_argument("--upright-sigma", type=float, default=MPGConfig().upright_sigma,
                        help="MPG pelvis-upright prior (rad per px; 0 = off)")
    parser.add_argument("--pose-prior", default=EstimatorConfig().pose_prior,
                        help="'' (none), 'default' (the shipped learned CMU prior) or a prior npz")
    parser.add_argument("--pose-prior-weight", type=float, default=MPGConfig().pose_prior_weight)
    parser.add_argument("--init-with-prior", action="store_true", help="the auto-init refinement uses the prior")
    parser.add_argument("--init-with-arms", action="store_true",
                        help="the auto-init places the neutral body on every keypoint, arms included")
    parser.add_argument("--root-velocity", type=float, default=EstimatorConfig().root_velocity_prediction,
                        help="MPG start moved on by this fraction of the last root-target step")
    parser.add_argument("--no-contact-cue", action="store_true",
                        help="feet stand by their estimated height only, not by their stillness in the image")
    parser.add_argument("--still-speed", type=float, default=ContactCueConfig().still_speed,
                        help="body lengths per second under which an ankle is still in the image")
    parser.add_argument("--no-swing-clearance", action="store_true", help="simulated feet not lifted on their way")
    parser.add_argument("--swing-gain", type=float, default=SwingClearanceConfig().gain)
    parser.add_argument("--swing-max-lift", type=float, default=SwingClearanceConfig().max_lift)
    parser.add_argument("--swing-min-distance", type=float, default=SwingClearanceConfig().min_distance)
    parser.add_argument("--no-heading-cue", action="store_true", help="switch off the travel-direction heading cue")
    parser.add_argument("--orientation", default=EstimatorConfig().root_orientation,
                        help="root-orientation cue: travel, learned (the shipped TCN) or a TCN .npz")
    parser.add_argument("--policy", default=EstimatorConfig().kinematic_policy,
                        help="kinematic policy: model-based, learned or a weights .npz")
    parser.add_argument("--flat-floor", action="store_true",
                        help="no terrain boxes under raised stances (subject 03 then floats over a flat floor)")
    parser.add_argument("--clips", default="", help="comma-separated clip name prefixes to keep (e.g. 07_)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    mpg = MPGConfig(stance_sigma=args.stance_sigma, posture_weight=args.posture, upright_sigma=args.upright_sigma,
                    pose_prior_weight=args.pose_prior_weight)
    base = EstimatorConfig(mpg=mpg, policy=PolicyConfig(smoothing=args.smoothing, root_smoothing=args.root_smoothing,
                                               root_alpha=args.root_alpha, root_beta=args.root_beta),
                           controller=replace(ControllerConfig(), max_force=args.max_force, max_torque=args.max_torque,
                                              joint_max_sag=args.max_sag, root_rot_omega=args.root_rot_omega),
                           root_filter=RootKalmanConfig(enabled=not args.no_root_filter,
                                                        keypoint_sigma_px=args.keypoint_sigma,
                                                        acceleration_sigma=args.acceleration_sigma),
                           physics_warmup_s=args.warmup, lift_targets=not args.no_lift_targets,
                           flat_feet=not args.no_flat_feet,
                           foot_lock=FootLockConfig(enabled=not args.no_foot_lock, ray_fusion=not args.no_ray_fusion,
                                                    still_height=args.still_height),
                           heading_cue=HeadingCueConfig(enabled=not args.no_heading_cue), pose_prior=args.pose_prior,
                           swing_clearance=SwingClearanceConfig(enabled=not args.no_swing_clearance,
                                                                gain=args.swing_gain, max_lift=args.swing_max_lift,
                                                                min_distance=args.swing_min_distance),
                           contact_cue=ContactCueConfig(enabled=not args.no_contact_cue, still_speed=args.still_speed),
                           init_with_prior=args.init_with_prior,
                           init=InitConfig(place_without_arms=not args.init_with_arms),
                           root_velocity_prediction=args.root_velocity, root_orientation=args.orientation,
                           kinematic_policy=args.policy)
    if not (args.speed or args.accuracy):
        args.speed = args.accuracy = True
    figures = {}
    if args.speed:
        figures["speed"] = speed(base)
    if args.accuracy:
        only = tuple(c for c in args.clips.split(",") if c)
        figures["accuracy"] = accuracy(args.seeds, tuple(args.scenes.split(",")), base, only,
                                       terrain=not args.flat_floor)
        figures["accuracy"]["config"] = base.to_dict()
    if args.json:
        write_json(args.json, figures)


if __name__ == "__main__":
    main()
