"""Benchmark `--camera auto` (embodied_pose.camera_auto): camera height, pitch, roll and focal recovered from
synthetic walking keypoints.

Sequences: the CMU walk shipped in the package and the walking clips of ../shared/data/mocap/cmu (the list of
bench/bench_estimator.py, skipped when absent), each retargeted and placed in the office as the demo does,
plus long walks (`--long`): the subject-07 clips chained into one ~30-60 s walk that turns back towards
the room's centre after each clip (empty room). Subject 03's two clips walk over uneven terrain (their
ankles are ~0.15 H above the floor on average), which breaks the flat-floor assumption: they are reported
apart.

Cameras: `observe.synthetic.sample_camera` (distance 2-8 m, field of view 40-90 deg, looking at the
trajectory's centre) at the default heights 0.5-2.5 m ("default") and at 2.5-4 m ("high", surveillance-like),
each turned about its optical axis by a random roll in +-10 deg; 2D keypoints from `synthesize` with the
default corruption (confidence-dependent pixel noise, dropout, bursts, occlusion by the furniture).

Cases: "focal": the true focal is given; "fov prior": nothing is given (60 deg prior, focal fitted, the
default); "prior fixed": the 60 deg prior without fitting the focal (whether fitting it helps);
"height 1.75": the focal given but the person's height assumed to be 1.75 m instead of the true stature.
The person's height passed is the stature of the retargeted body (`body_stature`).

Printed: median and 90th percentile of |camera height error| (m), |pitch error| (deg), |roll error| (deg),
|focal error| (%) where fitted, the share of runs whose height error lies within 2 std of the reported
uncertainty, refusals, and the run time per estimate.

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_camera_auto.py [--seeds 3] [--long] [--json PATH]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from embodied_pose.body.rotations import elementary_rotation
from embodied_pose.camera import Camera
from embodied_pose.camera_auto import AutoCameraConfig, AutoCameraError, camera_attitude, estimate_camera
from embodied_pose.demo import demo_clip_path
from embodied_pose.json_output import write_json
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.placement import move_motion, place_in_scene
from embodied_pose.motion.retarget import body_stature, retarget_file
from embodied_pose.observe.keypoint_file import KeypointSequence
from embodied_pose.observe.synthetic import CameraSampling, sample_camera, synthesize
from embodied_pose.scene import builtin_scene

SHARED = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "mocap" / "cmu"
WALKS = ("02_01", "05_01", "02_02", "03_01", "03_02", "06_01") + tuple(f"07_{i:02d}" for i in range(1, 13))
UNEVEN = ("03_01", "03_02")  # CMU subject 3: walking over uneven terrain
SAMPLINGS = {"default": CameraSampling(), "high": CameraSampling(height=(2.5, 4.0))}
CASES = ("focal", "fov prior", "prior fixed", "height 1.75")
MAX_ROLL_DEG = 10.0


def rolled(camera: Camera, roll_deg: float) -> Camera:
    """The camera turned about its optical axis by roll_deg (positive: clockwise seen from behind it)."""
    Rz = elementary_rotation("z", -math.radians(roll_deg))
    return Camera(K=camera.K, R=Rz @ camera.R, t=Rz @ camera.t, width=camera.width, height=camera.height)


def chained_walk(clips: list[Motion], rng: np.random.Generator) -> Motion:
    """The clips one after the other as one walk: each starts where the previous ended and heads back towards
    the origin (+-30 deg). The first clip's body is used throughout (same subject)."""
    poses, pos = [], np.zeros(2)
    for clip in clips:
        p = clip.pose
        dx, dy = p[-1, :2] - p[0, :2]
        heading = math.atan2(dy, dx)
        home = math.atan2(-pos[1], -pos[0]) if np.linalg.norm(pos) > 0.5 else rng.uniform(-np.pi, np.pi)
        yaw = home + rng.uniform(-np.pi / 6, np.pi / 6) - heading
        moved = move_motion(clip, yaw, np.zeros(2))
        moved = move_motion(moved, 0.0, pos - moved.pose[0, :2])
        poses.append(moved.pose)
        pos = moved.pose[-1, :2]
    return Motion(np.concatenate(poses), clips[0].fps, clips[0].body, "chained_walk")


