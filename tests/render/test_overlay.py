"""draw_overlay / write_overlay_video: the body lands where the camera projects it, keypoints where detected."""

import cv2
import numpy as np
import pytest

from embodied_pose.body.kinematics import joint_positions, keypoint_positions
from embodied_pose.body.skeleton import Body
from embodied_pose.body.surface import surface_points_local, surface_points_world
from embodied_pose.camera import Camera
from embodied_pose.observe.keypoint_file import KeypointSequence
from embodied_pose.render.overlay import OverlayError, draw_overlay, write_overlay_video
from embodied_pose.result import SequenceResult
from embodied_pose.video.frames import open_frames

W, H = 640, 480
GREY = 100
LEGEND = (slice(0, 80), slice(0, 220))  # rows, cols of the legend in the top-left corner


def _pose(body: Body, x: float = 0.5, y: float = 0.0, yaw: float = 0.4) -> np.ndarray:
    pose = np.zeros(75)
    pose[:3] = [x, y, body.offsets[0, 2]]
    pose[5] = yaw
    pose[6 + 3 * 16 + 0] = 1.1  # R_shoulder (joint 17): the right arm down a little
    return pose


@pytest.fixture(scope="module")
def setup():
    body = Body(1.75)
    camera = Camera.look_at([4.0, -1.5, 1.5], [0.5, 0.0, 0.9], 60, W, H)
    return body, camera, _pose(body)


def _frame() -> np.ndarray:
    return np.full((H, W, 3), GREY, dtype=np.uint8)


def _near_body(camera: Camera, body: Body, pose: np.ndarray, radius: int, bodies=None) -> np.ndarray:
    """Pixels within `radius` of the projection of the body's surface (of `bodies` only). -> (H, W) bool"""
    local, index = surface_points_local(body, 4000, seed=0)
    if bodies is not None:
        keep = np.isin(index, bodies)
        local, index = local[keep], index[keep]
    px, _ = camera.project(surface_points_world(body, pose, local, index))
    mask = np.zeros((H, W), dtype=np.uint8)
    for u, v in px[np.isfinite(px).all(axis=1)]:
        cv2.circle(mask, (int(round(u)), int(round(v))), radius, 1, -1)
    return mask.astype(bool)


def _is_body_blue(rgb: np.ndarray) -> bool:
    r, g, b = (int(c) for c in rgb)
    return b > r + 40 and b > GREY + 30


def test_body_is_drawn_where_its_joints_project_and_nowhere_else(setup):
    body, camera, pose = setup
    frame = _frame()
    out = draw_overlay(frame, camera, body, pose, None)
    assert out.shape == frame.shape and out.dtype == np.uint8
    np.testing.assert_array_equal(frame, _frame())  # the input is not modified
    px, _ = camera.project(joint_positions(body, pose))
    assert camera.in_image(px).all()
    for j, (u, v) in enumerate(px):
        assert _is_body_blue(out[int(v), int(u)]), f"joint {j} at ({u:.0f}, {v:.0f}): {out[int(v), int(u)]}"
    far = ~_near_body(camera, body, pose, radius=6)
    far[LEGEND] = False
    np.testing.assert_array_equal(out[far], frame[far])
    # the body covers the projected surface: nearly every surface pixel was changed
    near = _near_body(camera, body, pose, radius=0)
    changed = np.any(out != frame, axis=-1)
    assert changed[near].mean() > 0.97


