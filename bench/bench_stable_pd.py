"""Benchmark stable PD and MuJoCo stepping of the humanoid (budget: controller + 15 substeps <= 2 ms).

The 1.75 m humanoid (free root, 69 hinges with motors) stands on a floor plane in the rest pose, hinges
held by `default_gains` and the root by `root_gains`. Figures, each the best of several repeats of
``--calls`` calls, in microseconds per call:

* ``stable_pd``: `stable_pd_torques` (MuJoCo sparse LDL^T of M + dt Kd on a scratch MjData), after
  `mj_step1`; ``stable_pd_dense``: the same with `mj_fullM` + scipy Cholesky; ``plain_pd``: explicit PD;
* ``mj_step``: one uncontrolled `mj_step` from the standing state (the body starts to sag; more
  constraint work than standing still); ``mj_step1_step2``: the same with the split step;
* ``substep_mj_step1`` / ``substep_stable_pd`` / ``substep_mj_step2``: the phases of one controlled substep
  while standing (foot contacts), ``pd_substep`` their sum (what the estimator runs 15 times per frame),
  ``frame_15_substeps_ms``: 15 of those (ms).

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_stable_pd.py [--calls 2000] [--json PATH]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core: before numpy loads OpenBLAS

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from embodied_pose.body import Body  # noqa: E402
from embodied_pose.humanoid import (  # noqa: E402
    default_gains,
    make_humanoid,
    make_workspace,
    pd_torques,
    pose_to_qpos,
    root_gains,
    stable_pd_torques,
    stable_pd_torques_dense,
)


def best_us(fn: Callable[[], object], calls: int, repeats: int = 10, setup: Callable[[], None] | None = None) -> float:
    """Best mean time per call over `repeats` runs of `calls` calls (each after `setup`), in microseconds."""
    best = float("inf")
    for _ in range(repeats):
        if setup is not None:
            setup()
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--calls", type=int, default=2000, help="calls per repeat of the PD timings")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args()

    body = Body(1.75)
    hum = make_humanoid(body, floor=True)
    model, idx = hum.model, hum.indices
    kp, kd = default_gains(model, idx, body)
    kr, dr = root_gains(model, idx)
    kp, kd = kp + kr, kd + dr
    target = pose_to_qpos(np.zeros(75), idx)
    data = mujoco.MjData(model)
    data.qpos[:] = target
    ws = make_workspace(model)
    for _ in range(450):  # settle on the floor for 1 s
        mujoco.mj_step1(model, data)
        data.qfrc_applied[:] = stable_pd_torques(model, data, target, kp, kd, workspace=ws)
        mujoco.mj_step2(model, data)
    mujoco.mj_step1(model, data)
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_PHYSICS))
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_PHYSICS)

    def restore() -> None:
        mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_PHYSICS)
        data.qfrc_applied[:] = 0.0
        mujoco.mj_step1(model, data)

    n = args.calls
    figures: dict[str, float] = {}
    restore()
    figures["stable_pd"] = best_us(lambda: stable_pd_torques(model, data, target, kp, kd, workspace=ws), n)
    figures["stable_pd_dense"] = best_us(lambda: stable_pd_torques_dense(model, data, target, kp, kd), n)
    figures["plain_pd"] = best_us(lambda: pd_torques(model, data, target, kp, kd), n)
    # uncontrolled stepping: runs of 0.5 s from the settled standing state (the body starts to sag)
    steps = 225
    repeats = max(10, n // steps)

    def split_step() -> None:
        mujoco.mj_step1(model, data)
        mujoco.mj_step2(model, data)

    figures["mj_step"] = best_us(lambda: mujoco.mj_step(model, data), steps, repeats, restore)
    figures["mj_step1_step2"] = best_us(split_step, steps, repeats, restore)

    # controlled substeps (standing, held): time each phase of mj_step1 + stable PD + mj_step2
    phases = np.full(3, np.inf)
    clock = time.perf_counter
    for _ in range(repeats):
        restore()
        acc = np.zeros(3)
        for _ in range(steps):
            t0 = clock()
            mujoco.mj_step1(model, data)
            t1 = clock()
            tau = stable_pd_torques(model, data, target, kp, kd, workspace=ws)
            t2 = clock()
            data.qfrc_applied[:] = tau
            mujoco.mj_step2(model, data)
            acc += (t1 - t0, t2 - t1, clock() - t2)
        phases = np.minimum(phases, acc / steps * 1e6)
    figures["substep_mj_step1"], figures["substep_stable_pd"], figures["substep_mj_step2"] = map(float, phases)
    figures["pd_substep"] = float(phases.sum())
    figures["frame_15_substeps_ms"] = 15 * figures["pd_substep"] / 1000.0
    restore()
    figures["ncon_standing"] = float(data.ncon)

    for k, v in figures.items():
        unit = "ms" if k.endswith("_ms") else ("" if k.startswith("ncon") else "us")
        print(f"{k:24s} {v:9.2f} {unit}")
    if args.json is not None:
        out = {
            "figures": figures,
            "calls": n,
            "mujoco": mujoco.__version__,
            "numpy": np.__version__,
            "machine": platform.processor() or platform.machine(),
            "nv": int(model.nv),
        }
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