def one_run(stature: float, camera: Camera, kp: KeypointSequence, case: str) -> dict:
    """Estimate the camera for one case. -> errors, reported std, time (or the refusal)"""
    truth = camera_attitude(camera)
    kwargs: dict = {}
    height = stature
    config = AutoCameraConfig()
    if case in ("focal", "height 1.75"):
        kwargs["focal_px"] = float(camera.K[0, 0])
    if case == "prior fixed":
        config = replace(config, estimate_focal=False)
    if case == "height 1.75":
        height = 1.75
    start = time.perf_counter()
    try:
        est = estimate_camera(kp, height, config=config, **kwargs)
    except AutoCameraError as exc:
        return {"refused": str(exc), "seconds": time.perf_counter() - start}
    seconds = time.perf_counter() - start
    return {
        "height_err": est.camera_height - truth["camera_height"], "pitch_err": est.pitch_deg - truth["pitch_deg"],
        "roll_err": est.roll_deg - truth["roll_deg"],
        "focal_err_pct": 100.0 * (est.focal_px / camera.K[0, 0] - 1.0) if case in ("fov prior", "prior fixed")
        else float("nan"),
        "height_std": est.std["camera_height"], "pitch_std": est.std["pitch_deg"], "seconds": seconds,
        "frames_used": est.frames_used, "residual_px": est.residual_px, "truth": truth,
        "fov_deg": math.degrees(camera.fov_x), "gait_offsets": est.gait_offsets,
    }


def summarise(runs: list[dict]) -> dict:
    """Median / 90th percentile of the absolute errors over the runs that were not refused."""
    ok = [r for r in runs if "refused" not in r]
    out: dict = {"runs": len(runs), "refused": len(runs) - len(ok)}
    if not ok:
        return out
    for key, name in (("height_err", "height_m"), ("pitch_err", "pitch_deg"), ("roll_err", "roll_deg"),
                      ("focal_err_pct", "focal_pct")):
        v = np.abs([r[key] for r in ok])
        if np.all(np.isnan(v)):
            continue
        out[f"{name}_median"] = float(np.nanmedian(v))
        out[f"{name}_p90"] = float(np.nanpercentile(v, 90))
    out["height_within_2std"] = float(np.mean([abs(r["height_err"]) <= 2 * r["height_std"] for r in ok]))
    out["seconds_median"] = float(np.median([r["seconds"] for r in ok]))
    out["seconds_max"] = float(np.max([r["seconds"] for r in ok]))
    out["frames_median"] = float(np.median([r["frames_used"] for r in ok]))
    return out


def print_table(title: str, table: dict[str, dict]) -> None:
    print(f"\n{title}")
    print(f"{'':28s} {'runs':>5s} {'refused':>7s} | {'height m':>13s} | {'pitch deg':>11s} | {'roll deg':>11s} | "
          f"{'focal %':>11s} | {'h in 2std':>9s} | {'s/run':>5s}")
    print(f"{'':28s} {'':5s} {'':7s} | {'med':>6s} {'p90':>6s} | {'med':>5s} {'p90':>5s} | {'med':>5s} {'p90':>5s} | "
          f"{'med':>5s} {'p90':>5s} |")
    for name, s in table.items():
        def cell(key: str, fmt: str, s: dict = s) -> str:
            return format(s[key], fmt) if key in s else "-".rjust(len(format(0.0, fmt)))
        print(f"{name:28s} {s['runs']:5d} {s['refused']:7d} | {cell('height_m_median', '6.3f')} "
              f"{cell('height_m_p90', '6.3f')} | {cell('pitch_deg_median', '5.2f')} {cell('pitch_deg_p90', '5.2f')} | "
              f"{cell('roll_deg_median', '5.2f')} {cell('roll_deg_p90', '5.2f')} | {cell('focal_pct_median', '5.1f')} "
              f"{cell('focal_pct_p90', '5.1f')} | {cell('height_within_2std', '9.0%')} | "
              f"{cell('seconds_median', '5.2f')}")


def clip_paths() -> list[tuple[str, Path]]:
    """The shipped walk (CMU 02_01), then the other shared walking clips that exist."""
    out = [("02_01 (shipped)", demo_clip_path())]
    if SHARED.is_dir():
        out += [(c, SHARED / f"{c}.bvh") for c in WALKS if c != "02_01" and (SHARED / f"{c}.bvh").is_file()]
    else:
        print(f"(no shared clips in {SHARED}: only the shipped walk)")
    return out


