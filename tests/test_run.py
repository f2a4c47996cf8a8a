import json
from pathlib import Path

import numpy as np
import pytest

from embodied_pose.body.keypoints import keypoints_present
from embodied_pose.camera import Camera, load_camera, save_camera
from embodied_pose.observe.keypoint_file import KeypointSequence
from embodied_pose.result import load_result
from embodied_pose.run import (
    RunError,
    RunOptions,
    camera_from_file,
    run_video,
)

SPORTS2D = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "video" / "sports2d_demo"
HAVE_SPORTS2D = (SPORTS2D / "demo.mp4").is_file()


def _keypoints(width: int = 640, height: int = 360, frames: int = 3) -> KeypointSequence:
    kp = np.zeros((frames, 12, 3))
    kp[..., 0], kp[..., 1], kp[..., 2] = width / 2, height / 2, 1.0
    return KeypointSequence(kp, "ep12", 30.0, width, height)


def test_present_keypoints_need_finite_pixels_and_confidence():
    kp = _keypoints().keypoints.copy()
    kp[1, :7, :2] = np.nan
    kp[2, :6, 2] = 0.05
    assert keypoints_present(kp).sum(axis=1).tolist() == [12, 5, 6]


@pytest.mark.parametrize("bad, match", [
    (dict(height=-1.0), "--height"), (dict(mass=-5.0), "--mass"), (dict(fps=0.0), "--fps"),
    (dict(focal_px=-1.0), "--focal"), (dict(fov_deg=0.0), "--fov"), (dict(focal_px=900.0, fov_deg=60.0), "not both"),
    (dict(camera="cam.toml", focal_px=900.0), "auto only"), (dict(camera_name="cam_01"), "camera file"),
    (dict(camera_height=0.0), "--camera-height must be"), (dict(camera_height=float("nan")), "--camera-height"),
    (dict(camera="cam.toml", camera_height=1.6), "--camera-height applies to --camera auto only"),
])
def test_bad_options_fail_before_anything_runs(bad, match):
    with pytest.raises(RunError, match=match):
        RunOptions(**bad)


def test_camera_file_for_another_resolution_is_rescaled(tmp_path):
    cam = Camera.look_at([4.0, 0.0, 1.5], [0.0, 0.0, 1.0], 60.0, 1280, 720)
    save_camera(cam, tmp_path / "cam.json")
    camera, notes = camera_from_file(tmp_path / "cam.json", 640, 360)
    assert (camera.width, camera.height) == (640, 360)
    np.testing.assert_allclose(camera.K[:2], cam.K[:2] * 0.5)
    np.testing.assert_allclose(camera.R, cam.R)
    assert "1280x720" in notes[0]
    with pytest.raises(RunError, match="another aspect ratio"):
        camera_from_file(tmp_path / "cam.json", 640, 640)
    with pytest.raises(RunError, match="no such file"):
        camera_from_file(tmp_path / "missing.json", 640, 360)


def test_a_file_with_several_cameras_needs_a_name(tmp_path):
    from embodied_pose.camera import save_cameras

    a = Camera.look_at([4.0, 0.0, 1.5], [0.0, 0.0, 1.0], 60.0, 640, 360)
    b = Camera.look_at([0.0, 4.0, 1.5], [0.0, 0.0, 1.0], 60.0, 640, 360)
    save_cameras({"left": a, "right": b}, tmp_path / "rig.toml")
    with pytest.raises(RunError, match="2 cameras .*left, right.*--camera-name"):
        camera_from_file(tmp_path / "rig.toml", 640, 360)
    camera, _ = camera_from_file(tmp_path / "rig.toml", 640, 360, name="right")
    np.testing.assert_allclose(camera.center, b.center, atol=1e-6)
    with pytest.raises(RunError, match="no camera named 'middle'"):
        camera_from_file(tmp_path / "rig.toml", 640, 360, name="middle")


def test_a_video_without_a_person_is_a_clear_error(tmp_path):
    cv2 = pytest.importorskip("cv2")
    folder = tmp_path / "empty_room"
    folder.mkdir()
    for i in range(4):
        cv2.imwrite(str(folder / f"{i:03d}.png"), np.full((240, 320, 3), 128, np.uint8))
    with pytest.raises(RunError, match="a person was found in 0 of 4 frames, but in none with 8"):
        run_video(folder, tmp_path / "out", RunOptions(camera="auto", progress=False), echo=lambda s: None)


