"""`embodied-pose run`: from a video (and maybe a calibration and a room) to a 3D result people can look at.

Stages, each with its own progress bar: frames -> 2D detection (cached in ``keypoints.json``) -> camera
(a file, or ``auto`` from the person) -> the causal estimator -> plausibility metrics -> ``overlay.mp4``,
``scene.mp4``, ``plots/``, ``report.html``. Every file lands in the output folder:

- ``keypoints.json``: the detections (BlazePose-33 pixels + confidences; also the cache),
- ``camera.json``: the camera used (the auto-estimate with its figures in ``camera_auto.json``),
- ``result.npz``: the estimator's result (see `embodied_pose.result`),
- ``metrics.json``: plausibility metrics that need no ground truth, plus the run summary,
- ``overlay.mp4``, ``scene.mp4``, ``plots/*.png``, ``report.html``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from embodied_pose.body.keypoints import MISSING_CONFIDENCE
from embodied_pose.body.skeleton import Body
from embodied_pose.camera import Camera, load_camera, save_camera
from embodied_pose.estimator import EstimatorConfig, estimate_sequence
from embodied_pose.json_output import write_json
from embodied_pose.observe.keypoint_file import KeypointSequence
from embodied_pose.scene import Scene, load_scene

# Fewer usable frames than this and a run has nothing to estimate.
MIN_USABLE_FRAMES = 2
# A frame is usable when at least this many of the 12 keypoints are present.
MIN_VISIBLE_KEYPOINTS = 6
# An auto camera whose height is less certain than this (1 sigma, metres) gets a note.
AUTO_CAMERA_UNCERTAIN_M = 0.25


class RunError(ValueError):
    """The inputs of `run` do not fit together; the message names the file and the field."""


@dataclass
class RunOptions:
    """Settings of one `run`. camera: a camera file or "auto"; scene: a scene file or built-in name;
    focal_px / fov_deg: intrinsics for the auto camera; person: (x, y) pixel near the person to follow
    on the first frame; fps: override the video's frame rate; renders: write overlay.mp4 and scene.mp4."""

    camera: str = "auto"
    scene: str = "empty"
    height: float = 1.75
    mass: float | None = None
    person: tuple[float, float] | None = None
    fps: float | None = None
    focal_px: float | None = None
    fov_deg: float | None = None
    physics: bool = True
    renders: bool = True
    plots: bool = True
    progress: bool = True


@dataclass
class RunSummary:
    """What a run did: frame counts, speeds of each stage and the files written."""

    frames: int
    detected_frames: int
    usable_frames: int
    skipped_frames: list[int]
    detector_fps: float
    detector_cached: bool
    estimator_fps: float
    camera_source: str
    failed_frames: int
    coasted_frames: int
    seconds: dict[str, float] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        """JSON-ready dict (skipped frames as a list of frame indices)."""
        return {
            "frames": self.frames, "detected_frames": self.detected_frames, "usable_frames": self.usable_frames,
            "skipped_frames": len(self.skipped_frames), "skipped_frame_indices": self.skipped_frames,
            "detector_fps": self.detector_fps, "detector_cached": self.detector_cached,
            "estimator_fps": self.estimator_fps, "camera_source": self.camera_source,
            "failed_frames": self.failed_frames, "coasted_frames": self.coasted_frames,
            "seconds": self.seconds, "files": self.files, "notes": self.notes,
        }


