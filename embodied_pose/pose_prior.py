"""A learned pose prior: a Gaussian over the 23 local joint rotations (axis-angle, 69 numbers), fitted to
retargeted mocap, used by the MPG as a Mahalanobis penalty (it replaces the isotropic pull towards the
neutral standing pose when given).

    penalty(q) = w (r - mu)^T P (r - mu),   r = q[6:] (69,), P = (Sigma + s I)^-1

The shipped prior (`embodied_pose/data/pose_prior_cmu.npz`) is fitted by `scripts/train_pose_prior.py`
to the CMU clips that are *not* in the walking accuracy benchmark (jumps, runs, dance, a soccer kick,
bending over, dribbling, salsa) and to the benchmark walks of every subject but 02 (the demo's clip is
subject 02's). Without walks its mean leaned the body forwards (bending and playground clips). The
bench estimates each subject's walks with a prior fitted the same way without any clip of that subject
(leave one subject out), so no clip is measured with a prior that saw its subject move.

Prior npz fields: ``mean`` (69,), ``precision`` (69, 69), ``shrinkage`` (rad^2), ``frames`` (int),
``clips`` (str, comma-separated), ``format`` = "embodied-pose-pose-prior".
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from embodied_pose.body.skeleton import POSE_DIM
from embodied_pose.motion.motion import MotionError, require_npz

PRIOR_FORMAT = "embodied-pose-pose-prior"
ROTATION_DIMS = POSE_DIM - 6  # 69: the 23 local joint axis-angles
DEFAULT_PRIOR_PATH = Path(__file__).resolve().parent / "data" / "pose_prior_cmu.npz"


class PosePriorError(ValueError):
    """A pose prior file or its training data is unusable; the message names the file and field."""


@dataclass(frozen=True, eq=False)
class PosePrior:
    """mean (69,) and precision (69, 69) of the local joint rotations; shrinkage (rad^2) added to the
    covariance's diagonal before inversion; frames and clips it was fitted to."""

    mean: np.ndarray
    precision: np.ndarray
    shrinkage: float
    frames: int
    clips: tuple[str, ...] = ()

    def penalty(self, pose: np.ndarray) -> float:
        """Mahalanobis distance squared of a pose's joint rotations. pose (75,) -> float"""
        d = np.asarray(pose, dtype=float)[6:] - self.mean
        return float(d @ self.precision @ d)

    def save(self, path: str | Path) -> None:
        """Write the prior npz (fields in the module docstring)."""
        from embodied_pose.atomic_io import write_npz_atomic

        write_npz_atomic(path, {"mean": self.mean, "precision": self.precision, "shrinkage": np.array(self.shrinkage),
                                "frames": np.array(self.frames), "clips": np.array(",".join(self.clips)),
                                "format": np.array(PRIOR_FORMAT)})


def fit_pose_prior(poses: np.ndarray, *, shrinkage: float = 0.01, clips: tuple[str, ...] = ()) -> PosePrior:
    """Gaussian fit to poses (N, 75) (only the joint rotations are used); shrinkage rad^2 regularises
    the covariance (rotations the data never moves still get a finite variance). -> PosePrior"""
    p = np.asarray(poses, dtype=float)
    if p.ndim != 2 or p.shape[1] != POSE_DIM:
        raise PosePriorError(f"training poses must be (N, {POSE_DIM}), got shape {p.shape}")
    if len(p) < 2 or not np.all(np.isfinite(p)):
        raise PosePriorError(f"need at least 2 finite training poses, got {len(p)} "
                             f"({int((~np.isfinite(p)).any(axis=1).sum())} with non-finite values)")
    if not shrinkage > 0:
        raise PosePriorError(f"shrinkage must be positive, got {shrinkage}")
    r = p[:, 6:]
    mean = r.mean(axis=0)
    cov = np.cov(r, rowvar=False) + shrinkage * np.eye(ROTATION_DIMS)
    precision = np.linalg.inv(cov)
    return PosePrior(mean, 0.5 * (precision + precision.T), float(shrinkage), len(p), tuple(clips))


def load_pose_prior(path: str | Path = DEFAULT_PRIOR_PATH) -> PosePrior:
    """Read a prior npz (default: the shipped CMU prior). -> PosePrior"""
    path = Path(path)
    try:
        require_npz(path, "pose prior npz", written_by="scripts/train_pose_prior.py")
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:  # MotionError is a ValueError
        raise PosePriorError(str(exc) if isinstance(exc, MotionError) else f"{path}: not an npz file ({exc})") from None
    with data:
        if "format" not in data or str(data["format"]) != PRIOR_FORMAT:
            raise PosePriorError(f"{path}: field 'format' must be {PRIOR_FORMAT!r}")
        for name, shape in (("mean", (ROTATION_DIMS,)), ("precision", (ROTATION_DIMS, ROTATION_DIMS))):
            if name not in data or data[name].shape != shape or not np.all(np.isfinite(data[name])):
                raise PosePriorError(f"{path}: field {name!r} must be a finite {shape} array")
        clips = tuple(c for c in str(data["clips"]).split(",") if c)
        return PosePrior(np.array(data["mean"], dtype=float), np.array(data["precision"], dtype=float),
                         float(data["shrinkage"]), int(data["frames"]), clips)
