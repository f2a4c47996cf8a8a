"""The `embodied-pose` command line: retarget, synth, estimate, eval, run, export, demo, dataset, train, info."""

from __future__ import annotations

import sys
from pathlib import Path

import click
import numpy as np

from embodied_pose.atomic_io import interrupts_deferred
from embodied_pose.json_output import write_json


class _CleanErrors(click.Group):
    """Turn the package's own input errors (ValueError subclasses, missing files) into one clear line."""

    def invoke(self, ctx: click.Context) -> object:
        try:
            return super().invoke(ctx)
        except (ValueError, OSError) as exc:
            if isinstance(exc, click.ClickException):
                raise
            raise click.ClickException(str(exc)) from exc
        except KeyboardInterrupt:  # files are written whole or not at all: what is complete stays
            click.echo("interrupted: the files already complete stay, none is half-written", err=True)
            sys.exit(130)


@click.group(cls=_CleanErrors)
@click.version_option(package_name="embodied-pose")
def main() -> None:
    """Global 3D human pose from one calibrated camera in a known room (Luo et al., NeurIPS 2022)."""


def _write_json(path: str | Path | None, data: dict) -> None:
    if path is not None:
        write_json(path, data)


def _check_out(path: str, option: str, inputs: tuple[str | None, ...] = ()) -> None:
    """Refuse an output file that cannot be written or names an input (before any work); say when it replaces
    an existing file."""
    from embodied_pose.output_paths import check_output_file

    note = check_output_file(path, option, inputs)
    if note:
        click.echo(f"note: {note}")


_CAMERA_NAME = click.option("--camera-name", help="Which camera of a calibration file that holds several.")


def _require_suffix(path: str, option: str, suffixes: tuple[str, ...]) -> None:
    """Refuse an output name whose suffix the writer would not honour (before anything is written)."""
    if Path(path).suffix.lower() not in suffixes:
        raise click.UsageError(f"{option} {path}: the file name must end in {' or '.join(suffixes)}")


@main.command()
@click.argument("source", type=click.Path(exists=True, dir_okay=False))
@click.option("--amc", type=click.Path(exists=True, dir_okay=False), help="AMC motion for an ASF skeleton SOURCE.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Motion npz to write.")
@click.option("--height", type=float, help="Subject height in metres (default: estimated from the file).")
@click.option("--fps", "fps_out", type=float, default=30.0, show_default=True, help="Output frame rate.")
@click.option("--fps-in", type=float, help="Override the file's frame rate (some headers are wrong).")
@click.option("--unit", help="Length unit of a BVH file: m, cm, mm, inch or a scale to metres (default: detect).")
@click.option("--up", type=click.Choice(["y", "z"]), help="Up axis of a BVH file (default: detect).")
@click.option("--map", "map_path", type=click.Path(exists=True, dir_okay=False),
              help="Landmark map JSON naming the source joints of our landmarks (README: 'Landmark map').")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the retargeting figures as JSON.")
def retarget(source: str, amc: str | None, out: str, height: float | None, fps_out: float, fps_in: float | None,
             unit: str | None, up: str | None, map_path: str | None, json_out: str | None) -> None:
    """Retarget a mocap file (BVH, ASF+AMC, AMASS npz) onto our skeleton and write a motion npz."""
    from embodied_pose.motion.retarget import retarget_file

    _require_suffix(out, "--out", (".npz",))
    if fps_in is not None and not (np.isfinite(fps_in) and 1.0 <= fps_in <= 1000.0):
        raise click.BadParameter(f"{fps_in:g}: a mocap file's frame rate lies between 1 and 1000 frames per second",
                                 param_hint="--fps-in")
    _check_out(out, "--out", (source, amc, map_path, json_out))
    unit_arg: str | float | None = unit
    if unit is not None:
        try:
            unit_arg = float(unit)
        except ValueError:
            unit_arg = unit
    motion = retarget_file(source, amc=amc, out=out, height=height, fps_out=fps_out, unit=unit_arg, up=up,
                           fps_in=fps_in, progress=True, landmark_map=map_path)
    from embodied_pose.input_checks import motion_warnings

    warnings = motion_warnings(motion.joints(), motion.fps, source)
    if len(motion) < 2:
        warnings.append(f"{source}: the retargeted motion has {len(motion)} frame (check --fps-in and --fps)")
    for line in warnings:
        click.echo(f"warning: {line}")
    info = {k: v for k, v in motion.meta.items() if isinstance(v, int | float | str)}
    info.update(frames=len(motion), fps=motion.fps, height=motion.body.height, out=out)
    for key, value in info.items():
        click.echo(f"{key:>24}: {value}")
    _write_json(json_out, {**info, "warnings": warnings})


@main.command()
@click.option("--motion", "motion_path", required=True, type=click.Path(exists=True, dir_okay=False),
              help="Motion npz (from `retarget`).")
@click.option("--scene", default="empty", show_default=True, help="Scene JSON/MJCF file or built-in name.")
@click.option("--camera", "camera_path", type=click.Path(exists=True, dir_okay=False), help="Camera file.")
@click.option("--random-camera", is_flag=True, help="Sample a camera that keeps the person in view.")
@click.option("--place/--no-place", default=False, help="First move the motion to a free spot in the scene.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Keypoints file (.json or .npz).")
@click.option("--camera-out", type=click.Path(dir_okay=False),
              help="Where to write the camera (default: next to --out).")
