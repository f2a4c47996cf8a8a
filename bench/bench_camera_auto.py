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

Conditions (`--conditions LIBRARY`): what real footage has and the walks do not. Held-out motion from the
motion library's validation and test splits (subjects never trained or tuned on): walks (HDM05 sneaking,
SFU walks), standing idle (ReActIdle, 4 s windows), one-leg stances (HDM05 elbow-to-knee, kicks), squats,
reaching high, bending to the floor. Cameras from `observe.framing.frame_camera`: portrait 1080x1920 or
landscape 1920x1080, pitched 0-35 deg down, rolled up to +-30 deg, 55-80 deg field of view on the long side,
the whole body in view or the feet cut off by the bottom edge (a quarter of the runs). Keypoints with a
detector's definitions (`DETECTOR_OFFSETS`, sampled per sequence) and the default corruption. Cases:
"focal" (the true focal and the person's true stature), "focal, height 1.70" (the stature assumed 1.70 m),
"fov prior" (nothing given). Printed per condition group: errors as above, the share of runs whose truth
lies within the reported 2-sigma interval for height and for pitch, and the share the fit flagged as
uncertain.

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_camera_auto.py [--seeds 3] [--long] [--json PATH]
    OPENBLAS_NUM_THREADS=1 python bench/bench_camera_auto.py --no-clips --conditions out/library [--per-group 12]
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
from embodied_pose.camera_auto import (
    ASSUMED_STATURE_SIGMA,
    AutoCameraConfig,
    AutoCameraError,
    camera_attitude,
    estimate_camera,
)
from embodied_pose.demo import demo_clip_path
from embodied_pose.json_output import write_json
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.placement import move_motion, place_in_scene
from embodied_pose.motion.retarget import body_stature, retarget_file
from embodied_pose.observe.framing import Framing, FramingError, frame_camera
from embodied_pose.observe.keypoint_file import KeypointSequence
from embodied_pose.observe.synthetic import CameraSampling, DefinitionOffsets, sample_camera, synthesize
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


def sampled_offsets(rng: np.random.Generator) -> DefinitionOffsets:
    """A detector's keypoint definitions drawn from `DETECTOR_OFFSETS`."""
    return DefinitionOffsets(**{n: float(rng.uniform(*r)) for n, r in DETECTOR_OFFSETS.items()})


def clips_benchmark(seeds: int, detector_offsets: bool = False) -> dict:
    """The CMU walks; detector_offsets: project a detector's keypoint definitions instead of our joints."""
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
                    offsets = sampled_offsets(rng) if detector_offsets else None
                    kp = synthesize(motion, camera, scene, seed=seed, offsets=offsets).keypoints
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


# --------------------------------------------------------------------------------------------- conditions

#: held-out motion groups: (source, category, description substring or "")
CONDITION_GROUPS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "walk": (("hdm05", "walk", ""), ("sfu_accad", "walk", "")),
    "idle": (("reactidle", "idle", ""),),
    "one leg": (("hdm05", "exercise", "elbowToKnee"), ("hdm05", "kick", "")),
    "squat": (("hdm05", "squat", ""),),
    "reach": (("hdm05", "reach", ""),),
    "bend": (("hdm05", "bend", ""),),
}
#: a detector's keypoint definitions against our joints, sampled per sequence (m, uniform ranges; positive
#: = up the body). Measured with mediapipe on the shared Sports2D walker (bench/bench_detector_offsets.py):
#: its 2D hip points sit 3-5 cm below our hip joints (+-2-3 cm), its ankles up to 5 cm above or its knees
#: up to 4 cm below, depending on which points are taken to match; the shoulders were not separable.
DETECTOR_OFFSETS = {"hip": (-0.06, 0.0), "shoulder": (-0.02, 0.02), "knee": (-0.03, 0.01), "ankle": (-0.01, 0.04)}
CONDITION_CASES = ("focal", "focal, height 1.70", "focal, camera height", "fov prior")
WINDOW_S = 5.0


def held_out_clips(library_path: Path, splits: tuple[str, ...] = ("validation", "test")) -> dict[str, list[dict]]:
    """Index entries of each condition group from the library's validation and test splits (or others)."""
    from embodied_pose.dataset.library import MotionLibrary

    lib = MotionLibrary(library_path)
    out: dict[str, list[dict]] = {}
    for group, selectors in CONDITION_GROUPS.items():
        entries = []
        for source, category, name in selectors:
            for split in splits:
                entries += [e for e in lib.clips(split, source=source, category=category) if name in e["id"]]
        out[group] = sorted(entries, key=lambda e: e["id"])
    return out


