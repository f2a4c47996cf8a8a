"""The interactive 3D view of `report.html`: the data it shows, its script files and its HTML fragment.

The view is drawn in the browser by ``viewer/viewer.js`` (this project's code) with three.js
(``viewer/three.js``, vendored from npm by ``scripts/vendor_three.sh``, MIT, licence in
``viewer/THREE_LICENSE.txt``). Both are classic scripts (ES modules do not load from ``file://``), linked
relative to the report, so the run's folder works offline. It shows the floor, the scene's primitives, the
estimation camera's frustum, the root (pelvis) trajectory and the body of the current frame (a capsule
per bone and a sphere per joint; the frames the observations did not steer, coasted or failed, in another
colour), with play / pause, a frame slider and the label "frame k / T" (k from 0, as in ``overlay.mp4``).
When the report has ``overlay.mp4`` (``<video id="ep-overlay-video">``) the view follows the video's frame
while it plays or is seeked, and the slider seeks the video.

Use (all three go together; the assets and the report in the same folder)::

    data = viewer_data(result, scene, camera)
    write_viewer_assets(out_dir)
    write_report(out_dir, ..., viewer=viewer_section(data))

The data (`viewer_data`, JSON, world frame z up, metres unless the key says ``_mm``) is inlined in the page
as ``<script type="application/json" id="ep-view-data">``. Joint positions are integer millimetres, so a
10-minute 30 fps result (18 000 frames) makes about 8 MB of JSON.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from embodied_pose.atomic_io import write_bytes_atomic
from embodied_pose.body.skeleton import PARENTS
from embodied_pose.camera import Camera
from embodied_pose.export.axes import unobserved_frames
from embodied_pose.result import SequenceResult
from embodied_pose.scene.primitives import Box, Capsule, Cylinder, Primitive, Scene, Sphere

__all__ = ["VIEWER_ASSETS", "VIEWER_DATA_FORMAT", "VIEWER_DIR", "viewer_data", "viewer_section",
           "write_viewer_assets"]

#: the folder, next to report.html, that holds the viewer's scripts
VIEWER_DIR = "viewer"
#: the files of `embodied_pose/render/viewer/` that the page needs (three.js first: viewer.js uses it)
VIEWER_ASSETS: tuple[str, ...] = ("three.js", "THREE_LICENSE.txt", "viewer.js")
#: the ``format`` field of `viewer_data`
VIEWER_DATA_FORMAT = "embodied-pose-view"

_POSITION_DIGITS = 4  # 0.1 mm for the scene and the camera
_ROTATION_DIGITS = 6


def _round(values: Any, digits: int) -> list[Any]:
    """Nested lists of floats rounded to `digits` decimals (non-finite -> None). (...) -> list"""
    arr = np.asarray(values, dtype=np.float64)
    out = np.round(arr, digits).tolist()
    if np.all(np.isfinite(arr)):
        return out
    flat = [None if not math.isfinite(v) else v for v in np.asarray(out, dtype=np.float64).reshape(-1).tolist()]
    return np.asarray(flat, dtype=object).reshape(arr.shape).tolist()


def _millimetres(points: np.ndarray) -> list[int | None]:
    """(..., 3) metres -> a flat list of integer millimetres, row-major (non-finite -> None)."""
    arr = np.asarray(points, dtype=np.float64).reshape(-1)
    finite = np.isfinite(arr)
    mm = np.zeros(arr.shape, dtype=np.int64)
    mm[finite] = np.rint(arr[finite] * 1000.0).astype(np.int64)
    values: list[int | None] = mm.tolist()
    if not finite.all():
        for i in np.flatnonzero(~finite):
            values[int(i)] = None
    return values


def _primitive(prim: Primitive) -> dict[str, Any]:
    """One primitive as {kind, name, center (3,), rotation (3, 3) local -> world, sizes} (metres)."""
    item: dict[str, Any] = {"kind": prim.kind, "name": prim.name, "center": _round(prim.center, _POSITION_DIGITS)}
    rotation = np.eye(3) if isinstance(prim, Sphere) else prim.rotation()
    item["rotation"] = _round(rotation, _ROTATION_DIGITS)
    if isinstance(prim, Box):
        item["half_size"] = _round(prim.half_size, _POSITION_DIGITS)
    elif isinstance(prim, Cylinder):  # axis: the local z axis
        item["radius"] = round(prim.radius, _POSITION_DIGITS)
        item["half_height"] = round(prim.half_height, _POSITION_DIGITS)
    elif isinstance(prim, Sphere):
        item["radius"] = round(prim.radius, _POSITION_DIGITS)
    elif isinstance(prim, Capsule):  # axis: the local z axis, from a to b
        item["radius"] = round(prim.radius, _POSITION_DIGITS)
        item["half_length"] = round(prim.half_length, _POSITION_DIGITS)
        item["a"] = _round(prim.a, _POSITION_DIGITS)
        item["b"] = _round(prim.b, _POSITION_DIGITS)
    return item


def _frustum(camera: Camera, depth: float) -> dict[str, Any]:
    """The camera's centre, axes and its image corners' world points at `depth` metres along the optical axis.

    corners: (4, 3) for the pixels (0, 0), (W, 0), (W, H), (0, H) (top-left, top-right, bottom-right,
    bottom-left), through the lens model (`Camera.rays`); a corner the distortion model cannot invert falls
    back to the pinhole ray K^-1 (u, v, 1).
    """
    w, h = camera.width, camera.height
    pixels = np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])
    _, dirs = camera.rays(pixels)
    pinhole = np.linalg.solve(camera.K, np.c_[pixels, np.ones(4)].T).T @ camera.R  # rows: R^T K^-1 (u, v, 1)
    bad = ~np.all(np.isfinite(dirs), axis=1)
    dirs[bad] = pinhole[bad]
    forward = camera.forward
    along = dirs @ forward
    corners = camera.center + dirs * (depth / along)[:, None]
    return {
        "center": _round(camera.center, _POSITION_DIGITS),
        "forward": _round(forward, _ROTATION_DIGITS),
        "up": _round(-camera.R[1], _ROTATION_DIGITS),  # image up (OpenCV y points down)
        "corners": _round(corners, _POSITION_DIGITS),
        "depth": float(depth),
        "width": int(w),
        "height": int(h),
    }


def viewer_data(result: SequenceResult, scene: Scene, camera: Camera, *, frustum_depth: float = 1.0) -> dict[str, Any]:
    """The 3D view's data: JSON-ready (plain lists, ints, floats, strings; no NaN).

    result: the estimate (joints (T, 24, 3) world metres, coasted / failed (T,), fps_input, body, init_frame);
    scene: its primitives; camera: the estimation camera (drawn as a frustum `frustum_depth` metres deep).
    -> {
        "format": "embodied-pose-view", "version": 1,
        "frames": T, "fps": the video's frame rate, "init_frame": first estimated frame,
        "parents": (24,) parent joint (-1 for the pelvis),
        "radius": (24,) metres, body j's capsule radius (`Body.capsules`); viewer.js draws the bone from
            parents[j] to j with its parent's radius (body p's capsule runs from joint p to its child)
            and a sphere of radius[j] at joint j,
        "joints_mm": (T * 24 * 3,) int millimetres, row-major (T, 24, 3) (None where not finite),
        "trajectory_mm": (T * 3,) int millimetres, the pelvis (joint 0) of every frame,
        "unobserved": (T,) 0/1, coasted or failed (`unobserved_frames`),
        "primitives": [{"kind": "box" | "cylinder" | "sphere" | "capsule", "name", "center" (3,),
            "rotation" (3, 3) local -> world, box "half_size" (3,), cylinder "radius", "half_height" (axis
            local z), sphere "radius", capsule "radius", "half_length" (axis local z, a -> b), "a", "b"}],
        "floor": bool (the plane z = 0),
        "camera": {"center" (3,), "forward" (3,), "up" (3,) image up, "corners" (4, 3) top-left, top-right,
            bottom-right, bottom-left image corners at "depth" m, "width", "height" pixels},
    }
    """
    joints = np.asarray(result.joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (len(PARENTS), 3):
        raise ValueError(f"result.joints: expected shape (T, {len(PARENTS)}, 3), got {joints.shape}")
    frames = len(joints)
    fps = float(result.fps_input)
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"result.fps_input: expected a positive frame rate, got {result.fps_input!r}")
    if not (math.isfinite(frustum_depth) and frustum_depth > 0):
        raise ValueError(f"frustum_depth: expected a positive depth in metres, got {frustum_depth!r}")
    unobserved = unobserved_frames(result.coasted, result.failed)
    if unobserved.shape != (frames,):
        raise ValueError(f"result.coasted / failed: expected shape ({frames},), got {unobserved.shape}")
    radius = np.asarray(result.body.capsules[2], dtype=np.float64)
    return {
        "format": VIEWER_DATA_FORMAT,
        "version": 1,
        "frames": frames,
        "fps": fps,
        "init_frame": int(result.init_frame),
        "parents": [int(p) for p in PARENTS],
        "radius": _round(radius, _POSITION_DIGITS),
        "joints_mm": _millimetres(joints),
        "trajectory_mm": _millimetres(joints[:, 0]),
        "unobserved": unobserved.astype(int).tolist(),
        "primitives": [_primitive(p) for p in scene.primitives],
        "floor": bool(scene.floor),
        "camera": _frustum(camera, float(frustum_depth)),
    }


def _asset_bytes(name: str) -> bytes:
    return (resources.files("embodied_pose") / "render" / VIEWER_DIR / name).read_bytes()


def write_viewer_assets(out_dir: str | Path, names: Sequence[str] = VIEWER_ASSETS) -> list[Path]:
    """Copy the viewer's files (three.js, THREE_LICENSE.txt, viewer.js) to out_dir / "viewer" /. -> their paths"""
    folder = Path(out_dir) / VIEWER_DIR
    return [write_bytes_atomic(folder / name, _asset_bytes(name)) for name in names]


