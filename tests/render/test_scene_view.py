"""SceneRenderer: the MuJoCo camera view lands where Camera.project puts the body (principal point off
centre, fx != fy and distortion too); the elevated view frames the person; scene.mp4 round-trips."""

import cv2
import numpy as np
import pytest

import embodied_pose  # noqa: F401  (before anything imports mujoco: it selects EGL on a display-less Linux)
from embodied_pose.body.kinematics import joint_positions, keypoint_positions
from embodied_pose.body.skeleton import Body
from embodied_pose.body.surface import surface_points_local, surface_points_world
from embodied_pose.camera import Camera
from embodied_pose.humanoid.qpos import pose_to_qpos
from embodied_pose.render.scene_view import SceneRenderer, SceneViewError, follow_targets, render_scene_video
from embodied_pose.result import SequenceResult
from embodied_pose.scene.builtin import builtin_scene
from embodied_pose.video.frames import open_frames

W, H = 320, 240


def _pose(body: Body, x: float = 0.3, y: float = -0.8) -> np.ndarray:
    """The rest pose moved into the office, turned, right arm lowered, left knee bent."""
    pose = np.zeros(75)
    pose[:3] = [x, y, body.offsets[0, 2]]
    pose[5] = 0.6
    pose[6 + 3 * 16] = 1.1  # R_shoulder x: the right arm down
    pose[6 + 3 * 3 + 1] = 0.5  # L_knee y: flexed
    return pose


@pytest.fixture(scope="module")
def world():
    body = Body(1.75)
    scene = builtin_scene("office")
    camera = Camera.look_at([-2.8, -2.5, 1.6], [0.3, -0.8, 0.9], 60, W, H)
    return body, scene, camera, _pose(body)


def _off_centre(camera: Camera) -> Camera:
    K = camera.K.copy()
    K[0, 2], K[1, 2] = 0.36 * W, 0.62 * H
    return Camera(K, camera.R, camera.t, W, H)


def _distorted(camera: Camera) -> Camera:
    K = _off_centre(camera).K.copy()
    K[1, 1] *= 1.15  # non-square pixels
    return Camera(K, camera.R, camera.t, W, H, dist=[-0.25, 0.06, 0.001, -0.002, 0.0])


@pytest.mark.parametrize("variant", ["centred", "off_centre", "distorted"])
def test_humanoid_mask_covers_the_projected_joints(world, variant):
    body, scene, base, pose = world
    camera = {"centred": base, "off_centre": _off_centre(base), "distorted": _distorted(base)}[variant]
    with SceneRenderer(scene, body, camera, (W, H)) as renderer:
        assert renderer.camera_geometry == ("remap" if variant == "distorted" else "direct")
        mask = renderer.humanoid_mask(pose)
    assert mask.shape == (H, W) and mask.dtype == bool
    grown = cv2.dilate(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)  # one pixel of tolerance
    px, _ = camera.project(joint_positions(body, pose))
    assert camera.in_image(px).all()
    for j, (u, v) in enumerate(px):
        assert grown[int(v), int(u)], f"joint {j} projects to ({u:.1f}, {v:.1f}) outside the rendered humanoid"
    # the silhouette's extent is the projected surface's (rotation, field of view and principal point right)
    local, index = surface_points_local(body, 4000, seed=0)
    sp, _ = camera.project(surface_points_world(body, pose, local, index))
    ys, xs = np.nonzero(mask)
    np.testing.assert_allclose([xs.min(), xs.max() + 1, ys.min(), ys.max() + 1],
                               [sp[:, 0].min(), sp[:, 0].max(), sp[:, 1].min(), sp[:, 1].max()], atol=2.0)
    # and the humanoid covers most of the projected surface points (a few are hidden behind the desk)
    inside = camera.in_image(sp)
    assert grown[sp[inside, 1].astype(int), sp[inside, 0].astype(int)].mean() > 0.95


