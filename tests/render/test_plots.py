"""PNG plots of a real estimate (the shipped CMU walk, synthetic keypoints, real MuJoCo) and scene footprints."""

import math
import struct

import numpy as np
import pytest
from matplotlib.image import imread

from embodied_pose.demo import demo_clip_path
from embodied_pose.estimator import EstimatorConfig, estimate_sequence
from embodied_pose.metrics.plausibility import plausibility_series
from embodied_pose.motion.placement import place_in_scene
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.observe.synthetic import sample_camera, synthesize
from embodied_pose.render.plots import (
    PLOT_FILES,
    TIME_PLOT_SIZE_PX,
    TRAJECTORY_SIZE_PX,
    PlotError,
    primitive_footprint,
    write_plots,
)
from embodied_pose.scene import Box, Capsule, Cylinder, Scene, Sphere, builtin_scene

FRAMES = 30
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SHADE_FAILED = np.array([245, 201, 201]) / 255  # tab:red at alpha 0.25 over white


@pytest.fixture(scope="module")
def case():
    scene = builtin_scene("office")
    motion = place_in_scene(retarget_file(demo_clip_path()), scene)
    camera, _ = sample_camera(motion, np.random.default_rng(2), scene)
    kp = synthesize(motion, camera, scene, seed=2).keypoints.ep12()[:FRAMES]
    res = estimate_sequence(kp, camera, scene, motion.body, fps=motion.fps, init=motion.pose[0])
    return scene, motion, camera, kp, res


def png_size(path) -> tuple[int, int]:
    """(width, height) from the PNG header."""
    data = path.read_bytes()[:24]
    assert data[:8] == PNG_SIGNATURE and data[12:16] == b"IHDR", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


def assert_not_blank(path) -> np.ndarray:
    img = imread(path)[..., :3]
    non_white = np.any(img < 0.95, axis=-1).mean()
    assert non_white > 0.03, f"{path.name}: only {non_white:.1%} of the pixels are drawn"
    assert img.std() > 0.05
    return img


def count_colour(img: np.ndarray, colour: np.ndarray, tol: float = 3 / 255) -> int:
    return int(np.all(np.abs(img - colour) <= tol, axis=-1).sum())


def test_plots_of_a_real_estimate_are_valid_pngs_of_the_right_size(case, tmp_path):
    scene, _, _, _, res = case
    paths = write_plots(tmp_path / "plots", res, scene, plausibility_series(res, scene))
    assert [p.name for p in paths] == list(PLOT_FILES)
    for path in paths:
        assert path.parent == tmp_path / "plots" and path.is_file()
        expected = TRAJECTORY_SIZE_PX if path.name == "trajectory.png" else TIME_PLOT_SIZE_PX
        assert png_size(path) == expected, path.name
        assert_not_blank(path)


def test_failed_frames_are_shaded_and_marked(case, tmp_path):
    scene, _, _, _, res = case
    series = plausibility_series(res, scene)
    clean = dict(series, failed=np.zeros(FRAMES, bool))
    marked = dict(series, failed=np.arange(FRAMES) % 10 == 5)  # three lost-balance frames
    for name, s in (("clean", clean), ("marked", marked)):
        write_plots(tmp_path / name, res, scene, s)
    for plot in ("joint_heights.png", "penetration.png", "residual_force.png", "acceleration.png", "contacts.png"):
        # each shaded frame is a band about 30 px wide over the axes' height (antialiased red lines add a few)
        shaded = [count_colour(imread(tmp_path / name / plot)[..., :3], SHADE_FAILED) for name in ("clean", "marked")]
        assert shaded[1] > shaded[0] + 3000, (plot, shaded)
    red = np.array([214, 39, 40]) / 255  # the crosses on the trajectory
    assert count_colour(imread(tmp_path / "marked" / "trajectory.png")[..., :3], red, 10 / 255) > \
        count_colour(imread(tmp_path / "clean" / "trajectory.png")[..., :3], red, 10 / 255) + 50


