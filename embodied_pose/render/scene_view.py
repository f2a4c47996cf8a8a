"""The scene picture: an offscreen MuJoCo render of the humanoid in the room, from two viewpoints.

`SceneRenderer` compiles one MuJoCo model of the scene and the humanoid of a `Body` (the same assembly as
`control.simulation.Simulation`: `assemble_model_xml(scene, build_humanoid_xml(body))`), restyled for
pictures only (physics is never stepped): a checker floor (0.5 m squares) so foot contact and sliding
show, the furniture in a neutral grey, the humanoid in blue (red in a failed frame), the scene's overhead
light as a soft fill, a shadow-casting spot light that follows the person (`KEY_LIGHT_OFFSET` from the
elevated view's target) and a gradient sky. It renders with `mujoco.Renderer` (offscreen;
``import embodied_pose`` selects EGL on a Linux machine without a display before mujoco is imported).

View 1, "camera view": the estimation camera. A fixed ``<camera>`` sits at the camera centre with the
OpenCV axes converted to MuJoCo's (MuJoCo cameras look along their -z with y up, OpenCV along +z with
y down: MuJoCo x = OpenCV x, MuJoCo y = -OpenCV y, MuJoCo z = -OpenCV z, so the camera-to-world
rotation is ``R^T diag(1, -1, -1)``). The OpenGL frustum is set from K after every scene update, so an
off-centre principal point renders exactly (asymmetric frustum: at the near plane n,
``top = n cy / fy``, ``bottom = -n (h - cy) / fy``, horizontal centre ``n (w / 2 - cx) / fx``).
OpenGL ties the horizontal extent to the vertical one through the viewport's aspect ratio, so cameras
with ``fx != fy``, a skew or lens distortion are rendered through a square-pixel pinhole proxy image
that covers the whole (undistorted) view and then resampled with ``cv2.remap`` through the camera's own
model (`Camera.normalized_coordinates`): the render then lands where `Camera.project` puts the points,
distortion included. Image pixels without an inverse (beyond the distortion's monotonic radius) stay
dark grey.

View 2, "elevated view": MuJoCo's free camera looking down at 45 degrees from a fixed direction, the
estimation camera's horizontal viewing direction turned by 35 degrees (so it looks from behind and
beside the camera), at ``2.6 * body.height`` from a target on the person's pelvis; `follow_targets`
smooths the target over a sequence (Gaussian, sigma 0.5 s) so the view follows the person without jitter.

`render` returns both views side by side, each with a small label; `render_scene_video` writes
``scene.mp4`` for a whole result.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

import cv2
import mujoco
import numpy as np

from embodied_pose.body.kinematics import PoseError, check_pose
from embodied_pose.body.skeleton import POSE_DIM, Body
from embodied_pose.camera import Camera
from embodied_pose.humanoid.mjcf import build_humanoid_xml, humanoid_indices
from embodied_pose.humanoid.qpos import pose_to_qpos
from embodied_pose.motion.resample import gaussian_smooth
from embodied_pose.render.overlay import FAILED_COLOR, TEXT_COLOR, draw_text
from embodied_pose.scene.mujoco_scene import assemble_model_xml
from embodied_pose.scene.primitives import Scene

if TYPE_CHECKING:
    from embodied_pose.result import SequenceResult

#: RGBA colours of the model (0-1)
HUMANOID_RGBA = (0.22, 0.48, 0.95, 1.0)
FAILED_RGBA = (0.92, 0.18, 0.18, 1.0)
FURNITURE_RGBA = (0.74, 0.72, 0.68, 1.0)
#: RGB (0-255) of image pixels that no ray of the camera reaches (beyond the distortion's domain)
OUTSIDE_RGB = (40, 40, 40)
#: the elevated view: elevation above the horizon, turn from the camera's heading, distance per body height
ELEVATION_DEG = 45.0
AZIMUTH_OFFSET_DEG = 35.0
DISTANCE_PER_HEIGHT = 2.6
ELEVATED_FOVY_DEG = 45.0
#: height of the elevated view's target above the floor, per body height; smoothing of the target (s)
TARGET_HEIGHT_PER_HEIGHT = 0.5
FOLLOW_SIGMA_S = 0.5
#: largest proxy image side (pixels) for cameras rendered through a remap
MAX_PROXY_SIDE = 4096

#: the shadow-casting key light sits at this offset (m) from the elevated view's target and points at it
KEY_LIGHT_OFFSET = (2.0, 1.3, 7.0)

_CAMERA_NAME = "ep_estimation_camera"
_KEY_LIGHT = "ep_key_light"
_DIRECT_TOL = 1e-9


class SceneViewError(ValueError):
    """An input of the scene renderer is unusable, or offscreen rendering is unavailable."""


# --------------------------------------------------------------------------------------------
# pure helpers
# --------------------------------------------------------------------------------------------


def mujoco_camera_frame(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """Position and MuJoCo ``xyaxes`` of a fixed MuJoCo camera with the same pose as an OpenCV camera.

    camera -> pos (3,) the camera centre (world metres), xyaxes (6,): the MuJoCo camera's x axis (= OpenCV
    x, image right) and y axis (= -OpenCV y, image up) in world coordinates; it looks along -z = OpenCV +z.
    """
    return camera.center.copy(), np.concatenate([camera.R[0], -camera.R[1]])


def scaled_intrinsics(camera: Camera, width: int, height: int) -> np.ndarray:
    """K of the camera's image resampled to width x height pixels (continuous-image convention).

    -> (3, 3) with the first row scaled by width / camera.width and the second by height / camera.height.
    """
    S = np.diag([width / camera.width, height / camera.height, 1.0])
    return S @ camera.K


def follow_targets(pose: np.ndarray, fps: float, height: float, *, sigma_s: float = FOLLOW_SIGMA_S) -> np.ndarray:
    """Smoothed look-at points for the elevated view over a sequence.

    pose: (T, 75) poses; fps: frames per second; height: body height (m).
    -> (T, 3): the pelvis' x, y smoothed with a Gaussian of sigma `sigma_s` seconds, z =
    TARGET_HEIGHT_PER_HEIGHT * height. The ends are padded by odd reflection (a steady walk continues in
    a straight line), so the view does not lag behind the person at the start and the end.
    """
    pose = np.asarray(pose, dtype=float)
    if pose.ndim != 2 or pose.shape[1] != POSE_DIM:
        raise SceneViewError(f"pose: expected shape (T, {POSE_DIM}), got {pose.shape}")
    xy = gaussian_smooth(pose[:, :2], float(sigma_s) * float(fps), ends="odd")
    return np.column_stack([xy, np.full(len(xy), TARGET_HEIGHT_PER_HEIGHT * float(height))])


def _fmt(values: object) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(np.asarray(values, dtype=float)))


def _picture_model_xml(scene: Scene, body: Body, camera: Camera, offsize: tuple[int, int]) -> str:
    """The scene + humanoid document restyled for pictures, with the estimation camera as a fixed camera."""
    root = ET.fromstring(assemble_model_xml(scene, build_humanoid_xml(body)))
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth=str(offsize[0]), offheight=str(offsize[1]), fovy=_fmt(ELEVATED_FOVY_DEG))
    ET.SubElement(visual, "quality", shadowsize="1024", offsamples="0")  # software GL (llvmpipe) is slow
    ET.SubElement(visual, "headlight", ambient="0.25 0.25 0.25", diffuse="0.3 0.3 0.3", specular="0.05 0.05 0.05")
    ET.SubElement(visual, "map", znear="0.005", zfar="60")
    asset = root.find("asset")
    if asset is None:
        asset = ET.Element("asset")
        root.insert(list(root).index(root.find("worldbody")), asset)
    ET.SubElement(asset, "texture", name="ep_sky", type="skybox", builtin="gradient", rgb1="0.62 0.68 0.74",
                  rgb2="0.22 0.24 0.27", width="256", height="256")
    ET.SubElement(asset, "texture", name="ep_checker", type="2d", builtin="checker", rgb1="0.8 0.8 0.78",
                  rgb2="0.6 0.6 0.58", width="256", height="256", mark="edge", markrgb="0.5 0.5 0.5")
    ET.SubElement(asset, "material", name="ep_floor", texture="ep_checker", texrepeat="1 1", texuniform="true",
                  reflectance="0", specular="0.1")
    world = root.find("worldbody")
    assert world is not None  # assemble_model_xml always writes one
    for geom in world.findall("geom"):
        if geom.get("name") == "floor":
            geom.set("material", "ep_floor")
            geom.attrib.pop("rgba", None)
            geom.set("size", "0 0 0.05")
    for light in world.findall("light"):  # the scene's overhead light fills; the key light casts the shadows
        light.set("diffuse", "0.3 0.3 0.3")
        light.set("specular", "0.05 0.05 0.05")
        light.set("castshadow", "false")
    ET.SubElement(world, "light", name=_KEY_LIGHT, pos=_fmt(KEY_LIGHT_OFFSET), dir=_fmt(-np.asarray(KEY_LIGHT_OFFSET)),
                  directional="false", castshadow="true", cutoff="40", exponent="1", diffuse="0.5 0.5 0.5",
                  specular="0.1 0.1 0.1", attenuation="1 0 0")
    pos, xyaxes = mujoco_camera_frame(camera)
    world.append(ET.Element("camera", name=_CAMERA_NAME, pos=_fmt(pos), xyaxes=_fmt(xyaxes), fovy="45"))
    return ET.tostring(root, encoding="unicode")


def _make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # no GL backend: mujoco imported before embodied_pose, no EGL/OSMesa, ...
        raise SceneViewError(
            f"offscreen rendering with MuJoCo is unavailable ({exc}); on Linux without a display set "
            "MUJOCO_GL=egl (or osmesa) before anything imports mujoco (importing embodied_pose first does it)"
        ) from None


# --------------------------------------------------------------------------------------------
# the renderer
# --------------------------------------------------------------------------------------------


class SceneRenderer:
    """Offscreen MuJoCo pictures of the humanoid of `body` in `scene`, from `camera` and from above.

    scene, body, camera: the estimation's scene, body shape and camera.
    view_size: (width, height) of each view in pixels; None: the camera's aspect ratio at height 480.
    Use as a context manager (or call `close`) to free the OpenGL contexts.

    Attributes: model, data (the MuJoCo model and state; never stepped), indices (`HumanoidIndices`),
    view_size, camera_geometry ("direct": the frustum matches K exactly; "remap": rendered through a
    square-pixel proxy and resampled for fx != fy, skew or distortion), elevated_azimuth_deg.
    """

    def __init__(
        self, scene: Scene, body: Body, camera: Camera, view_size: tuple[int, int] | None = None
    ) -> None:
        if view_size is None:
            view_size = (max(2, int(round(480 * camera.width / camera.height))), 480)
        try:
            w, h = (int(v) for v in view_size)
        except (TypeError, ValueError):
            raise SceneViewError(f"view_size: expected (width, height) in pixels, got {view_size!r}") from None
        if w < 16 or h < 16 or w > MAX_PROXY_SIDE or h > MAX_PROXY_SIDE:
            raise SceneViewError(f"view_size: each side must be in [16, {MAX_PROXY_SIDE}] pixels, got {w}x{h}")
        self.scene, self.body, self.camera = scene, body, camera
        self.view_size = (w, h)
        self._K = scaled_intrinsics(camera, w, h)
        fx, skew, fy = self._K[0, 0], self._K[0, 1], self._K[1, 1]
        direct = camera.dist is None and abs(skew) <= _DIRECT_TOL * fx and abs(fx - fy) <= _DIRECT_TOL * fy
        self.camera_geometry = "direct" if direct else "remap"
        self._map: tuple[np.ndarray, np.ndarray] | None = None
        self._proxy_window = np.array([0.0, 0.0, 0.0])  # xmin, ymin (normalised) and proxy focal (pixels)
        proxy_size = (w, h)
        if not direct:
            proxy_size = self._build_remap()

        offsize = (max(w, proxy_size[0]), max(h, proxy_size[1]))
        self.model = mujoco.MjModel.from_xml_string(_picture_model_xml(scene, body, camera, offsize))
        self.data = mujoco.MjData(self.model)
        self.indices = humanoid_indices(self.model)
        self._camera_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, _CAMERA_NAME)
        self._light_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_LIGHT, _KEY_LIGHT)
        self._human_geom = np.isin(self.model.geom_bodyid, self.indices.body_ids)
        env = ~self._human_geom & (self.model.geom_bodyid == 0)
        floor = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        if floor >= 0:
            env[floor] = False
        self.model.geom_rgba[env] = FURNITURE_RGBA
        self._failed_color: bool | None = None
        self._set_humanoid_color(False)

        self._proxy_size = proxy_size
        self._renderers: list[mujoco.Renderer] = []
        try:
            self._view1 = _make_renderer(self.model, *proxy_size)
            self._renderers.append(self._view1)
            self._view2 = _make_renderer(self.model, w, h)
            self._renderers.append(self._view2)
        except BaseException:
            self.close()  # no OpenGL context left behind when the second one fails
            raise
        self._free = mujoco.MjvCamera()
        self._free.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._free.distance = DISTANCE_PER_HEIGHT * body.height
        self._free.elevation = -ELEVATION_DEG
        heading = camera.forward[:2]
        if np.linalg.norm(heading) < 1e-6:  # looking straight down: use the image's up direction
            heading = -camera.R[1, :2]
        base = math.degrees(math.atan2(heading[1], heading[0])) if np.linalg.norm(heading) > 1e-9 else 0.0
        self.elevated_azimuth_deg = base + AZIMUTH_OFFSET_DEG
        self._free.azimuth = self.elevated_azimuth_deg
        # the first offscreen render of a context comes out with other shadows than every later one: do it now
        try:
            self.render(np.concatenate([body.offsets[0], np.zeros(POSE_DIM - 3)]))
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Free the OpenGL contexts (idempotent)."""
        while self._renderers:
            self._renderers.pop().close()

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # ------------------------------------------------------------------ camera geometry
    def _build_remap(self) -> tuple[int, int]:
        """Proxy pinhole covering the camera's view and the remap tables from it. -> proxy (width, height)"""
        w, h = self.view_size
        cam = self.camera
        cols = (np.arange(w) + 0.5) * (cam.width / w)
        rows = (np.arange(h) + 0.5) * (cam.height / h)
        grid = np.stack(np.meshgrid(cols, rows), axis=-1)  # (h, w, 2) camera pixels of the view's pixel centres
        norm = cam.normalized_coordinates(grid)  # (h, w, 2), NaN where the distortion has no inverse
        ok = np.isfinite(norm).all(axis=-1)
        if not ok.any():
            raise SceneViewError("camera: no pixel of its image can be back-projected through its distortion model")
        f = float(max(self._K[0, 0], self._K[1, 1]))  # the proxy is at least as fine as the view
        lo = norm[ok].min(axis=0)
        hi = norm[ok].max(axis=0)
        span = hi - lo
        f = min(f, (MAX_PROXY_SIDE - 4) / max(float(span.max()), 1e-9))
        lo = lo - 1.5 / f  # a pixel and a half of margin for bilinear sampling
        pw, ph = (int(math.ceil(s * f)) + 3 for s in span)
        self._proxy_window = np.array([lo[0], lo[1], f])
        mapx = np.where(ok, (norm[..., 0] - lo[0]) * f - 0.5, -10.0).astype(np.float32)
        mapy = np.where(ok, (norm[..., 1] - lo[1]) * f - 0.5, -10.0).astype(np.float32)
        self._map = (mapx, mapy)
        return pw, ph

    def _set_frustum(self, renderer: mujoco.Renderer) -> None:
        """Replace the OpenGL frustum of the last scene update by the camera's (or its proxy's)."""
        gl = renderer.scene.camera
        n = float(gl[0].frustum_near)
        if self._map is None:
            w, h = self.view_size
            fx, fy, cx, cy = self._K[0, 0], self._K[1, 1], self._K[0, 2], self._K[1, 2]
            top, bottom, center = n * cy / fy, -n * (h - cy) / fy, n * (0.5 * w - cx) / fx
        else:
            pw, ph = self._proxy_size
            xmin, ymin, f = self._proxy_window
            top, bottom, center = -n * ymin, -n * (ymin + ph / f), n * (xmin + 0.5 * pw / f)
        for k in range(2):  # both eyes (mono rendering uses the left one; keep them equal)
            gl[k].frustum_top = top
            gl[k].frustum_bottom = bottom
            gl[k].frustum_center = center

    # ------------------------------------------------------------------ state
    def _set_humanoid_color(self, failed: bool) -> None:
        if self._failed_color == failed:
            return
        self.model.geom_rgba[self._human_geom] = FAILED_RGBA if failed else HUMANOID_RGBA
        self._failed_color = failed

    def set_state(self, state: np.ndarray) -> None:
        """Pose the humanoid. state: (75,) pose vector or (nq,) MuJoCo qpos of this model."""
        arr = np.asarray(state, dtype=float)
        nq = self.model.nq
        if arr.shape == (POSE_DIM,):
            try:
                qpos = pose_to_qpos(check_pose(arr), self.indices)
            except PoseError as exc:
                raise SceneViewError(f"pose: {exc}") from None
        elif arr.shape == (nq,):
            if not np.all(np.isfinite(arr)):
                raise SceneViewError(f"qpos: non-finite value at index {int(np.flatnonzero(~np.isfinite(arr))[0])}")
            qpos = arr
        else:
            raise SceneViewError(f"state: expected a ({POSE_DIM},) pose or a ({nq},) qpos, got shape {arr.shape}")
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        self.place_light(self.default_target())

    def pelvis(self) -> np.ndarray:
        """World position of the posed pelvis. -> (3,)"""
        return np.array(self.data.xpos[self.indices.body_ids[0]])

    def default_target(self) -> np.ndarray:
        """The elevated view's look-at point without smoothing: above the pelvis. -> (3,)"""
        p = self.pelvis()
        return np.array([p[0], p[1], TARGET_HEIGHT_PER_HEIGHT * self.body.height])

    def place_light(self, target: np.ndarray) -> None:
        """Move the shadow-casting key light to `KEY_LIGHT_OFFSET` from target (3,) (it keeps pointing at it)."""
        self.model.light_pos[self._light_id] = np.asarray(target, dtype=float) + np.asarray(KEY_LIGHT_OFFSET)
        mujoco.mj_camlight(self.model, self.data)

    # ------------------------------------------------------------------ views
    def _camera_render(self, segmentation: bool) -> np.ndarray:
        r = self._view1
        r.update_scene(self.data, camera=self._camera_id)
        self._set_frustum(r)
        if segmentation:
            r.enable_segmentation_rendering()
            try:
                seg = r.render()
            finally:
                r.disable_segmentation_rendering()
            human = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & (seg[..., 0] >= 0)
            human &= self._human_geom[np.clip(seg[..., 0], 0, None)]
            return human
        return r.render()

    def camera_view(self) -> np.ndarray:
        """The current state seen by the estimation camera. -> (h, w, 3) uint8 RGB"""
        img = self._camera_render(segmentation=False)
        if self._map is not None:
            img = cv2.remap(img, *self._map, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                            borderValue=OUTSIDE_RGB)
        return img

    def humanoid_mask(self, state: np.ndarray | None = None) -> np.ndarray:
        """Pixels of the camera view that show the humanoid (segmentation render; occlusion by furniture
        included). state: (75,) pose or (nq,) qpos, or None for the current state. -> (h, w) bool"""
        if state is not None:
            self.set_state(state)
        mask = self._camera_render(segmentation=True)
        if self._map is not None:
            mask = cv2.remap(mask.astype(np.uint8), *self._map, interpolation=cv2.INTER_NEAREST,
                             borderMode=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)
        return mask

    def elevated_view(self, target: np.ndarray | None = None) -> np.ndarray:
        """The current state seen from above. target: (3,) look-at point, or None: above the pelvis.
        -> (h, w, 3) uint8 RGB"""
        t = self._check_target(target)
        self._free.lookat[:] = t
        self._view2.update_scene(self.data, camera=self._free)
        return self._view2.render()

    def _check_target(self, target: np.ndarray | None) -> np.ndarray:
        if target is None:
            return self.default_target()
        t = np.asarray(target, dtype=float)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise SceneViewError(f"target: expected a finite (3,) point, got {t!r}")
        return t

    def render(
        self,
        state: np.ndarray,
        *,
        failed: bool = False,
        target: np.ndarray | None = None,
        label: str | None = None,
    ) -> np.ndarray:
        """Both views side by side, each labelled.

        state: (75,) pose or (nq,) qpos; failed: draw the humanoid red and say "BALANCE LOST";
        target: (3,) look-at point of the elevated view (None: above the pelvis); label: extra text
        (e.g. the frame number) at the bottom-left. -> (h, 2 w, 3) uint8 RGB
        """
        self.set_state(state)
        target = self._check_target(target)
        self.place_light(target)
        self._set_humanoid_color(bool(failed))
        left = self.camera_view()
        right = self.elevated_view(target)
        out = np.concatenate([left, right], axis=1)
        w, h = self.view_size
        scale = max(0.35, h / 900.0)
        step = int(round(30 * scale)) + 4
        draw_text(out, "camera view", (8, step), scale, TEXT_COLOR)
        draw_text(out, "elevated view", (w + 8, step), scale, TEXT_COLOR)
        if failed:
            draw_text(out, "BALANCE LOST", (8, 2 * step + 4), 1.3 * scale, FAILED_COLOR)
        if label:
            draw_text(out, label, (8, h - step // 2), scale, TEXT_COLOR)
        return out


# --------------------------------------------------------------------------------------------
# the video
# --------------------------------------------------------------------------------------------


def render_scene_video(
    path: str | Path,
    result: SequenceResult,
    scene: Scene,
    camera: Camera,
    *,
    view_height: int = 480,
    progress: bool = True,
) -> Path:
    """Write ``scene.mp4``: every frame of the result rendered from the camera and from above.

    path: the .mp4 to write; result: the estimate (qpos (T, nq) when simulated, else (T, 0) and the
    pose (T, 75) is used; failed (T,); body; fps_input); scene, camera: those of the estimate;
    view_height: height of each view (the width follows the camera's aspect ratio, even);
    progress: show a progress bar. -> the path written (frames of view_height x 2 width).
    """
    from tqdm import tqdm

    from embodied_pose.video.writer import Mp4Writer

    path = Path(path)
    pose = np.asarray(result.pose, dtype=float)
    if pose.ndim != 2 or pose.shape[1] != POSE_DIM or len(pose) == 0:
        raise SceneViewError(f"{path}: result.pose: expected shape (T, {POSE_DIM}) with T > 0, got {pose.shape}")
    bad = ~np.isfinite(pose).all(axis=1)
    if bad.any():
        raise SceneViewError(f"{path}: result.pose: frame {int(np.flatnonzero(bad)[0])} has non-finite values")
    failed = np.asarray(result.failed, dtype=bool)
    if failed.shape != (len(pose),):
        raise SceneViewError(f"{path}: result.failed: expected shape ({len(pose)},), got {failed.shape}")
    h = int(view_height)
    if h < 16:
        raise SceneViewError(f"{path}: view_height must be at least 16 pixels, got {view_height!r}")
    w = max(2, 2 * int(round(0.5 * h * camera.width / camera.height)))
    fps = float(result.fps_input)
    targets = follow_targets(pose, fps, result.body.height)
    with SceneRenderer(scene, result.body, camera, (w, h)) as renderer:
        qpos = np.asarray(result.qpos, dtype=float)
        use_qpos = qpos.shape == (len(pose), renderer.model.nq) and bool(np.isfinite(qpos).all())
        states = qpos if use_qpos else pose
        with Mp4Writer(path, fps=fps) as writer, tqdm(
            total=len(pose), desc=path.name, unit="frame", disable=not progress
        ) as bar:
            for t in range(len(pose)):
                writer.write(renderer.render(states[t], failed=bool(failed[t]), target=targets[t],
                                             label=f"frame {t}"))
                bar.update(1)
    return path