@pytest.mark.skipif(not HAVE_SPORTS2D, reason="shared Sports2D video not present")
def test_run_on_real_frames_writes_every_output(tmp_path):
    """20 frames of the Sports2D clip (downscaled to half size; the calibration is rescaled), the walker
    picked with --person: detections, camera, result, metrics, both videos, plots and the report."""
    cv2 = pytest.importorskip("cv2")
    folder = tmp_path / "frames"
    folder.mkdir()
    cap = cv2.VideoCapture(str(SPORTS2D / "demo.mp4"))
    i = 0
    while i < 100:
        ok, frame = cap.read()
        assert ok
        if i >= 80:
            cv2.imwrite(str(folder / f"frame_{i:04d}.png"), cv2.resize(frame, (884, 497), interpolation=cv2.INTER_AREA))
        i += 1
    cap.release()
    out = tmp_path / "out"
    options = RunOptions(camera=str(SPORTS2D / "Calib_demo.toml"), person=(560.0, 374.0), progress=False)
    summary = run_video(folder, out, options, echo=lambda s: None)
    for name in ("keypoints.json", "camera.json", "result.npz", "metrics.json", "overlay.mp4", "scene.mp4",
                 "report.html"):
        assert (out / name).is_file(), name
    assert len(list((out / "plots").glob("*.png"))) >= 5
    assert summary.frames == 20 and summary.detected_frames == 20 and not summary.detector_cached
    assert summary.init_frame == 0 and not summary.frames_without_person
    assert load_camera(out / "camera.json").width == 884
    result = load_result(out / "result.npz")
    assert result.joints.shape == (20, 24, 3)
    # the walker is ~10 m in front of the camera (x ~ 0 in the calibration's frame), on the floor
    assert np.all(np.abs(result.joints[:, 0, 0]) < 3.0)
    assert np.all(result.joints[:, :, 2].min(axis=1) > -0.1)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["run"]["frames"] == 20 and "ground_pen_freq" in metrics["metrics"]
    assert {"metrics", "report", "overlay", "scene"} <= set(metrics["run"]["files"])
    # the walker, not the man on the roof: the left-most detected hip stays right of the building
    kp = json.loads((out / "keypoints.json").read_text())["keypoints"]
    hips = np.array([[p[0] for p in frame[23:25]] for frame in kp])
    assert hips.min() > 884 * 0.5
    again = run_video(folder, out, RunOptions(**{**options.__dict__, "renders": False}), echo=lambda s: None)
    assert again.detector_cached


def test_pixels_beyond_the_frame_edge_are_outside():
    from embodied_pose.camera import pixels_in_image

    px = np.array([[[10.0, 10.0], [-3.0, 10.0], [639.0, 359.0], [650.0, 20.0], [np.nan, np.nan]]])
    assert pixels_in_image(px, 640, 360).tolist() == [[True, False, True, False, False]]


def test_auto_camera_notes_say_what_is_uncertain_and_what_to_pass():
    """A person standing still: the run's notes carry the estimate's warnings; a default height is said."""
    from embodied_pose.run import auto_camera_for

    seq = _standing_keypoints()
    _, figures, notes = auto_camera_for(seq, 1.75, focal_px=1400.0, height_given=False)
    assert figures["height_given"] is False and figures["warnings"]
    assert "a default: give --height" in notes[0]
    assert any("weakly determined" in n and "--camera-height" in n for n in notes[1:])
    _, measured, notes = auto_camera_for(seq, 1.75, focal_px=1400.0, camera_height=1.8)
    assert measured["cues"]["camera_height_from"] == "measured"
    assert abs(measured["camera_height"] - 1.8) < 0.15


def _standing_keypoints() -> KeypointSequence:
    """A still upright 'person' 3 m in front of a 1.8 m high camera pitched 20 deg down (portrait)."""
    from embodied_pose.camera_auto import auto_camera, point_heights

    camera = auto_camera(1.8, 20.0, 5.0, 1400.0, 1080, 1920)
    z = point_heights(1.75)
    rng = np.random.default_rng(0)
    frames = 90
    kp3 = np.zeros((frames, 12, 3))
    for m, idx in enumerate(([10, 11], [8, 9], [7], [0, 1, 2])):
        kp3[:, idx, 0] = 3.0
        kp3[:, idx, 2] = z[m]
    kp3[:, [1, 3, 5, 8, 10], 1] -= 0.1  # right side
    kp3[:, [2, 4, 6, 9, 11], 1] += 0.1
    kp3[:, [3, 4], 2] = 1.1
    kp3[:, [5, 6], 2] = 0.85
    px, _ = camera.project(kp3 + rng.normal(0.0, 0.005, kp3.shape))
    return KeypointSequence(np.concatenate([px, np.ones((frames, 12, 1))], axis=-1), "ep12", 30.0, 1080, 1920)


def test_a_bad_controller_fails_before_anything_runs(tmp_path):
    from embodied_pose.control.learned import ControllerWeightsError

    with pytest.raises(ControllerWeightsError, match="missing.npz: no such controller weights file"):
        RunOptions(humanoid_controller=str(tmp_path / "missing.npz"))
