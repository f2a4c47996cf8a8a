"""Tests for `--camera auto` (embodied_pose.camera_auto) on synthetic walking keypoints.

Tolerances come from bench/bench_camera_auto.py and from these very sequences over more seeds, with
margin. The shipped 2.9 s walk played back and forth four times (11 s), 8 sampled cameras: with the focal
known, height error 0.02 m typical and 0.15 m at worst, pitch 1.6 deg at worst, roll 0.25 deg at worst;
with the 60 deg FOV prior, height 0.06 m, pitch 3.2 deg, roll 0.25 deg at worst. One short straight walk
is weaker (the shipped clip alone, 6 cameras: median 0.17 m, 1.7 deg, 1.3 deg; the bench over all CMU
walks: median 0.10 m, 0.9 deg, 0.5 deg, 90th percentile 0.36 m, 3.1 deg, 1.4 deg).
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from embodied_pose.body.rotations import elementary_rotation
from embodied_pose.camera import Camera
from embodied_pose.camera_auto import (
    AutoCamera,
    AutoCameraConfig,
    AutoCameraError,
    auto_camera,
    camera_attitude,
    estimate_camera,
    point_heights,
)
from embodied_pose.demo import demo_clip_path
from embodied_pose.motion.motion import Motion
from embodied_pose.motion.placement import move_motion
from embodied_pose.motion.retarget import body_stature, retarget_file
from embodied_pose.observe.keypoint_file import KeypointSequence
from embodied_pose.observe.synthetic import sample_camera, synthesize

SPORTS2D = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "video" / "sports2d_demo"


@functools.lru_cache(maxsize=1)
def shipped_walk() -> Motion:
    return retarget_file(demo_clip_path())


def rolled(camera: Camera, roll_deg: float) -> Camera:
    Rz = elementary_rotation("z", -math.radians(roll_deg))
    return Camera(K=camera.K, R=Rz @ camera.R, t=Rz @ camera.t, width=camera.width, height=camera.height)


def back_and_forth(clip: Motion, times: int) -> Motion:
    """The clip walked `times` times, each time back the way it came (turned by 180 deg at the end)."""
    poses, pos = [], np.zeros(2)
    for k in range(times):
        moved = move_motion(clip, math.pi * (k % 2), np.zeros(2))
        moved = move_motion(moved, 0.0, pos - moved.pose[0, :2])
        poses.append(moved.pose)
        pos = moved.pose[-1, :2] + (0.3, 0.0)  # a little to the side, not on the same line
    return Motion(np.concatenate(poses), clip.fps, clip.body, "back_and_forth")


def observe(motion: Motion, seed: int) -> tuple[Camera, KeypointSequence]:
    """A sampled camera (random roll in +-10 deg) and its corrupted ep12 keypoints of the motion."""
    rng = np.random.default_rng(seed)
    camera, _ = sample_camera(motion, rng)
    camera = rolled(camera, rng.uniform(-10.0, 10.0))
    return camera, synthesize(motion, camera, seed=seed).keypoints


def errors(est: AutoCamera, camera: Camera) -> tuple[float, float, float]:
    truth = camera_attitude(camera)
    return (abs(est.camera_height - truth["camera_height"]), abs(est.pitch_deg - truth["pitch_deg"]),
            abs(est.roll_deg - truth["roll_deg"]))


def upright_line_keypoints(camera: Camera, height: float = 1.75, frames: int = 60) -> KeypointSequence:
    """A rigid upright 'person': the model points exactly at their heights above a floor point that walks
    away from the camera and across the image."""
    z = point_heights(height)
    t = np.linspace(0.0, 1.0, frames)[:, None]
    floor = np.concatenate([3.0 + 3.0 * t, -1.0 + 2.0 * t, 0.0 * t], axis=1)
    kp3 = np.zeros((frames, 12, 3))
    for m, idx in enumerate(([10, 11], [8, 9], [7], [0, 1, 2])):
        kp3[:, idx] = (floor + [0.0, 0.0, z[m]])[:, None]
    kp3[:, 3:7] = kp3[:, [7]]  # arms hanging: elbows and wrists at the hips
    facing_shoulders(kp3, camera, height)
    px, _ = camera.project(kp3)
    return KeypointSequence(np.concatenate([px, np.ones((frames, 12, 1))], axis=-1), "ep12", 30.0, camera.width,
                            camera.height)


def facing_shoulders(kp3: np.ndarray, camera: Camera, height: float) -> None:
    """Put the shoulders (ep12 1 right, 2 left) of kp3 (T, 12, 3) the model's half shoulder width to each
    side of the neck, the body facing the camera."""
    from embodied_pose.camera_auto import SHOULDER_HALF_WIDTH

    w = SHOULDER_HALF_WIDTH * height
    to_cam = camera.center[:2] - kp3[:, 0, :2]
    psi = np.arctan2(to_cam[:, 1], to_cam[:, 0])
    left = np.stack([-np.sin(psi), np.cos(psi), 0.0 * psi], axis=1)
    kp3[:, 1] = kp3[:, 0] - w * left
    kp3[:, 2] = kp3[:, 0] + w * left


# ---------------------------------------------------------------------------------------------- geometry


def test_attitude_round_trip_and_roll_sign():
    cam = auto_camera(1.6, 12.0, -4.0, 900.0, 1280, 720)
    att = camera_attitude(cam)
    assert att["camera_height"] == pytest.approx(1.6)
    assert att["pitch_deg"] == pytest.approx(12.0)
    assert att["roll_deg"] == pytest.approx(-4.0)
    assert att["heading_deg"] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(cam.center, [0.0, 0.0, 1.6], atol=1e-12)
    # a look-at camera has no roll; positive roll turns the horizon counter-clockwise in the image
    level = Camera.look_at([0.0, 0.0, 1.5], [5.0, 2.0, 1.0], 60.0, 1280, 720)
    assert camera_attitude(level)["roll_deg"] == pytest.approx(0.0, abs=1e-9)
    tilted = rolled(level, 5.0)
    assert camera_attitude(tilted)["roll_deg"] == pytest.approx(5.0)
    far = level.center + 50.0 * level.forward
    left_right = np.array([far + 10.0 * level.R[0], far - 10.0 * level.R[0]])  # image right, image left
    (u_r, v_r), (u_l, v_l) = tilted.project(left_right)[0]
    assert u_r > u_l and v_r < v_l


def test_point_heights_follow_the_body_model_and_the_format():
    z = point_heights(1.75)
    np.testing.assert_allclose(z / 1.75, [0.039, 0.285, 0.540, 0.810], atol=1e-3)
    assert point_heights(1.75, "coco17")[2] == pytest.approx(0.525 * 1.75)  # mid-hip = mean of the hips
    np.testing.assert_allclose(point_heights(1.5), point_heights(1.75) * 1.5 / 1.75)


def test_exact_upright_person_gives_the_camera():
    camera = rolled(Camera.look_at([0.0, 0.0, 1.3], [5.0, 0.0, 0.8], 60.0, 1280, 720), 3.0)
    est = estimate_camera(upright_line_keypoints(camera), 1.75, focal_px=float(camera.K[0, 0]))
    h, pitch, roll = errors(est, camera)
    # the priors (pitch 10 +- 20 deg, the body's proportions) pull a noise-free fit by about a centimetre
    assert h < 0.02 and pitch < 0.2 and roll < 0.25, (h, pitch, roll)
    assert est.residual_px < 0.1
    assert est.frames_used == 60
    assert est.focal_source == "given"
    # the returned camera reproduces the observations (world frame: camera at (0, 0, h), heading +x)
    assert camera_attitude(est.camera)["heading_deg"] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(est.camera.center, [0.0, 0.0, est.camera_height], atol=1e-12)


# ---------------------------------------------------------------------------------------------- synthetic walks


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_recovers_a_sampled_camera_from_a_long_walk(seed):
    clip = shipped_walk()
    motion = back_and_forth(clip, 4)
    camera, kp = observe(motion, seed)
    stature = body_stature(clip.body)
    known = estimate_camera(kp, stature, focal_px=float(camera.K[0, 0]))
    h, pitch, roll = errors(known, camera)
    assert h < 0.25 and pitch < 2.5 and roll < 0.6, (h, pitch, roll)
    assert known.frames_used > 120  # of 340: the posture tests keep the upright frames
    prior = estimate_camera(kp, stature)  # the 60 deg FOV prior, focal fitted
    h, pitch, roll = errors(prior, camera)
    assert h < 0.2 and pitch < 4.5 and roll < 0.6, (h, pitch, roll)
    assert prior.focal_source == "estimated"
    fov = estimate_camera(kp, stature, fov_deg=math.degrees(camera.fov_x))  # a known field of view
    assert fov.focal_px == pytest.approx(camera.K[0, 0])
    assert errors(fov, camera)[0] < 0.25


def test_short_straight_walk_median_errors():
    clip = shipped_walk()
    stature = body_stature(clip.body)
    errs = []
    for seed in range(6):
        camera, kp = observe(clip, seed)
        errs.append(errors(estimate_camera(kp, stature, focal_px=float(camera.K[0, 0])), camera))
    median = np.median(errs, axis=0)
    assert median[0] < 0.25 and median[1] < 2.5 and median[2] < 3.0, median


def test_bending_frames_do_not_wreck_the_fit():
    clip = shipped_walk()
    motion = back_and_forth(clip, 4)
    camera, kp = observe(motion, 1)
    arr = kp.keypoints.copy()
    rng = np.random.default_rng(5)
    bent = rng.random(len(arr)) < 0.25
    size = np.linalg.norm(arr[:, 0, :2] - arr[:, 10, :2], axis=-1)
    # bending forward: shoulders and neck far in front of the hips and lower
    for k in (0, 1, 2):
        arr[bent, k, 0] += 0.35 * size[bent]
        arr[bent, k, 1] += 0.25 * size[bent]
    seq = KeypointSequence(arr, "ep12", kp.fps, kp.width, kp.height)
    est = estimate_camera(seq, body_stature(clip.body), focal_px=float(camera.K[0, 0]))
    h, pitch, roll = errors(est, camera)
    assert h < 0.15 and pitch < 1.5 and roll < 1.0, (h, pitch, roll)


def test_to_dict_is_strict_json():
    clip = shipped_walk()
    camera, kp = observe(clip, 0)
    est = estimate_camera(kp, body_stature(clip.body))
    d = est.to_dict()
    json.dumps(d, allow_nan=False)
    assert set(d) >= {"camera", "camera_height", "pitch_deg", "roll_deg", "focal_px", "frames_used", "residual_px"}
    back = Camera(K=np.array(d["camera"]["K"]), R=np.array(d["camera"]["R"]), t=np.array(d["camera"]["t"]),
                  width=d["camera"]["width"], height=d["camera"]["height"])
    assert camera_attitude(back)["camera_height"] == pytest.approx(est.camera_height)
    assert "camera auto: height" in est.summary()


# ---------------------------------------------------------------------------------------------- refusals


def test_too_few_frames():
    clip = shipped_walk()
    camera, kp = observe(clip, 0)
    short = KeypointSequence(kp.keypoints[:5], "ep12", kp.fps, kp.width, kp.height)
    with pytest.raises(AutoCameraError, match=r"5 usable frame\(s\) of 5, need at least 10"):
        estimate_camera(short, 1.6)


def test_all_nan_keypoints():
    kp = KeypointSequence(np.full((40, 12, 3), np.nan), "ep12", 30.0, 1280, 720)
    with pytest.raises(AutoCameraError, match=r"0 usable frame\(s\) of 40.*missing keypoints 40"):
        estimate_camera(kp, 1.75)


def test_low_confidence_points_are_missing():
    camera = Camera.look_at([0.0, 0.0, 1.3], [5.0, 0.0, 0.8], 60.0, 1280, 720)
    kp = upright_line_keypoints(camera)
    arr = kp.keypoints.copy()
    arr[:, 10, 2] = 0.05  # right ankle below the 0.1 confidence threshold everywhere: the knees stand in
    assert estimate_camera(KeypointSequence(arr, "ep12", 30.0, 1280, 720), 1.75).cues["frames_no_feet"] == 60
    arr[:, 8, 2] = 0.05  # and the right knee: nothing below the hip
    with pytest.raises(AutoCameraError, match="missing keypoints 60"):
        estimate_camera(KeypointSequence(arr, "ep12", 30.0, 1280, 720), 1.75)


def test_not_upright_frames_are_counted():
    camera = Camera.look_at([0.0, 0.0, 1.3], [5.0, 0.0, 0.8], 60.0, 1280, 720)
    arr = upright_line_keypoints(camera).keypoints.copy()
    arr[:, [0, 1, 2], :2] = arr[:, [10], :2] + [200.0, 0.0]  # shoulders beside the ankles: lying down
    with pytest.raises(AutoCameraError, match="not upright 60"):
        estimate_camera(KeypointSequence(arr, "ep12", 30.0, 1280, 720), 1.75)


def test_camera_below_the_floor_is_refused():
    """Without the camera's height and pitch priors (which keep a fit above the floor) the fit reaches the
    truth, a camera under the floor, and that is refused."""
    camera = Camera.look_at([0.0, 0.0, -0.3], [5.0, 0.0, -0.1], 60.0, 1280, 720)
    with pytest.raises(AutoCameraError, match="on or below the floor"):
        estimate_camera(upright_line_keypoints(camera), 1.75, focal_px=float(camera.K[0, 0]),
                        config=AutoCameraConfig(height_prior=None, pitch_prior=None))


def test_bad_arguments():
    camera = Camera.look_at([0.0, 0.0, 1.3], [5.0, 0.0, 0.8], 60.0, 1280, 720)
    kp = upright_line_keypoints(camera)
    with pytest.raises(AutoCameraError, match="height"):
        estimate_camera(kp, 0.4)
    with pytest.raises(AutoCameraError, match="not both"):
        estimate_camera(kp, 1.75, focal_px=1000.0, fov_deg=60.0)
    with pytest.raises(AutoCameraError, match="focal_px"):
        estimate_camera(kp, 1.75, focal_px=-5.0)
    with pytest.raises(AutoCameraError, match="fov_deg"):
        estimate_camera(kp, 1.75, fov_deg=200.0)


# ---------------------------------------------------------------------------------------------- real video


@pytest.mark.skipif(not (SPORTS2D / "demo.mp4").is_file(), reason="shared Sports2D demo video absent")
def test_real_walk_gives_a_plausible_camera():
    """The Sports2D demo walker (BlazePose through the project's detector and tracker). The walk is across
    the image at ~10 m, the weakly constrained case: Sports2D's own estimate is 1.71 m high and level with
    f = 2520 px; with that focal we get ~3.1 m and ~6 deg, with the FOV prior ~2.2 m and ~3 deg. Only
    plausibility is asserted (the person's true height is unknown; 1.75 m is assumed)."""
    pytest.importorskip("mediapipe")
    from embodied_pose.detect.mediapipe_pose import detect_keypoints
    from embodied_pose.video.frames import open_frames

    seq = detect_keypoints(open_frames(SPORTS2D / "demo.mp4"), person=(1520.0, 760.0), progress=False)
    for kwargs in ({"focal_px": 2520.09}, {}):
        est = estimate_camera(seq, 1.75, **kwargs)
        assert est.frames_used > 100
        assert 1.0 < est.camera_height < 4.0 and abs(est.pitch_deg) < 10.0 and abs(est.roll_deg) < 5.0
        assert est.inlier_fraction > 0.9


# ---------------------------------------------------------------------------------------------- real-footage conditions


def standing_person(seconds: float = 4.0, fps: float = 30.0) -> Motion:
    """The shipped walk's body standing on the floor, arms hanging (the rest pose's arms turned down 75 deg
    about the forward axis at the shoulders), swaying 2 cm, for `seconds`."""
    from embodied_pose.body.skeleton import POSE_DIM
    from embodied_pose.motion.retarget import lowest_foot_points

    body = shipped_walk().body
    T = int(seconds * fps)
    pose = np.zeros((T, POSE_DIM))
    shoulder = {16: -1.0, 17: 1.0}  # SMPL L_shoulder, R_shoulder: rotation vector about +x (rad sign)
    for joint, sign in shoulder.items():
        pose[:, 6 + 3 * (joint - 1)] = sign * np.radians(75.0)
    pose[:, 2] -= float(lowest_foot_points(body, pose[:1]).min())
    t = np.arange(T) / fps
    pose[:, 0] += 0.02 * np.sin(2 * np.pi * 0.3 * t)
    pose[:, 1] += 0.01 * np.sin(2 * np.pi * 0.2 * t)
    return Motion(pose, fps, body, "standing")


def framed(motion: Motion, seed: int, **framing) -> tuple[Camera, KeypointSequence]:
    from embodied_pose.observe.framing import Framing, frame_camera

    rng = np.random.default_rng(seed)
    camera = frame_camera(motion, rng, Framing(pitch_deg=(15.0, 30.0), roll_deg=25.0, **framing))
    return camera, synthesize(motion, camera, seed=seed).keypoints


def test_a_standing_person_is_honestly_uncertain_and_a_measured_camera_height_settles_it():
    motion = standing_person()
    stature = body_stature(motion.body)
    covered, flagged = 0, 0
    for seed in range(4):
        camera, kp = framed(motion, seed, portrait=True)
        truth = camera_attitude(camera)
        est = estimate_camera(kp, stature, focal_px=float(camera.K[0, 0]))
        h, pitch, _ = errors(est, camera)
        covered += h <= 2 * est.std["camera_height"] and pitch <= 2 * est.std["pitch_deg"]
        flagged += any("weakly determined" in w for w in est.warnings)
        assert est.to_dict()["warnings"] == list(est.warnings)
        # with the camera's height measured, the pitch of a person standing still is determined
        known = estimate_camera(kp, stature, focal_px=float(camera.K[0, 0]), camera_height=truth["camera_height"])
        h, pitch, roll = errors(known, camera)
        assert h < 0.06 and pitch < 2.0 and roll < 3.0, (seed, h, pitch, roll)
        assert known.cues["camera_height_from"] == "measured"
    assert covered >= 3 and flagged >= 3, (covered, flagged)


def test_feet_out_of_view_still_give_an_estimate_from_knees_and_hips():
    motion = standing_person(3.0)
    camera, kp = framed(motion, 1, portrait=True, feet_cut=True)
    est = estimate_camera(kp, body_stature(motion.body), focal_px=float(camera.K[0, 0]))
    assert est.cues["frames_no_feet"] > 0.5 * est.frames_used
    h, pitch, _ = errors(est, camera)
    assert h <= 2 * est.std["camera_height"] + 0.05 and pitch <= 2 * est.std["pitch_deg"] + 1.0
    assert any("feet are out of view" in w for w in est.warnings)


def test_one_lifted_foot_is_not_taken_for_the_floor():
    """A person on one leg: the lower ankle is the floor point, not the mean of both ankles."""
    camera = Camera.look_at([0.0, 0.0, 1.5], [4.0, 0.0, 0.9], 60.0, 1280, 720)
    z = point_heights(1.75)
    frames = 60
    t = np.linspace(0.0, 1.0, frames)[:, None]
    floor = np.concatenate([3.0 + 2.0 * t, -0.5 + 1.0 * t, 0.0 * t], axis=1)
    kp3 = np.zeros((frames, 12, 3))
    for m, idx in enumerate(([10, 11], [8, 9], [7], [0, 1, 2])):
        kp3[:, idx] = (floor + [0.0, 0.0, z[m]])[:, None]
    kp3[:, [4, 6, 3, 5]] = kp3[:, [7]] + [0.0, 0.0, 0.1]  # arms hanging
    kp3[:, 11, 2] += 0.30  # the left ankle lifted 30 cm, its knee forward and up
    kp3[:, 9] += [0.15, 0.0, 0.15]
    px, _ = camera.project(kp3)
    seq = KeypointSequence(np.concatenate([px, np.ones((frames, 12, 1))], axis=-1), "ep12", 30.0, camera.width,
                           camera.height)
    est = estimate_camera(seq, 1.75, focal_px=float(camera.K[0, 0]))
    assert est.cues["frames_one_foot"] == frames
    h, pitch, roll = errors(est, camera)
    assert h < 0.03 and pitch < 0.3 and roll < 0.3, (h, pitch, roll)


def test_portrait_default_focal_is_taken_on_the_long_side():
    camera = Camera.look_at([0.0, 0.0, 1.3], [5.0, 0.0, 0.8], 60.0, 1920, 1080)
    portrait = Camera(K=np.array([[camera.K[0, 0], 0.0, 540.0], [0.0, camera.K[0, 0], 960.0], [0.0, 0.0, 1.0]]),
                      R=camera.R, t=camera.t, width=1080, height=1920)
    est = estimate_camera(upright_line_keypoints(portrait), 1.75, config=None)
    assert est.focal_source == "estimated"
    assert est.focal_px == pytest.approx(portrait.K[0, 0], rel=0.15)  # the 60 deg prior on the 1920 px side


def test_shoulder_line_option_pins_the_pitch_of_a_turned_person_who_stands_still():
    """The optional shoulder-line cue (off by default): a person standing still, turned 50 deg from the camera,
    2 px noise. Without the cue the pitch is weakly determined; the shoulders' apparent width (not foreshortened
    by the pitch, unlike the body's height) and tilt pin it."""
    from embodied_pose.camera_auto import SHOULDER_HALF_WIDTH

    camera = auto_camera(1.9, 22.0, 8.0, 1400.0, 1080, 1920)
    z = point_heights(1.75)
    frames = 90
    kp3 = np.zeros((frames, 12, 3))
    for m, idx in enumerate(([10, 11], [8, 9], [7], [0])):
        kp3[:, idx] = np.array([3.5, 0.4, z[m]])
    kp3[:, 3:7] = kp3[:, [7]]
    psi = math.atan2(-0.4, -3.5) + math.radians(50.0)
    left = SHOULDER_HALF_WIDTH * 1.75 * np.array([-math.sin(psi), math.cos(psi), 0.0])
    kp3[:, 1], kp3[:, 2] = kp3[:, 0] - left, kp3[:, 0] + left
    rng = np.random.default_rng(3)
    px = camera.project(kp3)[0] + rng.normal(0.0, 2.0, (frames, 12, 2))
    seq = KeypointSequence(np.concatenate([px, np.ones((frames, 12, 1))], axis=-1), "ep12", 30.0, 1080, 1920)
    without = estimate_camera(seq, 1.75, focal_px=1400.0)
    with_line = estimate_camera(seq, 1.75, focal_px=1400.0, config=AutoCameraConfig(shoulder_line=True))
    h, pitch, _ = errors(with_line, camera)
    assert with_line.std["pitch_deg"] < 0.5 * without.std["pitch_deg"], (with_line.std, without.std)
    assert pitch < 2 * with_line.std["pitch_deg"] and h < 2 * with_line.std["camera_height"], (h, pitch)
