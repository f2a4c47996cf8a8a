"""The overlay picture: input frames with the detected 2D keypoints and the simulated body reprojected.

`draw_overlay` draws on one frame (OpenCV drawing, RGB in and out):

* the **simulated body**: each of the 24 capsules of `Body.capsules`, posed by `forward_kinematics`, is
  sampled at a few points along its axis, projected through `Camera.project` (distortion included, so a
  limb bends with the lens) and drawn as a thick polyline with round ends whose width is the capsule's
  diameter at the sample's depth (``2 r f / z``; the lens' local magnification is ignored). Capsules are
  painted far to near, each with a dark rim and a shade that brightens with nearness, so the nearer limb
  covers the farther one; the whole body layer is then blended over the frame (semi-transparent, blue;
  red when the frame failed). Samples without an image (NaN pixels: behind the camera, closer than 2 cm
  to its plane, or beyond the distortion's monotonic radius) break the polyline there, so a limb that
  leaves the model's domain is cut, never folded back into the frame.
* the **detected keypoints** (ep12): a dot per present keypoint (confidence >= 0.1) and the ep12
  skeleton's lines between present pairs, opaque green with a dark rim.
* a legend, an optional label, and for a **failed** frame (balance lost) a red tint, a red border and
  the text "BALANCE LOST".

`write_overlay_video` draws every frame of a video source and writes ``overlay.mp4`` with `Mp4Writer`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import cv2
import numpy as np

from embodied_pose.body.keypoints import NUM_KEYPOINTS, keypoints_present
from embodied_pose.body.kinematics import PoseError, check_pose, forward_kinematics
from embodied_pose.body.skeleton import NUM_JOINTS, POSE_DIM, Body
from embodied_pose.body.surface import capsules_world
from embodied_pose.camera import Camera

if TYPE_CHECKING:
    from embodied_pose.observe.keypoint_file import KeypointSequence
    from embodied_pose.result import SequenceResult

#: RGB colours
BODY_COLOR = (60, 140, 255)
FAILED_COLOR = (235, 45, 45)
KEYPOINT_COLOR = (60, 230, 80)
RIM_COLOR = (15, 15, 25)
TEXT_COLOR = (255, 255, 255)
#: opacity of the body layer
BODY_ALPHA = 0.55
#: opacity of the red tint of a failed frame
FAILED_TINT = 0.18
#: samples along each capsule's axis with lens distortion (a straight pinhole projection needs the two ends)
CAPSULE_SAMPLES = 6
#: points closer than this to the camera plane (m) are not drawn
NEAR_PLANE = 0.02

#: the ep12 skeleton's lines (keypoint index pairs, see body/keypoints.py)
EP12_EDGES: tuple[tuple[int, int], ...] = (
    (0, 1), (0, 2), (1, 3), (3, 5), (2, 4), (4, 6), (0, 7), (7, 8), (8, 10), (7, 9), (9, 11),
)

_SHIFT = 4  # sub-pixel bits of OpenCV's drawing coordinates
_SCALE = 1 << _SHIFT
_MAX_THICKNESS = 4000


class OverlayError(ValueError):
    """An input of the overlay is unusable; the message names the field (and the frame)."""


class FrameSourceLike(Protocol):
    """What `write_overlay_video` needs from a video: RGB frames, their rate and size."""

    fps: float
    width: int
    height: int

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[np.ndarray]: ...


# --------------------------------------------------------------------------------------------
# geometry helpers
# --------------------------------------------------------------------------------------------


def _clip_segment(
    p0: np.ndarray, p1: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of segment p0-p1 inside the box [lo, hi] (Liang-Barsky), or None. (2,) each -> (2,), (2,)"""
    if lo[0] <= min(p0[0], p1[0]) and max(p0[0], p1[0]) <= hi[0] and lo[1] <= min(p0[1], p1[1]) \
            and max(p0[1], p1[1]) <= hi[1]:
        return p0, p1
    d = p1 - p0
    t0, t1 = 0.0, 1.0
    for k in range(2):
        if d[k] == 0.0:
            if p0[k] < lo[k] or p0[k] > hi[k]:
                return None
            continue
        a, b = (lo[k] - p0[k]) / d[k], (hi[k] - p0[k]) / d[k]
        if a > b:
            a, b = b, a
        t0, t1 = max(t0, a), min(t1, b)
        if t0 > t1:
            return None
    return p0 + t0 * d, p0 + t1 * d


