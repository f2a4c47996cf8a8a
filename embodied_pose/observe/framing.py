"""Cameras framed the way people film a person: a chosen pitch and roll, portrait or landscape, the whole
body in view or the feet cut off by the image's bottom edge.

`observe.synthetic.sample_camera` looks at the trajectory's centre from a random height with no roll; real
footage is often a phone held in portrait, pitched 15-30 degrees down at someone standing a few metres
away, rolled by a tilted hand, sometimes so close that the feet leave the frame. `frame_camera` builds
such a camera for a motion: the attitude is given (or sampled from `Framing`), and the distance along the
optical axis is searched so the person fills the image as asked.

The camera is an ideal pinhole (square pixels, principal point at the image centre), the field of view
given on the image's long side, as phone and consumer cameras are specified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from embodied_pose.body.kinematics import keypoints_from_joints
from embodied_pose.body.rotations import elementary_rotation
from embodied_pose.camera import Camera
from embodied_pose.camera_auto import camera_rotation
from embodied_pose.motion.motion import Motion

#: ep12 indices used to judge the framing
_UPPER = (0, 1, 2, 7)  # neck, shoulders, mid-hip: in view in every framing
_ANKLES = (10, 11)


class FramingError(ValueError):
    """No camera distance frames the person as asked."""


@dataclass(frozen=True)
class Framing:
    """Ranges of the framed camera.

    pitch_deg: downward pitch (deg, > 0 looking down); roll_deg: largest |roll| (deg); portrait: image taller
    than wide; feet_cut: the ankles below the image's bottom edge in most frames (neck, shoulders and
    mid-hip always in view); long_side_fov_deg: field of view on the long side (deg); long_side_px,
    short_side_px: image size; camera_height: accepted camera heights (m); fill: how far beyond the closest
    distance that frames the person the camera may stand (factor range; 1 = the person fills the image);
    aim_height: height (m, fraction of the person's height) on the person the optical axis passes through;
    margin_px: in-view margin; tries: attitudes tried before giving up.
    """

    pitch_deg: tuple[float, float] = (0.0, 35.0)
    roll_deg: float = 30.0
    portrait: bool = False
    feet_cut: bool = False
    long_side_fov_deg: tuple[float, float] = (55.0, 80.0)
    long_side_px: int = 1920
    short_side_px: int = 1080
    camera_height: tuple[float, float] = (0.3, 4.0)
    fill: tuple[float, float] = (1.0, 1.8)
    aim_height: tuple[float, float] = (0.3, 0.7)
    margin_px: float = 10.0
    tries: int = 200

    @property
    def image_size(self) -> tuple[int, int]:
        """(width, height) px"""
        if self.portrait:
            return self.short_side_px, self.long_side_px
        return self.long_side_px, self.short_side_px


def attitude_rotation(pitch: float, roll: float, heading: float) -> np.ndarray:
    """World -> camera rotation of a camera whose optical axis has the floor azimuth `heading` (from +x towards
    +y), pitched down by `pitch` and rolled by `roll` (clockwise about the optical axis seen from behind the
    camera). All radians. -> (3, 3): `camera_rotation` (heading +x) after turning the world by -heading."""
    return camera_rotation(pitch, roll) @ elementary_rotation("z", -heading)


def framed_camera(aim: np.ndarray, distance: float, pitch: float, roll: float, heading: float, focal_px: float,
                  width: int, height: int) -> Camera:
    """The camera `distance` m from `aim` (3,) along its optical axis, with that attitude (radians)."""
    R = attitude_rotation(pitch, roll, heading)
    eye = np.asarray(aim, dtype=float) - distance * R[2]
    K = np.array([[focal_px, 0.0, 0.5 * width], [0.0, focal_px, 0.5 * height], [0.0, 0.0, 1.0]])
    return Camera(K=K, R=R, t=-R @ eye, width=width, height=height)


def _framing_ok(camera: Camera, kp: np.ndarray, framing: Framing) -> tuple[bool, bool]:
    """kp (T, 12, 3) -> (the framing holds, the person is too large: a closer camera would not hold either)."""
    px, depth = camera.project(kp)
    m = framing.margin_px
    inside = ((depth > 0.3) & (px[..., 0] >= m) & (px[..., 0] <= camera.width - m) & (px[..., 1] >= m)
              & (px[..., 1] <= camera.height - m))
    upper = inside[:, list(_UPPER)].all(axis=1)
    if not framing.feet_cut:
        return bool(inside.all()), not bool(inside.all())
    # feet cut: both ankles beyond the bottom edge in at least 70 % of frames, the rest of the upper body in
    below = (px[:, list(_ANKLES), 1] > camera.height).all(axis=1) & (depth[:, list(_ANKLES)] > 0.3).all(axis=1)
    return bool(upper.all() and np.mean(below) >= 0.7), not bool(upper.all())


def frame_camera(motion: Motion, rng: np.random.Generator, framing: Framing | None = None, *,
                 pitch_deg: float | None = None, roll_deg: float | None = None) -> Camera:
    """A camera framing the person of `motion` as `framing` asks (attitude sampled unless given).

    Samples heading, field of view and aim height; the optical axis passes through the aim point above the
    trajectory's centre; the distance is the closest that frames the person (searched on a grid) times a
    factor from `framing.fill`. pitch_deg, roll_deg: fixed attitude (deg) instead of sampled.
    Raises FramingError when no try frames the person within the camera-height range.
    """
    f = framing or Framing()
    width, height = f.image_size
    joints = motion.joints()
    kp = keypoints_from_joints(joints[:: max(1, len(joints) // 90)])
    pelvis = joints[:, 0]
    centre = 0.5 * (pelvis.min(axis=0) + pelvis.max(axis=0))
    stature = motion.body.height
    distances = np.geomspace(0.5, 30.0, 80)
    for _ in range(f.tries):
        pitch = math.radians(pitch_deg if pitch_deg is not None else rng.uniform(*f.pitch_deg))
        roll = math.radians(roll_deg if roll_deg is not None else rng.uniform(-f.roll_deg, f.roll_deg))
        heading = rng.uniform(-math.pi, math.pi)
        fov = math.radians(rng.uniform(*f.long_side_fov_deg))
        focal = 0.5 * max(width, height) / math.tan(0.5 * fov)
        aim_frac = rng.uniform(0.55, 0.8) if f.feet_cut else rng.uniform(*f.aim_height)
        aim = np.array([centre[0], centre[1], aim_frac * stature])
        closest = None
        for d in distances:
            cam = framed_camera(aim, float(d), pitch, roll, heading, focal, width, height)
            ok, too_large = _framing_ok(cam, kp, f)
            if ok:
                closest = float(d)
                break
            if not too_large and f.feet_cut:
                break  # the whole body fits already: farther cameras cannot cut the feet
        if closest is None:
            continue
        d = closest * rng.uniform(*f.fill) if not f.feet_cut else closest * rng.uniform(1.0, 1.15)
        cam = framed_camera(aim, d, pitch, roll, heading, focal, width, height)
        if not _framing_ok(cam, kp, f)[0]:
            cam = framed_camera(aim, closest, pitch, roll, heading, focal, width, height)
        if f.camera_height[0] <= cam.center[2] <= f.camera_height[1]:
            return cam
    raise FramingError(f"no camera of {f.tries} tries frames {motion.name!r} as asked ({f})")
