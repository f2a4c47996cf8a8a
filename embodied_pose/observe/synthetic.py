"""Synthetic 2D observations of a `Motion`: a camera, a scene, and realistic detector corruption.

Corruption model (all seeded, `CorruptionConfig` holds every number):
1. Confidence of each visible point ~ Beta(a, b) (default mean 0.8), like a detector's heatmap peak.
2. Pixel noise: Gaussian, standard deviation ``pixel_noise * (1 + 2 (1 - c))`` pixels, so low-confidence
   points are noisier.
3. Random dropout: each point independently missing with probability ``dropout``.
4. Bursts: a Poisson process (``burst_rate`` per second) picks a limb (forearm or shank, or a lone
   wrist/ankle) that is missing for ``burst_frames`` frames, as when a detector loses an arm.
5. Scene occlusion: the segment from the camera centre to the 3D keypoint is tested against the
   scene SDF (furniture, not the floor); a hidden point keeps a noisier 2D estimate but gets a low
   confidence in ``occluded_confidence``, like a detector guessing behind a table.
6. Points outside the image or behind the camera are missing.
Missing points have NaN x, y and confidence 0 (written as ``null`` in the JSON file).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from embodied_pose.body.keypoints import NUM_KEYPOINTS
from embodied_pose.body.kinematics import keypoints_from_joints
from embodied_pose.camera import Camera
from embodied_pose.motion.motion import Motion
from embodied_pose.observe.keypoint_file import KeypointSequence
from embodied_pose.scene.primitives import Scene
from embodied_pose.scene.sdf import scene_sdf_without_floor

# keypoint groups a burst can remove (ep12 indices)
_BURST_GROUPS: tuple[tuple[int, ...], ...] = ((3, 5), (4, 6), (8, 10), (9, 11), (5,), (6,), (10,), (11,))


@dataclass(frozen=True)
class CorruptionConfig:
    """Every number of the corruption model (see the module docstring)."""

    confidence_beta: tuple[float, float] = (8.0, 2.0)
    pixel_noise: float = 2.0
    dropout: float = 0.02
    burst_rate: float = 0.2
    burst_frames: tuple[int, int] = (5, 30)
    occluded_confidence: tuple[float, float] = (0.0, 0.3)
    occluded_noise_factor: float = 3.0
    ray_end_margin: float = 0.05


@dataclass(frozen=True)
class CameraSampling:
    """Ranges of the random camera: horizontal distance to the trajectory centre (m), height (m),
    horizontal field of view (deg), image size (px) and the in-image margin (px)."""

    distance: tuple[float, float] = (2.0, 8.0)
    height: tuple[float, float] = (0.5, 2.5)
    fov_deg: tuple[float, float] = (40.0, 90.0)
    width: int = 1280
    height_px: int = 720
    margin_px: float = 10.0
    tries: int = 300
    clearance: float = 0.3  # minimum distance of the camera centre from furniture (m)


@dataclass(frozen=True, eq=False)
class SyntheticObservation:
    """keypoints: the corrupted sequence (format ep12); clean (T, 12, 2) exact projections;
    occluded (T, 12) hidden behind the scene; counts: how many points each corruption touched."""

    keypoints: KeypointSequence
    clean: np.ndarray
    occluded: np.ndarray
    counts: dict


@dataclass(frozen=True)
class DefinitionOffsets:
    """Where a detector puts its points relative to our joints (m, positive = up the body): a detector's hip
    and shoulder points are skin landmarks, not joint centres. Each moves along its segment: hips and
    shoulders along the trunk (mid-hip -> neck), knees along the thigh (knee -> hip), ankles along the shank
    (ankle -> knee); both sides alike."""

    hip: float = 0.0
    shoulder: float = 0.0
    knee: float = 0.0
    ankle: float = 0.0


def detector_keypoints(motion: Motion, offsets: DefinitionOffsets) -> np.ndarray:
    """The 12 keypoints in 3D as a detector with these definitions would place them. -> (T, 12, 3)"""
    joints = motion.joints()
    kp = keypoints_from_joints(joints)

    def unit(v: np.ndarray) -> np.ndarray:
        return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)

    trunk = unit(kp[:, 0] - kp[:, 7])[:, None]
    kp[:, [1, 2, 0]] += offsets.shoulder * trunk
    kp[:, 7] += offsets.hip * trunk[:, 0]
    hips = joints[:, [2, 1]]  # SMPL R_hip 2, L_hip 1, in ep12 side order (R knee 8, L knee 9)
    kp[:, [8, 9]] += offsets.knee * unit(hips - kp[:, [8, 9]])
    kp[:, [10, 11]] += offsets.ankle * unit(kp[:, [8, 9]] - kp[:, [10, 11]])
    return kp


class CameraPlacementError(ValueError):
    """No camera in the sampled ranges keeps the person in view."""


def frames_in_view(camera: Camera, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """points (T, N, 3) -> (T,) bool: every point in front of the camera and inside the image."""
    px, depth = camera.project(points)
    inside = (
        (depth > 0.3)
        & (px[..., 0] >= margin) & (px[..., 0] <= camera.width - margin)
        & (px[..., 1] >= margin) & (px[..., 1] <= camera.height - margin)
    )
    return np.all(inside, axis=-1)


def sample_camera(
    motion: Motion, rng: np.random.Generator, scene: Scene | None = None, sampling: CameraSampling | None = None
) -> tuple[Camera, float]:
    """Sample a camera that sees the person in every frame.

    Tries random cameras (distance, height, field of view, azimuth) looking at the trajectory's centre
    and keeps the first whose image contains all joints in all frames (and whose centre is at least
    `clearance` from furniture). If none does, returns the best one found.
    -> (camera, fraction of frames with the whole body in view)
    """
    s = sampling or CameraSampling()
    joints = motion.joints()
    pelvis = joints[:, 0]
    lo, hi = pelvis.min(axis=0), pelvis.max(axis=0)
    centre = 0.5 * (lo + hi)
    target = np.array([centre[0], centre[1], 0.55 * motion.body.height])
    sub = joints[:: max(1, len(joints) // 120)]
    best: tuple[Camera | None, float] = (None, -1.0)
    for _ in range(s.tries):
        dist = rng.uniform(*s.distance)
        azim = rng.uniform(0.0, 2.0 * np.pi)
        eye = np.array([centre[0] + dist * np.cos(azim), centre[1] + dist * np.sin(azim), rng.uniform(*s.height)])
        fov = rng.uniform(*s.fov_deg)
        if scene is not None and len(scene.primitives) and scene_sdf_without_floor(scene, eye) < s.clearance:
            continue
        camera = Camera.look_at(eye, target, fov, s.width, s.height_px)
        frac = float(np.mean(frames_in_view(camera, sub, s.margin_px)))
        if frac == 1.0 and np.all(frames_in_view(camera, joints, s.margin_px)):
            return camera, 1.0
        if frac > best[1]:
            best = (camera, frac)
    if best[0] is None:
        raise CameraPlacementError(f"no camera of {s.tries} tries is clear of the scene geometry")
    camera = best[0]
    return camera, float(np.mean(frames_in_view(camera, joints, s.margin_px)))


def occluded_by_scene(camera: Camera, points: np.ndarray, scene: Scene, max_steps: int = 64,
                      end_margin: float = 0.05) -> np.ndarray:
    """Whether the line of sight from the camera centre to each point passes through furniture.

    Sphere tracing along each segment with the scene SDF (floor excluded): a point is hidden when the
    ray reaches a surface (sdf < 1 mm) more than `end_margin` metres before the point.
    points (..., 3) -> (...) bool
    """
    if not len(scene.primitives):
        return np.zeros(points.shape[:-1], dtype=bool)
    origin = camera.center
    seg = np.asarray(points, dtype=float) - origin
    length = np.linalg.norm(seg, axis=-1)
    direction = seg / np.maximum(length, 1e-9)[..., None]
    reach = length - end_margin
    t = np.zeros_like(length)
    hit = np.zeros(length.shape, dtype=bool)
    active = reach > 0
    for _ in range(max_steps):
        if not active.any():
            break
        d = scene_sdf_without_floor(scene, origin + direction[active] * t[active, None])
        newly = d < 1e-3
        idx = np.flatnonzero(active.ravel())
        hit.ravel()[idx[newly]] = True
        t.ravel()[idx] += np.maximum(d, 1e-3)
        active.ravel()[idx[newly]] = False
        active &= t < reach
    return hit


def synthesize(
    motion: Motion, camera: Camera, scene: Scene | None = None, *, seed: int = 0,
    config: CorruptionConfig | None = None, offsets: DefinitionOffsets | None = None,
) -> SyntheticObservation:
    """Project the motion's 12 keypoints and corrupt them (see the module docstring).

    offsets: a detector's keypoint definitions (`detector_keypoints`), None for our joints' own.
    -> SyntheticObservation with keypoints (T, 12, 3) in format 'ep12'
    """
    cfg = config or CorruptionConfig()
    rng = np.random.default_rng(seed)
    kp3d = motion.keypoints() if offsets is None else detector_keypoints(motion, offsets)
    T = len(kp3d)
    clean, depth = camera.project(kp3d)
    in_view = (depth > 0) & camera.in_image(clean)
    occluded = occluded_by_scene(camera, kp3d, scene, end_margin=cfg.ray_end_margin) if scene else (
        np.zeros((T, NUM_KEYPOINTS), dtype=bool))

    conf = rng.beta(*cfg.confidence_beta, size=(T, NUM_KEYPOINTS))
    occ_conf = rng.uniform(*cfg.occluded_confidence, size=(T, NUM_KEYPOINTS))
    conf = np.where(occluded, occ_conf, conf)
    sigma = cfg.pixel_noise * (1.0 + 2.0 * (1.0 - conf))
    sigma = np.where(occluded, sigma * cfg.occluded_noise_factor, sigma)
    noisy = clean + rng.normal(size=clean.shape) * sigma[..., None]

    dropped = rng.random((T, NUM_KEYPOINTS)) < cfg.dropout
    burst = np.zeros((T, NUM_KEYPOINTS), dtype=bool)
    n_bursts = rng.poisson(cfg.burst_rate * T / motion.fps)
    for _ in range(n_bursts):
        group = _BURST_GROUPS[rng.integers(len(_BURST_GROUPS))]
        start = int(rng.integers(T))
        length = int(rng.integers(cfg.burst_frames[0], cfg.burst_frames[1] + 1))
        burst[start:start + length, list(group)] = True

    missing = dropped | burst | ~in_view
    out = np.concatenate([noisy, conf[..., None]], axis=-1)
    out[missing] = [np.nan, np.nan, 0.0]
    meta = {
        "synthetic": True, "seed": int(seed), "motion": motion.name, "corruption": asdict(cfg),
    }
    seq = KeypointSequence(out, "ep12", motion.fps, camera.width, camera.height, meta=meta)
    counts = {
        "points": int(T * NUM_KEYPOINTS), "dropout": int(dropped.sum()), "burst": int(burst.sum()),
        "bursts": int(n_bursts), "occluded": int(occluded.sum()), "out_of_view": int((~in_view).sum()),
        "missing": int(missing.sum()),
    }
    return SyntheticObservation(keypoints=seq, clean=clean, occluded=occluded, counts=counts)