def _fixed(p: np.ndarray) -> tuple[int, int]:
    """A pixel (2,) as OpenCV fixed-point coordinates (``_SHIFT`` fractional bits)."""
    return int(round(float(p[0]) * _SCALE)), int(round(float(p[1]) * _SCALE))


def _projected_capsules(
    camera: Camera, body: Body, pose: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Axis samples of the posed capsules in the image.

    pose (75,) -> pixels (24, S, 2) (NaN where there is no image), radius_px (24, S), depth (24, S) metres
    """
    kin = forward_kinematics(body, pose)
    a, b, r = capsules_world(body, kin)
    s = np.linspace(0.0, 1.0, 2 if camera.dist is None else CAPSULE_SAMPLES)
    points = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]  # (24, S, 3)
    pixels, depth = camera.project(points)
    ok = np.isfinite(pixels).all(axis=-1) & (depth > NEAR_PLANE)
    pixels[~ok] = np.nan
    focal = 0.5 * (camera.K[0, 0] + camera.K[1, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = np.where(ok, r[:, None] * focal / np.where(ok, depth, 1.0), np.nan)
    return pixels, radius, depth


def _check_frame(frame: np.ndarray, camera: Camera) -> np.ndarray:
    arr = np.asarray(frame)
    if arr.dtype != np.uint8 or arr.ndim != 3 or arr.shape[2] != 3:
        raise OverlayError(f"frame: expected an (H, W, 3) uint8 RGB image, got shape {arr.shape} dtype {arr.dtype}")
    if arr.shape[:2] != (camera.height, camera.width):
        raise OverlayError(
            f"frame: size {arr.shape[1]}x{arr.shape[0]} differs from the camera's image size "
            f"{camera.width}x{camera.height}"
        )
    return arr


def _check_keypoints(keypoints: np.ndarray) -> np.ndarray:
    kp = np.asarray(keypoints, dtype=float)
    if kp.shape != (NUM_KEYPOINTS, 3):
        raise OverlayError(f"keypoints: expected shape ({NUM_KEYPOINTS}, 3) ep12 (x, y, confidence), got {kp.shape}")
    return kp


# --------------------------------------------------------------------------------------------
# drawing
# --------------------------------------------------------------------------------------------


def _draw_body(out: np.ndarray, camera: Camera, body: Body, pose: np.ndarray, color: tuple[int, int, int]) -> None:
    """Blend the posed body's capsules over `out` (H, W, 3) uint8, in place."""
    pixels, radius, depth = _projected_capsules(camera, body, pose)
    h, w = out.shape[:2]
    seg_ok = np.isfinite(pixels[:, :-1, 0]) & np.isfinite(pixels[:, 1:, 0])  # (24, S-1)
    if not seg_ok.any():
        return
    rim = max(1.0, min(h, w) / 400.0)
    # region of interest: every drawable sample with its radius, clipped to the image
    sample_ok = np.isfinite(pixels[..., 0])
    pts = pixels[sample_ok]
    pad = min(float(radius[sample_ok].max()), _MAX_THICKNESS / 2) + rim + 2.0
    x0 = max(0, math.floor(min(max(float(pts[:, 0].min()) - pad, -1.0), w)))
    y0 = max(0, math.floor(min(max(float(pts[:, 1].min()) - pad, -1.0), h)))
    x1 = min(w, math.ceil(max(min(float(pts[:, 0].max()) + pad, w + 1.0), 0.0)))
    y1 = min(h, math.ceil(max(min(float(pts[:, 1].max()) + pad, h + 1.0), 0.0)))
    if x1 <= x0 or y1 <= y0:
        return
    layer = np.zeros((y1 - y0, x1 - x0, 4), dtype=np.uint8)
    local = pixels - np.array([x0, y0], dtype=float)
    margin = pad + 4.0
    lo = np.array([-margin, -margin])
    hi = np.array([x1 - x0 + margin, y1 - y0 + margin])

    # paint order and shade: mean depth of each capsule's drawable samples, far to near
    mean_depth = np.where(sample_ok, depth, 0.0).sum(axis=1) / np.maximum(sample_ok.sum(axis=1), 1)
    drawable = np.flatnonzero(seg_ok.any(axis=1))
    order = drawable[np.argsort(-mean_depth[drawable], kind="stable")]
    d_near, d_far = float(mean_depth[drawable].min()), float(mean_depth[drawable].max())
    nearness = np.ones(NUM_JOINTS) if d_far - d_near < 1e-6 else (d_far - mean_depth) / (d_far - d_near)
    shade = 0.7 + 0.3 * np.clip(nearness, 0.0, 1.0)
    fills = np.rint(np.clip(np.array(color, dtype=float) * shade[:, None] + 40.0 * (1.0 - shade[:, None]), 0, 255))
    fills = fills.astype(int).tolist()
    # segments between consecutive samples, in fixed point; the few that leave the box are clipped
    p, q = local[:, :-1], local[:, 1:]
    inside = (np.minimum(p, q) >= lo).all(axis=-1) & (np.maximum(p, q) <= hi).all(axis=-1)
    p_fixed = np.rint(np.nan_to_num(p) * _SCALE).astype(np.int64).tolist()
    q_fixed = np.rint(np.nan_to_num(q) * _SCALE).astype(np.int64).tolist()
    diameter = radius[:, :-1] + radius[:, 1:]  # twice the mean radius of the segment
    fill_width = np.clip(np.rint(np.nan_to_num(diameter)), 1, _MAX_THICKNESS).astype(int).tolist()
    rim_width = np.clip(np.rint(np.nan_to_num(diameter) + 2.0 * rim), 1, _MAX_THICKNESS).astype(int).tolist()
    rim_rgba = (*RIM_COLOR, 255)
    for j in order.tolist():
        segments = []
        for k in np.flatnonzero(seg_ok[j]).tolist():
            if inside[j, k]:
                segments.append((tuple(p_fixed[j][k]), tuple(q_fixed[j][k]), rim_width[j][k], fill_width[j][k]))
                continue
            clipped = _clip_segment(p[j, k], q[j, k], lo, hi)
            if clipped is not None:
                segments.append((_fixed(clipped[0]), _fixed(clipped[1]), rim_width[j][k], fill_width[j][k]))
        fill_rgba = (*fills[j], 255)
        for a, b, width, _ in segments:
            cv2.line(layer, a, b, rim_rgba, thickness=width, lineType=cv2.LINE_AA, shift=_SHIFT)
        for a, b, _, width in segments:
            cv2.line(layer, a, b, fill_rgba, thickness=width, lineType=cv2.LINE_AA, shift=_SHIFT)
    # blend: out = out (1 - a) + layer a, with a = coverage * BODY_ALPHA, in 8-bit fixed point
    alpha = (layer[..., 3:4].astype(np.uint16) * int(round(BODY_ALPHA * 256))) >> 8
    roi = out[y0:y1, x0:x1]
    roi[...] = ((roi * (256 - alpha) + layer[..., :3] * alpha + 128) >> 8).astype(np.uint8)


def _draw_keypoints(out: np.ndarray, keypoints: np.ndarray) -> None:
    """Draw the present ep12 keypoints and the skeleton lines between them on `out`, in place."""
    h, w = out.shape[:2]
    present = keypoints_present(keypoints)
    # keep coordinates in a range OpenCV's fixed-point drawing accepts; far-off points are off-image anyway
    xy = np.clip(np.nan_to_num(keypoints[:, :2]), -4.0 * (w + h), 5.0 * (w + h))
    line = max(2, int(round(min(h, w) / 360.0)))
    dot = max(3, int(round(min(h, w) / 170.0)))
    for pass_rim in (True, False):
        rgb = RIM_COLOR if pass_rim else KEYPOINT_COLOR
        extra = 2 if pass_rim else 0
        for i, k in EP12_EDGES:
            if present[i] and present[k]:
                cv2.line(out, _fixed(xy[i]), _fixed(xy[k]), rgb, thickness=line + extra, lineType=cv2.LINE_AA,
                         shift=_SHIFT)
        for i in np.flatnonzero(present):
            cv2.circle(out, _fixed(xy[i]), (dot + extra // 2) * _SCALE, rgb, thickness=-1, lineType=cv2.LINE_AA,
                       shift=_SHIFT)


def draw_text(out: np.ndarray, text: str, org: tuple[int, int], scale: float, color: tuple[int, int, int]) -> None:
    """Draw text with a dark rim (readable on any background) on `out` (H, W, 3) uint8, in place.

    org: (x, y) pixel of the text's bottom-left; scale: OpenCV font scale; color: RGB.
    """
    thickness = max(1, int(round(scale * 2)))
    x, y = org
    for dx, dy in ((-1, -1), (1, -1), (-1, 1), (1, 1)):  # OpenCV widens glyph advances with thickness: shift instead
        cv2.putText(out, text, (x + dx, y + dy), cv2.FONT_HERSHEY_SIMPLEX, scale, RIM_COLOR, thickness, cv2.LINE_AA)
    cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, thickness, cv2.LINE_AA)


def _draw_legend(out: np.ndarray, body_color: tuple[int, int, int], label: str | None, failed: bool) -> None:
    h, w = out.shape[:2]
    scale = max(0.35, min(h, w) / 1200.0)
    step = int(round(32 * scale)) + 4
    x, y = int(round(12 * scale)) + 4, step
    size = max(3, int(round(7 * scale)))
    for text, color in (("2D keypoints", KEYPOINT_COLOR), ("simulated body", body_color)):
        cv2.circle(out, (x + size, y - size), size + 1, RIM_COLOR, -1, cv2.LINE_AA)
        cv2.circle(out, (x + size, y - size), size, color, -1, cv2.LINE_AA)
        draw_text(out, text, (x + 3 * size, y), scale, TEXT_COLOR)
        y += step
    if failed:
        draw_text(out, "BALANCE LOST", (x, y + step // 3), 1.4 * scale, FAILED_COLOR)
    if label:
        draw_text(out, label, (x, h - step // 2), scale, TEXT_COLOR)


def draw_overlay(
    frame: np.ndarray,
    camera: Camera,
    body: Body,
    pose: np.ndarray | None,
    keypoints: np.ndarray | None,
    *,
    failed: bool = False,
    label: str | None = None,
) -> np.ndarray:
    """One overlay picture: the frame with the simulated body reprojected and the detected keypoints.

    frame: (H, W, 3) uint8 RGB, the size of `camera`'s image (not modified).
    camera: the estimation camera. body: the person's shape.
    pose: (75,) the simulated pose, or None (no body drawn).
    keypoints: (12, 3) ep12 (x, y, confidence) pixels, NaN or confidence < 0.1 where missing, or None.
    failed: the frame lost balance (red body, red tint and border, "BALANCE LOST").
    label: optional text at the bottom-left (e.g. the frame number).
    -> (H, W, 3) uint8 RGB. Raises OverlayError on malformed inputs.
    """
    src = _check_frame(frame, camera)
    out = src.copy()
    color = FAILED_COLOR if failed else BODY_COLOR
    if failed:
        cv2.addWeighted(out, 1.0 - FAILED_TINT, np.full_like(out, FAILED_COLOR), FAILED_TINT, 0.0, dst=out)
    if pose is not None:
        try:
            p = check_pose(pose)
        except PoseError as exc:
            raise OverlayError(f"pose: {exc}") from None
        if p.shape != (POSE_DIM,):
            raise OverlayError(f"pose: expected shape ({POSE_DIM},), got {p.shape}")
        _draw_body(out, camera, body, p, color)
    if keypoints is not None:
        _draw_keypoints(out, _check_keypoints(keypoints))
    if failed:
        h, w = out.shape[:2]
        border = max(3, int(round(min(h, w) / 90.0)))
        cv2.rectangle(out, (0, 0), (w - 1, h - 1), FAILED_COLOR, thickness=border)
    _draw_legend(out, color, label, failed)
    return out


# --------------------------------------------------------------------------------------------
# the video
# --------------------------------------------------------------------------------------------


def _check_sequence(result: SequenceResult, keypoints: KeypointSequence | None) -> tuple[np.ndarray, np.ndarray | None]:
    """Validate the result's poses and the keypoints before any frame is written.

    -> pose (T, 75), ep12 (T, 12, 3) or None
    """
    pose = np.asarray(result.pose, dtype=float)
    if pose.ndim != 2 or pose.shape[1] != POSE_DIM:
        raise OverlayError(f"result.pose: expected shape (T, {POSE_DIM}), got {pose.shape}")
    bad = ~np.isfinite(pose).all(axis=1)
    if bad.any():
        raise OverlayError(f"result.pose: frame {int(np.flatnonzero(bad)[0])} has non-finite values")
    failed = np.asarray(result.failed)
    if failed.shape != (len(pose),):
        raise OverlayError(f"result.failed: expected shape ({len(pose)},), got {failed.shape}")
    if keypoints is None:
        return pose, None
    ep12 = np.asarray(keypoints.ep12(), dtype=float)
    if len(ep12) != len(pose):
        raise OverlayError(f"keypoints: {len(ep12)} frames, but the result has {len(pose)}")
    return pose, ep12


def write_overlay_video(
    path: str | Path,
    source: FrameSourceLike,
    camera: Camera,
    result: SequenceResult,
    keypoints: KeypointSequence | None,
    *,
    progress: bool = True,
) -> Path:
    """Write ``overlay.mp4``: every frame of `source` with the keypoints and the simulated body drawn.

    path: the .mp4 to write. source: any object with ``frames(start=0, stop=None)`` yielding (H, W, 3)
    uint8 RGB frames, ``fps``, ``width`` and ``height`` (e.g. `embodied_pose.video.frames.FrameSource`).
    camera: the estimation camera (its image size must be the video's). result: the estimate
    (pose (T, 75), failed (T,), body). keypoints: the detections the result was estimated from (T frames,
    any format; drawn as ep12), or None. progress: show a progress bar.
    Draws T = len(result) frames (fewer, with a warning, when the video ends first). -> the path written.
    """
    from tqdm import tqdm

    from embodied_pose.video.writer import Mp4Writer

    path = Path(path)
    if (int(source.width), int(source.height)) != (camera.width, camera.height):
        raise OverlayError(
            f"{path}: the video is {source.width}x{source.height} but the camera's image is "
            f"{camera.width}x{camera.height}"
        )
    if keypoints is not None and (keypoints.width, keypoints.height) != (camera.width, camera.height):
        raise OverlayError(
            f"{path}: the keypoints are for a {keypoints.width}x{keypoints.height} image but the camera's is "
            f"{camera.width}x{camera.height}"
        )
    pose, ep12 = _check_sequence(result, keypoints)
    failed = np.asarray(result.failed, dtype=bool)
    coasted = np.asarray(getattr(result, "coasted", np.zeros(len(pose), dtype=bool)), dtype=bool)
    total = len(pose)
    written = 0
    with Mp4Writer(path, fps=float(source.fps)) as writer, tqdm(
        total=total, desc=path.name, unit="frame", disable=not progress
    ) as bar:
        for t, frame in enumerate(source.frames(0, total)):
            if t >= total:
                break
            label = f"frame {t}" + ("  (coasting: too few keypoints)" if coasted.shape == (total,) and coasted[t]
                                    else "")
            try:
                picture = draw_overlay(frame, camera, result.body, pose[t], None if ep12 is None else ep12[t],
                                       failed=bool(failed[t]), label=label)
            except OverlayError as exc:
                raise OverlayError(f"{path}: frame {t}: {exc}") from None
            writer.write(picture)
            written += 1
            bar.update(1)
    if written < total:
        warnings.warn(f"{path}: the video ended after {written} frames; the result has {total}", stacklevel=2)
    return path
