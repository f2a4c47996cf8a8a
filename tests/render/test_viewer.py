"""The report's 3D view: its data, its vendored three.js, its HTML, and the page in the real (Debian) headless
Chromium from file://: the body where the camera projects it, scrubbing, playing, the overlay video's sync,
and no console errors."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from collections.abc import Iterator
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from embodied_pose.body.skeleton import PARENTS
from embodied_pose.render.report import OVERLAY_FRAME_ID, OVERLAY_VIDEO_ID, write_report
from embodied_pose.render.viewer import VIEWER_ASSETS, VIEWER_DIR, viewer_data, viewer_section, write_viewer_assets
from embodied_pose.scene.primitives import Box, Scene

ROOT = Path(__file__).resolve().parents[2]
ASSETS = ROOT / "embodied_pose" / "render" / "viewer"
THREE_PACKAGE = ROOT / "web" / "node_modules" / "three"
#: WebGL without a GPU: ANGLE on SwiftShader (Chromium >= 137 wants the explicit opt-in to SwiftShader)
CHROMIUM_ARGS = ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
VIEWPORT = {"width": 1280, "height": 900}
UNOBSERVED = slice(70, 80)  # frames marked coasted in the browser tests' result
K_SCRUB = 60  # an observed frame where the body stands far (on screen) from frame 0


# ------------------------------------------------------------------------------------------------ helpers


def _json_in_section(section: str) -> Any:
    """The viewer data read back from the fragment's <script type="application/json"> (up to the first </script)."""
    start = section.index('<script type="application/json" id="ep-view-data">')
    body = section[section.index(">", start) + 1:]
    return json.loads(body[: body.index("</script")])