def test_keypoints_dots_and_lines_in_their_colour_missing_ones_absent(setup):
    body, camera, pose = setup
    kp_px, _ = camera.project(keypoint_positions(body, pose))
    keypoints = np.concatenate([kp_px, np.ones((12, 1))], axis=1)
    keypoints[6, :2] = np.nan  # L_wrist missing
    keypoints[11, 2] = 0.05  # L_ankle below the confidence threshold
    frame = _frame()
    out = draw_overlay(frame, camera, body, None, keypoints)
    for k in range(12):
        u, v = (int(round(c)) for c in kp_px[k])
        r, g, b = (int(c) for c in out[v, u])
        if k in (6, 11):
            np.testing.assert_array_equal(out[v - 2:v + 3, u - 2:u + 3], frame[v - 2:v + 3, u - 2:u + 3])
        else:
            assert g > r + 80 and g > b + 80, f"keypoint {k}: {out[v, u]}"
    # the line neck -> mid-hip is drawn along its whole length
    for s in np.linspace(0.2, 0.8, 5):
        u, v = (kp_px[0] * (1 - s) + kp_px[7] * s).round().astype(int)
        assert out[v, u, 1] > 150


def test_failed_frame_is_tinted_red_with_a_red_body(setup):
    body, camera, pose = setup
    frame = _frame()
    out = draw_overlay(frame, camera, body, pose, None, failed=True, label="frame 7")
    px, _ = camera.project(joint_positions(body, pose))
    u, v = px[0].astype(int)
    r, g, b = (int(c) for c in out[v, u])
    assert r > b + 40 and r > g + 40
    r, g, b = (int(c) for c in out[H // 2, W - 60])  # background far from the body
    assert r > g + 10 and r > b + 10
    assert out[H // 2, 1, 0] > 200 and out[H // 2, 1, 2] < 100  # red border


def test_depth_order_the_nearer_arm_is_painted_over_the_torso(setup):
    body, camera, _ = setup
    pose = _pose(body, yaw=0.0)
    cam = Camera.look_at([4.0, 0.0, 1.2], [0.5, 0.0, 1.2], 50, W, H)  # straight in front of the person
    pose[6 + 3 * 16: 9 + 3 * 16] = [0.0, 0.0, 1.3]  # R_shoulder: the right arm swung forward
    pose[6 + 3 * 18: 9 + 3 * 18] = [1.2, 0.0, 1.2]  # R_elbow: the forearm across the chest
    out = draw_overlay(_frame(), cam, body, pose, None)
    joints = joint_positions(body, pose)
    wrist, depth = cam.project(joints[21])
    chest, chest_depth = cam.project(joints[9])
    assert depth < chest_depth - 0.2
    u, v = wrist.astype(int)
    cu, cv = chest.astype(int)
    # the wrist lies over the trunk's silhouette; nearer capsules are painted later and brighter
    assert _near_body(cam, body, pose, radius=0, bodies=[0, 3, 6, 9, 13, 14])[v, u]
    assert _is_body_blue(out[v, u]) and out[v, u].astype(int).sum() > out[cv, cu].astype(int).sum() + 20


def test_points_without_an_image_do_not_crash_or_fold_back(setup):
    body, _, pose = setup
    pelvis = pose[:3]
    # a camera right next to the body (part of it behind the image plane) with a strong barrel distortion
    cam = Camera.look_at(pelvis + [0.15, -0.3, 0.2], pelvis + [0.4, 1.0, 0.0], 120, W, H,
                         dist=[-0.35, 0.05, 0.0, 0.0, 0.0])
    assert np.isfinite(cam.max_distortion_radius)
    j = joint_positions(body, pose)
    px, depth = cam.project(j)
    assert np.isnan(px).any() and (depth <= 0).any()
    out = draw_overlay(_frame(), cam, body, pose, None)
    assert out.shape == (H, W, 3)
    # a camera looking away from the person: nothing of the body is drawn
    away = Camera.look_at(pelvis + [1.0, 0.0, 0.0], pelvis + [3.0, 0.0, 0.0], 60, W, H)
    out = draw_overlay(_frame(), away, body, pose, None)
    mask = np.ones((H, W), dtype=bool)
    mask[LEGEND] = False
    np.testing.assert_array_equal(out[mask], _frame()[mask])


def test_bad_inputs_raise_overlay_errors(setup):
    body, camera, pose = setup
    with pytest.raises(OverlayError, match="camera's image size 640x480"):
        draw_overlay(np.zeros((100, 100, 3), np.uint8), camera, body, pose, None)
    with pytest.raises(OverlayError, match="uint8"):
        draw_overlay(np.zeros((H, W, 3), np.float32), camera, body, pose, None)
    with pytest.raises(OverlayError, match="pose"):
        draw_overlay(_frame(), camera, body, pose[:70], None)
    with pytest.raises(OverlayError, match="keypoints"):
        draw_overlay(_frame(), camera, body, None, np.zeros((17, 3)))


def _result(body: Body, poses: np.ndarray, failed: np.ndarray) -> SequenceResult:
    T = len(poses)
    joints = joint_positions(body, poses)
    return SequenceResult(
        joints=joints, keypoints3d=keypoint_positions(body, poses), pose=poses, target_pose=poses,
        qpos=np.zeros((T, 0)), failed=failed, coasted=np.zeros(T, bool), residual_force=np.zeros(T),
        visible=np.full(T, 12), reprojection_px=np.zeros(T), fps=100.0, fps_input=10.0, body=body,
    )


def test_write_overlay_video_round_trips(setup, tmp_path):
    body, camera, _ = setup
    T = 5
    rng = np.random.default_rng(0)
    folder = tmp_path / "frames"
    folder.mkdir()
    for t in range(T):
        img = np.clip(GREY + rng.normal(0, 3, (H, W, 3)), 0, 255).astype(np.uint8)
        cv2.imwrite(str(folder / f"frame_{t:03d}.png"), img)
    source = open_frames(folder, fps=10.0)
    poses = np.stack([_pose(body, x=0.5, y=-0.3 + 0.15 * t) for t in range(T)])
    failed = np.zeros(T, bool)
    failed[3] = True
    kp_px, _ = camera.project(keypoint_positions(body, poses))
    kps = KeypointSequence(np.concatenate([kp_px, np.ones((T, 12, 1))], axis=-1), "ep12", 10.0, W, H)
    path = write_overlay_video(tmp_path / "overlay.mp4", source, camera, _result(body, poses, failed), kps,
                               progress=False)
    video = open_frames(path)
    back = list(video.frames())
    assert len(back) == T and back[0].shape == (H, W, 3)
    assert video.fps == pytest.approx(10.0)
    for t in (0, 4):
        head, _ = camera.project(joint_positions(body, poses[t])[15] + [0.0, 0.0, 0.04])  # no keypoint line there
        u, v = head.astype(int)
        assert _is_body_blue(back[t][v, u])
        assert abs(int(back[t][H - 100, W - 60].mean()) - GREY) < 8  # far from the body: the input
    assert back[3][H // 2, W - 60, 0] > back[3][H // 2, W - 60, 2] + 10  # the failed frame is tinted


def test_write_overlay_video_refuses_mismatched_inputs(setup, tmp_path):
    body, camera, pose = setup
    folder = tmp_path / "frames"
    folder.mkdir()
    cv2.imwrite(str(folder / "a.png"), np.zeros((240, 320, 3), np.uint8))
    source = open_frames(folder, fps=10.0)
    result = _result(body, pose[None], np.zeros(1, bool))
    with pytest.raises(OverlayError, match="the video is 320x240 but the camera's image is 640x480"):
        write_overlay_video(tmp_path / "o.mp4", source, camera, result, None, progress=False)
    cv2.imwrite(str(folder / "a.png"), np.zeros((H, W, 3), np.uint8))
    source = open_frames(folder, fps=10.0)
    kps = KeypointSequence(np.zeros((2, 12, 3)), "ep12", 10.0, W, H)
    with pytest.raises(OverlayError, match="keypoints: 2 frames, but the result has 1"):
        write_overlay_video(tmp_path / "o.mp4", source, camera, result, kps, progress=False)
