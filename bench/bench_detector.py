"""Benchmark the 2D detector (mediapipe BlazePose, model_complexity=1, with the person tracker).

For each clip: the Sports2D demo (../shared/data/video/sports2d_demo/demo.mp4, 1768x994, 30 fps, 230 frames)
and OpenCV's vtest.avi (768x576, 10 fps, 795 frames, several pedestrians) where present, print

* ``detect_keypoints`` with the default person choice: detector frames per second (detection and tracking,
  decoding excluded), the fraction of frames with a detection, re-acquisitions;
* the same with ``person=(x, y)`` where the clip has a second person of interest (the Sports2D walker, from
  the frame he enters);
* the baseline: mediapipe's video mode alone on whole frames (no window, no person choice): its frames per
  second and fraction of frames with a detection;
* decoding alone: frames per second of ``FrameSource.frames()``.

Usage::

    python bench/bench_detector.py [--frames N] [--no-baseline] [--json PATH]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from embodied_pose.detect.mediapipe_pose import BlazePose, detect_keypoints, frames_without_detection
from embodied_pose.json_output import write_json
from embodied_pose.video.frames import FrameSource, open_frames

SPORTS2D = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "video" / "sports2d_demo" / "demo.mp4"
VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")
# (clip name, first frame, pixel near the person on that frame): the Sports2D walker once he is in view
POINT_RUNS = {"sports2d": (40, (1560.0, 750.0))}


def decode_fps(source: FrameSource) -> float:
    """Frames per second of decoding alone (RGB conversion included)."""
    start = time.perf_counter()
    n = sum(1 for _ in source.frames())
    return n / (time.perf_counter() - start)


def baseline(source: FrameSource) -> dict:
    """mediapipe's video mode on whole frames, no tracker. -> {"detector_fps", "detected_fraction"}"""
    found, seconds = 0, 0.0
    with BlazePose(video=True, smooth_landmarks=True) as pose:
        for frame in source.frames():
            tick = time.perf_counter()
            found += pose(frame) is not None
            seconds += time.perf_counter() - tick
    return {"detector_fps": source.n_frames / seconds, "detected_fraction": found / source.n_frames}


def tracked(source: FrameSource, person: tuple[float, float] | None = None) -> dict:
    """detect_keypoints figures. -> {"detector_fps", "detected_fraction", "frames", "acquisitions", "rejected"}"""
    seq = detect_keypoints(source, person=person, progress=True)
    missing = frames_without_detection(seq)
    return {
        "frames": len(seq),
        "detector_fps": seq.meta["detector_fps"],
        "detected_fraction": 1.0 - missing / len(seq),
        "acquisitions": seq.meta["acquisitions"],
        "rejected": seq.meta["rejected"],
        "mean_visibility": float(np.nanmean(np.where(np.isfinite(seq.keypoints[..., 0]), seq.keypoints[..., 2],
                                                     np.nan))) if missing < len(seq) else None,
    }


def main() -> None:
    """Run the benchmark and print (optionally write) the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=None, help="at most this many frames per clip")
    parser.add_argument("--no-baseline", action="store_true", help="skip mediapipe alone on whole frames")
    parser.add_argument("--json", type=Path, default=None, help="write the figures to this JSON file")
    args = parser.parse_args()

    clips = {name: path for name, path in (("sports2d", SPORTS2D), ("vtest", VTEST)) if path.is_file()}
    if not clips:
        raise SystemExit(f"no clip found: {SPORTS2D} and {VTEST} are both absent")
    figures: dict[str, dict] = {}
    for name, path in clips.items():
        source = open_frames(path).clip(0, args.frames)
        row: dict = {"path": str(path), "width": source.width, "height": source.height, "fps": source.fps,
                     "frames": source.n_frames, "decode_fps": decode_fps(source), "default": tracked(source)}
        if name in POINT_RUNS:
            first, point = POINT_RUNS[name]
            row["point"] = {"first_frame": first, "person": list(point),
                            **tracked(open_frames(path).clip(first, args.frames), person=point)}
        if not args.no_baseline:
            row["mediapipe_alone"] = baseline(source)
        figures[name] = row

    print("detector: mediapipe BlazePose full (model_complexity=1) + person tracker; fps = detection only")
    for name, row in figures.items():
        print(f"  {name}: {row['width']}x{row['height']} {row['fps']:g} fps, {row['frames']} frames, "
              f"decoding {row['decode_fps']:.1f} fps")
        for key, label in (("default", "default person"), ("point", "person=(x, y)"),
                           ("mediapipe_alone", "mediapipe alone")):
            if key in row:
                r = row[key]
                extra = f", {r['acquisitions']} acquisitions" if "acquisitions" in r else ""
                print(f"    {label:16s} {r['detector_fps']:6.1f} fps, detected in {100 * r['detected_fraction']:.1f} % "
                      f"of frames{extra}")
    if args.json is not None:
        write_json(args.json, figures)


if __name__ == "__main__":
    main()
