"""How far the detector's keypoints (mediapipe BlazePose) sit from our body model's joints, for ``--camera auto``.

``--camera auto`` (`embodied_pose.camera_auto`) places four points of an upright person at fixed heights above
the floor, taken from the rest pose of ``Body(height)``: mid-ankle (SMPL 7, 8), mid-knee (4, 5), mid-hip (for
BlazePose: the hip joints 1, 2) and neck (mean of the shoulders 16, 17). Where BlazePose puts its hip, knee,
ankle and shoulder points need not be where those joints are. This bench measures the difference on a real
video with the real detector (mediapipe 0.10.21, legacy ``solutions.pose``, ``model_complexity=1``, video
mode, its own landmark smoothing):

* the walker of the Sports2D demo (``shared/data/video/sports2d_demo/demo.mp4``, from frame 40, followed by
  the project's `PersonTracker` from the pixel (1560, 750)); the follow detector also keeps mediapipe's
  ``pose_world_landmarks`` (metres, hip-centred, scaled by the model's own body-size prior);
* frames where shoulders, hips, knees and ankles all have visibility > 0.5 (frames re-acquired by the
  single-image detector carry no world landmarks and are left out);
* per frame, rotation-invariant lengths: trunk |mid-shoulder - mid-hip|, thigh |hip - knee| and shank
  |knee - ankle| per side, shoulder and hip widths, and the ratios trunk / leg (leg = thigh + shank, mean of
  the sides) and thigh / shank; medians and interquartile ranges over frames. Two sources: (world) the world
  landmarks; (image) the 2D landmarks in pixels, the points ``--camera auto`` actually uses: the walker
  crosses the image at a nearly constant distance, so her trunk and legs move nearly in the image plane and
  their pixel lengths keep their ratios (widths are foreshortened there and not compared);
* the same on ``Body(1.75)`` and on the fitted bodies of the library (``out/library``, train split, where
  built), for the BlazePose definitions above;
* implied vertical offsets of the detector's points from ours in a standing pose for a 1.75 m person. Only
  ratios are used (the world landmarks' scale is the model's prior, the image's the camera's), so two points
  must be assumed to match: (A) knees and neck match, the two ratios place the hip and ankle points;
  (B) ankles and neck match, the ratios place the hip and knee points. Uncertainty: the frames' IQR, a block
  bootstrap of the median (1 s blocks) and the spread of the same figures over the library bodies (the
  walker is one person: how far one person's proportions stray from the model's);
* a rough direct check: on upright mid-stance frames (ankles close together in x, the lower leg straight in
  the image, trunk within 10 degrees of the image vertical) the pixel ratio (neck - mid-hip) / (mid-hip -
  mid-ankle), against our model's rest pose standing where the walker stands, projected with the demo's
  estimated camera (``Calib_demo.toml``), and the hip offset it implies with ankles and neck fixed.

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_detector_offsets.py [--json PATH]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from embodied_pose.body.skeleton import Body
from embodied_pose.camera import Camera, load_camera
from embodied_pose.dataset.library import MotionLibrary
from embodied_pose.detect.mediapipe_pose import (
    MODEL_COMPLEXITY,
    NUM_LANDMARKS,
    BlazePose,
    _mediapipe,
    landmark_pixels,
    mediapipe_version,
    native_stderr_silenced,
)
from embodied_pose.detect.tracking import PersonTracker, Window
from embodied_pose.json_output import write_json
from embodied_pose.video.frames import open_frames

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / ".." / "shared" / "data" / "video" / "sports2d_demo"
VIDEO = DATA / "demo.mp4"
CALIB = DATA / "Calib_demo.toml"
LIBRARY = ROOT / "out" / "library"
START_FRAME = 40  # the walker is properly in view from here
PERSON = (1560.0, 750.0)  # pixel near the walker on START_FRAME
HEIGHT = 1.75  # stature of the person the offsets are given for (m)

# BlazePose landmarks
L_SH, R_SH, L_HIP, R_HIP, L_KNEE, R_KNEE, L_ANK, R_ANK = 11, 12, 23, 24, 25, 26, 27, 28
BODY8 = (L_SH, R_SH, L_HIP, R_HIP, L_KNEE, R_KNEE, L_ANK, R_ANK)
BP_POINTS = ((L_SH, R_SH), (L_HIP, R_HIP), (L_KNEE, R_KNEE), (L_ANK, R_ANK))
MIN_VISIBILITY = 0.5
# SMPL joints of the BlazePose definitions: (left, right) shoulders, hips, knees, ankles
SMPL_POINTS = ((16, 17), (1, 2), (4, 5), (7, 8))
# direct image check: mid-stance = ankles within this fraction of the leg's pixel length in x, the lower
# ankle's leg straight in the image, upright trunk
MAX_ANKLE_GAP = 0.15
MIN_KNEE_ANGLE_DEG = 160.0
MAX_TRUNK_TILT_DEG = 10.0
BLOCK_FRAMES = 30  # block bootstrap block (1 s at 30 fps)
BOOTSTRAP = 2000
POINTS = ("hip", "neck", "knee", "ankle")
QUANTITIES = ("trunk", "thigh_L", "thigh_R", "shank_L", "shank_R", "thigh", "shank", "leg", "shoulder_width",
              "hip_width", "trunk_over_leg", "thigh_over_shank")
OffsetFn = Callable[[dict[str, float], np.ndarray, np.ndarray], dict[str, np.ndarray]]


class WorldPose:
    """mediapipe legacy Pose (video mode, model_complexity=1) on a window, as `BlazePose`, keeping the world
    landmarks of the last call: `world` (33, 4) x, y, z metres and visibility (None when nobody was found) and
    `out`, the (33, 3) array the call returned."""

    def __init__(self, smooth_landmarks: bool = True) -> None:
        self._args = dict(static_image_mode=False, model_complexity=MODEL_COMPLEXITY,
                          smooth_landmarks=smooth_landmarks, enable_segmentation=False,
                          min_detection_confidence=0.5, min_tracking_confidence=0.5)
        self._pose = _mediapipe().solutions.pose.Pose(**self._args)
        self.world: np.ndarray | None = None
        self.out: np.ndarray | None = None

    def __call__(self, image: np.ndarray, window: Window | None = None) -> np.ndarray | None:
        h, w = image.shape[:2]
        x0, y0, x1, y1 = window if window is not None else (0, 0, w, h)
        result = self._pose.process(np.ascontiguousarray(image[y0:y1, x0:x1]))
        self.world, self.out = None, None
        if result.pose_landmarks is None:
            return None
        out = landmark_pixels(result.pose_landmarks, (x0, y0, x1, y1))
        if result.pose_world_landmarks is not None:
            self.world = np.array([(p.x, p.y, p.z, p.visibility) for p in result.pose_world_landmarks.landmark])
        self.out = out
        return out

    def reset(self) -> None:
        self._pose.close()
        self._pose = _mediapipe().solutions.pose.Pose(**self._args)

    def close(self) -> None:
        self._pose.close()


def detect(video: Path, start: int, person: tuple[float, float]) -> dict[str, np.ndarray]:
    """Follow the walker. -> {"image": (T, 33, 3) px + visibility, "world": (T, 33, 4), "frames": (T,)
    file frame indices}; NaN where the frame has no followed detection"""
    source = open_frames(video).clip(start)
    n = source.n_frames
    image = np.full((n, NUM_LANDMARKS, 3), np.nan)
    world = np.full((n, NUM_LANDMARKS, 4), np.nan)
    follow = WorldPose()
    try:
        with native_stderr_silenced(), BlazePose(video=False) as find:
            tracker = PersonTracker(follow, find, source.width, source.height, source.fps, person)
            for t, frame in enumerate(tqdm(source.frames(), total=n, unit="frame", desc="detect")):
                found = tracker(frame)
                if found is None:
                    continue
                image[t] = found
                if found is follow.out and follow.world is not None:  # followed, not re-acquired
                    world[t] = follow.world
    finally:
        follow.close()
    return {"image": image, "world": world, "frames": np.arange(start, start + n)}


def lengths(p: np.ndarray, points: tuple[tuple[int, int], ...]) -> dict[str, np.ndarray]:
    """Rotation-invariant lengths and ratios of points p (..., J, 2 or 3); points: (left, right) indices of
    the shoulders, hips, knees, ankles."""
    sh, hip, knee, ank = points

    def dist(a: int, b: int) -> np.ndarray:
        return np.linalg.norm(p[..., a, :] - p[..., b, :], axis=-1)

    mid_sh = p[..., list(sh), :].mean(axis=-2)
    mid_hip = p[..., list(hip), :].mean(axis=-2)
    out = {
        "trunk": np.linalg.norm(mid_sh - mid_hip, axis=-1),
        "thigh_L": dist(hip[0], knee[0]), "thigh_R": dist(hip[1], knee[1]),
        "shank_L": dist(knee[0], ank[0]), "shank_R": dist(knee[1], ank[1]),
        "shoulder_width": dist(*sh), "hip_width": dist(*hip),
    }
    out["thigh"] = (out["thigh_L"] + out["thigh_R"]) / 2
    out["shank"] = (out["shank_L"] + out["shank_R"]) / 2
    out["leg"] = out["thigh"] + out["shank"]
    out["trunk_over_leg"] = out["trunk"] / out["leg"]
    out["thigh_over_shank"] = out["thigh"] / out["shank"]
    return out


def model_heights(body: Body) -> dict[str, float]:
    """Rest-pose heights (m) of the BlazePose-defined points on our body (means of the two sides)."""
    z = body.rest_joints[:, 2]
    return {name: float(z[list(idx)].mean()) for name, idx in zip(("neck", "hip", "knee", "ankle"), SMPL_POINTS,
                                                                  strict=True)}


def offsets_knee_neck(z: dict[str, float], r_trunk_leg: np.ndarray, r_thigh_shank: np.ndarray) -> dict:
    """(A) knee and neck points where ours are; the ratios place the hip and ankle points.
    -> {"hip", "neck", "knee", "ankle"} vertical offsets (m, detector - ours)"""
    u = (z["neck"] - z["knee"]) / (1 + r_trunk_leg * (1 + 1 / r_thigh_shank))  # detector thigh
    hip, ankle = z["knee"] + u, z["knee"] - u / r_thigh_shank
    zero = np.zeros_like(np.asarray(u, dtype=float))
    return {"hip": hip - z["hip"], "neck": zero, "knee": zero, "ankle": ankle - z["ankle"]}


def offsets_ankle_neck(z: dict[str, float], r_trunk_leg: np.ndarray, r_thigh_shank: np.ndarray) -> dict:
    """(B) ankle and neck points where ours are; the ratios place the hip and knee points. -> as above"""
    leg = (z["neck"] - z["ankle"]) / (1 + r_trunk_leg)
    hip, knee = z["ankle"] + leg, z["ankle"] + leg / (1 + r_thigh_shank)
    zero = np.zeros_like(np.asarray(leg, dtype=float))
    return {"hip": hip - z["hip"], "neck": zero, "knee": knee - z["knee"], "ankle": zero}


ASSUMPTIONS: dict[str, OffsetFn] = {"A_knee_neck_fixed": offsets_knee_neck, "B_ankle_neck_fixed": offsets_ankle_neck}


def summary(values: np.ndarray | list[float]) -> dict[str, float]:
    """-> {"median", "q25", "q75", "iqr"} of the finite values"""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"median": float("nan"), "q25": float("nan"), "q75": float("nan"), "iqr": float("nan")}
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "q25": float(q25), "q75": float(q75), "iqr": float(q75 - q25)}


def block_bootstrap_medians(frames: np.ndarray, values: dict[str, np.ndarray], block: int, n: int,
                            seed: int = 0) -> dict[str, np.ndarray]:
    """Medians of `values` (each (N,), aligned with the file frame indices `frames`) over `n` resamples of
    `block`-frame blocks. -> {name: (n,)}"""
    rng = np.random.default_rng(seed)
    ids = (frames - frames.min()) // block
    groups = [np.flatnonzero(ids == b) for b in np.unique(ids)]
    out = {k: np.empty(n) for k in values}
    for i in range(n):
        pick = np.concatenate([groups[g] for g in rng.integers(0, len(groups), len(groups))])
        for k, v in values.items():
            out[k][i] = np.median(v[pick])
    return out


def body_figures(bodies: list[Body], z_ref: dict[str, float]) -> dict:
    """Ratios of `bodies` (BlazePose definitions on our joints) and the offsets they would imply against
    Body(HEIGHT) if the detector saw them exactly: the person-to-person spread of a one-person measurement."""
    unique = {}
    for b in bodies:  # clips of one subject share a body
        scale = () if b.segment_scale is None else tuple(np.round(b.segment_scale, 4))
        unique[(round(b.height, 4), *scale)] = b
    le = lengths(np.stack([b.rest_joints for b in unique.values()]), SMPL_POINTS)
    r1, r2 = le["thigh_over_shank"], le["trunk_over_leg"]
    return {
        "n_bodies": len(unique),
        "height": summary([b.height for b in unique.values()]),
        "trunk_over_leg": summary(r2) | {"sd": float(np.std(r2))},
        "thigh_over_shank": summary(r1) | {"sd": float(np.std(r1))},
        "offsets_sd_m": {name: {k: float(np.std(v)) for k, v in fn(z_ref, r2, r1).items()}
                         for name, fn in ASSUMPTIONS.items()},
    }


def implied_offsets(le: dict[str, np.ndarray], frames: np.ndarray, z: dict[str, float],
                    library: dict | None) -> dict:
    """Offsets under each assumption from the median ratios of per-frame lengths `le`, with their spreads."""
    r2, r1 = float(np.median(le["trunk_over_leg"])), float(np.median(le["thigh_over_shank"]))
    boot = block_bootstrap_medians(frames, {"r2": le["trunk_over_leg"], "r1": le["thigh_over_shank"]},
                                   BLOCK_FRAMES, BOOTSTRAP)
    out: dict[str, dict] = {}
    for name, fn in ASSUMPTIONS.items():
        central = fn(z, np.asarray(r2), np.asarray(r1))
        per_frame = fn(z, le["trunk_over_leg"], le["thigh_over_shank"])
        booted = fn(z, boot["r2"], boot["r1"])
        out[name] = {}
        for k in POINTS:
            lib = None if library is None else library["offsets_sd_m"][name][k]
            spread = summary(per_frame[k])
            boot_sd = float(np.std(booted[k]))
            out[name][k] = {"offset_m": float(central[k]), "frames_q25_m": spread["q25"],
                            "frames_q75_m": spread["q75"], "bootstrap_sd_m": boot_sd, "library_sd_m": lib,
                            "total_sd_m": float(np.hypot(boot_sd, lib or 0.0))}
    return out


def image_check(image: np.ndarray, frames: np.ndarray, camera: Camera, z: dict[str, float]) -> dict:
    """Pixel ratio (neck - mid-hip) / (mid-hip - mid-ankle) on upright mid-stance frames, against the model's
    projected at the walker's place. image (T, 33, 3). -> figures"""
    ok = np.all(np.nan_to_num(image[:, list(BODY8), 2]) > MIN_VISIBILITY, axis=1)
    xy = np.where(ok[:, None, None], image[..., :2], 0.0)
    neck, hip, ank = (xy[:, list(idx)].mean(axis=1) for idx in (BP_POINTS[0], BP_POINTS[1], BP_POINTS[3]))
    trunk_v, leg_v = neck - hip, hip - ank
    leg_px = np.maximum(np.linalg.norm(leg_v, axis=1), 1e-9)
    tilt = np.degrees(np.arctan2(np.abs(trunk_v[:, 0]), -trunk_v[:, 1]))
    gap = np.abs(xy[:, L_ANK, 0] - xy[:, R_ANK, 0]) / leg_px
    lower = np.where(xy[:, L_ANK, 1] >= xy[:, R_ANK, 1], 0, 1)  # the stance side: the lower ankle in the image
    rows = np.arange(len(xy))
    hip_s, knee_s, ank_s = (xy[rows, np.array(idx)[lower]] for idx in BP_POINTS[1:])
    u, v = hip_s - knee_s, ank_s - knee_s
    cos = np.sum(u * v, axis=1) / np.maximum(np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1), 1e-9)
    knee_angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    sel = ok & (gap < MAX_ANKLE_GAP) & (tilt < MAX_TRUNK_TILT_DEG) & (knee_angle >= MIN_KNEE_ANGLE_DEG)
    ratio = np.linalg.norm(trunk_v, axis=1)[sel] / leg_px[sel]
    # the model standing where the walker stands: the mid-ankle ray meets the plane of the ankle joints
    origin, direction = camera.rays(ank[sel])
    s = (z["ankle"] - origin[:, 2]) / direction[:, 2]
    foot = origin + s[:, None] * direction
    pts = np.repeat(foot[:, None, :], 3, axis=1)
    pts[:, :, 2] = [z["ankle"], z["hip"], z["neck"]]
    px, _ = camera.project(pts)
    model_proj = np.linalg.norm(px[:, 2] - px[:, 1], axis=1) / np.linalg.norm(px[:, 1] - px[:, 0], axis=1)
    model_ortho = (z["neck"] - z["hip"]) / (z["hip"] - z["ankle"])
    corrected = ratio * model_ortho / model_proj  # the detector's ratio seen level, ankles and neck fixed
    hip_offsets = z["ankle"] + (z["neck"] - z["ankle"]) / (1 + corrected) - z["hip"]
    return {
        "frames": frames[sel].tolist(),
        "n_frames": int(np.count_nonzero(sel)),
        "distance_m": summary(np.linalg.norm(foot[:, :2] - camera.center[:2], axis=1)),
        "ratio_image": summary(ratio),
        "ratio_model_projected": summary(model_proj),
        "ratio_model_orthographic": model_ortho,
        "hip_offset_ankle_neck_fixed_m": summary(hip_offsets),
    }