def test_render_side_by_side_colours_failed_and_qpos(world):
    body, scene, camera, pose = world
    with SceneRenderer(scene, body, camera, (W, H)) as renderer:
        img = renderer.render(pose)
        labelled = renderer.render(pose, label="frame 3")
        same = renderer.render(pose_to_qpos(pose, renderer.indices))
        red = renderer.render(pose, failed=True)
        again = renderer.render(pose)
    assert img.shape == (H, 2 * W, 3) and img.dtype == np.uint8
    np.testing.assert_array_equal(img, same)  # a qpos renders like its pose
    np.testing.assert_array_equal(img, again)  # the failed colour is undone
    assert np.any(labelled[H - 20:, :60] != img[H - 20:, :60])  # the label, bottom-left
    spine, _ = camera.project(joint_positions(body, pose)[6])
    u, v = spine.astype(int)
    r, g, b = (int(c) for c in img[v, u])
    assert b > r + 40 and b > g + 20, f"humanoid pixel {img[v, u]} is not blue"
    r, g, b = (int(c) for c in red[v, u])
    assert r > b + 40 and r > g + 40, f"failed humanoid pixel {red[v, u]} is not red"
    # the elevated view looks at the pelvis: the humanoid fills the middle of the right half
    centre = img[H // 2 - 2:H // 2 + 3, W + W // 2 - 2:W + W // 2 + 3].reshape(-1, 3).astype(int)
    assert np.all(centre[:, 2] > centre[:, 0] + 40), centre
    assert np.any(red[H // 2 - 2:H // 2 + 3, W + W // 2 - 2:W + W // 2 + 3, 0] > 150)


def test_follow_targets_smooth_the_pelvis_path():
    rng = np.random.default_rng(0)
    T = 60
    pose = np.zeros((T, 75))
    pose[:, 0] = np.linspace(0.0, 2.0, T)  # walking along x at 1 m/s (30 fps)
    pose[:, :2] += rng.normal(0.0, 0.05, (T, 2))  # 5 cm jitter
    target = follow_targets(pose, fps=30.0, height=1.8)
    assert target.shape == (T, 3)
    np.testing.assert_allclose(target[:, 2], 0.9)
    # the path is followed without lag, to the ends too (odd reflection keeps a steady walk straight)
    assert np.abs(target[:, 0] - np.linspace(0.0, 2.0, T)).max() < 0.05
    assert np.abs(np.diff(target[:, :2], 2, axis=0)).max() < 0.004  # no frame-to-frame jitter left
    still = follow_targets(np.tile(pose[:1], (5, 1)), fps=30.0, height=1.8)
    np.testing.assert_allclose(still[:, :2], np.tile(pose[0, :2], (5, 1)))


def test_render_scene_video_round_trips_kinematic_result(world, tmp_path):
    body, scene, camera, _ = world
    T = 4
    poses = np.stack([_pose(body, x=0.3, y=-0.8 + 0.1 * t) for t in range(T)])
    result = SequenceResult(
        joints=joint_positions(body, poses), keypoints3d=keypoint_positions(body, poses), pose=poses,
        target_pose=poses, qpos=np.zeros((T, 0)), failed=np.array([False, False, True, False]),
        coasted=np.zeros(T, bool), residual_force=np.zeros(T), visible=np.full(T, 12),
        reprojection_px=np.zeros(T), fps=100.0, fps_input=10.0, body=body,
    )
    path = render_scene_video(tmp_path / "scene.mp4", result, scene, camera, view_height=120, progress=False)
    video = open_frames(path)
    frames = list(video.frames())
    assert len(frames) == T
    assert frames[0].shape == (120, 2 * 160, 3)
    assert video.fps == pytest.approx(10.0)


def test_bad_inputs_raise_scene_view_errors(world):
    body, scene, camera, pose = world
    with pytest.raises(SceneViewError, match="view_size"):
        SceneRenderer(scene, body, camera, (8, 8))
    with SceneRenderer(scene, body, camera, (64, 48)) as renderer:
        with pytest.raises(SceneViewError, match=r"\(75,\) pose or a \(76,\) qpos"):
            renderer.render(pose[:70])
        bad = pose.copy()
        bad[4] = np.nan
        with pytest.raises(SceneViewError, match="pose"):
            renderer.render(bad)
        with pytest.raises(SceneViewError, match="target"):
            renderer.render(pose, target=np.array([0.0, 1.0]))