def clips_benchmark(seeds: int) -> dict:
    scene = builtin_scene("office")
    clips = clip_paths()
    runs: list[dict] = []
    with tqdm(total=len(clips) * seeds * len(SAMPLINGS), unit="seq", desc="clips") as bar:
        for ci, (name, path) in enumerate(clips):
            motion = place_in_scene(retarget_file(path), scene)
            stature = body_stature(motion.body)
            for si, (sampling_name, sampling) in enumerate(SAMPLINGS.items()):
                for seed in range(seeds):
                    rng = np.random.default_rng([seed, ci, si])
                    camera, _ = sample_camera(motion, rng, scene, sampling)
                    camera = rolled(camera, rng.uniform(-MAX_ROLL_DEG, MAX_ROLL_DEG))
                    kp = synthesize(motion, camera, scene, seed=seed).keypoints
                    for case in CASES:
                        r = one_run(stature, camera, kp, case)
                        runs.append({"clip": name, "seed": seed, "sampling": sampling_name, "case": case,
                                     "frames": len(motion), "stature": stature, **r})
                    bar.update(1)
    table = {}
    for sampling_name in SAMPLINGS:
        for case in CASES:
            sel = [r for r in runs if r["sampling"] == sampling_name and r["case"] == case]
            flat = [r for r in sel if r["clip"] not in UNEVEN]
            table[f"{sampling_name} / {case}"] = summarise(flat)
    for case in ("focal", "fov prior"):
        uneven = [r for r in runs if r["clip"] in UNEVEN and r["case"] == case]
        if uneven:
            table[f"uneven terrain / {case}"] = summarise(uneven)
    print_table(f"clips: {len(clips)} sequences x {seeds} seeds x cameras {list(SAMPLINGS)} (flat-floor clips; "
                "subject 03 apart)", table)
    return {"summary": table, "runs": runs, "clips": [c for c, _ in clips], "seeds": seeds}


def long_benchmark(seeds: int) -> dict:
    if not SHARED.is_dir():
        print(f"(no shared clips in {SHARED}: no long walks)")
        return {}
    paths = [SHARED / f"07_{i:02d}.bvh" for i in range(1, 13) if (SHARED / f"07_{i:02d}.bvh").is_file()]
    if not paths:
        return {}
    clips = [retarget_file(p) for p in paths]
    stature = body_stature(clips[0].body)
    scene = builtin_scene("empty")
    runs: list[dict] = []
    with tqdm(total=seeds * len(SAMPLINGS), unit="seq", desc="long walks") as bar:
        for si, (sampling_name, sampling) in enumerate(SAMPLINGS.items()):
            for seed in range(seeds):
                rng = np.random.default_rng([seed, 100, si])
                order = rng.permutation(len(clips))
                motion = chained_walk([clips[i] for i in order], rng)
                camera, in_view = sample_camera(motion, rng, scene, sampling)
                camera = rolled(camera, rng.uniform(-MAX_ROLL_DEG, MAX_ROLL_DEG))
                kp = synthesize(motion, camera, scene, seed=seed).keypoints
                for case in ("focal", "fov prior"):
                    r = one_run(stature, camera, kp, case)
                    runs.append({"seed": seed, "sampling": sampling_name, "case": case, "frames": len(motion),
                                 "seconds_of_video": len(motion) / motion.fps, "in_view": in_view, **r})
                bar.update(1)
    table = {f"{s} / {c}": summarise([r for r in runs if r["sampling"] == s and r["case"] == c])
             for s in SAMPLINGS for c in ("focal", "fov prior")}
    lengths = sorted({round(r["seconds_of_video"]) for r in runs})
    print_table(f"long walks: the {len(clips)} subject-07 clips chained ({lengths} s of video), {seeds} seeds", table)
    return {"summary": table, "runs": runs}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--long", action="store_true", help="also the chained long walks")
    parser.add_argument("--long-seeds", type=int, default=4)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    figures = {"config": asdict(AutoCameraConfig()), "clips": clips_benchmark(args.seeds)}
    if args.long:
        figures["long"] = long_benchmark(args.long_seeds)
    if args.json:
        write_json(args.json, figures)


if __name__ == "__main__":
    main()