class _Tags(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.headings: list[str] = []
        self._in_h2 = False

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        self._in_h2 = tag == "h2"

    def handle_endtag(self, tag):
        self._in_h2 = False

    def handle_data(self, data):
        if self._in_h2:
            self.headings.append(data)


def _tiny_mp4(path: Path, frames: int, fps: float) -> Path:
    """An H.264 mp4 of `frames` grey frames (160 x 90), a different grey each frame."""
    from embodied_pose.video.writer import Mp4Writer

    with Mp4Writer(path, fps=fps) as writer:
        for k in range(frames):
            writer.write(np.full((90, 160, 3), 40 + (k * 7) % 200, dtype=np.uint8))
    return path


def _is_body(rgb: np.ndarray) -> bool:
    """Lit body orange (#e0782e)."""
    r, g, b = (int(v) for v in rgb)
    return r > 110 and r - g > 30 and r - b > 70


def _is_unobserved(rgb: np.ndarray) -> bool:
    """Lit coasted/failed violet (#8a84d6)."""
    r, g, b = (int(v) for v in rgb)
    return b > 120 and b - r > 40 and b - g > 40


def _canvas_shot(page) -> np.ndarray:
    """A screenshot of the canvas element (border included). -> (H, W, 3) uint8 RGB"""
    png = page.locator("#ep-viewer-canvas").screenshot()
    bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    return bgr[:, :, ::-1]


def _joint_pixel(page, joint: int) -> tuple[int, int]:
    """(column, row) in `_canvas_shot` of `epViewer.projectJoint(joint)` (CSS pixels in the canvas's content box)."""
    x, y, left, top = page.evaluate(
        "j => { const c = document.getElementById('ep-viewer-canvas'); const p = epViewer.projectJoint(j);"
        " return [p[0], p[1], c.clientLeft, c.clientTop]; }", joint)
    return int(round(x + left)), int(round(y + top))


def _patch(shot: np.ndarray, xy: tuple[int, int]) -> np.ndarray:
    """The 3 x 3 pixels around (column, row). -> (9, 3)"""
    x, y = xy
    assert 1 <= x < shot.shape[1] - 1 and 1 <= y < shot.shape[0] - 1, (xy, shot.shape)
    return shot[y - 1:y + 2, x - 1:x + 2].reshape(-1, 3)


_STATE = (f"(() => {{ const v = document.getElementById('{OVERLAY_VIDEO_ID}');"
          f" const l = document.getElementById('{OVERLAY_FRAME_ID}');"
          " return {frame: epViewer.frame(), playing: epViewer.playing(),"
          " label: document.getElementById('ep-viewer-frame').textContent, video: v && {time: v.currentTime,"
          " paused: v.paused, seeking: v.seeking, ready: v.readyState, error: v.error && v.error.message},"
          " videoLabel: l && l.textContent}; })()")


def _wait(page, condition: str, timeout_ms: float = 20_000) -> None:
    """Wait until the JS expression `condition` holds; on a timeout fail with the viewer's and the video's state."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        page.wait_for_function(condition, timeout=timeout_ms)
    except PlaywrightTimeout:
        pytest.fail(f"timed out waiting for {condition}; state {page.evaluate(_STATE)}")


def _scrub(page, k: int) -> None:
    """Move the slider to k the way a user does (its value, then an input event)."""
    page.evaluate("k => { const s = document.getElementById('ep-viewer-slider'); s.value = String(k);"
                  " s.dispatchEvent(new Event('input', {bubbles: true})); }", k)


# ------------------------------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def view_result(office_result):
    """(scene, camera, result): `office_result` with frames UNOBSERVED marked coasted."""
    scene, camera, result = office_result
    coasted = np.array(result.coasted, dtype=bool)
    coasted[UNOBSERVED] = True
    return scene, camera, replace(result, coasted=coasted)


@pytest.fixture(scope="module")
def browser(chromium_executable) -> Iterator[Any]:
    """The Debian chromium, headless, driven by Playwright (no browser download)."""
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=chromium_executable, args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


def _write_run(out: Path, view_result, *, video: bool) -> Path:
    """A run folder with the viewer's assets and report.html (with a real overlay.mp4 when `video`)."""
    scene, camera, result = view_result
    data = viewer_data(result, scene, camera)
    videos = [_tiny_mp4(out / "overlay.mp4", len(result), result.fps_input)] if video else []
    write_viewer_assets(out)
    return write_report(out, title="3D view", metrics={}, summary={"frames": len(result)}, plots=[],
                        videos=videos, viewer=viewer_section(data))


@pytest.fixture(scope="module")
def report(tmp_path_factory, view_result) -> Path:
    return _write_run(tmp_path_factory.mktemp("view"), view_result, video=False)


@pytest.fixture(scope="module")
def report_with_video(tmp_path_factory, view_result) -> Path:
    return _write_run(tmp_path_factory.mktemp("view_video"), view_result, video=True)


@pytest.fixture
def open_page(browser):
    """open_page(report path) -> (page, errors): the page from file://, once the first frame is rendered; errors
    collects console errors, page errors and failed requests (asserted empty by each test)."""
    contexts = []

    def _open(path: Path):
        context = browser.new_context(viewport=VIEWPORT, device_scale_factor=1)
        contexts.append(context)
        page = context.new_page()
        errors: list[str] = []
        page.on("console", lambda m: errors.append(f"console: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
        page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
        page.goto(path.as_uri())
        page.wait_for_function("window.epViewer !== undefined && window.epViewer.ready === true", timeout=30_000)
        return page, errors

    yield _open
    for context in contexts:
        context.close()


# ------------------------------------------------------------------------------------------------ vendored three.js


def test_vendored_three_is_the_pinned_release_with_its_licence():
    pin = json.loads((ROOT / "web" / "package.json").read_text(encoding="utf-8"))["dependencies"]["three"]
    vendored = (ASSETS / "three.js").read_text(encoding="utf-8")
    header = re.match(r"/\*!\n \* three\.js (\d+\.\d+\.\d+) ", vendored)
    assert header is not None and header.group(1) == pin
    assert "THREE_LICENSE.txt" in vendored[:1000] and "MIT" in vendored[:1000]
    assert vendored.rstrip().endswith("window.THREE = main;\n})();")
    assert f"const REVISION = '{pin.split('.')[1]}';" in vendored
    licence = (ASSETS / "THREE_LICENSE.txt").read_text(encoding="utf-8")
    assert licence.startswith("The MIT License") and "three.js authors" in licence


def test_vendored_three_wraps_the_npm_build_verbatim_and_the_script_reproduces_it(tmp_path):
    if not (THREE_PACKAGE / "package.json").is_file():
        pytest.skip("web/node_modules/three is not installed (cd web && npm ci)")
    package = json.loads((THREE_PACKAGE / "package.json").read_text(encoding="utf-8"))
    pin = json.loads((ROOT / "web" / "package.json").read_text(encoding="utf-8"))["dependencies"]["three"]
    assert package["version"] == pin
    vendored = (ASSETS / "three.js").read_text(encoding="utf-8")
    for name in ("three.core.js", "three.module.js"):  # every line but the import / export statements, in order
        lines = (THREE_PACKAGE / "build" / name).read_text(encoding="utf-8").split("\n")
        body = "\n".join(line for line in lines if not re.match(r"^(import|export) \{", line))
        assert body in vendored, name
    assert (ASSETS / "THREE_LICENSE.txt").read_bytes() == (THREE_PACKAGE / "LICENSE").read_bytes()
    if shutil.which("node") is None:
        pytest.skip("node is not installed: scripts/vendor_three.sh cannot be re-run")
    subprocess.run(["bash", str(ROOT / "scripts" / "vendor_three.sh"), str(tmp_path)], check=True,
                   capture_output=True)
    for name in ("three.js", "THREE_LICENSE.txt"):
        assert (tmp_path / name).read_bytes() == (ASSETS / name).read_bytes(), name


# ------------------------------------------------------------------------------------------------ data and HTML


def test_viewer_data_is_strict_json_of_the_result_scene_and_camera(office_result):
    scene, camera, result = office_result
    data = viewer_data(result, scene, camera)
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    T = len(result)
    assert data["format"] == "embodied-pose-view" and data["frames"] == T and data["fps"] == result.fps_input
    assert data["parents"] == PARENTS.tolist() and len(data["radius"]) == 24
    np.testing.assert_allclose(data["radius"], result.body.capsules[2], atol=1e-4)
    joints = np.array(data["joints_mm"], dtype=float).reshape(T, 24, 3) / 1000
    assert all(isinstance(v, int) for v in data["joints_mm"][:100])
    np.testing.assert_allclose(joints, result.joints, atol=0.5e-3 + 1e-9)
    np.testing.assert_array_equal(np.array(data["trajectory_mm"]).reshape(T, 3), np.array(data["joints_mm"]).reshape(
        T, 24, 3)[:, 0])
    assert data["unobserved"] == (result.coasted | result.failed).astype(int).tolist()
    assert data["init_frame"] == result.init_frame
    assert [p["kind"] for p in data["primitives"]] == [p.kind for p in scene.primitives] and len(scene) == 13
    for item, prim in zip(data["primitives"], scene.primitives, strict=True):
        np.testing.assert_allclose(item["center"], prim.center, atol=1e-4)
        rotation = np.eye(3) if prim.kind == "sphere" else prim.rotation()
        np.testing.assert_allclose(item["rotation"], rotation, atol=1e-6)
        if prim.kind == "box":
            np.testing.assert_allclose(item["half_size"], prim.half_size, atol=1e-4)
    cam = data["camera"]
    corners = np.array(cam["corners"])
    np.testing.assert_allclose(cam["center"], camera.center, atol=1e-4)
    np.testing.assert_allclose((corners - camera.center) @ camera.forward, 1.0, atol=1e-3)  # 1 m deep
    pixels, _ = camera.project(corners)  # the corners' rays go through the image corners
    W, H = camera.width, camera.height
    np.testing.assert_allclose(pixels, [[0, 0], [W, 0], [W, H], [0, H]], atol=0.5)


def test_a_ten_minute_result_makes_a_few_megabytes(office_result):
    scene, camera, result = office_result
    frames = 10 * 60 * 30
    reps = -(-frames // len(result))
    long = replace(result, joints=np.tile(result.joints, (reps, 1, 1))[:frames],
                   coasted=np.tile(result.coasted, reps)[:frames], failed=np.tile(result.failed, reps)[:frames])
    size = len(viewer_section(viewer_data(long, scene, camera)).encode("utf-8"))
    assert size < 15e6, size


def test_the_data_script_cannot_be_closed_by_names_in_the_data(office_result):
    _, camera, result = office_result
    evil = "</script><script>alert(1)</script><!-- </SCRIPT"
    scene = Scene((Box(center=(0.0, 0.0, 0.5), half_size=(0.1, 0.2, 0.5), name=evil),))
    data = viewer_data(result, scene, camera)
    section = viewer_section(data)
    assert evil not in section and "<!--" not in section
    assert section.lower().count("</script") == 3  # the data, three.js, viewer.js
    assert _json_in_section(section) == data


def test_report_with_the_view_links_local_scripts_after_the_videos(office_result, tmp_path):
    scene, camera, result = office_result
    (tmp_path / "overlay.mp4").write_bytes(b"not decoded here")
    (tmp_path / "scene.mp4").write_bytes(b"not decoded here")
    written = write_viewer_assets(tmp_path)
    assert written == [tmp_path / VIEWER_DIR / name for name in VIEWER_ASSETS]
    for path in written:
        assert path.read_bytes() == (ASSETS / path.name).read_bytes()
    path = write_report(tmp_path, title="t", metrics={}, summary={}, plots=[],
                        videos=[tmp_path / "overlay.mp4", tmp_path / "scene.mp4"],
                        viewer=viewer_section(viewer_data(result, scene, camera)))
    page = _Tags()
    page.feed(path.read_text(encoding="utf-8"))
    assert page.headings == ["Summary", "Videos", "3D view", "Metrics"]
    videos = [attrs for tag, attrs in page.tags if tag == "video"]
    assert [v.get("id") for v in videos] == [OVERLAY_VIDEO_ID, None]
    assert any(attrs.get("id") == OVERLAY_FRAME_ID for _, attrs in page.tags)
    scripts = [attrs.get("src") for tag, attrs in page.tags if tag == "script"]
    assert scripts == [None, "viewer/three.js", "viewer/viewer.js"]  # the data, then the two local scripts
    for src in scripts[1:]:
        assert (tmp_path / src).is_file()
    assert "http:" not in path.read_text(encoding="utf-8").replace("https://threejs.org", "")


# ------------------------------------------------------------------------------------------------ in Chromium


def test_the_body_is_drawn_where_its_pelvis_projects(open_page, report):
    page, errors = open_page(report)
    assert page.evaluate("[epViewer.frame(), epViewer.frames, epViewer.renderedFrame]") == [0, 86, 0]
    assert page.locator("#ep-viewer-frame").inner_text() == "frame 0 / 86"
    shot = _canvas_shot(page)
    pelvis = _joint_pixel(page, 0)
    assert all(_is_body(px) for px in _patch(shot, pelvis)), _patch(shot, pelvis)
    for corner in [(3, 3), (shot.shape[1] - 4, 3)]:  # the far background: no body
        assert not any(_is_body(px) for px in _patch(shot, corner))
    assert np.mean([_is_body(px) for px in shot.reshape(-1, 3)[::7]]) < 0.05  # a person, not the whole picture
    assert errors == []


def test_scrubbing_moves_the_body_and_changes_the_picture(open_page, report):
    page, errors = open_page(report)
    before = _canvas_shot(page)
    old_pelvis = _joint_pixel(page, 0)
    assert page.evaluate(f"epViewer.setFrame({K_SCRUB})") == K_SCRUB
    after = _canvas_shot(page)
    changed = np.any(np.abs(after.astype(int) - before.astype(int)) > 30, axis=2)
    assert changed.sum() > 500
    pelvis = _joint_pixel(page, 0)
    assert np.hypot(pelvis[0] - old_pelvis[0], pelvis[1] - old_pelvis[1]) > 40
    assert all(_is_body(px) for px in _patch(after, pelvis))
    assert not any(_is_body(px) for px in _patch(after, old_pelvis))  # the body left its old place
    assert page.locator("#ep-viewer-frame").inner_text() == f"frame {K_SCRUB} / 86"
    # the slider, as a user drags it: frame, label and picture follow
    _scrub(page, 20)
    assert page.evaluate("[epViewer.frame(), epViewer.renderedFrame]") == [20, 20]
    assert page.locator("#ep-viewer-frame").inner_text() == "frame 20 / 86"
    shot20 = _canvas_shot(page)
    assert all(_is_body(px) for px in _patch(shot20, _joint_pixel(page, 0)))
    assert np.any(np.abs(shot20.astype(int) - after.astype(int)) > 30, axis=2).sum() > 500
    assert errors == []


def test_coasted_frames_are_drawn_in_another_colour(open_page, report):
    page, errors = open_page(report)
    k = UNOBSERVED.start + 3
    page.evaluate(f"epViewer.setFrame({k})")
    shot = _canvas_shot(page)
    patch = _patch(shot, _joint_pixel(page, 0))
    assert all(_is_unobserved(px) and not _is_body(px) for px in patch), patch
    assert errors == []


def test_play_advances_the_frames_on_its_own_clock_and_pause_stops(open_page, report):
    page, errors = open_page(report)
    page.evaluate("epViewer.setFrame(10)")
    page.click("#ep-viewer-play")
    assert page.locator("#ep-viewer-play").inner_text() == "Pause"
    _wait(page, "epViewer.playing() && epViewer.frame() >= 14")
    page.click("#ep-viewer-play")
    assert page.evaluate("epViewer.playing()") is False
    assert page.locator("#ep-viewer-play").inner_text() == "Play"
    k = page.evaluate("epViewer.frame()")
    assert page.evaluate("[epViewer.renderedFrame, document.getElementById('ep-viewer-slider').value]") == [k, str(k)]
    assert errors == []


def test_the_view_follows_the_overlay_video_and_the_slider_seeks_it(open_page, report_with_video):
    page, errors = open_page(report_with_video)
    playable = page.evaluate("document.createElement('video').canPlayType('video/mp4; codecs=\"avc1.64001F\"')")
    assert playable in ("probably", "maybe"), "this chromium cannot decode H.264"
    video = f"document.getElementById('{OVERLAY_VIDEO_ID}')"
    _wait(page, f"{video}.readyState >= 1")
    fps = page.evaluate("epViewer.fps")
    label = page.locator(f"#{OVERLAY_FRAME_ID}")
    # seeking the video moves the view, and the label beside the video shows the video's frame
    page.evaluate(f"{video}.currentTime = {(33 + 0.5) / fps}")
    _wait(page, f"epViewer.frame() === 33 && document.getElementById('{OVERLAY_FRAME_ID}').textContent === "
                "'frame 33 / 86'")
    assert page.evaluate("epViewer.renderedFrame") == 33
    # scrubbing the view's slider seeks the paused video to the middle of that frame
    _scrub(page, 50)
    _wait(page, f"!{video}.seeking && Math.abs({video}.currentTime - {(50 + 0.5) / fps}) < 1e-3 && "
                f"document.getElementById('{OVERLAY_FRAME_ID}').textContent === 'frame 50 / 86'")
    assert page.evaluate("epViewer.frame()") == 50
    assert label.inner_text() == "frame 50 / 86"
    # Play plays the video; the view follows its frames
    page.click("#ep-viewer-play")
    _wait(page, f"!{video}.paused && epViewer.frame() >= 54")
    page.click("#ep-viewer-play")
    # paused: view, slider and both labels show the video's frame
    _wait(page, f"{video}.paused && !{video}.seeking && "
                f"epViewer.frame() === Math.min(85, Math.floor({video}.currentTime * {fps} + 1e-3))")
    k = page.evaluate("epViewer.frame()")
    assert k >= 54 and label.inner_text() == f"frame {k} / 86"
    assert page.locator("#ep-viewer-frame").inner_text() == f"frame {k} / 86"
    assert page.evaluate("document.getElementById('ep-viewer-slider').value") == str(k)
    assert errors == []