@_CAMERA_NAME
def synth(motion_path: str, scene: str, camera_path: str | None, random_camera: bool, place: bool, seed: int,
          out: str, camera_out: str | None, camera_name: str | None) -> None:
    """Synthesise corrupted 2D keypoints of a motion seen by a camera in a scene."""
    from embodied_pose.camera import load_camera, save_camera
    from embodied_pose.motion.motion import load_motion
    from embodied_pose.motion.placement import place_in_scene
    from embodied_pose.observe.keypoint_file import save_keypoints
    from embodied_pose.observe.synthetic import frames_in_view, sample_camera, synthesize
    from embodied_pose.scene import load_scene

    if random_camera == (camera_path is not None):
        raise click.UsageError("give exactly one of --camera FILE and --random-camera")
    _require_suffix(out, "--out", (".json", ".npz"))
    _check_out(out, "--out", (motion_path, camera_path, camera_out))
    if camera_out is not None:
        _require_suffix(camera_out, "--camera-out", (".json", ".toml", ".yml", ".yaml"))
        _check_out(camera_out, "--camera-out", (motion_path, camera_path, out))
    motion = load_motion(motion_path)
    the_scene = load_scene(scene)
    if place:
        motion = place_in_scene(motion, the_scene)
        moved = Path(out).with_suffix("").as_posix() + ".motion.npz"
        motion.save(moved)
        click.echo(f"placed motion written to {moved}")
    if random_camera:
        camera, frac = sample_camera(motion, np.random.default_rng(seed), the_scene)
        if frac < 1.0:
            click.echo(f"warning: the best camera found keeps the whole body in view in {frac:.0%} of frames")
    else:
        camera = load_camera(camera_path, camera_name)
        frac = float(np.mean(frames_in_view(camera, motion.joints())))
        if frac == 0.0:
            raise click.ClickException(f"{camera_path}: the camera never sees the whole body of {motion_path} "
                                       "(behind the camera or outside the image in every frame)")
        if frac < 1.0:
            click.echo(f"warning: {camera_path} sees the whole body in only {frac:.0%} of the frames")
    obs = synthesize(motion, camera, the_scene, seed=seed)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    save_keypoints(obs.keypoints, out)
    cam_path = camera_out or (Path(out).with_suffix("").as_posix() + ".camera.json")
    save_camera(camera, cam_path)
    click.echo(f"{len(obs.keypoints)} frames -> {out}; camera -> {cam_path}")
    for key, value in obs.counts.items():
        click.echo(f"{key:>12}: {value}")


def _load_prediction(path: str) -> dict:
    """A motion npz or an estimator result npz -> dict with joints (T,24,3), pose (T,75) or None,
    fps or None, body or None, failed, residual_force (or None)."""
    from embodied_pose.motion.motion import MOTION_FORMAT, load_motion, read_npz
    from embodied_pose.result import RESULT_FORMAT, load_result

    fields = read_npz(path, "motion or result npz", written_by="`embodied-pose retarget`, `estimate` or `run`")
    kind = str(fields.get("format", ""))
    if kind == MOTION_FORMAT or (kind != RESULT_FORMAT and "pose" in fields and "joints" not in fields):
        motion = load_motion(path)
        return {"joints": motion.joints(), "pose": motion.pose, "fps": motion.fps, "body": motion.body}
    if kind != RESULT_FORMAT:
        raise click.ClickException(f"{path}: neither a motion npz nor an estimator result npz")
    r = load_result(path)
    physics = r.qpos.shape[1] > 0
    return {"joints": r.joints, "pose": r.pose, "fps": r.fps_input, "body": r.body, "failed": r.failed,
            "residual_force": r.residual_force if physics else None, "estimate_fps": r.fps}


@main.command(name="eval")
@click.option("--pred", required=True, type=click.Path(exists=True, dir_okay=False),
              help="Estimator result npz or motion npz.")
@click.option("--gt", required=True, type=click.Path(exists=True, dir_okay=False), help="Ground-truth motion npz.")
@click.option("--scene", help="Scene file or built-in name for the scene-penetration metrics.")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the metrics as JSON.")
def eval_cmd(pred: str, gt: str, scene: str | None, json_out: str | None) -> None:
    """Compare a prediction with the ground truth: SR, (A-/PA-)MPJPE, accel, penetration, foot skate."""
    from embodied_pose.metrics import evaluate, format_table
    from embodied_pose.motion.motion import load_motion
    from embodied_pose.scene import load_scene

    if json_out is not None:
        _check_out(json_out, "--json", (pred, gt))
    truth = load_motion(gt)
    p = _load_prediction(pred)
    if len(p["joints"]) != len(truth):
        raise click.ClickException(f"{pred} has {len(p['joints'])} frames but {gt} has {len(truth)}")
    the_scene = load_scene(scene) if scene else None
    metrics = evaluate(p["joints"], truth.joints(), fps=p["fps"] or truth.fps, body=p["body"] or truth.body,
                       pred_pose=p["pose"], scene_sdf=the_scene, failed=p.get("failed"),
                       residual_force=p.get("residual_force"))
    if "estimate_fps" in p:
        metrics["FPS"] = float(p["estimate_fps"])
    click.echo(format_table({Path(pred).name: metrics}, transpose=True))
    _write_json(json_out, metrics)


def _load_init_pose(path: str) -> np.ndarray:
    """--init FILE: a motion npz (its first pose) or an npz with 'pose' (75,) or (T, 75)."""
    from embodied_pose.motion.motion import read_npz

    data = read_npz(path, "initial pose npz", written_by="`embodied-pose retarget` or `estimate`")
    if "pose" not in data:
        raise click.ClickException(f"{path}: field 'pose' is missing (expected (75,) or (T, 75))")
    try:
        given = np.asarray(data["pose"], dtype=float)
    except (TypeError, ValueError):
        raise click.ClickException(f"{path}: field 'pose' is not numeric (dtype {data['pose'].dtype})") from None
    if given.ndim == 2 and given.shape[1] == 75 and len(given) == 0:
        raise click.ClickException(f"{path}: field 'pose' has no frames (shape {given.shape})")
    pose = given[0] if given.ndim == 2 else given
    if pose.shape != (75,):
        raise click.ClickException(f"{path}: field 'pose' must be (75,) or (T, 75), got {given.shape}")
    if not np.all(np.isfinite(pose)):
        raise click.ClickException(f"{path}: field 'pose' (frame 0) has non-finite values at "
                                   f"{np.flatnonzero(~np.isfinite(pose)).tolist()[:8]}")
    return pose


@main.command()
@click.option("--keypoints", "keypoints_path", required=True, type=click.Path(exists=True, dir_okay=False),
              help="Keypoints JSON/npz (any supported format).")
@click.option("--camera", "camera_path", required=True, type=click.Path(exists=True, dir_okay=False),
              help="Camera file (JSON, Pose2Sim TOML, OpenCV YAML).")
