"""Time the learned networks at run time (numpy, one core): the kinematic policy (features + network +
composition), the root-orientation TCN (camera normalisation + network) and what the learned controller adds to
the model-based one (its observation of the simulation, the network, the correction), per frame.

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_inference.py [--policy learned|PATH] [--orientation learned|PATH] \
        [--controller learned|PATH]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from embodied_pose.body.skeleton import Body, neutral_pose
from embodied_pose.camera import Camera
from embodied_pose.control.learned import correction_of, make_controller, policy_mean
from embodied_pose.control.observation import body_features, controller_observation
from embodied_pose.control.simulation import Simulation
from embodied_pose.json_output import write_json
from embodied_pose.orientation_tcn import make_orientation_cue
from embodied_pose.policy.learned import make_kinematic_policy
from embodied_pose.scene import builtin_scene


def per_frame_ms(fn, frames: int) -> float:
    """Median over 5 repeats of the mean time of `frames` calls of fn(i), in ms."""
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        for i in range(frames):
            fn(i)
        runs.append((time.perf_counter() - t0) / frames * 1e3)
    return float(np.median(runs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--policy", default="learned")
    parser.add_argument("--orientation", default="learned")
    parser.add_argument("--controller", default="learned")
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    camera = Camera.look_at((4.0, 1.0, 1.6), (0.0, 0.0, 1.0), 60.0, 1280, 720)
    body = Body(1.75)
    policy = make_kinematic_policy(args.policy, body, 30.0, camera)
    cue = make_orientation_cue(args.orientation, camera)
    state = neutral_pose(body)
    phis = rng.normal(0.0, 0.02, (args.frames, 75))
    occupancy = (rng.random((16, 16, 16)) < 0.1).astype(np.float32)
    uv, _ = camera.project(rng.normal([0.0, 0.0, 1.0], 0.3, (12, 3)))
    keypoints = np.concatenate([uv, np.ones((12, 1))], axis=1)
    figures = {
        "policy_ms": per_frame_ms(lambda i: policy.step(state, phis[i], occupancy), args.frames),
        "tcn_ms": per_frame_ms(lambda i: (cue.observe(keypoints), cue.cue(state[3:6])), args.frames),
    }
    figures["total_ms"] = figures["policy_ms"] + figures["tcn_ms"]
    weights = make_controller(args.controller).weights
    sim = Simulation(body, builtin_scene("empty"))
    sim.reset(state)
    qpos = sim.qpos
    body_part = body_features(body)

    def learned_part(i: int) -> None:
        observation = controller_observation(sim, qpos, qpos, body_part)
        correction_of(policy_mean(weights, observation), weights.scale, sim.weight, body.height,
                      weights.architecture.action)

    figures["controller_ms"] = per_frame_ms(learned_part, args.frames)
    print(f"per frame, one core: policy {figures['policy_ms']:.3f} ms, TCN {figures['tcn_ms']:.3f} ms, "
          f"together {figures['total_ms']:.3f} ms; the learned controller adds {figures['controller_ms']:.3f} ms")
    if args.json:
        write_json(args.json, figures)


if __name__ == "__main__":
    main()