def condition_run(kp: KeypointSequence, camera: Camera, height: float, case: str) -> dict:
    """One estimate of the conditions suite. -> errors, reported std, coverage, flags (or the refusal)"""
    truth = camera_attitude(camera)
    kwargs: dict = {"focal_px": float(camera.K[0, 0])} if case.startswith("focal") else {}
    if "1.70" in case:
        kwargs["stature_sigma"] = ASSUMED_STATURE_SIGMA
    if "camera height" in case:
        kwargs["camera_height"] = truth["camera_height"] + float(np.random.default_rng(len(kp)).normal(0.0, 0.03))
    start = time.perf_counter()
    try:
        est = estimate_camera(kp, 1.70 if "1.70" in case else height, **kwargs)
    except AutoCameraError as exc:
        return {"refused": str(exc), "seconds": time.perf_counter() - start}
    s = est.std
    h_err, p_err = est.camera_height - truth["camera_height"], est.pitch_deg - truth["pitch_deg"]
    return {
        "height_err": h_err, "pitch_err": p_err, "roll_err": est.roll_deg - truth["roll_deg"],
        "focal_err_pct": 100.0 * (est.focal_px / camera.K[0, 0] - 1.0) if not kwargs else float("nan"),
        "height_std": s["camera_height"], "pitch_std": s["pitch_deg"],
        "height_within_2std": bool(abs(h_err) <= 2 * s["camera_height"]),
        "pitch_within_2std": bool(abs(p_err) <= 2 * s["pitch_deg"]),
        "flagged": bool(getattr(est, "warnings", ())), "warnings": list(getattr(est, "warnings", ())),
        "seconds": time.perf_counter() - start, "frames_used": est.frames_used, "residual_px": est.residual_px,
        "truth": truth, "estimate": {"camera_height": est.camera_height, "pitch_deg": est.pitch_deg,
                                     "roll_deg": est.roll_deg, "focal_px": est.focal_px},
    }


def summarise_conditions(runs: list[dict]) -> dict:
    """summarise() plus pitch coverage and the flagged share."""
    out = summarise(runs)
    ok = [r for r in runs if "refused" not in r]
    if ok:
        out["pitch_within_2std"] = float(np.mean([r["pitch_within_2std"] for r in ok]))
        out["flagged"] = float(np.mean([r["flagged"] for r in ok]))
    return out


def conditions_benchmark(library_path: Path, per_group: int, seed: int = 0, groups_only: tuple[str, ...] = (),
                         splits: tuple[str, ...] = ("validation", "test"),
                         cases: tuple[str, ...] = CONDITION_CASES) -> dict:
    """The conditions suite (module docstring). -> {"summary": {case: {group: figures}}, "runs": [...]}"""
    from embodied_pose.dataset.library import MotionLibrary

    lib = MotionLibrary(library_path)
    groups = held_out_clips(library_path, splits)
    if groups_only:
        groups = {g: e for g, e in groups.items() if g in groups_only}
    runs: list[dict] = []
    with tqdm(total=per_group * len(groups), unit="seq", desc="conditions") as bar:
        for gi, (group, entries) in enumerate(groups.items()):
            if not entries:
                print(f"(no held-out clips for {group!r} in {library_path})")
                bar.update(per_group)
                continue
            gi = list(CONDITION_GROUPS).index(group)  # the same sequences with or without --groups
            for k in range(per_group):
                rng = np.random.default_rng([seed, gi, k])
                entry = entries[k % len(entries)]
                motion = lib.load(entry)
                window = int(WINDOW_S * motion.fps)
                if len(motion) > window:
                    start = int(rng.integers(0, len(motion) - window))
                    motion = motion.slice(start, start + window)
                framing = Framing(portrait=bool(rng.random() < 0.5), feet_cut=bool(rng.random() < 0.25))
                try:
                    camera = frame_camera(motion, rng, framing)
                except FramingError:
                    bar.update(1)
                    continue
                offsets = sampled_offsets(rng)
                kp = synthesize(motion, camera, seed=int(rng.integers(1 << 30)), offsets=offsets).keypoints
                truth = camera_attitude(camera)
                stature = body_stature(motion.body)
                condition = {
                    "group": group, "clip": entry["id"], "frames": len(motion),
                    "image": "portrait" if framing.portrait else "landscape",
                    "view": "feet cut" if framing.feet_cut else "whole body",
                    "pitch_bin": ("pitch 0-12" if truth["pitch_deg"] < 12 else "pitch 12-24"
                                  if truth["pitch_deg"] < 24 else "pitch 24-35"),
                    "roll_bin": "roll 0-10" if abs(truth["roll_deg"]) < 10 else "roll 10-30",
                    "stature": stature, "offsets": asdict(offsets),
                }
                for case in cases:
                    runs.append({**condition, "case": case,
                                 **condition_run(kp, camera, stature, case)})
                bar.update(1)
    summary: dict = {}
    for case in cases:
        sel = [r for r in runs if r["case"] == case]
        table = {"all": summarise_conditions(sel)}
        for key in ("group", "image", "view", "pitch_bin", "roll_bin"):
            for value in dict.fromkeys(r[key] for r in sel):
                table[f"{key.replace('_bin', '')}: {value}"] = summarise_conditions(
                    [r for r in sel if r[key] == value])
        summary[case] = table
        print_conditions(f"conditions / {case} ({len(sel)} runs, {'+'.join(splits)} clips)", table)
    return {"summary": summary, "runs": runs, "per_group": per_group, "detector_offsets": DETECTOR_OFFSETS,
            "splits": list(splits), "calibration": std_calibration(runs)}


