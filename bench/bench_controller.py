"""Benchmark the model-based controller: ms per video frame for `ModelBasedController.act` (target
conversion, gains, support Jacobian, 15 substeps of residual PD + stable PD + MuJoCo step) at 30 fps.

Scenarios (budget: controller + 15 physics substeps <= 2 ms per frame):

* ``standing``: a 1.75 m body in the ``empty`` scene, target = its rest pose (feet on the floor);
* ``walking``: the CMU walk shipped in the package (`demo_clip_path`, retargeted: 86 frames at 30 fps),
  the body tracking its poses frame by frame from the first frame.

Figures per scenario, each the best of ``--repeats`` runs (a run: reset, then every frame once):
``<scenario>_ms_per_frame`` (mean over the frames of the run), ``<scenario>_ms_p90`` (90th percentile of
the frames of the best run) and ``<scenario>_mj_ms_per_frame``: the bare physics, 15 ``mj_step1`` +
``mj_step2`` from the same states with the forces of the run (what the controller adds is the
difference). The walk also reports its tracking: ``walking_err_mean_m`` / ``walking_err_max_m`` (mean of
the 24 joint distances to the target per frame, mean / max over frames), ``walking_residual_force_mean``
/ ``_max`` (fraction of m g), ``walking_residual_torque_mean_nm`` / ``_max_nm``, ``walking_lowest_z_m``
(lowest capsule point over the run).

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_controller.py [--repeats 5] [--json PATH]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core: before numpy loads OpenBLAS

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from embodied_pose.body import Body, forward_kinematics  # noqa: E402
from embodied_pose.control import ModelBasedController, Simulation  # noqa: E402
from embodied_pose.demo import demo_clip_path  # noqa: E402
from embodied_pose.motion.retarget import retarget_file  # noqa: E402
from embodied_pose.scene import builtin_scene  # noqa: E402


def run_frames(sim: Simulation, ctl: ModelBasedController, targets: np.ndarray, start: np.ndarray,
               previous: np.ndarray | None) -> tuple[np.ndarray, list, np.ndarray, np.ndarray]:
    """Reset to `start` (velocity from `previous`), then one `act` per target (T, 75).
    -> (seconds per frame (T,), infos, sim joints (T, 24, 3), lowest point per frame (T,))"""
    sim.reset(start, previous_pose=previous)
    ctl.reset()
    seconds = np.empty(len(targets))
    joints = np.empty((len(targets), 24, 3))
    lowest = np.empty(len(targets))
    infos = []
    clock = time.perf_counter
    for t, target in enumerate(targets):
        t0 = clock()
        info = ctl.act(sim, target, sim.body)
        seconds[t] = clock() - t0
        infos.append(info)
        joints[t] = sim.joints()
        lowest[t] = sim.lowest_point()
    return seconds, infos, joints, lowest


def bare_physics_ms(sim: Simulation, start: np.ndarray, previous: np.ndarray | None, frames: int,
                    ctl: ModelBasedController, targets: np.ndarray) -> float:
    """Mean ms per frame of 15 bare mj_step2 + mj_step1 along the controlled trajectory: each frame is
    replayed from its saved state with the forces the controller applied. -> ms"""
    sim.reset(start, previous_pose=previous)
    ctl.reset()
    kind = mujoco.mjtState.mjSTATE_PHYSICS
    state = np.empty(mujoco.mj_stateSize(sim.model, kind))
    total = 0.0
    m, d = sim.model, sim.data
    for t in range(frames):
        mujoco.mj_getState(m, d, state, kind)
        ctl.act(sim, targets[t], sim.body)
        forces = d.qfrc_applied.copy()
        after = np.empty_like(state)
        mujoco.mj_getState(m, d, after, kind)
        mujoco.mj_setState(m, d, state, kind)
        mujoco.mj_step1(m, d)
        t0 = time.perf_counter()
        for _ in range(sim.substeps):
            d.qfrc_applied[:] = forces
            mujoco.mj_step2(m, d)
            mujoco.mj_step1(m, d)
        total += time.perf_counter() - t0
        mujoco.mj_setState(m, d, after, kind)
        mujoco.mj_step1(m, d)
    return total / frames * 1e3


def scenario(name: str, sim: Simulation, targets: np.ndarray, start: np.ndarray, previous: np.ndarray | None,
             repeats: int, figures: dict[str, float]) -> None:
    """Time one scenario into `figures` (see the module docstring)."""
    ctl = ModelBasedController()
    best = None
    for _ in range(repeats):
        seconds, infos, joints, lowest = run_frames(sim, ctl, targets, start, previous)
        if best is None or seconds.mean() < best[0].mean():
            best = (seconds, infos, joints, lowest)
    assert best is not None
    seconds, infos, joints, lowest = best
    figures[f"{name}_ms_per_frame"] = float(seconds.mean() * 1e3)
    figures[f"{name}_ms_p90"] = float(np.percentile(seconds, 90) * 1e3)
    figures[f"{name}_mj_ms_per_frame"] = min(
        bare_physics_ms(sim, start, previous, len(targets), ctl, targets) for _ in range(max(1, repeats // 2)))
    err = np.linalg.norm(joints - forward_kinematics(sim.body, targets).joints, axis=-1).mean(axis=-1)
    figures[f"{name}_err_mean_m"] = float(err.mean())
    figures[f"{name}_err_max_m"] = float(err.max())
    figures[f"{name}_residual_force_mean"] = float(np.mean([i.residual_force for i in infos]))
    figures[f"{name}_residual_force_max"] = float(np.max([i.residual_force_max for i in infos]))
    figures[f"{name}_residual_torque_mean_nm"] = float(np.mean([i.residual_torque for i in infos]))
    figures[f"{name}_residual_torque_max_nm"] = float(np.max([i.residual_torque_max for i in infos]))
    figures[f"{name}_joint_torque_rms_nm"] = float(np.mean([i.joint_torque_rms for i in infos]))
    figures[f"{name}_lowest_z_m"] = float(lowest.min())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per scenario (best is reported)")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args()

    figures: dict[str, float] = {}
    body = Body(1.75)
    sim = Simulation(body, builtin_scene("empty"))
    rest = np.zeros(75)
    rest[:3] = body.offsets[0]
    scenario("standing", sim, np.repeat(rest[None], 90, axis=0), rest, None, args.repeats, figures)

    motion = retarget_file(demo_clip_path())
    walk_sim = Simulation(motion.body, builtin_scene("empty"), fps=motion.fps)
    poses = motion.pose
    scenario("walking", walk_sim, poses[2:], poses[1], poses[0], args.repeats, figures)

    for k, v in figures.items():
        unit = "ms" if "_ms" in k else ("m" if k.endswith("_m") else ("N m" if k.endswith("_nm") else "m g"))
        print(f"{k:34s} {v:9.4f} {unit}")
    if args.json is not None:
        out = {
            "figures": figures,
            "repeats": args.repeats,
            "substeps": sim.substeps,
            "walk_frames": int(len(poses) - 2),
            "mujoco": mujoco.__version__,
            "numpy": np.__version__,
            "machine": platform.processor() or platform.machine(),
        }
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
