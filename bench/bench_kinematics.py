"""Benchmark forward kinematics, the analytic keypoint Jacobian and the camera projection Jacobian.

These are the inner loop of the MPG (budget: 5 steps <= 1.5 ms on one core). Prints microseconds
per call for one pose (the streaming case) and per pose for a batch of 256 (training), and the cost
of one reprojection-gradient step (keypoint Jacobian + projection Jacobian + the chain rule).

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_kinematics.py [--calls 2000] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from embodied_pose.body import Body, forward_kinematics, joints_jacobian, keypoints_jacobian
from embodied_pose.camera import Camera


def _time(fn, calls: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - start) / calls * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--json", type=Path, help="write the figures to this JSON file")
    args = parser.parse_args()

    body = Body(1.75)
    rng = np.random.default_rng(0)
    pose = rng.normal(0, 0.3, 75)
    pose[:3] = [0.0, 0.0, 0.95]
    batch = rng.normal(0, 0.3, (256, 75))
    camera = Camera.look_at([0.0, -4.0, 1.5], [0.0, 0.0, 1.0], 60.0, 1280, 720, dist=[0.01, 0.001, 0, 0, 0])
    observed = rng.uniform(0, 700, (12, 2))

    def gradient_step() -> np.ndarray:
        kp, J = keypoints_jacobian(body, pose)
        px, Jp = camera.project_jacobian(kp)
        residual = px - observed  # (12, 2)
        # d loss / d pose = sum_k r_k^T Jp_k J_k
        return np.einsum("kc,kcd,kdp->p", residual, Jp, J)

    figures = {
        "fk_us": _time(lambda: forward_kinematics(body, pose), args.calls),
        "joints_jacobian_us": _time(lambda: joints_jacobian(body, pose), args.calls),
        "keypoints_jacobian_us": _time(lambda: keypoints_jacobian(body, pose), args.calls),
        "project_jacobian_12_us": _time(lambda: camera.project_jacobian(np.zeros((12, 3)) + [0, 0, 1.0]),
                                        args.calls),
        "reprojection_gradient_step_us": _time(gradient_step, args.calls),
        "fk_batch256_us_per_pose": _time(lambda: forward_kinematics(body, batch), max(args.calls // 20, 10)) / 256,
        "keypoints_jacobian_batch256_us_per_pose": _time(lambda: keypoints_jacobian(body, batch),
                                                         max(args.calls // 20, 10)) / 256,
    }
    figures["mpg_5_steps_ms_estimate"] = 5 * figures["reprojection_gradient_step_us"] / 1000
    for name, value in figures.items():
        print(f"{name:>42}: {value:9.2f}")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