def std_calibration(runs: list[dict], coverage: float = 0.9) -> dict:
    """Per case, the factor by which the reported std would have to grow for the truth to lie within 2 of
    them in `coverage` of the runs (height, pitch): what `AutoCameraConfig.std_scale` is fitted to on the
    training split."""
    out = {}
    for case in dict.fromkeys(r["case"] for r in runs):
        ok = [r for r in runs if r["case"] == case and "refused" not in r]
        if ok:
            out[case] = {k: float(np.percentile([abs(r[f"{k}_err"]) / (2.0 * r[f"{k}_std"]) for r in ok],
                                                100 * coverage)) for k in ("height", "pitch")}
    return out


def print_conditions(title: str, table: dict[str, dict]) -> None:
    print(f"\n{title}")
    print(f"{'':24s} {'runs':>4s} {'ref':>3s} | {'height m':>11s} | {'pitch deg':>11s} | {'roll':>5s} | "
          f"{'focal%':>6s} | {'h 2sd':>5s} {'p 2sd':>5s} | {'flag':>4s}")
    for name, s in table.items():
        def cell(key: str, fmt: str, s: dict = s) -> str:
            return format(s[key], fmt) if key in s else "-".rjust(len(format(0.0, fmt)))
        print(f"{name:24s} {s['runs']:4d} {s['refused']:3d} | {cell('height_m_median', '5.2f')} "
              f"{cell('height_m_p90', '5.2f')} | {cell('pitch_deg_median', '5.1f')} {cell('pitch_deg_p90', '5.1f')} | "
              f"{cell('roll_deg_median', '5.1f')} | {cell('focal_pct_median', '6.1f')} | "
              f"{cell('height_within_2std', '5.0%')} {cell('pitch_within_2std', '5.0%')} | {cell('flagged', '4.0%')}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--long", action="store_true", help="also the chained long walks")
    parser.add_argument("--long-seeds", type=int, default=4)
    parser.add_argument("--no-clips", action="store_true", help="skip the CMU walks")
    parser.add_argument("--detector-offsets", action="store_true",
                        help="CMU walks: keypoints with a detector's definitions (DETECTOR_OFFSETS)")
    parser.add_argument("--conditions", type=Path, metavar="LIBRARY",
                        help="also the conditions suite on this motion library's held-out clips")
    parser.add_argument("--per-group", type=int, default=12, help="sequences per motion group (conditions)")
    parser.add_argument("--groups", default="", help="conditions: only these motion groups (comma-separated)")
    parser.add_argument("--split", choices=("held-out", "train"), default="held-out",
                        help="conditions: the library's validation + test clips (the figures), or its training "
                        "clips (what the std calibration is fitted on)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    figures: dict = {"config": asdict(AutoCameraConfig())}
    if not args.no_clips:
        figures["clips"] = clips_benchmark(args.seeds, args.detector_offsets)
    if args.conditions:
        groups = tuple(g.strip() for g in args.groups.split(",") if g.strip())
        splits = ("validation", "test") if args.split == "held-out" else ("train",)
        figures["conditions"] = conditions_benchmark(args.conditions, args.per_group, groups_only=groups,
                                                     splits=splits)
        for case, factors in figures["conditions"]["calibration"].items():
            print(f"std factor for 90 % within 2 sigma, {case}: height {factors['height']:.2f}, "
                  f"pitch {factors['pitch']:.2f}")
    if args.long:
        figures["long"] = long_benchmark(args.long_seeds)
    if args.json:
        write_json(args.json, figures)


if __name__ == "__main__":
    main()