@click.option("--scene", default="empty", show_default=True, help="Scene JSON/MJCF file or built-in name.")
@click.option("--height", type=float, default=1.75, show_default=True, help="Body height in metres.")
@click.option("--mass", type=float, help="Body mass in kg (default: from height at BMI 22.5).")
@click.option("--body", "body_path", type=click.Path(exists=True, dir_okay=False),
              help="Take the body (height, mass, segment scales) from a motion or result npz instead.")
@click.option("--init", "init", default="auto", show_default=True,
              help="'auto' (fit the first frames) or an npz with the first pose ('pose').")
@click.option("--physics/--no-physics", default=True, show_default=True,
              help="--no-physics runs the kinematic-only baseline.")
@click.option("--policy", "kinematic_policy", default="model-based", show_default=True,
              help="Kinematic policy: 'model-based', 'learned' (the shipped network) or a weights .npz file.")
@click.option("--controller", "humanoid_controller", default="model-based", show_default=True,
              help="Humanoid controller: 'model-based', 'learned' (the shipped PPO correction) or a weights .npz.")
@click.option("--orientation", "root_orientation", default="learned", show_default=True,
              help="Root-orientation cue of the MPG: 'travel' (direction of travel), 'learned' (the shipped TCN) "
                   "or a TCN weights .npz file.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Result npz to write.")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the run summary as JSON.")
@_CAMERA_NAME
def estimate(keypoints_path: str, camera_path: str, scene: str, height: float, mass: float | None,
             body_path: str | None, init: str, physics: bool, kinematic_policy: str, humanoid_controller: str,
             root_orientation: str, out: str, json_out: str | None, camera_name: str | None) -> None:
    """Estimate the global 3D motion from 2D keypoints, a camera and a scene (causal, frame by frame)."""
    from tqdm import tqdm

    from embodied_pose.body import Body
    from embodied_pose.camera import load_camera
    from embodied_pose.control.learned import check_controller_name
    from embodied_pose.estimator import EstimateInterrupted, EstimatorConfig, estimate_sequence
    from embodied_pose.input_checks import fit_warnings, keypoint_warnings, start_pose_penetration
    from embodied_pose.observe.keypoint_file import load_keypoints
    from embodied_pose.orientation_tcn import check_orientation_name
    from embodied_pose.output_paths import check_output_file
    from embodied_pose.policy.learned import check_policy_name
    from embodied_pose.scene import load_scene

    _require_suffix(out, "--out", (".npz",))
    replaced = check_output_file(out, "--out", (keypoints_path, camera_path, body_path, init, json_out))
    if json_out is not None:
        check_output_file(json_out, "--json", (keypoints_path, camera_path, body_path, init, out))
    if replaced:
        click.echo(f"note: {replaced}")
    seq = load_keypoints(keypoints_path)
    camera = load_camera(camera_path, camera_name)
    check_policy_name(kinematic_policy)  # a bad weights file fails before any work
    check_controller_name(humanoid_controller)
    check_orientation_name(root_orientation)
    if (seq.width, seq.height) != (camera.width, camera.height):
        click.echo(f"warning: keypoints are for {seq.width}x{seq.height} images, the camera is "
                   f"{camera.width}x{camera.height}")
    kp, warnings = keypoint_warnings(seq, camera.width, camera.height, keypoints_path)  # bad points: missing
    for line in warnings:
        click.echo(f"warning: {line}")
    bad = ~np.isfinite(kp[..., :2]).all(axis=-1) | (kp[..., 2] < 0.1)
    init_pose = init if init == "auto" else _load_init_pose(init)
    if body_path is not None:
        from embodied_pose.motion.motion import body_from_npz, read_npz

        body = body_from_npz(read_npz(body_path, "motion or result npz"), body_path)
    else:
        body = Body(height, mass)
    the_scene = load_scene(scene)
    if not isinstance(init_pose, str):  # said before the work; an automatic start is checked after it
        inside = start_pose_penetration(body, init_pose, the_scene)
        if inside is not None:
            warnings.append(f"{init}: the start pose is {inside}")
            click.echo(f"warning: {warnings[-1]}")
    config = EstimatorConfig(physics=physics, kinematic_policy=kinematic_policy,
                             humanoid_controller=humanoid_controller, root_orientation=root_orientation)
    try:
        with tqdm(total=len(kp), unit="frame", desc="estimate") as bar:
            result = estimate_sequence(kp, camera, the_scene, body, fps=seq.fps,
                                       config=config, init=init_pose, progress=bar.update,
                                       keypoint_format=seq.format)
    except EstimateInterrupted as stop:
        with interrupts_deferred():
            stop.result.save(out)
        done = "marked partial" if stop.result.partial else "all of them"
        click.echo(f"interrupted after frame {len(stop.result) - 1} of {stop.frames_total}: the {len(stop.result)} "
                   f"frames done are saved in {out} ({done})", err=True)
        sys.exit(130)
    except KeyboardInterrupt:
        click.echo(f"interrupted before the first frame was estimated: nothing saved, {out} not written", err=True)
        sys.exit(130)
    with interrupts_deferred() as interrupted:
        result.save(out)
    if interrupted:
        click.echo(f"interrupted while saving: the whole result was saved first in {out}", err=True)
        sys.exit(130)
    late = fit_warnings(result.reprojection_px, result.coasted, camera.width, camera.height)
    if isinstance(init_pose, str):
        inside = start_pose_penetration(body, result.target_pose[result.init_frame], the_scene)
        if inside is not None:
            late.append(f"the automatic start pose (frame {result.init_frame}) is {inside}")
    for line in late:
        warnings.append(line)
        click.echo(f"warning: {line}")
    summary = result.summary()
    summary.update(empty_frames=len(seq.empty_frames), frames_with_missing_points=int(bad.any(axis=1).sum()),
                   init_frame=result.init_frame, timings_ms=result.timings_ms, out=out, warnings=warnings)
    speed = f"{result.fps:.0f} frames/s" if np.isfinite(result.fps) else "- frames/s (one frame: nothing stepped)"
    click.echo(f"{len(result)} frames -> {out} at {speed} (detector excluded)")
    click.echo(f"coasted {summary['coasted_frames']} frames (too few keypoints), "
               f"balance lost in {summary['failed_frames']}, {summary['empty_frames']} empty frames in the input, "
               f"{summary['restarts']} fresh starts after long coasts")
    click.echo("ms per frame: " + ", ".join(f"{k} {v:.2f}" for k, v in result.timings_ms.items()))
    _write_json(json_out, summary)


