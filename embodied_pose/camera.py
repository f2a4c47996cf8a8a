"""Pinhole camera with OpenCV distortion: projection, analytic Jacobian, rays, and file formats.

Conventions (docs/DESIGN.md):

* World: right-handed, z up, metres.
* ``x_cam = R @ x_world + t`` (R world->camera), camera x right, y down, z forward (OpenCV).
* Normalised coordinates ``(x, y) = (x_cam / z, y_cam / z)`` are distorted with the OpenCV model
  ``(k1, k2, p1, p2, k3)``::

      r2 = x^2 + y^2,  radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
      xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
      yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y

  and mapped to pixels by K: ``u = fx xd + s yd + cx``, ``v = fy yd + cy`` (s = K[0, 1], skew).
* Image origin top-left, u right, v down. The image is the continuous rectangle
  ``[0, width] x [0, height]``; a centred principal point is ``(width / 2, height / 2)`` (the
  choice Pose2Sim / Sports2D make, and the one :meth:`Camera.from_fov` uses).
* Points at depth ``z <= 0`` (on or behind the camera plane) have no image: every projection
  function returns NaN pixels (and NaN Jacobians) for them, never mirrored pixels.
* The distortion polynomial folds back beyond some radius (barrel distortion, k1 < 0: the
  distorted radius ``r radial(r^2)`` peaks and then shrinks), which would put points far
  outside the view back inside the image. :attr:`Camera.max_distortion_radius` is the largest
  normalised radius ``r = |(x, y)|`` up to which the model is monotonic along every ray through
  the principal point: there ``d/dr [r radial(r^2)] - 6 |(p1, p2)| r > 0`` (the tangential terms
  change the radial derivative by ``6 r (p1 sin(theta) + p2 cos(theta))``, bounded by that
  conservatively). Points at ``r >= max_distortion_radius`` get NaN pixels and Jacobians like
  points behind the camera, and back-projection never returns a ray beyond it.

File formats (:func:`load_camera`, :func:`load_cameras`, :func:`save_camera`, :func:`save_cameras`):

* JSON (this project's own): ``{"K": 3x3, "R": 3x3, "t": [3], "width": W, "height": H,
  "dist": [k1, k2, p1, p2, k3]}`` (``dist`` optional), or a mapping ``name -> such object``.
* Pose2Sim / Sports2D / Anipose TOML (``Calib_*.toml``): one table per camera with ``name``,
  ``size = [W, H]``, ``matrix`` (K), ``distortions`` (k1, k2, p1, p2[, k3]), ``rotation``
  (Rodrigues vector, world->camera), ``translation`` (metres), ``fisheye``; a ``[metadata]``
  table is skipped. The frame is whatever world the calibration was made in. The Sports2D demo
  file (``Calib_demo.toml``) is *estimated* by Sports2D, not calibrated: its world is z-up with
  the floor at z = 0 at the person's depth and the origin on the floor where Sports2D put the
  start of the first person's gait (here the left image edge, v ~ 927 px); the camera sits
  10 m away (centre ~ (10, 3.51, 1.71) m) looking along -x (tilted 0.08 deg), so image right
  is world +y and the person walks in the world x = 0 plane, along y. (Sports2D's own .trc
  output uses another, y-up frame; this describes the calibration file only.)
* OpenCV YAML as written by ``cv::FileStorage`` (``%YAML:1.0`` and ``!!opencv-matrix``): keys
  ``camera_matrix``/``K``, ``distortion_coefficients``/``dist``/``D``, ``R`` (3x3, or 3 values
  read as Rodrigues) or ``rvec``, ``T``/``tvec``/``t``, ``image_width``/``image_height`` (or
  ``width``/``height``). One camera per file.
* VoxelPose multi-camera JSON (TUM Campus / Shelf, ``*_calibration_voxelpose.json``), read only:
  ``{"0": {"R": 3x3, "T": 3x1, "fx", "fy", "cx", "cy", "k": 3x1, "p": 2x1}, ...}``. There
  ``x_cam = R @ (x_world - T)``: T is the camera *centre* in the world, in **millimetres**; the
  world is z-up with the floor at z = 0. On loading, ``t = -R @ T / 1000`` (metres) and
  ``dist = (k1, k2, p1, p2, k3) = (k[0], k[1], p[0], p[1], k[2])`` (their tangential terms are
  OpenCV's p1, p2 in that order). The files carry no image size: pass ``image_size`` (Campus
  images are 360x288, Shelf 1032x776).

Every problem with camera parameters raises :class:`CameraError` (a ``ValueError``) naming the
field, and the file (and section) when it came from a file.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from embodied_pose.atomic_io import write_text_atomic
from embodied_pose.body.rotations import axis_angle_to_matrix, matrix_to_axis_angle

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

ROTATION_TOL = 1e-4
"""Largest accepted ``max |R R^T - I|`` and ``|det R - 1|``."""

_UNDISTORT_MAX_ITER = 30
_UNDISTORT_STEP_TOL = 1e-15
_UNDISTORT_RESIDUAL_TOL = 1e-9  # normalised units; about 1e-6 px at f = 1000 px
_ROOT_IMAG_TOL = 1e-6  # relative imaginary part below which a polynomial root counts as real
_DEFAULT_TOML_NAME = "cam_01"
_VOXELPOSE_KEYS = frozenset({"R", "T", "fx", "fy", "cx", "cy"})
_JSON_KEYS = frozenset({"K", "R", "t", "width", "height", "dist"})


class CameraError(ValueError):
    """Invalid camera parameters or an unreadable camera file; the message names the field/file."""


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _as_float_array(value: Any, field: str, shape: tuple[int, ...]) -> FloatArray:
    """Float64 copy of ``value`` with exactly ``shape`` and finite entries, else CameraError."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CameraError(f"{field}: cannot be read as an array of numbers ({exc})") from None
    if arr.shape != shape:
        raise CameraError(f"{field}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise CameraError(f"{field}: contains non-finite values (NaN or inf): {arr.tolist()}")
    return arr


def _as_size(value: Any, field: str) -> int:
    """A positive integer pixel count, else CameraError."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise CameraError(f"{field}: expected a positive integer number of pixels, got {value!r}")
    if value <= 0:
        raise CameraError(f"{field}: must be a positive number of pixels, got {value}")
    return int(value)


def _as_points(values: ArrayLike, dim: int, what: str) -> FloatArray:
    """``values`` as float64 with a last axis of length ``dim``. (..., dim) -> (..., dim)"""
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != dim:
        raise CameraError(f"{what}: expected shape (..., {dim}), got {arr.shape}")
    return arr


def _monotonic_radius(dist: FloatArray) -> float:
    """Largest normalised radius up to which the distortion ``dist`` is monotonic along rays.

    dist: (5,) OpenCV ``(k1, k2, p1, p2, k3)``. Returns the smallest positive root of
    ``h(r) = 1 + 3 k1 r^2 + 5 k2 r^4 + 7 k3 r^6 - 6 |(p1, p2)| r`` (a lower bound on the
    derivative of the distorted point's component along the ray direction), or ``inf`` when
    h stays positive for all r > 0. Near-real complex roots (a double root touching zero, split
    by rounding) count as roots, which errs on the safe side.
    """
    k1, k2, p1, p2, k3 = (float(v) for v in dist)
    coeffs = [7.0 * k3, 0.0, 5.0 * k2, 0.0, 3.0 * k1, -6.0 * math.hypot(p1, p2), 1.0]
    roots = np.roots(coeffs)  # leading zeros are stripped; constant-only -> no roots
    real = roots.real[(roots.real > 0) & (np.abs(roots.imag) <= _ROOT_IMAG_TOL * np.abs(roots))]
    return float(real.min()) if real.size else math.inf


def _frozen(arr: FloatArray) -> FloatArray:
    arr.setflags(write=False)
    return arr


def _hash_key(arr: FloatArray | None) -> bytes | None:
    return None if arr is None else (arr + 0.0).tobytes()  # + 0.0 folds -0.0 into 0.0


# --------------------------------------------------------------------------------------------
# the camera
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated pinhole camera with optional OpenCV distortion.

    Fields (stored as read-only float64 copies):
        K: (3, 3) intrinsics ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in pixels, fx, fy > 0.
        R: (3, 3) world->camera rotation (orthonormal, det +1, tolerance ``ROTATION_TOL``).
        t: (3,) world->camera translation in metres: ``x_cam = R @ x_world + t``.
        width, height: image size in pixels (positive integers).
        dist: (5,) OpenCV ``(k1, k2, p1, p2, k3)`` or None. An all-zero ``dist`` is stored as None.

    Two cameras compare equal when all fields are exactly equal.
    """

    K: FloatArray
    R: FloatArray
    t: FloatArray
    width: int
    height: int
    dist: FloatArray | None = None

    def __post_init__(self) -> None:
        K = _as_float_array(self.K, "K", (3, 3))
        if K[0, 0] <= 0:
            raise CameraError(f"K: focal length fx = K[0, 0] must be positive, got {float(K[0, 0])}")
        if K[1, 1] <= 0:
            raise CameraError(f"K: focal length fy = K[1, 1] must be positive, got {float(K[1, 1])}")
        if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
            raise CameraError(
                f"K: expected [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got {K.tolist()}"
            )
        R = _as_float_array(self.R, "R", (3, 3))
        with np.errstate(over="ignore", invalid="ignore"):  # 1e308 entries: an error below, not a warning
            ortho_dev = float(np.abs(R @ R.T - np.eye(3)).max())
        if ortho_dev > ROTATION_TOL:
            raise CameraError(
                f"R: not orthonormal, max |R R^T - I| = {ortho_dev:.3g} > {ROTATION_TOL:g}"
            )
        det = float(np.linalg.det(R))
        if abs(det - 1.0) > ROTATION_TOL:
            raise CameraError(
                f"R: determinant must be +1 (a rotation, not a reflection), got det = {det:.6f} "
                f"(|det - 1| = {abs(det - 1.0):.3g} > {ROTATION_TOL:g})"
            )
        t = _as_float_array(self.t, "t", (3,))
        width = _as_size(self.width, "width")
        height = _as_size(self.height, "height")
        dist = None
        if self.dist is not None:
            dist = _as_float_array(self.dist, "dist", (5,))
            if not np.any(dist):
                dist = None
        object.__setattr__(self, "K", _frozen(K))
        object.__setattr__(self, "R", _frozen(R))
        object.__setattr__(self, "t", _frozen(t))
        object.__setattr__(self, "width", width)
        object.__setattr__(self, "height", height)
        object.__setattr__(self, "dist", None if dist is None else _frozen(dist))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Camera):
            return NotImplemented
        same_dist = (self.dist is None and other.dist is None) or (
            self.dist is not None and other.dist is not None and np.array_equal(self.dist, other.dist)
        )
        return (
            self.width == other.width
            and self.height == other.height
            and np.array_equal(self.K, other.K)
            and np.array_equal(self.R, other.R)
            and np.array_equal(self.t, other.t)
            and same_dist
        )

    def __hash__(self) -> int:
        return hash(
            (_hash_key(self.K), _hash_key(self.R), _hash_key(self.t), self.width, self.height,
             _hash_key(self.dist))
        )

    # ---- constructors ---------------------------------------------------------------------

    @classmethod
    def from_fov(
        cls,
        fov_deg: float,
        width: int,
        height: int,
        R: ArrayLike | None = None,
        t: ArrayLike | None = None,
        dist: ArrayLike | None = None,
    ) -> Camera:
        """Camera with square pixels, a centred principal point and horizontal field of view.

        fov_deg: horizontal field of view in degrees, in (0, 180).
        width, height: image size in pixels.
        R: (3, 3) world->camera rotation (default identity). t: (3,) (default zeros).
        dist: (5,) OpenCV distortion or None.
        Returns a camera with ``fx = fy = (width / 2) / tan(fov / 2)``, ``c = (width/2, height/2)``.
        """
        w = _as_size(width, "width")
        h = _as_size(height, "height")
        fov = float(fov_deg)
        if not (0.0 < fov < 180.0):
            raise CameraError(f"fov_deg: must be in (0, 180) degrees, got {fov_deg!r}")
        f = 0.5 * w / math.tan(math.radians(fov) / 2.0)
        K = np.array([[f, 0.0, 0.5 * w], [0.0, f, 0.5 * h], [0.0, 0.0, 1.0]])
        return cls(
            K=K,
            R=np.eye(3) if R is None else R,
            t=np.zeros(3) if t is None else t,
            width=w,
            height=h,
            dist=dist,
        )

    @classmethod
    def look_at(
        cls,
        eye: ArrayLike,
        target: ArrayLike,
        fov_deg: float,
        width: int,
        height: int,
        up: ArrayLike = (0.0, 0.0, 1.0),
        dist: ArrayLike | None = None,
    ) -> Camera:
        """Camera at ``eye`` whose optical axis passes through ``target``, with ``up`` up in the image.

        eye, target, up: (3,) world points / direction. fov_deg: horizontal field of view (deg).
        width, height: image size in pixels. dist: (5,) or None.
        The target lands on the principal point ``(width / 2, height / 2)``; world ``up`` points
        towards smaller v (image y down) and the image x axis is ``forward x up`` (no roll).
        Raises CameraError when eye == target or the view direction is parallel to ``up``.
        """
        eye_v = _as_float_array(eye, "eye", (3,))
        target_v = _as_float_array(target, "target", (3,))
        up_v = _as_float_array(up, "up", (3,))
        view = target_v - eye_v
        dist_to_target = float(np.linalg.norm(view))
        if dist_to_target < 1e-9:
            raise CameraError(
                f"look_at: eye and target coincide ({eye_v.tolist()}), the view direction is undefined"
            )
        up_norm = float(np.linalg.norm(up_v))
        if up_norm < 1e-12:
            raise CameraError("look_at: up must be a non-zero vector")
        forward = view / dist_to_target
        right = np.cross(forward, up_v / up_norm)
        right_norm = float(np.linalg.norm(right))
        if right_norm < 1e-6:
            raise CameraError(
                f"look_at: view direction {forward.tolist()} is parallel to up {up_v.tolist()}; "
                "pass another up vector"
            )
        right /= right_norm
        down = np.cross(forward, right)
        R = np.stack([right, down, forward])
        return cls.from_fov(fov_deg, width, height, R=R, t=-R @ eye_v, dist=dist)

    # ---- geometry -------------------------------------------------------------------------

    @property
    def center(self) -> FloatArray:
        """Camera centre in world coordinates, ``-R^T t``. Shape (3,)."""
        return -self.R.T @ self.t

    @property
    def forward(self) -> FloatArray:
        """Optical axis (camera +z) in world coordinates, unit vector. Shape (3,)."""
        return self.R[2].copy()

    @property
    def fov_x(self) -> float:
        """Horizontal field of view in radians (pinhole, distortion ignored)."""
        fx, cx = self.K[0, 0], self.K[0, 2]
        return float(math.atan(cx / fx) + math.atan((self.width - cx) / fx))

    @property
    def fov_y(self) -> float:
        """Vertical field of view in radians (pinhole, distortion ignored)."""
        fy, cy = self.K[1, 1], self.K[1, 2]
        return float(math.atan(cy / fy) + math.atan((self.height - cy) / fy))

    def to_camera(self, points: ArrayLike) -> FloatArray:
        """World points to camera coordinates, ``R @ x + t``. points: (..., 3) -> (..., 3)"""
        X = _as_points(points, 3, "points")
        return X @ self.R.T + self.t

    def in_front(self, points: ArrayLike) -> BoolArray:
        """Mask of world points strictly in front of the camera (depth > 0). (..., 3) -> (...)"""
        return self.to_camera(points)[..., 2] > 0

    def in_image(self, pixels: ArrayLike, margin: float = 0.0) -> BoolArray:
        """Mask of pixels inside the image, ``margin <= u < width - margin`` (same for v).

        pixels: (..., 2) -> (...) bool. A positive margin demands that many pixels of border;
        a negative one accepts pixels just outside. NaN pixels are outside.
        """
        return pixels_in_image(pixels, self.width, self.height, margin)

    # ---- distortion -----------------------------------------------------------------------

    @cached_property
    def max_distortion_radius(self) -> float:
        """Normalised radius ``|(x_cam, y_cam)| / z`` beyond which points get no image (NaN pixels).

        ``inf`` without distortion. Up to it the distortion is monotonic along every ray through
        the principal point (see the module docstring); beyond it the polynomial may fold points
        from outside the view back into the image, so they are treated like points behind the
        camera. Computed once per camera.
        """
        return math.inf if self.dist is None else _monotonic_radius(self.dist)

    def _in_model(self, x: FloatArray, y: FloatArray) -> BoolArray:
        """Mask of normalised points inside the monotonic region. (...), (...) -> (...) bool"""
        r_max = self.max_distortion_radius
        if math.isinf(r_max):
            return ~(np.isnan(x) | np.isnan(y))
        return x * x + y * y < r_max * r_max

    def _distort(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Apply the distortion to normalised coordinates. (...), (...) -> (...), (...)"""
        assert self.dist is not None
        k1, k2, p1, p2, k3 = self.dist
        xy = x * y
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * xy
        return xd, yd

    def _distort_jacobian(
        self, x: FloatArray, y: FloatArray
    ) -> tuple[FloatArray, FloatArray, tuple[FloatArray, FloatArray, FloatArray, FloatArray]]:
        """Distorted coordinates and the 2x2 Jacobian entries (dxd/dx, dxd/dy, dyd/dx, dyd/dy).

        x, y: (...) -> xd, yd: (...), and four (...) arrays.
        """
        assert self.dist is not None
        k1, k2, p1, p2, k3 = self.dist
        xy = x * y
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
        xd = x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * xy
        cross = 2.0 * xy * dradial + 2.0 * p1 * x + 2.0 * p2 * y
        dxx = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x
        dyy = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x
        return xd, yd, (dxx, cross, cross, dyy)

    # ---- projection -----------------------------------------------------------------------

    def project(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Project world points to pixels, with distortion when ``dist`` is set.

        points: (..., 3) world points in metres.
        Returns pixels (..., 2) and depth (...) (camera-frame z, metres). Points with
        depth <= 0 (behind the camera, or on its plane) and points beyond
        :attr:`max_distortion_radius` get NaN pixels; their depth is returned as is, so
        ``depth > 0`` tells points behind the camera apart from the others.
        """
        Xc = self.to_camera(points)
        z = Xc[..., 2]
        valid = z > 0
        inv_z = 1.0 / np.where(valid, z, 1.0)  # the same arithmetic as project_jacobian
        x = Xc[..., 0] * inv_z
        y = Xc[..., 1] * inv_z
        if self.dist is not None:
            valid &= self._in_model(x, y)
            x, y = self._distort(x, y)
        K = self.K
        fx, s, fy = K[0, 0], K[0, 1], K[1, 1]
        pixels = np.stack([fx * x + s * y + K[0, 2], fy * y + K[1, 2]], axis=-1)
        pixels[~valid] = np.nan
        return pixels, z.copy()

    def project_jacobian(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Project world points and return the analytic Jacobian d pixel / d world point.

        points: (..., 3) world points in metres.
        Returns pixels (..., 2) (as :meth:`project`) and J (..., 2, 3) in pixels per metre,
        distortion included. Points with depth <= 0 or beyond :attr:`max_distortion_radius`
        get NaN pixels and NaN Jacobians.
        """
        Xc = self.to_camera(points)
        z = Xc[..., 2]
        valid = z > 0
        inv_z = 1.0 / np.where(valid, z, 1.0)
        x = Xc[..., 0] * inv_z
        y = Xc[..., 1] * inv_z
        K = self.K
        fx, s, fy = K[0, 0], K[0, 1], K[1, 1]
        if self.dist is not None:
            valid &= self._in_model(x, y)
            xd, yd, (a, b, c, d) = self._distort_jacobian(x, y)
            # M = [[fx, s], [0, fy]] @ [[a, b], [c, d]]
            m11, m12, m21, m22 = fx * a + s * c, fx * b + s * d, fy * c, fy * d
        else:
            xd, yd = x, y
            zero = np.zeros_like(x)
            m11, m12, m21, m22 = fx + zero, s + zero, zero, fy + zero
        pixels = np.stack([fx * xd + s * yd + K[0, 2], fy * yd + K[1, 2]], axis=-1)
        # d(x, y)/d x_cam = [[1/z, 0, -x/z], [0, 1/z, -y/z]]; J_cam = M @ that; J = J_cam @ R.
        J_cam = np.empty(x.shape + (2, 3))
        J_cam[..., 0, 0] = m11 * inv_z
        J_cam[..., 0, 1] = m12 * inv_z
        J_cam[..., 0, 2] = -(m11 * x + m12 * y) * inv_z
        J_cam[..., 1, 0] = m21 * inv_z
        J_cam[..., 1, 1] = m22 * inv_z
        J_cam[..., 1, 2] = -(m21 * x + m22 * y) * inv_z
        J = J_cam @ self.R
        pixels[~valid] = np.nan
        J[~valid] = np.nan
        return pixels, J

    # ---- back-projection ------------------------------------------------------------------

    def _undistorted_normalized(self, pixels: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Pixels to undistorted normalised coordinates (x_cam / z, y_cam / z).

        pixels: (..., 2) -> x, y: (...). Newton iterations invert the distortion; where they do
        not converge, or converge to a point beyond :attr:`max_distortion_radius` (the folded
        branch of the polynomial, which :meth:`project` does not map), the result is NaN.
        """
        p = _as_points(pixels, 2, "pixels")
        K = self.K
        yd = (p[..., 1] - K[1, 2]) / K[1, 1]
        xd = (p[..., 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
        if self.dist is None:
            return xd, yd
        x, y = xd.copy(), yd.copy()
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for _ in range(_UNDISTORT_MAX_ITER):
                fx_, fy_, (a, b, c, d) = self._distort_jacobian(x, y)
                ex, ey = fx_ - xd, fy_ - yd
                det = a * d - b * c
                dx = (d * ex - b * ey) / det
                dy = (a * ey - c * ex) / det
                x = x - dx
                y = y - dy
                if not np.any(np.maximum(np.abs(dx), np.abs(dy)) > _UNDISTORT_STEP_TOL):
                    break
            rx, ry = self._distort(x, y)
            residual = np.maximum(np.abs(rx - xd), np.abs(ry - yd))
            bad = ~(residual <= _UNDISTORT_RESIDUAL_TOL) | ~self._in_model(x, y)
        x = np.where(bad, np.nan, x)
        y = np.where(bad, np.nan, y)
        return x, y

    def normalized_coordinates(self, pixels: ArrayLike) -> FloatArray:
        """Undistorted normalised image coordinates (x_cam / z, y_cam / z) of pixels.

        pixels: (..., 2) -> (..., 2); NaN where the distortion cannot be inverted (see `rays`).
        """
        x, y = self._undistorted_normalized(pixels)
        return np.stack([x, y], axis=-1)

    def undistort_pixels(self, pixels: ArrayLike) -> FloatArray:
        """Remove lens distortion: the pixels an ideal pinhole camera with the same K would see.

        pixels: (..., 2) observed (distorted) pixels -> (..., 2) undistorted pixels. Without
        distortion this is a copy. Pixels where the iterative inverse does not converge, or has no
        preimage within :attr:`max_distortion_radius`, are NaN.
        """
        x, y = self._undistorted_normalized(pixels)
        K = self.K
        return np.stack([K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]], axis=-1)

    def rays(self, pixels: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Viewing rays through (distorted) pixels, in the world frame.

        pixels: (..., 2). Returns origins (..., 3) (the camera centre) and unit directions
        (..., 3): every point ``origin + s * direction`` with s > 0 projects onto the pixel.
        """
        x, y = self._undistorted_normalized(pixels)
        d_cam = np.stack([x, y, np.ones_like(x)], axis=-1)
        d_world = d_cam @ self.R  # row-vector form of R^T d
        d_world /= np.linalg.norm(d_world, axis=-1, keepdims=True)
        origins = np.broadcast_to(self.center, d_world.shape).copy()
        return origins, d_world


# --------------------------------------------------------------------------------------------
# file reading helpers
# --------------------------------------------------------------------------------------------


def pixels_in_image(pixels: ArrayLike, width: int, height: int, margin: float = 0.0) -> BoolArray:
    """Mask of pixels inside a width x height image, ``margin <= u < width - margin`` (same for v); NaN
    pixels are outside. pixels (..., 2) -> (...) bool"""
    p = _as_points(pixels, 2, "pixels")
    u, v = p[..., 0], p[..., 1]
    return (u >= margin) & (u < width - margin) & (v >= margin) & (v < height - margin)


def _build_camera(src: str, **fields: Any) -> Camera:
    """Camera(**fields), with validation errors prefixed by the file/section ``src``."""
    try:
        return Camera(**fields)
    except CameraError as exc:
        raise CameraError(f"{src}: {exc}") from None


def _field(obj: Mapping[str, Any], keys: Iterable[str], src: str) -> Any:
    """The value of the first of ``keys`` present in ``obj``, else CameraError naming them."""
    keys = list(keys)
    for key in keys:
        if key in obj:
            return obj[key]
    alternatives = " (or " + ", ".join(repr(k) for k in keys[1:]) + ")" if len(keys) > 1 else ""
    raise CameraError(f"{src}: missing field {keys[0]!r}{alternatives}")


def _array_field(value: Any, src: str, field: str, size: int) -> FloatArray:
    """Flatten ``value`` to ``size`` floats, else CameraError. -> (size,)"""
    try:
        arr = np.array(value, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise CameraError(f"{src}: field {field!r} must be numbers, got {value!r}") from None
    if arr.size != size:
        raise CameraError(f"{src}: field {field!r} must hold {size} numbers, got {arr.size}")
    return arr


def _matrix_field(value: Any, src: str, field: str) -> FloatArray:
    """A 3x3 matrix given as nested lists or 9 numbers. -> (3, 3)"""
    return _array_field(value, src, field, 9).reshape(3, 3)


def _int_field(value: Any, src: str, field: str) -> int:
    """A positive pixel count given as an int or an integral float."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise CameraError(f"{src}: field {field!r} must be an integer, got {value!r}")
    if isinstance(value, float | np.floating):
        if not (math.isfinite(value) and float(value).is_integer()):
            raise CameraError(f"{src}: field {field!r} must be an integer, got {value!r}")
        value = int(value)
    if value <= 0:
        raise CameraError(f"{src}: field {field!r} must be a positive number of pixels, got {value}")
    return int(value)


def _dist_field(value: Any, src: str, field: str) -> FloatArray | None:
    """OpenCV distortion with 4, 5 or more coefficients -> (5,) (k1, k2, p1, p2, k3) or None.

    Models with more than 5 coefficients are accepted only when the extra ones are zero.
    """
    if value is None:
        return None
    try:
        arr = np.array(value, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise CameraError(f"{src}: field {field!r} must be numbers, got {value!r}") from None
    if arr.size == 0:
        return None
    if arr.size < 4:
        raise CameraError(
            f"{src}: field {field!r} needs 4 or 5 coefficients (k1, k2, p1, p2[, k3]), got {arr.size}"
        )
    if arr.size > 5 and np.any(arr[5:]):
        raise CameraError(
            f"{src}: field {field!r} has {arr.size} coefficients with non-zero terms beyond k3 "
            "(rational / thin-prism model), which this camera model does not support"
        )
    out = np.zeros(5)
    out[: min(arr.size, 5)] = arr[:5]
    return out


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise CameraError(f"{path}: not a text file (cannot decode as UTF-8)") from None


def _format_from_suffix(path: Path) -> str | None:
    suffix = path.suffix.lower()
    return {".json": "json", ".toml": "toml", ".yml": "yaml", ".yaml": "yaml"}.get(suffix)


def _sniff_format(path: Path, text: str) -> str:
    head = text.lstrip()
    if head.startswith("%YAML"):
        return "yaml"
    if head.startswith("{"):
        return "json"
    if re.search(r"^\s*\[[^\]]+\]\s*$", text, flags=re.MULTILINE) and "matrix" in text:
        return "toml"
    raise CameraError(
        f"{path}: unrecognised camera file format (expected .json, .toml, .yml or .yaml content)"
    )


# ---- JSON -----------------------------------------------------------------------------------


def _camera_from_json_object(obj: Mapping[str, Any], src: str) -> Camera:
    return _build_camera(
        src,
        K=_matrix_field(_field(obj, ["K"], src), src, "K"),
        R=_matrix_field(_field(obj, ["R"], src), src, "R"),
        t=_array_field(_field(obj, ["t"], src), src, "t", 3),
        width=_int_field(_field(obj, ["width"], src), src, "width"),
        height=_int_field(_field(obj, ["height"], src), src, "height"),
        dist=_dist_field(obj.get("dist"), src, "dist"),
    )


def _camera_from_voxelpose(obj: Mapping[str, Any], src: str, image_size: tuple[int, int]) -> Camera:
    R = _matrix_field(_field(obj, ["R"], src), src, "R")
    T_mm = _array_field(_field(obj, ["T"], src), src, "T", 3)
    fx, fy, cx, cy = (
        float(_array_field(_field(obj, [key], src), src, key, 1)[0]) for key in ("fx", "fy", "cx", "cy")
    )
    k = _array_field(obj.get("k", [0.0, 0.0, 0.0]), src, "k", 3)
    p = _array_field(obj.get("p", [0.0, 0.0]), src, "p", 2)
    return _build_camera(
        src,
        K=np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]),
        R=R,
        t=-R @ (T_mm / 1000.0),
        width=image_size[0],
        height=image_size[1],
        dist=np.array([k[0], k[1], p[0], p[1], k[2]]),
    )


def _cameras_from_json(path: Path, text: str, image_size: tuple[int, int] | None) -> dict[str, Camera]:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CameraError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise CameraError(f"{path}: expected a JSON object at the top level, got {type(data).__name__}")
    if data.keys() & _JSON_KEYS:
        return {path.stem: _camera_from_json_object(data, str(path))}
    if data and all(isinstance(v, dict) for v in data.values()):
        if all("K" in v for v in data.values()):
            return {str(n): _camera_from_json_object(v, f"{path} [{n}]") for n, v in data.items()}
        if all(_VOXELPOSE_KEYS <= v.keys() for v in data.values()):
            if image_size is None:
                raise CameraError(
                    f"{path}: VoxelPose calibrations carry no image size; pass image_size=(width, "
                    "height) (TUM Campus: 360x288, Shelf: 1032x776)"
                )
            size = (_int_field(image_size[0], str(path), "image_size[0]"),
                    _int_field(image_size[1], str(path), "image_size[1]"))
            return {str(n): _camera_from_voxelpose(v, f"{path} [camera {n}]", size) for n, v in data.items()}
    raise CameraError(
        f"{path}: missing field 'K' (expected a camera object with K, R, t, width, height[, dist], "
        "a mapping name -> such objects, or a VoxelPose calibration)"
    )


# ---- TOML -----------------------------------------------------------------------------------


def _cameras_from_toml(path: Path, text: str) -> dict[str, Camera]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CameraError(f"{path}: not valid TOML ({exc})") from None
    cameras: dict[str, Camera] = {}
    for key, section in data.items():
        if key == "metadata" or not isinstance(section, dict):
            continue
        src = f"{path} [{key}]"
        name = str(section.get("name", key))
        size = _array_field(_field(section, ["size"], src), src, "size", 2)
        width = _int_field(float(size[0]), src, "size[0]")
        height = _int_field(float(size[1]), src, "size[1]")
        dist = _dist_field(_field(section, ["distortions"], src), src, "distortions")
        fisheye = section.get("fisheye", False)
        if not isinstance(fisheye, bool):
            raise CameraError(f"{src}: field 'fisheye' must be true or false, got {fisheye!r}")
        if fisheye and dist is not None and np.any(dist):
            raise CameraError(
                f"{src}: field 'fisheye' is true; the fisheye (Kannala-Brandt) distortion model "
                "is not supported"
            )
        rvec = _array_field(_field(section, ["rotation"], src), src, "rotation", 3)
        camera = _build_camera(
            src,
            K=_matrix_field(_field(section, ["matrix"], src), src, "matrix"),
            R=axis_angle_to_matrix(rvec),
            t=_array_field(_field(section, ["translation"], src), src, "translation", 3),
            width=width,
            height=height,
            dist=dist,
        )
        if name in cameras:
            raise CameraError(f"{src}: duplicate camera name {name!r}")
        cameras[name] = camera
    if not cameras:
        raise CameraError(f"{path}: no camera sections found (only [metadata] or nothing)")
    return cameras


def _toml_key(name: str) -> str:
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else json.dumps(name)


def _floats(values: ArrayLike) -> str:
    """Comma-separated shortest round-trip reprs. (n,) -> 'a, b, c'"""
    return ", ".join(repr(float(v)) for v in np.asarray(values, dtype=np.float64).ravel())


def _toml_text(cameras: Mapping[str, Camera]) -> str:
    lines: list[str] = []
    for name, cam in cameras.items():
        if name == "metadata":
            raise CameraError("camera name 'metadata' is reserved in Pose2Sim TOML files")
        dist = np.zeros(5) if cam.dist is None else cam.dist
        dist_out = dist[:4] if dist[4] == 0 else dist  # Pose2Sim writes 4; keep k3 when set
        matrix = ", ".join(f"[ {_floats(row)}]" for row in cam.K)
        lines += [
            f"[{_toml_key(name)}]",
            f"name = {json.dumps(name)}",
            f"size = [ {cam.width}, {cam.height}]",
            f"matrix = [ {matrix}]",
            f"distortions = [ {_floats(dist_out)}]",
            f"rotation = [ {_floats(matrix_to_axis_angle(cam.R))}]",
            f"translation = [ {_floats(cam.t)}]",
            "fisheye = false",
            "",
        ]
    lines += ["[metadata]", "adjusted = false", "error = 0.0", ""]
    return "\n".join(lines)


# ---- OpenCV YAML ----------------------------------------------------------------------------


class _OpenCVMatrixError(ValueError):
    pass


class _OpenCVYamlLoader(yaml.SafeLoader):
    """SafeLoader that understands cv::FileStorage's ``!!opencv-matrix`` tag."""


def _construct_opencv_matrix(loader: yaml.SafeLoader, node: yaml.Node) -> FloatArray:
    if not isinstance(node, yaml.MappingNode):
        raise _OpenCVMatrixError(f"opencv-matrix at line {node.start_mark.line + 1} is not a mapping")
    m = loader.construct_mapping(node, deep=True)
    where = f"opencv-matrix at line {node.start_mark.line + 1}"
    try:
        rows, cols, data = int(m["rows"]), int(m["cols"]), m["data"]
    except (KeyError, TypeError, ValueError) as exc:
        raise _OpenCVMatrixError(f"{where}: needs integer rows, cols and data ({exc!r})") from None
    if not isinstance(data, list):
        data = [data]
    try:
        values = np.array([float(v) for v in data], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _OpenCVMatrixError(f"{where}: data must be numbers ({exc})") from None
    if values.size != rows * cols:
        raise _OpenCVMatrixError(f"{where}: {values.size} values for a {rows}x{cols} matrix")
    return values.reshape(rows, cols)


_OpenCVYamlLoader.add_constructor("tag:yaml.org,2002:opencv-matrix", _construct_opencv_matrix)
_OpenCVYamlLoader.add_constructor("!opencv-matrix", _construct_opencv_matrix)


def _camera_from_yaml(path: Path, text: str) -> Camera:
    src = str(path)
    lines = text.splitlines()
    if lines and lines[0].startswith("%YAML"):
        lines = lines[1:]  # cv::FileStorage writes "%YAML:1.0", which is not a valid directive
    try:
        data = yaml.load("\n".join(lines), Loader=_OpenCVYamlLoader)  # a SafeLoader subclass
    except (yaml.YAMLError, _OpenCVMatrixError) as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        reason = getattr(exc, "problem", None) or " ".join(str(exc).split())
        raise CameraError(f"{src}: not valid OpenCV YAML ({reason}{where})") from None
    if not isinstance(data, dict):
        raise CameraError(f"{src}: expected a YAML mapping of camera fields, got {type(data).__name__}")
    K = _matrix_field(_field(data, ["camera_matrix", "K"], src), src, "camera_matrix")
    dist_value = next((data[k] for k in ("distortion_coefficients", "dist", "D") if k in data), None)
    dist = _dist_field(dist_value, src, "distortion_coefficients")
    if "R" in data or "rvec" not in data:
        r = np.asarray(_field(data, ["R", "rvec"], src))
        if r.size == 3:
            R = axis_angle_to_matrix(_array_field(r, src, "R", 3))
        else:
            R = _matrix_field(r, src, "R")
    else:
        R = axis_angle_to_matrix(_array_field(data["rvec"], src, "rvec", 3))
    t = _array_field(_field(data, ["T", "tvec", "t"], src), src, "T", 3)
    width = _int_field(_field(data, ["image_width", "width"], src), src, "image_width")
    height = _int_field(_field(data, ["image_height", "height"], src), src, "image_height")
    return _build_camera(src, K=K, R=R, t=t, width=width, height=height, dist=dist)


def _yaml_matrix(name: str, arr: FloatArray) -> list[str]:
    arr2 = np.atleast_2d(arr)
    rows, cols = arr2.shape
    return [
        f"{name}: !!opencv-matrix",
        f"   rows: {rows}",
        f"   cols: {cols}",
        "   dt: d",
        f"   data: [ {_floats(arr2)} ]",
    ]


def _yaml_text(camera: Camera) -> str:
    lines = ["%YAML:1.0", "---", f"image_width: {camera.width}", f"image_height: {camera.height}"]
    lines += _yaml_matrix("camera_matrix", camera.K)
    if camera.dist is not None:
        lines += _yaml_matrix("distortion_coefficients", camera.dist[None, :])
    lines += _yaml_matrix("R", camera.R)
    lines += _yaml_matrix("T", camera.t[:, None])
    return "\n".join(lines) + "\n"


# ---- JSON writing ---------------------------------------------------------------------------


def _json_object_text(camera: Camera, indent: str) -> str:
    entries = [
        ("K", json.dumps(camera.K.tolist())),
        ("R", json.dumps(camera.R.tolist())),
        ("t", json.dumps(camera.t.tolist())),
        ("width", str(camera.width)),
        ("height", str(camera.height)),
    ]
    if camera.dist is not None:
        entries.append(("dist", json.dumps(camera.dist.tolist())))
    body = ",\n".join(f'{indent}  "{key}": {value}' for key, value in entries)
    return "{\n" + body + "\n" + indent + "}"


# --------------------------------------------------------------------------------------------
# public file API
# --------------------------------------------------------------------------------------------


def load_cameras(path: str | Path, *, image_size: tuple[int, int] | None = None) -> dict[str, Camera]:
    """Read every camera in a calibration file (format from the suffix, else from the content).

    path: .json (this project's format, a mapping of them, or VoxelPose), .toml (Pose2Sim),
    .yml / .yaml (OpenCV FileStorage, one camera).
    image_size: (width, height), needed only for VoxelPose files, which carry no image size.
    Returns {name: Camera} in file order; single-camera files use the file stem as the name.
    Units and world frames of each format: see the module docstring (VoxelPose mm -> metres).
    Raises CameraError naming the file (and section / field) for anything unreadable.
    """
    path = Path(path)
    text = _read_text(path)
    fmt = _format_from_suffix(path) or _sniff_format(path, text)
    if fmt == "json":
        return _cameras_from_json(path, text, image_size)
    if fmt == "toml":
        return _cameras_from_toml(path, text)
    return {path.stem: _camera_from_yaml(path, text)}


def load_camera(
    path: str | Path, name: str | None = None, *, image_size: tuple[int, int] | None = None
) -> Camera:
    """Read one camera from a calibration file: its only one, or the one called ``name``.

    path, image_size: as :func:`load_cameras`. name: camera name (the TOML ``name`` field, or
    the section name when that is absent; the JSON mapping key; the file stem for single-camera
    files) or None when the file holds one camera. A file with several and no name is a CameraError
    listing the names (a rig's first camera is rarely the user's).
    """
    cameras = load_cameras(path, image_size=image_size)
    if name is None:
        if len(cameras) > 1:
            raise CameraError(f"{path} holds {len(cameras)} cameras ({', '.join(cameras)}): pick one with "
                              "--camera-name")
        return next(iter(cameras.values()))
    if name not in cameras:
        raise CameraError(f"{path}: no camera named {name!r}; available: {', '.join(cameras)}")
    return cameras[name]


def save_camera(camera: Camera, path: str | Path, *, name: str | None = None) -> None:
    """Write one camera; the format follows the suffix (.json, .toml, .yml / .yaml).

    name: the camera's name in a TOML file (default ``"cam_01"``); ignored for JSON / YAML.
    JSON and YAML store K, R, t and dist exactly; TOML stores R as a Rodrigues vector
    (Pose2Sim's format), which reproduces R to about 1e-15.
    """
    path = Path(path)
    fmt = _format_from_suffix(path)
    if fmt == "json":
        text = _json_object_text(camera, "") + "\n"
    elif fmt == "toml":
        text = _toml_text({name or _DEFAULT_TOML_NAME: camera})
    elif fmt == "yaml":
        text = _yaml_text(camera)
    else:
        raise CameraError(f"{path}: unknown camera file suffix {path.suffix!r} (use .json, .toml, .yml, .yaml)")
    write_text_atomic(path, text)


def save_cameras(cameras: Mapping[str, Camera], path: str | Path) -> None:
    """Write several named cameras to one .json (a name -> camera mapping) or .toml file.

    cameras: {name: Camera}, at least one. OpenCV YAML holds one camera: use :func:`save_camera`.
    """
    path = Path(path)
    if not cameras:
        raise CameraError(f"{path}: no cameras to save")
    fmt = _format_from_suffix(path)
    if fmt == "json":
        body = ",\n".join(f"  {json.dumps(str(n))}: {_json_object_text(c, '  ')}" for n, c in cameras.items())
        text = "{\n" + body + "\n}\n"
    elif fmt == "toml":
        text = _toml_text(cameras)
    else:
        raise CameraError(f"{path}: several cameras can be saved to .json or .toml, not {path.suffix!r}")
    write_text_atomic(path, text)
