"""Fit the shipped pose prior (embodied_pose/data/pose_prior_cmu.npz) to the CMU clips that are not
benchmark walks plus the walks of every subject but 02 (the demo's clip is 02_01). The benchmark
(bench/bench_estimator.py) estimates each subject's walks with a prior fitted the same way without any
clip of that subject (`fit_prior_to(..., without_subject=...)`): leave one subject out, so that no walk
is measured with a prior that saw its subject move.

Usage::

    python scripts/train_pose_prior.py [--shrinkage 0.01] [--out embodied_pose/data/pose_prior_cmu.npz]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from functools import cache
from pathlib import Path

import numpy as np
from tqdm import tqdm

from embodied_pose.motion.retarget import retarget_file
from embodied_pose.pose_prior import DEFAULT_PRIOR_PATH, PosePrior, fit_pose_prior

ROOT = Path(__file__).resolve().parents[1]
CMU = ROOT / ".." / "shared" / "data" / "mocap" / "cmu"
# (file, ASF skeleton for an AMC motion) - every CMU clip of ../shared that is not a benchmark walk
NON_WALKS = (("01_01.bvh", None), ("01_08.bvh", None), ("02_03.bvh", None), ("02_04.bvh", None),
             ("02_06.bvh", None), ("05_06.bvh", None), ("06_02.bvh", None), ("11_01.amc", "11.asf"),
             ("60_10.bvh", None), ("61_10.bvh", None))
#: the subjects whose benchmark walks the shipped prior is fitted to (subject 02's stay unseen: the demo's)
PRIOR_WALK_SUBJECTS = ("03", "05", "06", "07")
#: the benchmark's walking clips (bench/bench_estimator.py imports them from here)
WALKS = ("02_01", "05_01", "02_02", "03_01", "03_02", "06_01") + tuple(f"07_{i:02d}" for i in range(1, 13))


def subject(clip: str) -> str:
    """CMU subject of a clip name ("07_03" -> "07")."""
    return clip.split("_")[0]


@cache
def retargeted_poses(path: Path, amc: Path | None = None) -> np.ndarray:
    """The poses (T, 75) of a CMU clip retargeted onto our skeleton, kept for the next fit (the bench
    fits one prior per held-out subject from the same clips)."""
    return retarget_file(path, amc=amc).pose


def fit_prior_to(walk_subjects: Sequence[str], shrinkage: float = 0.01, cmu: Path = CMU,
                 progress: bool = True, without_subject: str | None = None) -> PosePrior:
    """A pose prior fitted to every non-walk clip and the benchmark walks of `walk_subjects`, leaving out
    every clip of `without_subject` (its non-walks too) when given. -> PosePrior"""
    files = list(NON_WALKS) + [(f"{c}.bvh", None) for c in WALKS if subject(c) in walk_subjects]
    files = [(name, asf) for name, asf in files if subject(Path(name).stem) != without_subject]
    poses, names = [], []
    for name, asf in tqdm(files, unit="clip", desc="retarget", disable=not progress):
        poses.append(retargeted_poses(cmu / (asf if asf else name), cmu / name if asf else None))
        names.append(Path(name).stem)
    return fit_pose_prior(np.concatenate(poses), shrinkage=shrinkage, clips=tuple(names))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shrinkage", type=float, default=0.01, help="rad^2 added to the covariance diagonal")
    parser.add_argument("--out", type=Path, default=DEFAULT_PRIOR_PATH)
    args = parser.parse_args()
    prior = fit_prior_to(PRIOR_WALK_SUBJECTS, args.shrinkage)
    prior.save(args.out)
    std = np.sqrt(np.diag(np.linalg.inv(prior.precision)))
    print(f"{prior.frames} frames of {len(prior.clips)} clips -> {args.out}; joint rotation std "
          f"{np.degrees(std.min()):.1f}..{np.degrees(std.max()):.1f} deg")


if __name__ == "__main__":
    main()