def _parse_point(value: str | None) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        x, y = (float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter(f"expected two numbers 'x,y' (pixels), got {value!r}", param_hint="--person") from None
    return x, y


@main.command()
@click.argument("videos", metavar="VIDEO...", nargs=-1, required=True, type=click.Path(exists=True))
@click.option("--camera", "camera", default="auto", show_default=True,
              help="Camera file (JSON, Pose2Sim TOML, OpenCV YAML) or 'auto' (from the person over a flat floor).")
@click.option("--camera-name", help="Which camera of a calibration file that holds several.")
@click.option("--scene", default="empty", show_default=True, help="Scene JSON/MJCF file or built-in name.")
@click.option("--height", type=float, help="The person's height in metres (default 1.75, which --camera auto then "
              "treats as a guess, +-6 %).")
@click.option("--mass", type=float, help="Body mass in kg (default: from height at BMI 22.5).")
@click.option("--person", help="'x,y': follow the person nearest this pixel on the first frame (default: the most "
              "prominent).")
@click.option("--fps", type=float, help="Override the video's frame rate (image folders default to 30).")
@click.option("--focal", "focal_px", type=float, help="Focal length in pixels for --camera auto.")
@click.option("--fov", "fov_deg", type=float, help="Horizontal field of view in degrees for --camera auto.")
@click.option("--camera-height", "camera_height", type=float,
              help="The camera's height above the floor in metres, if you measured it (--camera auto): with it the "
              "pitch of a person who stands still is determined.")
@click.option("--physics/--no-physics", default=True, show_default=True,
              help="--no-physics runs the kinematic-only baseline.")
@click.option("--policy", "kinematic_policy", default="model-based", show_default=True,
              help="Kinematic policy: 'model-based', 'learned' or a weights .npz file.")
@click.option("--controller", "humanoid_controller", default="model-based", show_default=True,
              help="Humanoid controller: 'model-based', 'learned' (the shipped PPO correction) or a weights .npz.")
@click.option("--orientation", "root_orientation", default="learned", show_default=True,
              help="Root-orientation cue: 'travel', 'learned' (the shipped TCN) or a TCN weights .npz file.")
@click.option("--renders/--no-renders", default=True, show_default=True, help="Write overlay.mp4 and scene.mp4.")
@click.option("--export", "exports", default="",
              help="Also export the result: a comma-separated list of bvh, gltf, trc, smpl (see `export`).")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Output folder (a batch: one sub-folder per video, plus summary.csv/json and index.html).")
@click.option("--workers", type=click.IntRange(min=1), help="Batch: videos in parallel (default: cores or the "
              "cluster's CPUs).")
@click.option("--ray-address", help="Batch: run the videos on a Ray cluster: 'auto' or HOST:PORT (the [scale] extra).")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Also write the run summary as JSON here.")
def run(videos: tuple[str, ...], camera: str, camera_name: str | None, scene: str, height: float | None,
        mass: float | None, person: str | None,
        fps: float | None, focal_px: float | None, fov_deg: float | None, camera_height: float | None, physics: bool,
        kinematic_policy: str, humanoid_controller: str,
        root_orientation: str, renders: bool, exports: str, out_dir: str, workers: int | None,
        ray_address: str | None, json_out: str | None) -> None:
    """From a video file or image folder to a 3D result in the room: detections, camera, estimate, renders,
    plots, metrics and report.html in --out. Several videos, or a folder of videos, run as a batch."""
    from embodied_pose.batch import batch_inputs, run_batch
    from embodied_pose.run import RunInterrupted, RunOptions, run_video

    formats = tuple(f.strip() for f in exports.split(",") if f.strip())
    options = RunOptions(camera=camera, camera_name=camera_name, scene=scene,
                         height=1.75 if height is None else height, height_given=height is not None, mass=mass,
                         person=_parse_point(person), fps=fps, focal_px=focal_px, fov_deg=fov_deg,
                         camera_height=camera_height, physics=physics,
                         kinematic_policy=kinematic_policy, humanoid_controller=humanoid_controller,
                         root_orientation=root_orientation, renders=renders,
                         exports=formats)
    batch = batch_inputs(videos)
    if batch is not None:
        result = run_batch(batch, out_dir, options, executor=_executor_config(workers, ray_address), echo=click.echo)
        for row in result.rows:
            if row["status"] == "failed":
                click.echo(f"failed: {row['video']}: {row.get('message', '')}")
        click.echo(f"{len(result.rows)} videos: {result.count('done')} done, {result.count('skipped')} skipped "
                   f"(already done), {result.count('failed')} failed; index.html, summary.csv and summary.json "
                   f"in {out_dir}")
        _write_json(json_out, result.to_dict())
        if result.count("failed"):
            sys.exit(1)
        return
    if workers is not None or ray_address is not None:
        raise click.UsageError("--workers and --ray-address apply to a batch of several videos")
    if json_out is not None:
        _check_out(json_out, "--json", tuple(videos))
    try:
        summary = run_video(videos[0], out_dir, options, echo=click.echo)
    except RunInterrupted as stop:
        click.echo(str(stop), err=True)
        sys.exit(130)
    for note in summary.notes:
        click.echo(f"note: {note}")
    cached = " (cached detections)" if summary.detector_cached else ""
    click.echo(f"detector: a person in {summary.detected_frames}/{summary.frames} frames, "
               f"{summary.detector_fps:.1f} frames/s{cached}")
    before = f" (frames 0-{summary.init_frame - 1} before it repeat its pose)" if summary.init_frame else ""
    click.echo(f"estimator: {summary.estimator_fps:.0f} frames/s (detector excluded), balance lost in "
               f"{summary.failed_frames} frames, coasted {summary.coasted_after_start} after the start at frame "
               f"{summary.init_frame}{before}")
    click.echo(f"wrote {', '.join(summary.files.values())} in {out_dir}")
    _write_json(json_out, summary.to_dict())


@main.command(name="export")
@click.argument("result_path", metavar="RESULT", type=click.Path(exists=True, dir_okay=False))
@click.option("--to", "fmt", required=True, type=click.Choice(["bvh", "gltf", "trc", "smpl"]),
              help="bvh (Blender, Unity, MotionBuilder), gltf (.glb: body, furniture, camera), trc (OpenSim markers), "
                   "smpl (AMASS-layout npz).")
@click.option("--out", required=True, type=click.Path(dir_okay=False),
              help="File to write: .bvh, .glb, .trc or .npz, after the format.")
@click.option("--up", type=click.Choice(["y", "z"]), default="y", show_default=True,
              help="BVH up axis (Blender and Unity expect y).")
@click.option("--unit", type=click.Choice(["m", "cm"]), default="m", show_default=True, help="BVH length unit.")
@click.option("--scene", help="Scene file or built-in name whose furniture the glTF file shows.")
@click.option("--camera", "camera_path", type=click.Path(exists=True, dir_okay=False),
              help="Camera the glTF file shows (default: camera.json next to RESULT, when there is one).")
@click.option("--allow-unobserved", is_flag=True,
              help="Write coasted or failed frames as estimated (BVH cannot mark them; TRC leaves them empty).")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write what was exported as JSON.")
@_CAMERA_NAME
def export_cmd(result_path: str, fmt: str, out: str, up: str, unit: str, scene: str | None, camera_path: str | None,
               allow_unobserved: bool, json_out: str | None, camera_name: str | None) -> None:
    """Export an estimate (result.npz) for another tool: BVH, glTF 2.0 (.glb), OpenSim TRC or SMPL-style npz."""
    from embodied_pose.camera import load_camera
    from embodied_pose.export import ExportOptions, check_format, export_result
    from embodied_pose.result import load_result
    from embodied_pose.scene import load_scene

    check_format(fmt, out)
    if Path(out).resolve() == Path(result_path).resolve():
        raise click.UsageError(f"--out {out} is the result itself; choose another file")
    _check_out(out, "--out", (result_path, camera_path, scene, json_out))
    options = ExportOptions(up=up, unit=unit, allow_unobserved=allow_unobserved)
    result = load_result(result_path)
    the_scene = load_scene(scene) if scene is not None else None
    camera = None
    if fmt == "gltf":
        beside = Path(result_path).with_name("camera.json")
        if camera_path is None and beside.is_file():
            camera_path = str(beside)
        camera = load_camera(camera_path, camera_name) if camera_path is not None else None
    notes = export_result(result, fmt, out, options, scene=the_scene, camera=camera, source=result_path)
    if fmt == "gltf" and the_scene is None:
        notes.append("no --scene: the glTF file has the body and the camera, no furniture")
    for note in notes:
        click.echo(f"note: {note}")
    click.echo(f"{len(result)} frames at {result.fps_input:g} fps -> {out} ({fmt})")
    _write_json(json_out, {"result": result_path, "format": fmt, "out": out, "frames": len(result),
                           "fps": result.fps_input, "camera": camera_path, "scene": scene, "notes": notes})


@main.command()
@click.option("--out", "out_dir", default="out/demo", show_default=True, type=click.Path(file_okay=False))
@click.option("--scene", default="office", show_default=True, help="Scene for the demo.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
def demo(out_dir: str, scene: str, seed: int) -> None:
    """The embedded default: retarget the shipped CMU walk, place it in a room, observe it, evaluate."""
    from embodied_pose.demo import run_demo

    run_demo(Path(out_dir), scene_name=scene, seed=seed, echo=click.echo)


def _executor_config(workers: int | None, ray_address: str | None):
    from embodied_pose.parallel import ExecutorConfig

    return ExecutorConfig(workers=workers, ray_address=ray_address)


@main.group()
def dataset() -> None:
    """The motion library (every clip retargeted once, split by subject) and synthetic training episodes."""


@dataset.command(name="build")
@click.option("--mocap", "mocap_dirs", required=True, multiple=True, type=click.Path(exists=True, file_okay=False),
              help="A folder of mocap (BVH, ASF/AMC, AMASS npz), or a folder of such source folders; repeatable.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False), help="Library folder.")
@click.option("--fps", "fps_out", type=float, default=30.0, show_default=True, help="Frame rate of the clips.")
@click.option("--map", "map_path", type=click.Path(exists=True, dir_okay=False),
              help="Landmark map JSON for rigs the automatic map cannot read (see `retarget --map`).")
@click.option("--workers", type=click.IntRange(min=1), help="Parallel tasks (default: cores or the cluster's CPUs).")
@click.option("--ray-address", help="Run the tasks on a Ray cluster: 'auto' or HOST:PORT (the [scale] extra).")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the build report as JSON.")
def dataset_build(mocap_dirs: tuple[str, ...], out_dir: str, fps_out: float, map_path: str | None,
                  workers: int | None, ray_address: str | None, json_out: str | None) -> None:
    """Retarget every clip once into a library (cached by content: a re-run does only new or changed files)."""
    from embodied_pose.dataset.library import BuildReport, RetargetSettings, build_library, library_summary
    from embodied_pose.motion.resample import check_fps_out

    check_fps_out(fps_out)
    settings = RetargetSettings(fps_out=fps_out, landmark_map=Path(map_path).read_text() if map_path else None)
    try:
        report = build_library(mocap_dirs, out_dir, settings=settings,
                               executor=_executor_config(workers, ray_address), echo=click.echo)
    except KeyboardInterrupt as exc:
        done = exc.args[0] if exc.args and isinstance(exc.args[0], BuildReport) else None
        n = f"{done.retargeted} clips retargeted, " if done else ""
        click.echo(f"interrupted: {n}the index lists every finished clip; run the same command to continue",
                   err=True)
        sys.exit(130)
    from embodied_pose.dataset.library import MotionLibrary

    index = MotionLibrary(out_dir).index
    summary = library_summary(index)
    click.echo(f"{summary['clips']} clips, {summary['minutes']:.1f} min in {out_dir} "
               f"({report.retargeted} retargeted, {report.cached} cached, {len(report.failed)} failed, "
               f"{len(report.duplicates)} duplicate trials skipped) in {report.seconds:.0f} s on "
               f"{report.workers} {report.backend} worker(s)")
    click.echo(f"{'source':<14}{'clips':>7}{'minutes':>9}{'train':>8}{'valid':>8}{'test':>8}{'failed':>8}")
    for name, s in summary["sources"].items():
        click.echo(f"{name:<14}{s['clips']:>7}{s['minutes']:>9.1f}{s['train_minutes']:>8.1f}"
                   f"{s['validation_minutes']:>8.1f}{s['test_minutes']:>8.1f}{s['failures']:>8}")
    for split, s in summary["splits"].items():
        click.echo(f"{split:>10}: {s['clips']} clips, {s['minutes']:.1f} min, subjects {', '.join(s['subjects'])}")
    for f in report.failed:
        click.echo(f"failed: {f['input']}: {f['reason']}")
    _write_json(json_out, report.to_dict(index))


@dataset.command(name="episodes")
@click.argument("library", type=click.Path(exists=True, file_okay=False))
@click.option("--split", type=click.Choice(["train", "validation", "test"]), default="train", show_default=True)
@click.option("--count", type=click.IntRange(min=1), required=True, help="Number of episodes.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False), help="Folder for the shards.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--shard-size", type=click.IntRange(min=1), default=64, show_default=True, help="Episodes per shard.")
@click.option("--frames", type=click.IntRange(min=2), default=150, show_default=True,
              help="Episode length in frames (clipped to the clip).")
@click.option("--furniture", "furniture_paths", multiple=True, type=click.Path(exists=True),
              help="Furniture scene files (MJCF or JSON; a folder: every .xml / .json in it) placed in the random "
              "rooms beside the built-in kinds, e.g. ../shared/data/scenes/furniture_mujoco_mpc; repeatable.")
@click.option("--weighting", type=click.Choice(["category", "duration", "clip"]), default="category",
              show_default=True, help="How clips are drawn: every motion category equally, by duration, or uniform.")
@click.option("--preview/--no-preview", default=True, show_default=True,
              help="Also draw the first 4 episodes into DIR/preview.png (needs matplotlib, the [video] extra).")
@click.option("--workers", type=click.IntRange(min=1), help="Parallel tasks (default: cores or the cluster's CPUs).")
@click.option("--ray-address", help="Run the tasks on a Ray cluster: 'auto' or HOST:PORT (the [scale] extra).")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the job's figures as JSON.")
def dataset_episodes(library: str, split: str, count: int, out_dir: str, seed: int, shard_size: int, frames: int,
                     furniture_paths: tuple[str, ...], weighting: str, preview: bool, workers: int | None,
                     ray_address: str | None, json_out: str | None) -> None:
    """Synthetic training episodes (the paper's appendix): augmented clips in random rooms, random cameras,
    corrupted 2D keypoints; written as shards a trainer streams."""
    from dataclasses import asdict, replace

    from embodied_pose.dataset.episode_job import make_episode_shards
    from embodied_pose.dataset.episodes import EpisodeConfig
    from embodied_pose.dataset.library import MotionLibrary
    from embodied_pose.dataset.rooms import furniture_json
    from embodied_pose.scene import load_scene

    files = []
    for given in furniture_paths:
        path = Path(given)
        found = sorted(f for f in path.iterdir() if f.suffix.lower() in (".xml", ".json")) if path.is_dir() else [path]
        if not found:
            raise click.ClickException(f"--furniture {given}: no .xml or .json scene files in it")
        files += found
    furniture = tuple(furniture_json(load_scene(f)) for f in files)
    base = EpisodeConfig()
    config = replace(base, frames=frames, room=replace(base.room, furniture=furniture))
    if furniture:
        click.echo(f"furniture files in the rooms: {', '.join(f.name for f in files)}")
    try:
        report = make_episode_shards(MotionLibrary(library), split, count, out_dir, seed=seed, shard_size=shard_size,
                                     config=config, weighting=weighting,
                                     executor=_executor_config(workers, ray_address), echo=click.echo)
    except KeyboardInterrupt:
        click.echo(f"interrupted: {out_dir} has no manifest.json, so readers see it as incomplete; run the same "
                   "command again (the episodes are the same)", err=True)
        sys.exit(130)
    click.echo(f"{report.episodes} episodes ({report.frames} frames) from {report.clips} {split} clips -> "
               f"{report.shards} shards in {out_dir}, {report.seconds:.1f} s ({report.load_seconds:.1f} s loading), "
               f"{report.generation_frames_per_second:.0f} frames/s on {report.workers} {report.backend} worker(s)")
    if preview:
        import importlib.util

        if importlib.util.find_spec("matplotlib") is None:
            click.echo("no preview.png: matplotlib is not installed (pip install 'embodied-pose[video]')")
        else:
            from itertools import islice

            from embodied_pose.dataset.episodes import iter_episodes
            from embodied_pose.render.episode_preview import write_episode_preview

            shown = write_episode_preview(list(islice(iter_episodes(out_dir), 4)), Path(out_dir) / "preview.png")
            click.echo(f"the first episodes drawn: {shown}")
    _write_json(json_out, {**asdict(report), "frames_per_second": report.frames_per_second,
                           "generation_frames_per_second": report.generation_frames_per_second})


@dataset.command(name="preview")
@click.argument("episodes_dir", type=click.Path(exists=True, file_okay=False))
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="PNG to write.")
@click.option("--count", type=click.IntRange(min=1, max=24), default=4, show_default=True, help="Episodes to draw.")
@click.option("--first", type=click.IntRange(min=0), default=0, show_default=True, help="First episode drawn.")
def dataset_preview(episodes_dir: str, out: str, count: int, first: int) -> None:
    """Draw episodes of an episode folder: the camera's view with the corrupted keypoints, and the room from
    above with the path and the camera."""
    from itertools import islice

    from embodied_pose.dataset.episodes import iter_episodes
    from embodied_pose.render.episode_preview import write_episode_preview

    _require_suffix(out, "--out", (".png",))
    episodes = list(islice(iter_episodes(episodes_dir), first, first + count))
    if not episodes:
        raise click.ClickException(f"{episodes_dir}: fewer than {first + 1} episodes")
    write_episode_preview(episodes, out)
    click.echo(f"{len(episodes)} episodes drawn -> {out}")


@dataset.command(name="info")
@click.argument("library", type=click.Path(exists=True, file_okay=False))
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the summary as JSON.")
def dataset_info(library: str, json_out: str | None) -> None:
    """Clips, minutes, subjects and licences of a library, per source and split."""
    from embodied_pose.dataset.library import MotionLibrary

    lib = MotionLibrary(library)
    summary = lib.summary()
    click.echo(f"{summary['clips']} clips, {summary['minutes']:.1f} min")
    for split, s in summary["splits"].items():
        click.echo(f"{split:>10}: {s['clips']} clips, {s['minutes']:.1f} min, subjects {', '.join(s['subjects'])}")
    for name, src in lib.index["sources"].items():
        click.echo(f"{name}: use {src['use']}; {src['licence']}")
    _write_json(json_out, summary)


@main.group()
def train() -> None:
    """Train the learned components (the [train] extra: PyTorch on CPU)."""


@train.command(name="policy")
@click.option("--library", required=True, type=click.Path(exists=True, file_okay=False),
              help="Motion library folder (`dataset build`); episodes come from its train split.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Run folder: log.csv, tb/, checkpoint.pt, policy.npz.")
@click.option("--iterations", type=click.IntRange(min=1), default=100, show_default=True,
              help="Collect-and-fit iterations in all (a resumed run goes on to this number).")
@click.option("--episodes", "episodes_per_iteration", type=click.IntRange(min=1), default=32, show_default=True,
              help="Episodes run through the estimator per iteration.")
@click.option("--epochs", type=click.IntRange(min=1), default=10, show_default=True,
              help="Epochs over the memory per iteration.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--checkpoint-every", "checkpoint_every_s", type=click.FloatRange(min=1.0), default=300.0,
              show_default=True, help="Seconds between checkpoints.")
@click.option("--orientation", "root_orientation", default="learned", show_default=True,
              help="The rollouts' root-orientation cue: 'travel', 'learned' (the shipped TCN) or a TCN .npz.")
@click.option("--resume", is_flag=True, help="Continue the run in --out from its checkpoint.pt.")
@click.option("--workers", type=click.IntRange(min=1), help="Parallel rollouts (default: cores or the cluster's CPUs).")
@click.option("--ray-address", help="Run the rollouts on a Ray cluster: 'auto' or HOST:PORT (the [scale] extra).")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the last iteration's figures as JSON.")
def train_policy_cmd(library: str, out_dir: str, iterations: int, episodes_per_iteration: int, epochs: int, seed: int,
                     checkpoint_every_s: float, root_orientation: str, resume: bool, workers: int | None,
                     ray_address: str | None, json_out: str | None) -> None:
    """Dynamics-regulated training of the kinematic policy (the paper's Algorithm 1) on synthetic episodes."""
    try:
        import torch  # noqa: F401
    except ImportError:
        raise click.ClickException("training needs PyTorch: pip install 'embodied-pose[train]'") from None
    from dataclasses import replace

    from embodied_pose.dataset.library import MotionLibrary
    from embodied_pose.estimator import EstimatorConfig
    from embodied_pose.train.policy_trainer import TrainPolicyConfig, train_policy

    base = TrainPolicyConfig()
    rollout = replace(base.rollout, estimator=replace(EstimatorConfig(), root_orientation=root_orientation))
    config = replace(base, iterations=iterations, episodes_per_iteration=episodes_per_iteration,
                     epochs=epochs, seed=seed, checkpoint_every_s=checkpoint_every_s, rollout=rollout)
    try:
        row = train_policy(MotionLibrary(library), out_dir, config, resume=resume,
                           executor=_executor_config(workers, ray_address), echo=click.echo)
    except KeyboardInterrupt:
        sys.exit(130)
    nan = float("nan")
    click.echo(f"{row.get('iteration', -1) + 1} iterations in {out_dir}: policy.npz "
               f"(loss {row.get('loss_end', nan):.3f}, survival {row.get('survival', nan):.2f})")
    _write_json(json_out, row)


@train.command(name="tcn")
@click.option("--episodes", "episodes_dir", required=True, type=click.Path(exists=True, file_okay=False),
              help="Episode shards of the train split (`dataset episodes`).")
@click.option("--validation", "validation_dir", required=True, type=click.Path(exists=True, file_okay=False),
              help="Episode shards of the validation split.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Run folder: log.csv, checkpoint.pt, tcn.npz.")
@click.option("--epochs", type=click.IntRange(min=1), default=30, show_default=True)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--resume", is_flag=True, help="Continue the run in --out from its checkpoint.pt.")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the last epoch's figures as JSON.")
def train_tcn_cmd(episodes_dir: str, validation_dir: str, out_dir: str, epochs: int, seed: int, resume: bool,
                  json_out: str | None) -> None:
    """Supervised training of the root-orientation TCN on the episodes' 2D keypoints."""
    try:
        import torch  # noqa: F401
    except ImportError:
        raise click.ClickException("training needs PyTorch: pip install 'embodied-pose[train]'") from None
    from dataclasses import replace

    from embodied_pose.train.tcn_trainer import TrainTCNConfig, train_tcn

    config = replace(TrainTCNConfig(), epochs=epochs, seed=seed)
    try:
        row = train_tcn(episodes_dir, validation_dir, out_dir, config, resume=resume)
    except KeyboardInterrupt:
        sys.exit(130)
    click.echo(f"{row.get('epoch', -1) + 1} epochs in {out_dir}: tcn.npz, validation heading error median "
               f"{row.get('val_heading_median_deg', float('nan')):.1f} deg")
    _write_json(json_out, row)


@train.command(name="controller")
@click.option("--library", required=True, type=click.Path(exists=True, file_okay=False),
              help="Motion library folder (`dataset build`); reference clips come from its train split.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Run folder: log.csv, tb/, checkpoint.zip, controller.npz.")
@click.option("--steps", "total_steps", type=click.IntRange(min=1), default=2_000_000, show_default=True,
              help="Environment steps (video frames) in all (a resumed run goes on to this number).")
@click.option("--envs", "n_envs", type=click.IntRange(min=1), default=2, show_default=True,
              help="Environments, each in its own worker process (or Ray actor).")
@click.option("--action", type=click.Choice(["gains", "offsets"]), default="gains", show_default=True,
              help="What the policy corrects: each joint's PD gains or its hinge targets (both: and the residual "
                   "wrench).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--checkpoint-every", "checkpoint_every_s", type=click.FloatRange(min=1.0), default=300.0,
              show_default=True, help="Seconds between checkpoints.")
@click.option("--resume", is_flag=True, help="Continue the run in --out from its checkpoint.zip.")
@click.option("--targets", "targets_dir", type=click.Path(exists=True, file_okay=False),
              help="Second stage: follow the estimator's targets of this target set (`train targets`) instead of "
                   "the library's clips.")
@click.option("--start-from", "start_from", type=click.Path(exists=True, file_okay=False),
              help="Start from the policy of another run folder (e.g. the first stage's) instead of from scratch.")
@click.option("--ray-address", help="Run the environments as Ray actors on a cluster: 'auto' or HOST:PORT "
                                    "(the [scale] extra).")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the last rollout's figures as JSON.")
def train_controller_cmd(library: str, out_dir: str, total_steps: int, n_envs: int, action: str, seed: int,
                         checkpoint_every_s: float, resume: bool, targets_dir: str | None, start_from: str | None,
                         ray_address: str | None, json_out: str | None) -> None:
    """PPO training of the learned humanoid controller (a correction of the model-based one) by imitation."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError:
        raise click.ClickException("training needs PyTorch and Stable-Baselines3: pip install 'embodied-pose[train]'"
                                   ) from None
    from dataclasses import replace

    from tqdm import tqdm

    from embodied_pose.dataset.library import LibraryError
    from embodied_pose.train.controller_trainer import TrainControllerConfig, train_controller

    base = TrainControllerConfig()
    config = replace(base, total_steps=total_steps, n_envs=n_envs, seed=seed, checkpoint_every_s=checkpoint_every_s,
                     imitation=replace(base.imitation, action=action))
    try:
        with tqdm(total=total_steps, unit="step", desc="train controller", dynamic_ncols=True) as bar:
            summary = train_controller(library, out_dir, config, resume=resume, ray_address=ray_address,
                                       targets=targets_dir, start_from=start_from, progress=bar)
    except KeyboardInterrupt:
        sys.exit(130)
    except (FileNotFoundError, LibraryError, ValueError) as exc:
        raise click.ClickException(str(exc)) from None
    last = summary["last"]
    click.echo(f"{summary['steps']} steps in {out_dir}: controller.npz (success {last.get('success', 'nan')}, "
               f"joint error {last.get('joint_error_mm', 'nan')} mm, "
               f"residual force {last.get('residual_force', 'nan')})")
    _write_json(json_out, summary)


@train.command(name="targets")
@click.option("--library", required=True, type=click.Path(exists=True, file_okay=False),
              help="Motion library folder; episodes come from its train split.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Target-set folder: index.json and one npz per clip.")
@click.option("--count", type=click.IntRange(min=1), default=64, show_default=True, help="Episodes to estimate.")
@click.option("--frames", type=click.IntRange(min=10), default=150, show_default=True, help="Frames per episode.")
@click.option("--seed", type=click.IntRange(min=0), default=7000, show_default=True)
@click.option("--workers", type=click.IntRange(min=1), help="Parallel episodes (default: cores or the cluster's CPUs).")
@click.option("--ray-address", help="Run the episodes on a Ray cluster: 'auto' or HOST:PORT (the [scale] extra).")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), help="Write the set's summary as JSON.")
def train_targets_cmd(library: str, out_dir: str, count: int, frames: int, seed: int, workers: int | None,
                      ray_address: str | None, json_out: str | None) -> None:
    """The estimator's targets on synthetic train episodes: the reference of the controller's second stage."""
    from dataclasses import replace

    from tqdm import tqdm

    from embodied_pose.dataset.library import MotionLibrary
    from embodied_pose.train.estimator_targets import TargetSetConfig, make_target_set

    base = TargetSetConfig()
    config = replace(base, count=count, seed=seed, episodes=replace(base.episodes, frames=frames))
    with tqdm(total=count, unit="episode", desc="estimator targets") as bar:
        index = make_target_set(MotionLibrary(library), out_dir, config,
                                executor=_executor_config(workers, ray_address), progress=bar)
    for skipped in index["skipped"]:
        click.echo(f"episode {skipped['episode']} skipped: {skipped['reason']}")
    frames_kept = sum(c["frames"] for c in index["clips"])
    click.echo(f"{len(index['clips'])} target clips ({frames_kept} of {index['frames_estimated']} frames, "
               f"{index['estimator_failures']} balance failures of the model-based controller in them) in {out_dir}")
    _write_json(json_out, {k: v for k, v in index.items() if k != "clips"} | {"clips": len(index["clips"]),
                                                                             "frames": frames_kept})


@main.command()
def info() -> None:
    """Print the conventions, built-in scenes and keypoint formats."""
    from embodied_pose.body import JOINT_NAMES, KEYPOINT_NAMES
    from embodied_pose.body.keypoints import FORMAT_SIZES
    from embodied_pose.scene import BUILTIN_SCENES

    click.echo("world: z up, metres, floor z = 0; camera: OpenCV (x_cam = R x + t)")
    click.echo(f"joints (SMPL order): {', '.join(JOINT_NAMES)}")
    click.echo(f"keypoints (ep12): {', '.join(KEYPOINT_NAMES)}")
    click.echo(f"keypoint formats: {', '.join(f'{k} ({v})' for k, v in FORMAT_SIZES.items())}")
    click.echo(f"built-in scenes: {', '.join(BUILTIN_SCENES)}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