def camera_for_video(camera_spec: str, seq: KeypointSequence, height: float, *, focal_px: float | None = None,
                     fov_deg: float | None = None) -> tuple[Camera, dict, list[str]]:
    """The camera of a run: a camera file fitted to the video's image size, or "auto" (from the person).

    seq: the detections (their width/height are the video's); height: the person's height in metres.
    A calibration for another resolution with the same aspect ratio is rescaled (with a note); another
    aspect ratio is an error. -> (camera, figures for JSON, notes)
    """
    notes: list[str] = []
    if camera_spec == "auto":
        from embodied_pose.camera_auto import estimate_camera

        auto = estimate_camera(seq, height, focal_px=focal_px, fov_deg=fov_deg)
        figures = {"source": "auto", **auto.to_dict()}
        notes.append(f"camera estimated from the person (assumed {height:.2f} m tall): height "
                     f"{auto.camera_height:.2f} m, pitch {auto.pitch_deg:.1f} deg, roll {auto.roll_deg:.1f} deg, "
                     f"focal {auto.focal_px:.0f} px ({auto.focal_source}) from {auto.frames_used} frames")
        height_std = float(auto.std.get("camera_height", 0.0))
        if height_std > AUTO_CAMERA_UNCERTAIN_M:
            notes.append(f"the auto camera is uncertain (height +- {height_std:.2f} m): a walk across the image at a "
                         "constant distance constrains it weakly; give --focal, --fov or a camera file if you can")
        return auto.camera, figures, notes
    path = Path(camera_spec)
    if not path.exists():
        raise RunError(f"--camera {camera_spec}: no such file (give a camera file or 'auto')")
    camera = load_camera(path)
    size = (seq.width, seq.height)
    if (camera.width, camera.height) != size:
        sx, sy = seq.width / camera.width, seq.height / camera.height
        if abs(sx - sy) > 0.01 * max(sx, sy):
            raise RunError(f"{path}: the calibration is for {camera.width}x{camera.height} images, the video is "
                           f"{seq.width}x{seq.height} (another aspect ratio)")
        K = camera.K.copy()
        K[0] *= sx
        K[1] *= sy
        notes.append(f"{path.name}: intrinsics rescaled from {camera.width}x{camera.height} to the video's "
                     f"{seq.width}x{seq.height}")
        camera = Camera(K=K, R=camera.R, t=camera.t, width=seq.width, height=seq.height, dist=camera.dist)
    return camera, {"source": str(path)}, notes


def usable_frames(keypoints: np.ndarray) -> np.ndarray:
    """Frames with enough keypoints to steer the body. keypoints (T, 12, 3) -> (T,) bool"""
    kp = np.asarray(keypoints, dtype=float)
    present = np.isfinite(kp[..., :2]).all(axis=-1) & (kp[..., 2] >= MISSING_CONFIDENCE)
    return present.sum(axis=1) >= MIN_VISIBLE_KEYPOINTS


def _bar(progress: bool, total: int, desc: str):  # noqa: ANN202 - tqdm type
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc=desc, disable=not progress, dynamic_ncols=True)


