"""`embodied-pose demo`: the embedded default, end to end on files shipped inside the package.

The shipped CMU walk is retargeted onto our skeleton, placed in a built-in room, observed by a
sampled camera with realistic detector corruption (`synth`), estimated causally with automatic
initialisation (`estimate --init auto`, physics on), and evaluated against the truth (`eval`), side by
side with the kinematic-only baseline (the same MPG loop without physics) and with the ground truth's
own plausibility figures.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from embodied_pose.json_output import write_json

if TYPE_CHECKING:
    from embodied_pose.camera import Camera
    from embodied_pose.result import SequenceResult
    from embodied_pose.scene import Scene

DEMO_CLIP = "cmu_02_01_walk.bvh"
#: metrics shown by the demo (metrics.json holds all of them)
DEMO_COLUMNS = ("SR", "SR_frames", "A-MPJPE", "MPJPE", "PA-MPJPE", "accel", "ground_pen_freq", "ground_pen_mm",
                "scene_pen_freq", "scene_pen_mm", "limb_overlap_freq", "limb_overlap_mm", "foot_skate_mm",
                "residual_force", "FPS")


def demo_clip_path() -> Path:
    """Path of the CMU walking clip shipped in the package (see data/mocap/LICENSE_CMU.txt)."""
    return Path(str(resources.files("embodied_pose") / "data" / "mocap" / DEMO_CLIP))


def observation_quality(keypoints: np.ndarray, clean: np.ndarray, occluded: np.ndarray) -> dict[str, float]:
    """2D figures of a synthetic observation.

    keypoints (T, 12, 3) corrupted, clean (T, 12, 2) exact projections, occluded (T, 12) bool
    -> px error (mean, 90th percentile) of the present points, fractions missing and occluded
    """
    present = np.isfinite(keypoints[..., 0])
    err = np.linalg.norm(keypoints[..., :2] - clean, axis=-1)[present]
    return {
        "kp2d_err_px": float(np.mean(err)) if err.size else float("nan"),
        "kp2d_err_p90_px": float(np.percentile(err, 90)) if err.size else float("nan"),
        "missing_frac": float(1.0 - present.mean()),
        "occluded_frac": float(occluded.mean()),
    }


def write_demo_report(out_dir: Path, result: SequenceResult, scene: Scene, camera: Camera, metrics: dict,
                      observations: dict) -> Path:
    """report.html of the demo: its metrics against the truth and the interactive 3D view of the estimate."""
    from embodied_pose.render.report import write_report
    from embodied_pose.render.viewer import viewer_data, viewer_section, write_viewer_assets

    write_viewer_assets(out_dir)
    summary = {**result.summary(), **observations}
    return write_report(out_dir, title=f"embodied-pose demo: {DEMO_CLIP}", metrics=metrics, summary=summary,
                        plots=[], videos=[], viewer=viewer_section(viewer_data(result, scene, camera)))


def run_demo(out_dir: Path, *, scene_name: str = "office", seed: int = 0,
             echo: Callable[[str], None] = print) -> dict:
    """Run the demo and write motion.npz, keypoints.json, camera.json, result.npz, metrics.json, report.html (with
    its 3D view) and result.glb to out_dir.

    -> the metrics dict written to metrics.json
    """
    from embodied_pose.camera import save_camera
    from embodied_pose.estimator import EstimatorConfig, estimate_sequence
    from embodied_pose.export import export_result
    from embodied_pose.metrics import evaluate, format_table
    from embodied_pose.motion.motion import load_motion
    from embodied_pose.motion.placement import place_in_scene
    from embodied_pose.motion.retarget import retarget_file
    from embodied_pose.observe.keypoint_file import load_keypoints, save_keypoints
    from embodied_pose.observe.synthetic import sample_camera, synthesize
    from embodied_pose.scene import load_scene

    start = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    echo(f"[1/6] retargeting the shipped CMU clip {DEMO_CLIP}")
    motion = retarget_file(demo_clip_path())
    echo(f"      {len(motion)} frames at {motion.fps:g} fps, subject height {motion.body.height:.2f} m, "
         f"landmark error {100 * motion.meta.get('landmark_error_mean', float('nan')):.1f} cm")

    echo(f"[2/6] placing it in the built-in scene '{scene_name}'")
    scene = load_scene(scene_name)
    motion = place_in_scene(motion, scene)
    motion.save(out_dir / "motion.npz")
    echo(f"      clearance from furniture {motion.meta['placement']['clearance']:.2f} m")

    echo(f"[3/6] sampling a camera and synthesising corrupted 2D keypoints (seed {seed})")
    rng = np.random.default_rng(seed)
    camera, in_view = sample_camera(motion, rng, scene)
    obs = synthesize(motion, camera, scene, seed=seed)
    save_keypoints(obs.keypoints, out_dir / "keypoints.json")
    save_camera(camera, out_dir / "camera.json")
    echo(f"      camera at {np.round(camera.center, 2).tolist()} m, fov {np.degrees(camera.fov_x):.0f} deg, "
         f"body fully in view in {in_view:.0%} of frames")

    echo("[4/6] reading the files back")
    back = load_keypoints(out_dir / "keypoints.json")
    exact = bool(np.array_equal(back.keypoints, obs.keypoints.keypoints, equal_nan=True))
    truth = load_motion(out_dir / "motion.npz")
    exact &= bool(np.array_equal(truth.pose, motion.pose))
    echo(f"      keypoints and motion load back exactly: {exact}")

    echo("[5/6] estimating the 3D motion from the 2D keypoints (init auto, physics on, then off)")
    kp = back.ep12()
    result_phys = estimate_sequence(kp, camera, scene, truth.body, fps=back.fps, init="auto")
    result_phys.save(out_dir / "result.npz")
    result_kin = estimate_sequence(kp, camera, scene, truth.body, fps=back.fps, init="auto",
                                   config=EstimatorConfig(physics=False))
    echo(f"      {len(result_phys)} frames at {result_phys.fps:.0f} frames/s with physics "
         f"({result_kin.fps:.0f} without), balance lost in {int(result_phys.failed.sum())} frames")

    echo("[6/6] evaluating against the ground truth")
    gt_joints = truth.joints()
    rows = {}
    for name, res, physics in (("embodied (physics)", result_phys, True),
                               ("kinematic baseline", result_kin, False)):
        rows[name] = evaluate(res.joints, gt_joints, fps=truth.fps, body=truth.body, pred_pose=res.pose,
                              scene_sdf=scene, failed=res.failed,
                              residual_force=res.residual_force if physics else None)
        rows[name]["FPS"] = res.fps
    rows["ground truth (mocap)"] = evaluate(gt_joints, gt_joints, fps=truth.fps, body=truth.body,
                                            pred_pose=truth.pose, scene_sdf=scene)
    quality = observation_quality(obs.keypoints.keypoints, obs.clean, obs.occluded)
    echo(format_table(rows, DEMO_COLUMNS, transpose=True))
    echo("2D observations: " + ", ".join(f"{k} {v:.3g}" for k, v in quality.items()))
    result = {
        "clip": DEMO_CLIP, "scene": scene_name, "seed": seed, "frames": len(truth), "fps": truth.fps,
        "round_trip_exact": exact, "camera_in_view": in_view, "metrics": rows,
        "init_frame": result_phys.init_frame, "timings_ms": result_phys.timings_ms,
        "observations": quality, "corruption_counts": obs.counts,
        "seconds": time.perf_counter() - start,
    }
    write_json(out_dir / "metrics.json", result)
    write_demo_report(out_dir, result_phys, scene, camera, rows["embodied (physics)"], quality)
    export_result(result_phys, "gltf", out_dir / "result.glb", scene=scene, camera=camera)
    echo(f"wrote {out_dir}/motion.npz, keypoints.json, camera.json, result.npz, metrics.json, report.html "
         f"(with a 3D view), result.glb in {result['seconds']:.1f} s")
    return result
