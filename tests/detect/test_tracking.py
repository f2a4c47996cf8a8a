"""Person choice and tracking: the geometry on synthetic landmarks, the tracker with the real detector on the
Sports2D demo and OpenCV's vtest.avi (several pedestrians; skipped where either is absent)."""

from pathlib import Path

import numpy as np
import pytest

from embodied_pose.detect.tracking import (
    Box,
    body_length,
    hip_radius,
    landmark_box,
    mid_hip,
    most_prominent,
    nearest_to_point,
    square_window,
    tiles,
    visibility,
)

DEMO = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "video" / "sports2d_demo" / "demo.mp4"
VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")


def _person(x: float, y: float, scale: float = 1.0, vis: float = 0.9) -> np.ndarray:
    """A standing BlazePose skeleton with its mid-hip at (x, y): shoulders 100 px above the hips, knees and
    ankles 90 px apart below, all scaled by `scale`. -> (33, 3)"""
    lm = np.zeros((33, 3))
    lm[:, 2] = vis
    offsets = {0: (0, -140), 11: (20, -100), 12: (-20, -100), 13: (30, -50), 14: (-30, -50), 15: (35, 0),
               16: (-35, 0), 23: (10, 0), 24: (-10, 0), 25: (10, 90), 26: (-10, 90), 27: (10, 180), 28: (-10, 180)}
    for k in range(33):
        dx, dy = offsets.get(k, (0, -130))  # face and hands: near the head
        lm[k, :2] = (x + scale * dx, y + scale * dy)
    return lm


def test_boxes_and_body_measures():
    p = _person(200, 300)
    box = landmark_box(p)
    assert (box.x0, box.y0, box.x1, box.y1) == (165, 160, 235, 480)
    assert box.size == 320 and np.allclose(box.center, (200, 320))
    np.testing.assert_allclose(mid_hip(p), (200, 300))
    assert hip_radius(p) == 180
    assert body_length(p) == pytest.approx(100 + 90 * 2, rel=0.02)
    arms_up = p.copy()
    arms_up[[13, 14, 15, 16], 1] -= 200  # arms raised: box grows, body length does not
    assert landmark_box(arms_up).size > box.size and body_length(arms_up) == body_length(p)
    assert body_length(_person(0, 0, scale=2.0)) == pytest.approx(2 * body_length(p))
    hidden = p.copy()
    hidden[27:29, 2] = 0.0  # ankles not visible: the box ignores them
    assert landmark_box(hidden).y1 == 390
    assert Box(0, 0, 10, 10).distance_to(np.array([5.0, 5.0])) == 0 and Box(0, 0, 10, 10).distance_to(
        np.array([13.0, 14.0])) == 5


def test_most_prominent_is_the_largest_well_seen_person():
    small, large = _person(100, 300), _person(500, 300, scale=1.3)
    assert most_prominent([small, large]) is large
    faint_giant = _person(900, 300, scale=2.0, vis=0.2)
    assert visibility(faint_giant) == pytest.approx(0.2)
    assert most_prominent([small, faint_giant, large]) is large
    assert most_prominent([faint_giant]) is faint_giant
    assert most_prominent([]) is None


def test_nearest_to_point_needs_the_point_near_the_box():
    a, b = _person(100, 300), _person(400, 300)
    assert nearest_to_point([a, b], np.array([390.0, 250.0])) is b
    assert nearest_to_point([a, b], np.array([150.0, 500.0])) is a  # just below a's ankles
    assert nearest_to_point([a, b], np.array([250.0, 900.0])) is None  # far from both
    overlapping = _person(130, 300)
    assert nearest_to_point([a, overlapping], np.array([102.0, 300.0])) is a  # both contain it: nearest hip


def test_square_window_stays_inside_the_image():
    assert square_window(np.array([100.0, 100.0]), 50, 640, 480) == (75, 75, 125, 125)
    assert square_window(np.array([10.0, 470.0]), 100, 640, 480) == (0, 380, 100, 480)  # moved inside
    assert square_window(np.array([320.0, 240.0]), 1000, 640, 480) == (0, 0, 640, 480)  # cut to the image
    x0, y0, x1, y1 = square_window(np.array([320.0, 100.0]), 600, 640, 480)
    assert (y0, y1) == (0, 480) and x1 - x0 == 600 and 0 <= x0 and x1 <= 640