def run_video(video: str | Path, out_dir: str | Path, options: RunOptions | None = None, *,
              echo: Callable[[str], None] = print) -> RunSummary:
    """Run the whole pipeline on one video file or image folder and write every output into out_dir.

    -> RunSummary (also written into metrics.json under "run")
    """
    from embodied_pose.detect.cache import load_or_detect
    from embodied_pose.metrics.plausibility import plausibility_metrics, plausibility_series
    from embodied_pose.video.frames import open_frames

    opts = options or RunOptions()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    seconds: dict[str, float] = {}
    files: dict[str, str] = {}
    notes: list[str] = []

    source = open_frames(video, fps=opts.fps)
    echo(f"{source.path}: {source.n_frames} frames, {source.width}x{source.height}, {source.fps:g} fps")
    scene: Scene = load_scene(opts.scene)
    if opts.camera != "auto":  # a bad camera file fails now, not after the detector has run
        if not Path(opts.camera).exists():
            raise RunError(f"--camera {opts.camera}: no such file (give a camera file or 'auto')")
        load_camera(opts.camera)

    start = time.perf_counter()
    seq, cached = load_or_detect(source, out / "keypoints.json", person=opts.person, progress=opts.progress)
    seconds["detect"] = time.perf_counter() - start
    files["keypoints"] = "keypoints.json"
    detector_fps = float(seq.meta.get("detector_fps", float("nan")))
    kp = seq.ep12()
    present = np.isfinite(kp[..., :2]).all(axis=-1) & (kp[..., 2] >= MISSING_CONFIDENCE)
    detected = int(present.any(axis=1).sum())
    usable = usable_frames(kp)
    skipped = [int(t) for t in np.flatnonzero(~usable)]
    if usable.sum() < MIN_USABLE_FRAMES:
        raise RunError(f"{source.path}: a person was found in {detected} of {len(kp)} frames and only "
                       f"{int(usable.sum())} have {MIN_VISIBLE_KEYPOINTS}+ keypoints; nothing to estimate")
    if skipped:
        notes.append(f"{len(skipped)} of {len(kp)} frames had fewer than {MIN_VISIBLE_KEYPOINTS} keypoints: "
                     f"the body coasted through them (first: {skipped[:10]})")

    start = time.perf_counter()
    camera, camera_figures, camera_notes = camera_for_video(opts.camera, seq, opts.height, focal_px=opts.focal_px,
                                                            fov_deg=opts.fov_deg)
    seconds["camera"] = time.perf_counter() - start
    notes += camera_notes
    if opts.camera == "auto" and scene.primitives:
        notes.append("the auto camera defines its own room frame (camera above the origin, looking along +x): "
                     "the scene's furniture is not registered to it")
    save_camera(camera, out / "camera.json")
    files["camera"] = "camera.json"
    if opts.camera == "auto":
        write_json(out / "camera_auto.json", camera_figures)
        files["camera_auto"] = "camera_auto.json"

    body = Body(opts.height, opts.mass)
    start = time.perf_counter()
    with _bar(opts.progress, len(kp), "estimate") as bar:
        result = estimate_sequence(kp, camera, scene, body, fps=seq.fps, config=EstimatorConfig(physics=opts.physics),
                                   init="auto", progress=bar.update)
    seconds["estimate"] = time.perf_counter() - start
    result.save(out / "result.npz")
    files["result"] = "result.npz"

    series = plausibility_series(result, scene)
    metrics = plausibility_metrics(result, scene, series=series)

    videos: list[Path] = []
    if opts.renders:
        from embodied_pose.render.overlay import write_overlay_video
        from embodied_pose.render.scene_view import render_scene_video

        start = time.perf_counter()
        videos.append(write_overlay_video(out / "overlay.mp4", source, camera, result, seq, progress=opts.progress))
        seconds["overlay"] = time.perf_counter() - start
        start = time.perf_counter()
        videos.append(render_scene_video(out / "scene.mp4", result, scene, camera, progress=opts.progress))
        seconds["scene_render"] = time.perf_counter() - start
        files.update(overlay="overlay.mp4", scene="scene.mp4")
    plots: list[Path] = []
    if opts.plots:
        from embodied_pose.render.plots import write_plots

        start = time.perf_counter()
        plots = write_plots(out / "plots", result, scene, series)
        seconds["plots"] = time.perf_counter() - start
        files["plots"] = "plots/"

    summary = RunSummary(
        frames=len(kp), detected_frames=detected, usable_frames=int(usable.sum()), skipped_frames=skipped,
        detector_fps=detector_fps, detector_cached=cached, estimator_fps=float(result.fps),
        camera_source=str(camera_figures["source"]), failed_frames=int(result.failed.sum()),
        coasted_frames=int(result.coasted.sum()), seconds=seconds, files=files, notes=notes,
    )
    write_json(out / "metrics.json", {"metrics": metrics, "run": summary.to_dict(), "camera": camera_figures,
                                      "timings_ms": result.timings_ms})
    files["metrics"] = "metrics.json"
    if opts.plots:
        from embodied_pose.render.report import write_report

        shown = {k: v for k, v in summary.to_dict().items() if k not in ("skipped_frame_indices", "files", "notes",
                                                                           "seconds")}
        shown["seconds per stage"] = ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items())
        shown["estimator ms per frame"] = ", ".join(f"{k} {v:.2f}" for k, v in result.timings_ms.items())
        report = write_report(out, title=f"embodied-pose: {source.path.name}", metrics=metrics,
                              summary=shown, plots=plots, videos=videos, notes=notes)
        files["report"] = report.name
    return summary
