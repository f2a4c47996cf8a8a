"""Tests for embodied_pose.camera: projection, Jacobian, back-projection, look_at, file formats."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from embodied_pose.body.rotations import axis_angle_to_matrix
from embodied_pose.camera import (
    Camera,
    CameraError,
    load_camera,
    load_cameras,
    save_camera,
    save_cameras,
)

SHARED = Path(__file__).resolve().parents[1] / ".." / "shared"
SPORTS2D_CALIB = SHARED / "data" / "video" / "sports2d_demo" / "Calib_demo.toml"
CAMPUS_CALIB = SHARED / "data" / "cameras" / "campus_calibration_voxelpose.json"
SHELF_CALIB = SHARED / "data" / "cameras" / "shelf_calibration_voxelpose.json"

DIST = np.array([-0.21, 0.06, 1.2e-3, -8e-4, 0.015])


def _simple_camera(dist: np.ndarray | None = None) -> Camera:
    K = np.array([[100.0, 0.0, 50.0], [0.0, 200.0, 40.0], [0.0, 0.0, 1.0]])
    return Camera(K=K, R=np.eye(3), t=np.zeros(3), width=100, height=80, dist=dist)


def _general_camera(dist: np.ndarray | None = None) -> Camera:
    """Rotated, translated camera with skew, looking roughly at the origin from (3, -4, 1.5)."""
    base = Camera.look_at([3.0, -4.0, 1.5], [0.2, 0.1, 0.9], 70.0, 640, 480)
    K = base.K.copy()
    K[0, 1] = 0.7  # skew
    K[1, 1] *= 1.05
    return Camera(K=K, R=base.R, t=base.t, width=640, height=480, dist=dist)


def _points_in_view(camera: Camera, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pix = rng.uniform([0.1 * camera.width, 0.1 * camera.height], [0.9 * camera.width, 0.9 * camera.height],
                      size=(n, 2))
    origins, dirs = camera.rays(pix)
    return origins + rng.uniform(1.0, 8.0, size=(n, 1)) * dirs


# ---- projection -----------------------------------------------------------------------------


def test_project_hand_computed_identity_pose() -> None:
    cam = _simple_camera()
    pix, depth = cam.project([[1.0, 2.0, 10.0], [0.0, 0.0, 4.0]])
    np.testing.assert_allclose(pix, [[60.0, 80.0], [50.0, 40.0]])
    np.testing.assert_allclose(depth, [10.0, 4.0])


def test_project_hand_computed_rotated_translated() -> None:
    # camera rotated 90 deg about world z: x_cam = R x + t with R mapping world y -> cam x.
    R = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
    cam = Camera(K=K, R=R, t=np.array([0.1, -0.2, 2.0]), width=640, height=480)
    # world (1, 0.5, 3) -> cam (0.5 + 0.1, -1 - 0.2, 3 + 2) = (0.6, -1.2, 5)
    pix, depth = cam.project(np.array([1.0, 0.5, 3.0]))
    np.testing.assert_allclose(pix, [320.0 + 500.0 * 0.12, 240.0 - 500.0 * 0.24])
    assert depth == pytest.approx(5.0)
    np.testing.assert_allclose(cam.center, -R.T @ np.array([0.1, -0.2, 2.0]))
    np.testing.assert_allclose(cam.forward, [0.0, 0.0, 1.0])


def test_project_hand_computed_distortion() -> None:
    dist = np.array([0.1, 0.01, 0.002, 0.003, 0.001])
    cam = _simple_camera(dist)
    # normalised (0.1, 0.2): r2 = 0.05, radial = 1 + 0.005 + 0.000025 + 0.000000125 = 1.005025125
    # xd = 0.1 radial + 2*0.002*0.02 + 0.003*(0.05 + 0.02) = 0.1005025125 + 0.00008 + 0.00021
    # yd = 0.2 radial + 0.002*(0.05 + 0.08) + 2*0.003*0.02 = 0.201005025 + 0.00026 + 0.00012
    xd = 0.1005025125 + 0.00008 + 0.00021
    yd = 0.201005025 + 0.00026 + 0.00012
    pix, _ = cam.project([1.0, 2.0, 10.0])
    np.testing.assert_allclose(pix, [100.0 * xd + 50.0, 200.0 * yd + 40.0], rtol=0, atol=1e-12)


def test_project_broadcasts_over_leading_dims() -> None:
    cam = _general_camera(DIST)
    pts = _points_in_view(cam, 24, seed=1).reshape(2, 3, 4, 3)
    pix, depth = cam.project(pts)
    assert pix.shape == (2, 3, 4, 2) and depth.shape == (2, 3, 4)
    flat, _ = cam.project(pts.reshape(-1, 3))
    np.testing.assert_array_equal(pix.reshape(-1, 2), flat)


def test_behind_camera_gives_nan_not_mirrored() -> None:
    cam = _general_camera(DIST)
    front = _points_in_view(cam, 5, seed=2)
    mirrored = 2 * cam.center - front  # point reflection through the camera centre
    on_plane = cam.center + np.cross(cam.forward, [0.0, 0.0, 1.0])
    pts = np.concatenate([front, mirrored, on_plane[None]])
    pix, depth = cam.project(pts)
    assert np.all(np.isfinite(pix[:5]))
    assert np.all(np.isnan(pix[5:]))
    assert np.all(depth[5:10] < 0) and depth[10] == pytest.approx(0.0, abs=1e-12)
    pix_j, J = cam.project_jacobian(pts)
    np.testing.assert_array_equal(pix_j, pix)
    assert np.all(np.isnan(J[5:])) and np.all(np.isfinite(J[:5]))
    np.testing.assert_array_equal(cam.in_front(pts), [True] * 5 + [False] * 6)
    assert not np.any(cam.in_image(pix[5:]))


def test_in_image_and_margin() -> None:
    cam = _simple_camera()
    pix = np.array([[0.0, 0.0], [99.9, 79.9], [100.0, 10.0], [-0.1, 10.0], [5.0, 5.0], [np.nan, 3.0]])
    np.testing.assert_array_equal(cam.in_image(pix), [True, True, False, False, True, False])
    np.testing.assert_array_equal(cam.in_image(pix, margin=10), [False] * 6)
    np.testing.assert_array_equal(cam.in_image(pix, margin=-1)[:4], [True, True, True, True])


# ---- Jacobian -------------------------------------------------------------------------------


@pytest.mark.parametrize("dist", [None, DIST], ids=["pinhole", "distorted"])
def test_jacobian_matches_central_differences(dist: np.ndarray | None) -> None:
    cam = _general_camera(dist)
    pts = _points_in_view(cam, 40, seed=3)
    pix, J = cam.project_jacobian(pts)
    np.testing.assert_array_equal(pix, cam.project(pts)[0])
    eps = 1e-6
    J_fd = np.empty_like(J)
    for k in range(3):
        step = np.zeros(3)
        step[k] = eps
        plus, _ = cam.project(pts + step)
        minus, _ = cam.project(pts - step)
        J_fd[..., k] = (plus - minus) / (2 * eps)
    scale = np.abs(J).max()
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-6 * scale)


def test_jacobian_of_strong_distortion_near_image_corner() -> None:
    cam = _general_camera(np.array([-0.35, 0.15, 3e-3, 2e-3, -0.03]))
    corner = np.array([[5.0, 5.0], [635.0, 475.0]])
    o, d = cam.rays(corner)
    pts = o + 3.0 * d
    _, J = cam.project_jacobian(pts)
    eps = 1e-6
    for k in range(3):
        step = np.zeros(3)
        step[k] = eps
        fd = (cam.project(pts + step)[0] - cam.project(pts - step)[0]) / (2 * eps)
        np.testing.assert_allclose(J[..., k], fd, rtol=1e-6, atol=1e-4)


# ---- back-projection ------------------------------------------------------------------------


def test_undistort_inverts_distortion() -> None:
    distorted = _general_camera(DIST)
    pinhole = _general_camera(None)
    pts = _points_in_view(pinhole, 50, seed=4)
    observed, _ = distorted.project(pts)
    ideal, _ = pinhole.project(pts)
    np.testing.assert_allclose(distorted.undistort_pixels(observed), ideal, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(pinhole.undistort_pixels(ideal), ideal)


@pytest.mark.parametrize("dist", [None, DIST], ids=["pinhole", "distorted"])
def test_points_on_ray_project_back_onto_pixel(dist: np.ndarray | None) -> None:
    cam = _general_camera(dist)
    rng = np.random.default_rng(5)
    pix = rng.uniform([0, 0], [640, 480], size=(3, 7, 2))
    origins, dirs = cam.rays(pix)
    assert origins.shape == (3, 7, 3) and dirs.shape == (3, 7, 3)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=-1), 1.0)
    np.testing.assert_allclose(origins, np.broadcast_to(cam.center, origins.shape))
    for s in (0.5, 2.0, 25.0):
        back, depth = cam.project(origins + s * dirs)
        assert np.all(depth > 0)
        np.testing.assert_allclose(back, pix, rtol=0, atol=1e-6)


def test_undistort_gives_nan_where_the_model_folds() -> None:
    cam = _simple_camera(np.array([-0.5, 0.0, 0.0, 0.0, 0.0]))
    # xd = x (1 - 0.5 x^2) peaks at xd = 0.544 (x = 0.816): pixels beyond have no preimage.
    far = np.array([[50.0 + 100.0 * 0.7, 40.0]])
    assert np.all(np.isnan(cam.undistort_pixels(far)))
    assert np.all(np.isnan(cam.rays(far)[1]))


def test_distortion_does_not_fold_outside_points_into_the_image() -> None:
    # k1 = -0.25: x (1 - 0.25 x^2) peaks at x = sqrt(4/3) (49.1 deg) and falls back after it, so
    # the 58-deg point at x = 1.6 would land at u = 1008, inside the 45-deg point at u = 1120.
    cam = Camera.from_fov(90, 1280, 720, dist=[-0.25, 0, 0, 0, 0])
    assert cam.max_distortion_radius == pytest.approx(np.sqrt(4.0 / 3.0), rel=1e-12)
    pts = np.array([[1.6, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, -1.2, 1.0], [1.0, 1.0, 1.0]])
    pix, depth = cam.project(pts)
    np.testing.assert_allclose(pix[1], [1120.0, 360.0])
    assert np.all(np.isnan(pix[[0, 2, 3]])) and np.all(depth == 1.0)
    np.testing.assert_array_equal(cam.in_image(pix), [False, True, False, False])
    pix_j, J = cam.project_jacobian(pts)
    np.testing.assert_array_equal(pix_j, pix)
    assert np.all(np.isnan(J[[0, 2, 3]])) and np.all(np.isfinite(J[1]))
    # along the image x axis u grows strictly with the angle until the points lose their image
    x = np.linspace(0.0, 3.0, 3001)
    u = cam.project(np.stack([x, np.zeros_like(x), np.ones_like(x)], axis=-1))[0][:, 0]
    inside = x < cam.max_distortion_radius
    assert np.all(np.diff(u[inside]) > 0) and np.all(np.isnan(u[~inside]))
    assert Camera.from_fov(90, 1280, 720).max_distortion_radius == np.inf
    assert _simple_camera(np.array([0.1, 0.01, 0.0, 0.0, 0.001])).max_distortion_radius == np.inf


def test_monotonic_radius_with_tangential_terms_is_conservative() -> None:
    cam = _general_camera(np.array([-0.3, 0.02, 4e-3, -3e-3, 0.0]))
    r_max = cam.max_distortion_radius
    radial_only = _general_camera(np.array([-0.3, 0.02, 0.0, 0.0, 0.0])).max_distortion_radius
    assert 0.0 < r_max < radial_only < np.inf
    theta = np.linspace(0.0, 2.0 * np.pi, 73)
    r = np.linspace(0.0, r_max, 2001)[:-1]
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    xd, yd = cam._distort(r * c, r * s)
    along = xd * c + yd * s  # distorted point's component along its ray direction
    assert np.all(np.diff(along, axis=1) > 0)


def test_undistort_and_rays_agree_with_the_monotonic_region() -> None:
    cam = Camera.from_fov(90, 1280, 720, dist=[-0.25, 0, 0, 0, 0])
    r_max = cam.max_distortion_radius
    rd_max = r_max * (1.0 - 0.25 * r_max**2)  # largest distorted radius with a preimage
    rng = np.random.default_rng(11)
    pix = rng.uniform([0.0, 0.0], [1280.0, 720.0], size=(400, 2))
    rd = np.linalg.norm((pix - [640.0, 360.0]) / 640.0, axis=-1)
    assert np.any(rd > rd_max) and np.any(rd < rd_max)
    und = cam.undistort_pixels(pix)
    origins, dirs = cam.rays(pix)
    ok = np.isfinite(dirs).all(axis=-1)
    np.testing.assert_array_equal(np.isfinite(und).all(axis=-1), ok)
    assert np.all(rd[~ok] > 0.99 * rd_max) and np.all(ok[rd < 0.99 * rd_max])
    assert np.all(np.linalg.norm((und[ok] - [640.0, 360.0]) / 640.0, axis=-1) < r_max)
    back, _ = cam.project(origins[ok] + 3.0 * dirs[ok])
    np.testing.assert_allclose(back, pix[ok], rtol=0, atol=1e-6)
    # a pixel whose Newton iterate lands on the folded branch has no ray either
    assert np.all(np.isnan(cam.undistort_pixels([[640.0 + 640.0 * 0.9, 360.0]])))  # was u = -865


# ---- look_at / from_fov ---------------------------------------------------------------------


def test_look_at_target_at_principal_point_and_up_is_up() -> None:
    eye, target = np.array([4.0, -3.0, 2.5]), np.array([0.5, 0.5, 1.0])
    cam = Camera.look_at(eye, target, 60.0, 800, 600)
    pix, depth = cam.project(target)
    np.testing.assert_allclose(pix, [400.0, 300.0], atol=1e-9)
    assert depth == pytest.approx(np.linalg.norm(target - eye))
    np.testing.assert_allclose(cam.center, eye, atol=1e-12)
    np.testing.assert_allclose(cam.forward, (target - eye) / np.linalg.norm(target - eye))
    assert cam.fov_x == pytest.approx(np.radians(60.0))
    assert cam.fov_y == pytest.approx(2 * np.arctan(np.tan(np.radians(30.0)) * 600 / 800))
    low, _ = cam.project(target - [0, 0, 0.3])
    high, _ = cam.project(target + [0, 0, 0.3])
    assert high[1] < pix[1] < low[1]
    assert high[0] == pytest.approx(low[0], abs=1e-9)  # no roll: vertical stays vertical
    # image x goes to the right of the viewer: forward x up
    right, _ = cam.project(target + np.cross(cam.forward, [0.0, 0.0, 1.0]) * 0.3)
    assert right[0] > pix[0]


def test_look_at_errors() -> None:
    with pytest.raises(CameraError, match="coincide"):
        Camera.look_at([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], 60.0, 640, 480)
    with pytest.raises(CameraError, match="parallel to up"):
        Camera.look_at([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 60.0, 640, 480)
    with pytest.raises(CameraError, match="fov_deg"):
        Camera.look_at([0.0, -5.0, 1.0], [0.0, 0.0, 1.0], 180.0, 640, 480)
    cam = Camera.look_at([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 60.0, 640, 480, up=(0.0, 1.0, 0.0))
    assert cam.forward == pytest.approx([0.0, 0.0, -1.0])


def test_from_fov_intrinsics() -> None:
    cam = Camera.from_fov(90.0, 640, 480)
    np.testing.assert_allclose(cam.K, [[320.0, 0.0, 320.0], [0.0, 320.0, 240.0], [0.0, 0.0, 1.0]])
    assert cam.fov_x == pytest.approx(np.pi / 2)


# ---- validation -----------------------------------------------------------------------------


def test_fields_are_float64_read_only_copies() -> None:
    K = np.array([[100, 0, 50], [0, 100, 40], [0, 0, 1]])
    R = np.eye(3)
    cam = Camera(K=K, R=R, t=[0, 0, 0], width=100, height=80, dist=np.zeros(5))
    assert cam.K.dtype == np.float64 and cam.t.dtype == np.float64
    assert cam.dist is None  # all-zero distortion is stored as None
    R[0, 0] = 5.0
    assert cam.R[0, 0] == 1.0
    with pytest.raises(ValueError):
        cam.K[0, 0] = 1.0
    with pytest.raises(AttributeError):
        cam.width = 3  # type: ignore[misc]
    assert cam == Camera(K=K, R=np.eye(3), t=np.zeros(3), width=100, height=80)
    assert hash(cam) == hash(Camera(K=K, R=np.eye(3), t=-np.zeros(3), width=100, height=80))
    assert cam != _simple_camera()


def _kwargs(**overrides: object) -> dict[str, object]:
    base: dict[str, object] = dict(
        K=np.array([[100.0, 0.0, 50.0], [0.0, 100.0, 40.0], [0.0, 0.0, 1.0]]),
        R=np.eye(3), t=np.zeros(3), width=100, height=80, dist=None,
    )
    base.update(overrides)
    return base


@pytest.mark.parametrize(
    ("overrides", "pattern"),
    [
        (dict(R=np.diag([1.0, 1.0, 1.1])), r"R: not orthonormal.*0\.21"),
        (dict(R=np.diag([1.0, 1.0, -1.0])), r"R: determinant must be \+1.*-1\.0"),
        (dict(K=np.array([[-100.0, 0, 50], [0, 100, 40], [0, 0, 1]])), r"K: focal length fx.*-100"),
        (dict(K=np.array([[100.0, 0, 50], [0, 0, 40], [0, 0, 1]])), r"K: focal length fy"),
        (dict(K=np.array([[100.0, 0, 50], [0, 100, 40], [0, 0, 2]])), r"K: expected"),
        (dict(K=np.eye(4)), r"K: expected shape \(3, 3\), got \(4, 4\)"),
        (dict(t=np.zeros((3, 1))), r"t: expected shape \(3,\), got \(3, 1\)"),
        (dict(t=[0.0, np.nan, 0.0]), r"t: contains non-finite"),
        (dict(R=[[1, 0, 0], [0, 1, 0], [0, 0, np.inf]]), r"R: contains non-finite"),
        (dict(dist=np.zeros(4)), r"dist: expected shape \(5,\)"),
        (dict(width=0), r"width: must be a positive"),
        (dict(height=-5), r"height: must be a positive"),
        (dict(width=100.0), r"width: expected a positive integer"),
        (dict(K="garbage"), r"K: "),
    ],
)
def test_constructor_errors_name_the_field(overrides: dict[str, object], pattern: str) -> None:
    with pytest.raises(CameraError, match=pattern):
        Camera(**_kwargs(**overrides))  # type: ignore[arg-type]


def test_camera_error_is_value_error() -> None:
    assert issubclass(CameraError, ValueError)


def test_small_rotation_noise_is_accepted() -> None:
    R = axis_angle_to_matrix(np.array([0.3, -0.2, 0.1])) + 3e-6
    Camera(**_kwargs(R=R))  # type: ignore[arg-type]


# ---- file formats ---------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".json", ".yml", ".yaml"])
@pytest.mark.parametrize("dist", [None, DIST], ids=["pinhole", "distorted"])
def test_round_trip_exact(tmp_path: Path, suffix: str, dist: np.ndarray | None) -> None:
    cam = _general_camera(dist)
    path = tmp_path / f"cam{suffix}"
    save_camera(cam, path)
    loaded = load_camera(path)
    assert loaded == cam  # bitwise equal arrays
    assert (loaded.dist is None) == (dist is None)


@pytest.mark.parametrize("dist", [None, DIST, np.array([0.1, -0.02, 0.0, 1e-5, 0.0])],
                         ids=["pinhole", "distorted", "no-k3"])
def test_round_trip_toml(tmp_path: Path, dist: np.ndarray | None) -> None:
    cam = _general_camera(dist)
    path = tmp_path / "Calib_test.toml"
    save_camera(cam, path, name="front")
    loaded = load_camera(path, "front")
    # Pose2Sim stores R as a Rodrigues vector: exact except for R's last bits.
    np.testing.assert_array_equal(loaded.K, cam.K)
    np.testing.assert_array_equal(loaded.t, cam.t)
    assert (loaded.width, loaded.height) == (cam.width, cam.height)
    if dist is None:
        assert loaded.dist is None
    else:
        np.testing.assert_array_equal(loaded.dist, dist)
    np.testing.assert_allclose(loaded.R, cam.R, rtol=0, atol=1e-14)
    text = path.read_text()
    assert "[metadata]" in text and "fisheye = false" in text
    n_dist = len(text.split("distortions = [")[1].split("]")[0].split(","))
    assert n_dist == (5 if dist is not None and dist[4] != 0 else 4)


def test_multi_camera_toml_and_json(tmp_path: Path) -> None:
    cams = {
        "cam_01": _general_camera(DIST),
        "cam 2": Camera.look_at([0.0, -5.0, 1.5], [0.0, 0.0, 1.0], 50.0, 320, 240),
    }
    for suffix in (".toml", ".json"):
        path = tmp_path / f"calib{suffix}"
        save_cameras(cams, path)
        loaded = load_cameras(path)
        assert list(loaded) == list(cams)
        for name, cam in cams.items():
            np.testing.assert_allclose(loaded[name].R, cam.R, rtol=0, atol=1e-14)
            if suffix == ".json":
                assert loaded[name] == cam
        with pytest.raises(CameraError, match=r"holds 2 cameras \(cam_01, cam 2\): pick one with --camera-name"):
            load_camera(path)
        assert load_camera(path, "cam_01") == loaded["cam_01"]
        assert load_camera(path, "cam 2") == loaded["cam 2"]
        with pytest.raises(CameraError, match="no camera named 'nope'"):
            load_camera(path, "nope")
    with pytest.raises(CameraError, match="one camera|not '.yml'"):
        save_cameras(cams, tmp_path / "calib.yml")


def test_opencv_yaml_as_written_by_filestorage(tmp_path: Path) -> None:
    # Layout and number formatting as cv::FileStorage writes them (5-coefficient dist, rvec + tvec).
    text = """%YAML:1.0