def test_tiles_cover_the_image():
    for w, h, side in ((768, 576, 288), (1768, 994, 497), (100, 100, 100)):
        cover = np.zeros((h, w), bool)
        for x0, y0, x1, y1 in tiles(w, h, side):
            assert x1 - x0 == y1 - y0 == side and 0 <= x0 and x1 <= w and 0 <= y0 and y1 <= h
            cover[y0:y1, x0:x1] = True
        assert cover.all()


# --- with the real detector -------------------------------------------------------------------------------

@pytest.mark.skipif(not DEMO.is_file(), reason="shared Sports2D demo video not present")
def test_find_people_finds_both_and_the_walker_is_the_largest():
    pytest.importorskip("mediapipe")
    from embodied_pose.detect.mediapipe_pose import BlazePose
    from embodied_pose.detect.tracking import find_people
    from embodied_pose.video.frames import open_frames

    frame = next(open_frames(DEMO).frames(100, 101))
    with BlazePose(video=False) as pose:  # the whole frame and square tiles, as the tracker looks
        people = find_people(pose, frame, None, max_people=3)
        for tile in tiles(frame.shape[1], frame.shape[0], frame.shape[0]):
            people += find_people(pose, frame, tile, max_people=3)
    hips = sorted(float(mid_hip(p)[1]) for p in people)
    assert len(people) >= 2 and hips[0] < 400 and hips[-1] > 650
    chosen = most_prominent(people)
    assert mid_hip(chosen)[1] > 650  # the walker, the larger of the two
    assert body_length(chosen) > 1.05 * max(body_length(p) for p in people if mid_hip(p)[1] < 400)


@pytest.mark.skipif(not DEMO.is_file(), reason="shared Sports2D demo video not present")
def test_the_person_chosen_first_is_kept_when_a_larger_one_arrives():
    """From frame 0 only the person on the building is in view; the larger walker enters near frame 40. The
    track stays on the first person (mediapipe's own video mode does the same; the tracker must not switch)."""
    pytest.importorskip("mediapipe")
    from embodied_pose.detect.mediapipe_pose import detect_keypoints
    from embodied_pose.video.frames import open_frames

    seq = detect_keypoints(open_frames(DEMO).clip(0, 75), progress=False)
    hips = seq.keypoints[:, [23, 24], :2].mean(axis=1)
    seen = np.isfinite(hips[:, 0])
    assert seen.mean() > 0.9 and np.all(hips[seen, 1] < 400)


@pytest.mark.skipif(not VTEST.is_file(), reason="OpenCV's vtest.avi not present")
def test_track_on_several_pedestrians_does_not_jump():
    pytest.importorskip("mediapipe")
    from embodied_pose.detect.mediapipe_pose import detect_keypoints, frames_without_detection
    from embodied_pose.video.frames import open_frames

    src = open_frames(VTEST).clip(0, 120)  # 12 s at 10 fps, people about 90 px tall
    seq = detect_keypoints(src, progress=False)
    kp = seq.keypoints
    seen = np.isfinite(kp[:, 0, 0])
    assert frames_without_detection(seq) < 0.3 * len(kp)
    hips = kp[:, [23, 24], :2].mean(axis=1)
    lengths = np.array([body_length(p) if ok else np.nan for p, ok in zip(kp, seen, strict=True)])
    last = None
    for t in np.flatnonzero(seen):
        if last is not None:
            gap = t - last
            move = np.linalg.norm(hips[t] - hips[last])
            # 10 fps pedestrians: a few pixels a frame; never a jump to someone else
            bound = lengths[last] * min(1.5, 0.15 + 2.0 * gap / src.fps)
            assert move <= bound, f"mid-hip jumped {move:.0f} px between frames {last} and {t}"
            if gap == 1:
                assert move < 25 and 0.67 < lengths[t] / lengths[last] < 1.5
        last = t