def test_kinematic_result_with_a_lost_person_plots(case, tmp_path):
    scene, motion, camera, kp, _ = case
    kp = kp.copy()
    kp[10:16] = np.nan  # six frames without a person: coasted
    res = estimate_sequence(kp, camera, scene, motion.body, fps=motion.fps, init=motion.pose[0],
                            config=EstimatorConfig(physics=False))
    series = plausibility_series(res, scene)
    assert np.isnan(series["residual_force"]).all() and series["coasted"][10:16].all()
    for path in write_plots(tmp_path, res, scene, series):
        assert png_size(path) in (TRAJECTORY_SIZE_PX, TIME_PLOT_SIZE_PX)
        assert_not_blank(path)


def test_every_primitive_type_and_the_empty_room_plot(case, tmp_path):
    _, _, _, _, res = case
    tilted = (math.cos(0.4), math.sin(0.4), 0.0, 0.0)  # 0.8 rad about x
    room = Scene((Box((1.5, 0.5, 0.4), (0.3, 0.6, 0.4), yaw=0.5, name="cabinet"),
                  Cylinder((-1.0, -0.5, 0.3), radius=0.25, half_height=0.3, quat=tilted, name="barrel"),
                  Sphere((0.5, -1.5, 0.3), radius=0.3),
                  Capsule((-1.5, 1.0, 0.1), (-0.5, 1.5, 0.1), radius=0.1, name="rail")), name="all kinds")
    for name, scene in (("all", room), ("empty", builtin_scene("empty"))):
        series = plausibility_series(res, scene)
        path = write_plots(tmp_path / name, res, scene, series)[0]
        assert png_size(path) == TRAJECTORY_SIZE_PX
        assert_not_blank(path)


def polygon_area(poly: np.ndarray) -> float:
    x, y = poly.T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))  # > 0 counter-clockwise


def test_primitive_footprints_are_the_floor_projections():
    box = primitive_footprint(Box((1.0, 2.0, 0.5), (0.3, 0.6, 0.5), yaw=0.7))
    assert len(box) == 4 and polygon_area(box) == pytest.approx(4 * 0.3 * 0.6)
    np.testing.assert_allclose(box.mean(axis=0), [1.0, 2.0])
    np.testing.assert_allclose(sorted(np.linalg.norm(box - [1.0, 2.0], axis=1)), [math.hypot(0.3, 0.6)] * 4)
    disc = math.pi * 0.25**2 * (72 / (2 * math.pi)) * math.sin(2 * math.pi / 72)  # inscribed 72-gon
    assert polygon_area(primitive_footprint(Cylinder((0, 0, 0.5), 0.25, 0.5))) == pytest.approx(disc)
    assert polygon_area(primitive_footprint(Sphere((3, 0, 1.0), 0.25))) == pytest.approx(disc)
    # a horizontal capsule: a 1 m x 0.5 m rectangle with two half discs
    capsule = primitive_footprint(Capsule((0, 0, 0.3), (1, 0, 0.3), 0.25))
    assert polygon_area(capsule) == pytest.approx(1.0 * 0.5 + disc, rel=1e-3)
    # a cylinder lying on its side (axis along y) shadows a 0.5 m x 1 m rectangle
    lying = primitive_footprint(Cylinder((0, 0, 0.25), 0.25, 0.5, quat=(math.sqrt(0.5), math.sqrt(0.5), 0, 0)))
    np.testing.assert_allclose([np.ptp(lying[:, 0]), np.ptp(lying[:, 1])], [0.5, 1.0], atol=1e-9)


def test_series_that_do_not_fit_are_a_clear_error(case, tmp_path):
    scene, _, _, _, res = case
    series = plausibility_series(res, scene)
    with pytest.raises(PlotError, match="'accel'"):
        write_plots(tmp_path, res, scene, {k: v for k, v in series.items() if k != "accel"})
    with pytest.raises(PlotError, match=r"'failed' must be \(T,\) = \(30,\), got \(29,\)"):
        write_plots(tmp_path, res, scene, dict(series, failed=series["failed"][:-1]))
    assert not list(tmp_path.iterdir())  # nothing written
