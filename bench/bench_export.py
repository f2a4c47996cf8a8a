"""Time and size of every export format, and of the report's 3D-view data, for a long result.

The result is the shipped CMU walk (its retargeted truth, as a result would hold it) repeated to --frames frames
(default 18 000: 10 minutes at 30 fps), so the figures show what a long stream costs.

Usage::

    python bench/bench_export.py [--frames 18000] [--json out/bench_export.json]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from embodied_pose.body.keypoints import KEYPOINT_WEIGHTS
from embodied_pose.body.kinematics import forward_kinematics
from embodied_pose.json_output import write_json
from embodied_pose.result import SequenceResult


def long_result(frames: int) -> tuple[SequenceResult, object, object]:
    """(result, scene, camera): the shipped walk in the office, tiled to `frames` frames."""
    from embodied_pose.demo import demo_clip_path
    from embodied_pose.motion.placement import place_in_scene
    from embodied_pose.motion.retarget import retarget_file
    from embodied_pose.observe.synthetic import sample_camera
    from embodied_pose.scene import builtin_scene

    scene = builtin_scene("office")
    motion = place_in_scene(retarget_file(demo_clip_path(), progress=False), scene)
    camera, _ = sample_camera(motion, np.random.default_rng(0), scene)
    reps = -(-frames // len(motion))
    pose = np.tile(motion.pose, (reps, 1))[:frames]
    joints = forward_kinematics(motion.body, pose).joints
    T = len(pose)
    result = SequenceResult(
        joints=joints, keypoints3d=np.einsum("kj,tjd->tkd", KEYPOINT_WEIGHTS, joints), pose=pose,
        target_pose=pose.copy(), qpos=np.zeros((T, 0)), failed=np.zeros(T, bool), coasted=np.zeros(T, bool),
        residual_force=np.zeros(T), visible=np.full(T, 12), reprojection_px=np.zeros(T), fps=0.0,
        fps_input=motion.fps, body=motion.body)
    return result, scene, camera


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=18000)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    from embodied_pose.export import EXPORT_FORMATS, export_result

    result, scene, camera = long_result(args.frames)
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for fmt, suffix in EXPORT_FORMATS.items():
            path = Path(tmp) / f"result{suffix}"
            t0 = time.perf_counter()
            export_result(result, fmt, path, scene=scene, camera=camera)
            rows[fmt] = {"seconds": time.perf_counter() - t0, "MB": path.stat().st_size / 1e6}
        try:
            from embodied_pose.render.viewer import viewer_data, viewer_section
        except ImportError:
            viewer_data = None
        if viewer_data is not None:
            t0 = time.perf_counter()
            html = viewer_section(viewer_data(result, scene, camera))
            rows["3D view (report.html)"] = {"seconds": time.perf_counter() - t0, "MB": len(html.encode()) / 1e6}
    print(f"{len(result)} frames ({len(result) / result.fps_input / 60:.1f} min at {result.fps_input:g} fps)")
    print(f"{'format':>22} {'seconds':>8} {'MB':>8}")
    for fmt, row in rows.items():
        print(f"{fmt:>22} {row['seconds']:8.2f} {row['MB']:8.2f}")
    if args.json:
        write_json(args.json, {"frames": len(result), "fps": result.fps_input, "formats": rows})


if __name__ == "__main__":
    main()