def print_offsets(title: str, offsets: dict) -> None:
    print(f"\n{title}: implied vertical offsets, detector - ours, standing {HEIGHT} m person (cm); "
          "sd = sqrt(bootstrap^2 + library^2)")
    print(f"{'assumption':20s} {'point':6s} {'offset':>7s} {'frames IQR':>15s} {'boot sd':>8s} {'lib sd':>7s} "
          f"{'sd':>6s}")
    for name, table in offsets.items():
        for k, v in table.items():
            if v["offset_m"] == 0.0 and v["bootstrap_sd_m"] == 0.0:
                continue  # a point fixed by the assumption
            lib = float("nan") if v["library_sd_m"] is None else 100 * v["library_sd_m"]
            iqr = f"{100 * v['frames_q25_m']:.1f} to {100 * v['frames_q75_m']:.1f}"
            print(f"{name:20s} {k:6s} {100 * v['offset_m']:7.1f} {iqr:>15s} {100 * v['bootstrap_sd_m']:8.1f} "
                  f"{lib:7.1f} {100 * v['total_sd_m']:6.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write every printed figure to this JSON file")
    args = parser.parse_args()

    tick = time.perf_counter()
    det = detect(VIDEO, START_FRAME, PERSON)
    detect_s = time.perf_counter() - tick
    world, image, frames = det["world"], det["image"], det["frames"]
    n_followed = int(np.count_nonzero(np.isfinite(world[:, 0, 0])))
    used = np.isfinite(world[:, 0, 0]) & np.all(np.nan_to_num(image[:, list(BODY8), 2]) > MIN_VISIBILITY, axis=1)
    used_frames = frames[used]
    le = {"world": lengths(world[used, :, :3], BP_POINTS), "image": lengths(image[used, :, :2], BP_POINTS)}
    stats = {src: {k: summary(v[k]) for k in QUANTITIES} for src, v in le.items()}

    body = Body(HEIGHT)
    z = model_heights(body)
    ours = {k: float(v) for k, v in lengths(body.rest_joints, SMPL_POINTS).items()}
    library = body_figures(MotionLibrary(LIBRARY).bodies("train"), z) if (LIBRARY / "index.json").exists() else None
    offsets = {src: implied_offsets(v, used_frames, z, library) for src, v in le.items()}
    w = stats["world"]
    neck_ankle = w["trunk"]["median"] + w["leg"]["median"]
    implied_stature = HEIGHT * neck_ankle / (z["neck"] - z["ankle"])
    scale_a = (z["neck"] - z["knee"]) / (w["trunk"]["median"] + w["thigh"]["median"])  # our m per world-landmark m
    widths = {k: scale_a * w[k]["median"] for k in ("shoulder_width", "hip_width")}
    check = image_check(image, frames, load_camera(CALIB), z)
    seconds = time.perf_counter() - tick

    print(f"\nmediapipe {mediapipe_version()} model_complexity={MODEL_COMPLEXITY}, walker frames {frames[0]}-"
          f"{frames[-1]}: followed with world landmarks {n_followed}, used {int(used.sum())} "
          f"({used_frames.min()}-{used_frames.max()}; visibility > {MIN_VISIBILITY} on shoulders, hips, knees, "
          "ankles)")
    print(f"\n{'quantity':17s} {'world m (IQR)':>22s} {'image px (IQR)':>22s} {'Body(1.75) m':>13s}")
    for k in QUANTITIES:
        wk, ik = stats["world"][k], stats["image"][k]
        world_cell = f"{wk['median']:.3f} ({wk['q25']:.3f}-{wk['q75']:.3f})"
        image_cell = (f"{ik['median']:.3f} ({ik['q25']:.3f}-{ik['q75']:.3f})" if "_over_" in k else
                      f"{ik['median']:.1f} ({ik['q25']:.1f}-{ik['q75']:.1f})")
        print(f"{k:17s} {world_cell:>22s} {image_cell:>22s} {ours[k]:13.3f}")
    if library is not None:
        lt, lr = library["trunk_over_leg"], library["thigh_over_shank"]
        print(f"library ({library['n_bodies']} bodies): trunk/leg {lt['median']:.3f} (sd {lt['sd']:.3f}), "
              f"thigh/shank {lr['median']:.3f} (sd {lr['sd']:.3f})")
    print(f"world-landmark scale: neck-ankle {neck_ankle:.3f} m -> stature {implied_stature:.2f} m at our proportions;"
          f" widths at scale (A): shoulders {100 * widths['shoulder_width']:.1f} cm (ours "
          f"{100 * ours['shoulder_width']:.1f}), hips {100 * widths['hip_width']:.1f} cm (ours "
          f"{100 * ours['hip_width']:.1f})")
    print_offsets("world landmarks", offsets["world"])
    print_offsets("image landmarks", offsets["image"])
    ratio, proj, hip = check["ratio_image"], check["ratio_model_projected"], check["hip_offset_ankle_neck_fixed_m"]
    print(f"\ndirect check, {check['n_frames']} upright mid-stance frames {check['frames']} (walker "
          f"{check['distance_m']['median']:.1f} m from the camera): (neck-hip)/(hip-ankle) image {ratio['median']:.3f}"
          f" ({ratio['q25']:.3f}-{ratio['q75']:.3f}), model projected {proj['median']:.3f} (orthographic "
          f"{check['ratio_model_orthographic']:.3f}); hip offset (ankles, neck fixed) {100 * hip['median']:.1f} cm "
          f"({100 * hip['q25']:.1f} to {100 * hip['q75']:.1f})")
    print(f"\nrun time {seconds:.0f} s (detection {detect_s:.0f} s)")

    if args.json is not None:
        write_json(args.json, {
            "detector": {"name": "mediapipe.solutions.pose", "version": mediapipe_version(),
                         "model_complexity": MODEL_COMPLEXITY, "static_image_mode": False, "smooth_landmarks": True},
            "video": str(VIDEO.resolve()), "start_frame": START_FRAME, "person": list(PERSON),
            "frames_followed_with_world": n_followed, "frames_used": used_frames.tolist(),
            "n_frames_used": int(used.sum()), "min_visibility": MIN_VISIBILITY,
            "lengths": stats, "body": {"height": HEIGHT, "lengths": ours, "point_heights_m": z},
            "library": library, "world_neck_ankle_m": neck_ankle, "implied_stature_m": implied_stature,
            "widths_at_scale_A_m": widths, "offsets": offsets,
            "bootstrap": {"block_frames": BLOCK_FRAMES, "resamples": BOOTSTRAP},
            "direct_check": check, "seconds": seconds, "detection_seconds": detect_s,
        })
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