---
image_width: 1920
image_height: 1080
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.4001234567890123e+03, 0., 9.6050000000000000e+02, 0.,
       1.4009876543210987e+03, 5.4025000000000000e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.2e-01, 3.4e-02, 1.0e-05, -2.0e-04, 0. ]
rvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 1.2, -0.3, 0.1 ]
tvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0.5, 1.5, 4. ]
"""
    path = tmp_path / "calib.yml"
    path.write_text(text)
    cam = load_camera(path)
    assert (cam.width, cam.height) == (1920, 1080)
    assert cam.K[0, 0] == 1400.1234567890123 and cam.K[1, 2] == 540.25
    np.testing.assert_array_equal(cam.dist, [-0.12, 0.034, 1e-5, -2e-4, 0.0])
    np.testing.assert_allclose(cam.R, axis_angle_to_matrix(np.array([1.2, -0.3, 0.1])), atol=1e-15)
    np.testing.assert_array_equal(cam.t, [0.5, 1.5, 4.0])


def test_opencv_yaml_alternative_keys(tmp_path: Path) -> None:
    text = """%YAML:1.0
---
width: 640
height: 480
K: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]
D: [ 0.1, 0.01, 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0., 0.5 ]
t: [ 1., 2., 3. ]
"""
    path = tmp_path / "cam.yaml"
    path.write_text(text)
    cam = load_camera(path)
    np.testing.assert_array_equal(cam.dist, [0.1, 0.01, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(cam.R, axis_angle_to_matrix(np.array([0.0, 0.0, 0.5])), atol=1e-15)


def test_sports2d_demo_calibration() -> None:
    if not SPORTS2D_CALIB.exists():
        pytest.skip("shared data not available")
    cam = load_camera(SPORTS2D_CALIB)
    assert (cam.width, cam.height) == (1768, 994)
    assert cam.K[0, 0] == pytest.approx(2520.0897058227038)
    assert cam.dist is None
    assert load_cameras(SPORTS2D_CALIB).keys() == {"demo"}
    assert load_camera(SPORTS2D_CALIB, "demo") == cam
    # z-up world, camera 10 m out on +x, looking along -x, 1.71 m above the floor.
    np.testing.assert_allclose(cam.center, [10.0, 3.508, 1.713], atol=2e-3)
    np.testing.assert_allclose(cam.forward, [-1.0, 0.0, 0.0], atol=1e-6)
    foot, _ = cam.project([0.0, 0.0, 0.0])
    head, _ = cam.project([0.0, 0.0, 1.7])
    assert head[1] < foot[1] and abs(head[0] - foot[0]) < 1.0
    step, _ = cam.project([0.0, 1.0, 0.0])
    assert step[0] > foot[0] + 200  # world +y is image right


def _voxelpose_project(camera: dict, x_world_mm: np.ndarray) -> np.ndarray:
    """VoxelPose's documented model: x_cam = R (x - T), radial k, tangential p."""
    R, T = np.asarray(camera["R"]), np.asarray(camera["T"]).reshape(3)
    k, p = np.asarray(camera["k"]).ravel(), np.asarray(camera["p"]).ravel()
    xc = (x_world_mm - T) @ R.T
    x, y = xc[:, 0] / xc[:, 2], xc[:, 1] / xc[:, 2]
    r2 = x * x + y * y
    radial = 1 + k[0] * r2 + k[1] * r2**2 + k[2] * r2**3
    tan = p[0] * y + p[1] * x
    xd = x * (radial + 2 * tan) + p[1] * r2
    yd = y * (radial + 2 * tan) + p[0] * r2
    return np.stack([camera["fx"] * xd + camera["cx"], camera["fy"] * yd + camera["cy"]], -1)