def _script_json(data: dict[str, Any]) -> str:
    """`data` as compact strict JSON that cannot end or confuse an HTML ``<script>`` element."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, ensure_ascii=True)
    return text.replace("</", "<\\/").replace("<!--", "\\u003c!--")


def viewer_section(data: dict[str, Any]) -> str:
    """The HTML fragment of the 3D view (`viewer_data`'s data inlined; scripts from viewer/, next to the page).

    -> a ``<div id="ep-viewer">`` with the canvas and the controls, the JSON data script and the two
    ``<script src>`` elements (viewer/three.js, then viewer/viewer.js).
    """
    frames = int(data.get("frames", 0))
    return "\n".join([
        "<div class=\"ep-viewer\" id=\"ep-viewer\">",
        "<canvas class=\"ep-canvas\" id=\"ep-viewer-canvas\" tabindex=\"0\""
        " aria-label=\"3D view of the estimate; drag to orbit, right-drag or shift-drag to pan, wheel to zoom,"
        " double-click to reset\"></canvas>",
        "<div class=\"ep-controls\">",
        "<button type=\"button\" id=\"ep-viewer-play\" disabled>Play</button>",
        f"<input type=\"range\" id=\"ep-viewer-slider\" min=\"0\" max=\"{max(frames - 1, 0)}\" step=\"1\" value=\"0\""
        " aria-label=\"frame\" disabled>",
        f"<span class=\"ep-frame\" id=\"ep-viewer-frame\">frame 0 / {frames}</span>",
        "</div>",
        "<p class=\"ep-legend\" id=\"ep-viewer-message\">"
        "<span class=\"ep-key ep-body\"></span>body "
        "<span class=\"ep-key ep-unobserved\"></span>coasted or failed frame "
        "<span class=\"ep-key ep-trajectory\"></span>pelvis trajectory "
        "<span class=\"ep-key ep-camera\"></span>camera "
        "&middot; drag: orbit, right-drag: pan, wheel: zoom, double-click: reset</p>",
        "</div>",
        f"<script type=\"application/json\" id=\"ep-view-data\">{_script_json(data)}</script>",
        f"<script src=\"{VIEWER_DIR}/three.js\"></script>",
        f"<script src=\"{VIEWER_DIR}/viewer.js\"></script>",
    ])
