"""Plot the learned controller's training curves (the runs' log.csv): reward per frame, clip success, joint
error and residual force against environment steps, one line per run.

Usage::

    python bench/plot_controller_runs.py out/runs/controller_v1 out/runs/controller_v3 out/runs/controller_v4 \\
        --out bench/figures/controller_runs.png
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PANELS = (("reward_per_frame", "reward per frame"), ("clip_success", "clip success (mean over clips)"),
          ("joint_error_mm", "joint error in training episodes (mm)"), ("residual_force", "residual force (m g)"))


def smoothed(values: np.ndarray, window: int) -> np.ndarray:
    """Running mean over `window` rollouts (shorter at the start)."""
    out = np.empty_like(values)
    for i in range(len(values)):
        out[i] = np.nanmean(values[max(0, i - window + 1): i + 1])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--window", type=int, default=10)
    args = parser.parse_args()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for run in args.runs:
        with (run / "log.csv").open(newline="") as f:
            rows = list(csv.DictReader(f))
        steps = np.array([float(r["steps"]) for r in rows]) / 1e3
        for ax, (key, title) in zip(axes.ravel(), PANELS, strict=True):
            values = np.array([float(r[key]) if r.get(key) not in (None, "") else np.nan for r in rows])
            ax.plot(steps, smoothed(values, args.window), label=run.name)
            ax.set_title(title)
    for ax in axes[1]:
        ax.set_xlabel("environment steps (thousands)")
    axes[0, 0].legend()
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=80)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