def test_voxelpose_convention_with_distortion(tmp_path: Path) -> None:
    R = axis_angle_to_matrix(np.array([1.5, 0.2, -0.3]))
    raw = {"cam0": {"R": R.tolist(), "T": [[1500.0], [-4000.0], [1800.0]], "fx": 900.0, "fy": 910.0,
                    "cx": 500.0, "cy": 380.0, "k": [[-0.2], [0.05], [0.01]], "p": [[1e-3], [-2e-3]]}}
    path = tmp_path / "vp.json"
    path.write_text(json.dumps(raw))
    with pytest.raises(CameraError, match="image_size"):
        load_cameras(path)
    cam = load_camera(path, image_size=(1000, 760))
    np.testing.assert_allclose(cam.center, [1.5, -4.0, 1.8], atol=1e-12)
    pts = _points_in_view(cam, 20, seed=6)
    np.testing.assert_allclose(cam.project(pts)[0], _voxelpose_project(raw["cam0"], pts * 1000.0),
                               rtol=0, atol=1e-8)


@pytest.mark.parametrize(
    ("path", "size", "n", "probe"),
    [(CAMPUS_CALIB, (360, 288), 3, [3.0, 3.0, 1.0]), (SHELF_CALIB, (1032, 776), 5, [0.0, 0.0, 1.0])],
    ids=["campus", "shelf"],
)
def test_voxelpose_files(path: Path, size: tuple[int, int], n: int, probe: list[float]) -> None:
    if not path.exists():
        pytest.skip("shared data not available")
    cams = load_cameras(path, image_size=size)
    raw = json.loads(path.read_text())
    assert list(cams) == [str(i) for i in range(n)]
    for name, cam in cams.items():
        np.testing.assert_allclose(cam.center, np.ravel(raw[name]["T"]) / 1000.0, atol=1e-4)
        assert 0.5 < cam.center[2] < 3.0  # cameras mounted 1-3 m above the floor (z up)
        assert cam.R[1] @ [0.0, 0.0, 1.0] < -0.8  # image "down" is world -z
        pix, _ = cam.project(probe)
        assert cam.in_image(pix)  # the capture area is seen by every camera
        np.testing.assert_allclose(pix, _voxelpose_project(raw[name], np.array([probe]) * 1000.0)[0],
                                   atol=1e-6)


