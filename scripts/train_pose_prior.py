"""Fit the shipped pose prior (embodied_pose/data/pose_prior_cmu.npz) to the CMU clips that are not in the
walking accuracy benchmark (bench/bench_estimator.py WALKS), so the bench measures it on unseen motion.

Usage::

    python scripts/train_pose_prior.py [--shrinkage 0.01] [--out embodied_pose/data/pose_prior_cmu.npz]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from embodied_pose.motion.retarget import retarget_file
from embodied_pose.pose_prior import DEFAULT_PRIOR_PATH, fit_pose_prior

ROOT = Path(__file__).resolve().parents[1]
CMU = ROOT / ".." / "shared" / "data" / "mocap" / "cmu"
# (file, ASF skeleton for an AMC motion) - every CMU clip of ../shared that is not a benchmark walk
TRAINING = (("01_01.bvh", None), ("01_08.bvh", None), ("02_03.bvh", None), ("02_04.bvh", None),
            ("02_06.bvh", None), ("05_06.bvh", None), ("06_02.bvh", None), ("11_01.amc", "11.asf"),
            ("60_10.bvh", None), ("61_10.bvh", None))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shrinkage", type=float, default=0.01, help="rad^2 added to the covariance diagonal")
    parser.add_argument("--out", type=Path, default=DEFAULT_PRIOR_PATH)
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT / "bench"))
    from bench_estimator import WALKS  # the held-out clips

    poses, names = [], []
    for name, asf in tqdm(TRAINING, unit="clip", desc="retarget"):
        assert Path(name).stem not in WALKS, name
        path = CMU / (asf if asf else name)
        motion = retarget_file(path, amc=CMU / name if asf else None)
        poses.append(motion.pose)
        names.append(Path(name).stem)
    prior = fit_pose_prior(np.concatenate(poses), shrinkage=args.shrinkage, clips=tuple(names))
    prior.save(args.out)
    std = np.sqrt(np.diag(np.linalg.inv(prior.precision)))
    print(f"{prior.frames} frames of {len(names)} clips -> {args.out}; joint rotation std "
          f"{np.degrees(std.min()):.1f}..{np.degrees(std.max()):.1f} deg")


if __name__ == "__main__":
    main()
