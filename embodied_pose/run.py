"""`embodied-pose run`: from a video (and maybe a calibration and a room) to a 3D result people can look at.

Stages, each with its own progress bar: frames -> 2D detection (cached in ``keypoints.json``) -> camera
(a file, or ``auto`` from the person) -> the causal estimator -> plausibility metrics -> ``overlay.mp4``,
``scene.mp4``, ``plots/``, ``report.html``. Every file lands in the output folder:

- ``keypoints.json``: the detections (BlazePose-33 pixels + confidences; also the cache),
- ``camera.json``: the camera used (the auto-estimate with its figures in ``camera_auto.json``),
- ``result.npz``: the estimator's result (see `embodied_pose.result`),
- ``metrics.json``: plausibility metrics that need no ground truth, plus the run summary,
- ``overlay.mp4``, ``scene.mp4``, ``plots/*.png``, ``report.html`` (with an interactive 3D view, ``viewer/``),
- with ``exports``: ``result.bvh``, ``result.glb``, ``result.trc``, ``result.smpl.npz`` (`embodied_pose.export`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from embodied_pose.atomic_io import interrupts_deferred
from embodied_pose.body.keypoints import keypoints_present
from embodied_pose.body.skeleton import Body
from embodied_pose.camera import Camera, CameraError, load_camera, pixels_in_image, save_camera
from embodied_pose.control.learned import check_controller_name
from embodied_pose.estimator import EstimatorConfig, estimate_sequence
from embodied_pose.initialisation import InitConfig
from embodied_pose.json_output import write_json
from embodied_pose.observe.keypoint_file import KeypointSequence
from embodied_pose.orientation_tcn import check_orientation_name
from embodied_pose.policy.learned import check_policy_name
from embodied_pose.scene import Scene, load_scene

if TYPE_CHECKING:
    from embodied_pose.result import SequenceResult
    from embodied_pose.video.frames import FrameSource

# Fewer frames than this and a run has nothing to estimate.
MIN_FRAMES = 2


class RunError(ValueError):
    """The inputs of `run` do not fit together; the message names the file and the field."""


@dataclass
class RunOptions:
    """Settings of one `run`. camera: a camera file or "auto"; camera_name: which camera of a file that
    holds several; scene: a scene file or built-in name; height (m) and mass (kg) of the person;
    height_given: whether the user gave the height (the auto camera treats a default one as uncertain);
    focal_px / fov_deg: intrinsics for the auto camera; camera_height: its measured height (m); person:
    (x, y) pixel near the person to follow; fps: override the video's frame rate; kinematic_policy /
    humanoid_controller / root_orientation: as `EstimatorConfig`'s; renders: write overlay.mp4 and scene.mp4;
    exports: formats of `embodied_pose.export` to write beside the result. Checked on creation."""

    camera: str = "auto"
    camera_name: str | None = None
    scene: str = "empty"
    height: float = 1.75
    height_given: bool = True
    mass: float | None = None
    person: tuple[float, float] | None = None
    fps: float | None = None
    focal_px: float | None = None
    fov_deg: float | None = None
    camera_height: float | None = None
    physics: bool = True
    kinematic_policy: str = "model-based"
    humanoid_controller: str = "model-based"
    root_orientation: str = "learned"
    renders: bool = True
    plots: bool = True
    progress: bool = True
    exports: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        from embodied_pose.export import EXPORT_FORMATS

        unknown = [f for f in self.exports if f not in EXPORT_FORMATS]
        if unknown:
            raise RunError(f"--export {','.join(unknown)}: unknown format; choose from {', '.join(EXPORT_FORMATS)}")
        check_policy_name(self.kinematic_policy)  # a bad weights file fails before the detector runs
        check_controller_name(self.humanoid_controller)
        check_orientation_name(self.root_orientation)
        if not 1.0 <= self.height <= 2.5:
            raise RunError(f"--height must be between 1.0 and 2.5 m, got {self.height}")
        if self.mass is not None and not 20.0 <= self.mass <= 300.0:
            raise RunError(f"--mass must be between 20 and 300 kg, got {self.mass}")
        if self.fps is not None:
            from embodied_pose.estimator import MAX_FPS, MIN_FPS

            if not (np.isfinite(self.fps) and MIN_FPS <= self.fps <= MAX_FPS):
                raise RunError(f"--fps must be between {MIN_FPS:g} and {MAX_FPS:g} frames per second, got {self.fps:g}")
        if self.focal_px is not None and not (np.isfinite(self.focal_px) and self.focal_px > 0):
            raise RunError(f"--focal must be a positive number of pixels, got {self.focal_px}")
        if self.fov_deg is not None and not 1.0 <= self.fov_deg <= 170.0:
            raise RunError(f"--fov must be between 1 and 170 degrees, got {self.fov_deg}")
        if self.focal_px is not None and self.fov_deg is not None:
            raise RunError("give --focal or --fov, not both")
        if self.camera != "auto" and (self.focal_px is not None or self.fov_deg is not None):
            raise RunError(f"--focal / --fov apply to --camera auto only; {self.camera} has its own intrinsics")
        if self.camera_height is not None and not (np.isfinite(self.camera_height)
                                                   and 0.05 <= self.camera_height <= 100.0):
            raise RunError(f"--camera-height must be 0.05-100 m above the floor, got {self.camera_height}")
        if self.camera != "auto" and self.camera_height is not None:
            raise RunError(f"--camera-height applies to --camera auto only; {self.camera} has its own pose")
        if self.camera == "auto" and self.camera_name is not None:
            raise RunError("--camera-name applies to a camera file, not to --camera auto")


@dataclass
class RunSummary:
    """What a run did: frame counts, speeds of each stage and the files written."""

    frames: int
    detected_frames: int
    frames_without_person: list[int]
    init_frame: int
    coasted_frames: int
    failed_frames: int
    detector_fps: float
    detector_cached: bool
    estimator_fps: float
    camera_source: str
    seconds: dict[str, float] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    coasted_after_start: int = 0

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {
            "frames": self.frames, "detected_frames": self.detected_frames,
            "frames_without_person": len(self.frames_without_person),
            "frames_without_person_indices": self.frames_without_person, "init_frame": self.init_frame,
            "coasted_frames": self.coasted_frames, "coasted_after_start": self.coasted_after_start,
            "failed_frames": self.failed_frames,
            "detector_fps": self.detector_fps, "detector_cached": self.detector_cached,
            "estimator_fps": self.estimator_fps, "camera_source": self.camera_source,
            "seconds": self.seconds, "files": self.files, "notes": self.notes,
        }


def fit_camera_to_image(camera: Camera, width: int, height: int, source: str) -> tuple[Camera, list[str]]:
    """A calibration for another resolution of the same aspect ratio, rescaled to width x height (with a
    note); another aspect ratio is a RunError naming `source`. -> (camera, notes)"""
    if (camera.width, camera.height) == (width, height):
        return camera, []
    sx, sy = width / camera.width, height / camera.height
    if abs(sx - sy) > 0.01 * max(sx, sy):
        raise RunError(f"{source}: the calibration is for {camera.width}x{camera.height} images, the video is "
                       f"{width}x{height} (another aspect ratio)")
    K = camera.K.copy()
    K[0] *= sx
    K[1] *= sy
    note = (f"{Path(source).name}: intrinsics rescaled from {camera.width}x{camera.height} to the video's "
            f"{width}x{height}")
    return Camera(K=K, R=camera.R, t=camera.t, width=width, height=height, dist=camera.dist), [note]


def camera_from_file(path: str | Path, width: int, height: int, name: str | None = None) -> tuple[Camera, list[str]]:
    """The camera of a calibration file for width x height images: the only camera, or the one called `name`
    (a file with several needs a name). -> (camera, notes)"""
    path = Path(path)
    if not path.exists():
        raise RunError(f"--camera {path}: no such file (give a camera file or 'auto')")
    try:
        camera = load_camera(path, name, image_size=(width, height))
    except CameraError as exc:
        raise RunError(str(exc)) from None
    return fit_camera_to_image(camera, width, height, str(path))


def auto_camera_for(seq: KeypointSequence, height: float, *, focal_px: float | None = None,
                    fov_deg: float | None = None, camera_height: float | None = None,
                    height_given: bool = True) -> tuple[Camera, dict, list[str]]:
    """`--camera auto`: the camera estimated from the detected person (an upright adult of `height` m on a
    flat floor). seq: the detections; height_given: False when `height` is a default (then uncertain by
    `camera_auto.ASSUMED_STATURE_SIGMA`). -> (camera, figures for JSON, notes: the estimate and each of its
    warnings)"""
    from embodied_pose.camera_auto import ASSUMED_STATURE_SIGMA, estimate_camera

    auto = estimate_camera(seq, height, focal_px=focal_px, fov_deg=fov_deg, camera_height=camera_height,
                           stature_sigma=None if height_given else ASSUMED_STATURE_SIGMA)
    assumed = "" if height_given else ", a default: give --height"
    notes = [f"{auto.summary()} (the person assumed {height:.2f} m tall{assumed})", *auto.warnings]
    return auto.camera, {"source": "auto", "height_given": height_given, **auto.to_dict()}, notes


# Files a run writes; a re-run into the same folder removes the old ones first (keypoints.json stays: it
# is the detection cache and checks itself).
OUTPUT_FILES = ("camera.json", "camera_auto.json", "result.npz", "metrics.json", "overlay.mp4", "scene.mp4",
                "report.html", "result.bvh", "result.glb", "result.trc", "result.smpl.npz")
#: the file each export format writes in the output folder
EXPORT_FILES = {"bvh": "result.bvh", "gltf": "result.glb", "trc": "result.trc", "smpl": "result.smpl.npz"}


def _bar(progress: bool, total: int, desc: str):  # noqa: ANN202 - tqdm type
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc=desc, disable=not progress, dynamic_ncols=True)


class RunInterrupted(KeyboardInterrupt):
    """An interrupt (Ctrl-C) during `run_video`; the message says what was saved."""


def run_video(video: str | Path, out_dir: str | Path, options: RunOptions | None = None, *,
              echo: Callable[[str], None] = print) -> RunSummary:
    """Run the whole pipeline on one video file or image folder and write every output into out_dir.

    out_dir is checked before any work (a file, an unwritable folder or the input folder itself are refused);
    a run that fails before writing anything leaves no empty folder behind. An interrupt during the estimate
    saves the frames done as a partial result.npz; during the renders it keeps result.npz and metrics.json
    (both complete); either way it raises RunInterrupted saying which.
    -> RunSummary (also written into metrics.json under "run")
    """
    from embodied_pose.output_paths import check_output_folder

    out = Path(out_dir)
    check_output_folder(out, "--out", (video,))
    created = not out.exists()
    try:
        return _run_video(Path(video), out, options or RunOptions(), echo)
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # nothing was written: no empty folder left behind
        raise


def _run_video(video: Path, out: Path, opts: RunOptions, echo: Callable[[str], None]) -> RunSummary:
    """`run_video` once its output folder is checked."""
    from embodied_pose.detect.cache import load_or_detect
    from embodied_pose.estimator import EstimateInterrupted
    from embodied_pose.metrics.plausibility import plausibility_metrics, plausibility_series
    from embodied_pose.video.frames import open_frames

    out.mkdir(parents=True, exist_ok=True)
    if any((out / name).exists() for name in OUTPUT_FILES):
        echo(f"note: {out} holds an earlier run; its outputs are replaced (keypoints.json is kept when it matches)")
    for name in OUTPUT_FILES:  # no stale outputs of an earlier run next to this one's
        (out / name).unlink(missing_ok=True)
    seconds: dict[str, float] = {}
    files: dict[str, str] = {}
    notes: list[str] = []

    # everything that can be checked before the detector runs is checked now
    source = open_frames(video, fps=opts.fps)
    echo(f"{source.path}: {source.n_frames} frames, {source.width}x{source.height}, {source.fps:g} fps")
    if source.n_frames < MIN_FRAMES:
        raise RunError(f"{source.path}: {source.n_frames} frame(s); a run needs at least {MIN_FRAMES}")
    from embodied_pose.estimator import EstimatorError, check_fps

    try:
        check_fps(source.fps)  # before the detector runs
    except EstimatorError as exc:
        raise RunError(f"{source.path}: {exc}") from None
    scene: Scene = load_scene(opts.scene)
    body = Body(opts.height, opts.mass)
    camera: Camera | None = None
    camera_figures: dict = {"source": "auto"}
    if opts.camera != "auto":
        camera, camera_notes = camera_from_file(opts.camera, source.width, source.height, opts.camera_name)
        camera_figures = {"source": str(opts.camera), "name": opts.camera_name}
        notes += camera_notes

    start = time.perf_counter()
    seq, cached = load_or_detect(source, out / "keypoints.json", person=opts.person, progress=opts.progress)
    seconds["detect"] = time.perf_counter() - start
    files["keypoints"] = "keypoints.json"
    detector_fps = seq.meta.get("detector_fps")
    detector_fps = float(detector_fps) if detector_fps is not None else float("nan")
    kp = seq.ep12()
    outside = keypoints_present(kp) & ~pixels_in_image(kp[..., :2], source.width, source.height)
    if outside.any():  # a detector's guess of a limb beyond the frame edge: not an observation
        kp[outside] = [np.nan, np.nan, 0.0]
        notes.append(f"{int(outside.sum())} keypoints outside the image in {int(outside.any(axis=1).sum())} frames "
                     "were left out")
    present = keypoints_present(kp)
    detected = present.any(axis=1)
    need = InitConfig().min_visible
    if not np.any(present.sum(axis=1) >= need):
        raise RunError(f"{source.path}: a person was found in {int(detected.sum())} of {len(kp)} frames, but in "
                       f"none with {need} or more of the 12 body keypoints (needed to start); nothing to estimate")
    without = [int(t) for t in np.flatnonzero(~detected)]
    if without:
        notes.append(f"no person detected in {len(without)} of {len(kp)} frames (first: {without[:10]})")

    start = time.perf_counter()
    if camera is None:
        camera, camera_figures, camera_notes = auto_camera_for(seq, opts.height, focal_px=opts.focal_px,
                                                               fov_deg=opts.fov_deg, camera_height=opts.camera_height,
                                                               height_given=opts.height_given)
        notes += camera_notes
        if scene.primitives:
            notes.append("the auto camera defines its own room frame (camera above the origin, looking along "
                         "+x): the scene's furniture is not registered to it")
        write_json(out / "camera_auto.json", camera_figures)
        files["camera_auto"] = "camera_auto.json"
    seconds["camera"] = time.perf_counter() - start
    save_camera(camera, out / "camera.json")
    files["camera"] = "camera.json"

    start = time.perf_counter()
    try:
        with _bar(opts.progress, len(kp), "estimate") as bar:
            config = EstimatorConfig(physics=opts.physics, kinematic_policy=opts.kinematic_policy,
                                     humanoid_controller=opts.humanoid_controller,
                                     root_orientation=opts.root_orientation)
            result = estimate_sequence(kp, camera, scene, body, fps=seq.fps, config=config, init="auto",
                                       progress=bar.update, keypoint_format=seq.format)
    except EstimateInterrupted as stop:
        with interrupts_deferred():
            stop.result.save(out / "result.npz")
        raise RunInterrupted(f"interrupted after frame {len(stop.result) - 1} of {stop.frames_total}: the "
                             f"{len(stop.result)} frames done are saved in {out / 'result.npz'}, marked partial; "
                             "no metrics, renders or report") from None
    except KeyboardInterrupt:
        raise RunInterrupted(f"interrupted before the first frame was estimated: {out} holds the detections "
                             "(keypoints.json) and the camera, no result") from None
    seconds["estimate"] = time.perf_counter() - start
    with interrupts_deferred() as interrupted:  # the estimate is done: a late Ctrl-C must not lose it
        result.save(out / "result.npz")
    if interrupted:
        raise RunInterrupted(f"interrupted while saving: the whole result was saved first in {out / 'result.npz'}; "
                             "no metrics, renders or report")
    files["result"] = "result.npz"
    if result.init_frame > 0:
        notes.append(f"the estimate starts at frame {result.init_frame}, the first with {need}+ keypoints; the "
                     "frames before repeat its pose and are left out of the metrics")
    from embodied_pose.input_checks import fit_warnings

    notes += fit_warnings(result.reprojection_px, result.coasted, camera.width, camera.height)
    if result.restarted is not None and result.restarted.any():
        from embodied_pose.export.axes import frame_ranges

        notes.append(f"the estimate started afresh from the frame's own fit at {int(result.restarted.sum())} frames "
                     f"after coasting {config.reinit_after_coast_s:g} s or more (frames "
                     f"{frame_ranges(result.restarted)})")
    coasted_after = int(result.coasted[result.init_frame + 1:].sum())
    if coasted_after:
        notes.append(f"the body coasted (too few keypoints to steer it) through {coasted_after} frames after the start")

    series = plausibility_series(result, scene)
    start = result.init_frame  # the metrics cover the estimated frames, the plots the whole timeline
    metrics = plausibility_metrics(result.estimated(), scene, series={k: v[start:] for k, v in series.items()})
    summary = RunSummary(
        frames=len(kp), detected_frames=int(detected.sum()), frames_without_person=without,
        init_frame=result.init_frame, coasted_frames=int(result.coasted.sum()),
        failed_frames=int(result.failed.sum()), detector_fps=detector_fps, detector_cached=cached,
        estimator_fps=float(result.fps), camera_source=str(camera_figures["source"]), seconds=seconds, files=files,
        notes=notes, coasted_after_start=coasted_after,
    )

    def write_metrics() -> None:
        files["metrics"] = "metrics.json"
        write_json(out / "metrics.json", {"metrics": metrics, "run": summary.to_dict(), "camera": camera_figures,
                                          "timings_ms": result.timings_ms})

    write_metrics()  # now: a failing render below must not lose the figures
    try:
        _write_pictures(out, opts, result, scene, camera, source, seq, series, metrics, summary, files, seconds,
                        notes)
    except KeyboardInterrupt:
        raise RunInterrupted(f"interrupted while writing the exports, renders or report: {out / 'result.npz'} and "
                             "metrics.json are complete; files not finished were not written") from None
    write_metrics()
    return summary


def _write_pictures(out: Path, opts: RunOptions, result: SequenceResult, scene: Scene, camera: Camera,
                    source: FrameSource, seq: KeypointSequence, series: dict, metrics: dict, summary: RunSummary,
                    files: dict[str, str], seconds: dict[str, float], notes: list[str]) -> None:
    """The exports, overlay.mp4, scene.mp4, plots and report.html of a run (`files`, `seconds`, `notes` grow)."""
    if opts.exports:
        from embodied_pose.export import ExportOptions, export_result

        start = time.perf_counter()
        for fmt in opts.exports:  # a run exports what it has: unobserved frames are marked, or noted for BVH
            name = EXPORT_FILES[fmt]
            options = ExportOptions(allow_unobserved=fmt == "bvh")  # BVH cannot mark them: written, and noted
            notes += export_result(result, fmt, out / name, options, scene=scene, camera=camera,
                                   source=str(out / "result.npz"))
            files[f"export_{fmt}"] = name
        seconds["export"] = time.perf_counter() - start

    videos: list[Path] = []
    if opts.renders:
        from embodied_pose.render.overlay import write_overlay_video
        from embodied_pose.render.scene_view import render_scene_video

        for name, make in (("overlay", lambda p: write_overlay_video(p, source, camera, result, seq,
                                                                     progress=opts.progress)),
                           ("scene", lambda p: render_scene_video(p, result, scene, camera, progress=opts.progress))):
            start = time.perf_counter()
            try:
                videos.append(make(out / f"{name}.mp4"))
                files[name] = f"{name}.mp4"
            except (ValueError, RuntimeError, OSError) as exc:
                notes.append(f"{name}.mp4 was not written: {exc}")
            seconds[name] = time.perf_counter() - start
    plots: list[Path] = []
    if opts.plots:
        from embodied_pose.render.plots import write_plots
        from embodied_pose.render.report import write_report

        start = time.perf_counter()
        plots = write_plots(out / "plots", result, scene, series)
        seconds["plots"] = time.perf_counter() - start
        files["plots"] = "plots/"
        files["report"] = "report.html"
        shown = {k: v for k, v in summary.to_dict().items()
                 if k not in ("frames_without_person_indices", "files", "notes", "seconds")}
        shown["seconds per stage"] = ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items())
        shown["estimator ms per frame"] = ", ".join(f"{k} {v:.2f}" for k, v in result.timings_ms.items())
        from embodied_pose.render.viewer import viewer_data, viewer_section, write_viewer_assets

        write_viewer_assets(out)  # the report's interactive 3D view: three.js and our viewer beside it
        files["viewer"] = "viewer/"
        write_report(out, title=f"embodied-pose: {source.path.name}", metrics=metrics, summary=shown, plots=plots,
                     videos=videos, notes=notes, viewer=viewer_section(viewer_data(result, scene, camera)))