# ---- file errors ----------------------------------------------------------------------------


def _good_json() -> dict:
    cam = _simple_camera(DIST)
    return {"K": cam.K.tolist(), "R": cam.R.tolist(), "t": cam.t.tolist(), "width": 100, "height": 80,
            "dist": DIST.tolist()}


@pytest.mark.parametrize(
    ("mutate", "pattern"),
    [
        (lambda d: d.pop("K"), r"missing field 'K'"),
        (lambda d: d.pop("height"), r"missing field 'height'"),
        (lambda d: d.update(t=[1.0, 2.0]), r"field 't' must hold 3 numbers, got 2"),
        (lambda d: d.update(width=12.5), r"field 'width' must be an integer"),
        (lambda d: d.update(dist=[0.1, 0.2]), r"field 'dist' needs 4 or 5"),
        (lambda d: d.update(R=[[1, 0, 0], [0, 1, 0], [0, 0.3, 1]]), r"R: not orthonormal"),
        (lambda d: d.update(K=[[-5, 0, 1], [0, 5, 1], [0, 0, 1]]), r"K: focal length fx"),
    ],
)
def test_json_errors_name_file_and_field(tmp_path: Path, mutate, pattern: str) -> None:
    data = _good_json()
    mutate(data)
    path = tmp_path / "broken_cam.json"
    path.write_text(json.dumps(data))
    with pytest.raises(CameraError, match=pattern) as info:
        load_camera(path)
    assert "broken_cam.json" in str(info.value)


@pytest.mark.parametrize(
    ("name", "content", "pattern"),
    [
        ("junk.json", "{not json", r"not valid JSON"),
        ("junk.json", "[1, 2, 3]", r"top level"),
        ("junk.toml", "this is = = not toml", r"not valid TOML"),
        ("junk.toml", "[metadata]\nerror = 0.0\n", r"no camera sections"),
        ("junk.toml", '[cam]\nname = "cam"\nsize = [10, 10]\n', r"\[cam\]: missing field 'distortions'"),
        ("junk.yml", "%YAML:1.0\n---\nK: [1, 2\n", r"not valid OpenCV YAML"),
        ("junk.yml", "%YAML:1.0\n---\n- a\n- b\n", r"expected a YAML mapping"),
        ("junk.yml", "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n"
                     "   dt: d\n   data: [ 1., 2. ]\n", r"2 values for a 3x3 matrix"),
        ("junk.yml", "%YAML:1.0\n---\nimage_width: 10\nimage_height: 10\n"
                     "K: [1., 0., 5., 0., 1., 5., 0., 0., 1.]\nT: [0., 0., 0.]\n", r"missing field 'R'"),
        ("junk.bin", "\u0000\u0001 binary garbage", r"unrecognised camera file format"),
        ("junk", "hello world\n", r"unrecognised camera file format"),
    ],
)
def test_garbage_files_raise_camera_error(tmp_path: Path, name: str, content: str, pattern: str) -> None:
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(CameraError, match=pattern) as info:
        load_cameras(path)
    assert name in str(info.value)


def test_undecodable_file_and_fisheye(tmp_path: Path) -> None:
    path = tmp_path / "binary.json"
    path.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(CameraError, match="binary.json"):
        load_camera(path)
    toml = tmp_path / "Calib_fish.toml"
    save_camera(_general_camera(DIST), toml, name="fish")
    toml.write_text(toml.read_text().replace("fisheye = false", "fisheye = true"))
    with pytest.raises(CameraError, match=r"Calib_fish.toml \[fish\]: field 'fisheye'"):
        load_camera(toml)


def test_save_unknown_suffix(tmp_path: Path) -> None:
    with pytest.raises(CameraError, match="unknown camera file suffix"):
        save_camera(_simple_camera(), tmp_path / "cam.txt")


def test_normalized_coordinates_invert_projection_with_distortion():
    cam = Camera.look_at([0.5, -3.0, 1.4], [0.0, 0.0, 1.0], 60.0, 1280, 720, dist=[-0.05, 0.01, 0.001, -0.001, 0.0])
    pts = np.array([[0.1, 0.2, 1.0], [-0.4, 0.1, 0.3], [0.3, -0.2, 1.7]])
    px, _ = cam.project(pts)
    x_cam = cam.to_camera(pts)
    np.testing.assert_allclose(cam.normalized_coordinates(px), x_cam[:, :2] / x_cam[:, 2:], atol=1e-9)
