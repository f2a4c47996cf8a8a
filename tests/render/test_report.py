"""report.html of a real estimate: valid, self-contained HTML with relative links, every text escaped."""

import shutil
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest

from embodied_pose.demo import demo_clip_path
from embodied_pose.estimator import estimate_sequence
from embodied_pose.metrics.plausibility import PLAUSIBILITY_UNITS, plausibility_metrics, plausibility_series
from embodied_pose.motion.placement import place_in_scene
from embodied_pose.motion.retarget import retarget_file
from embodied_pose.observe.synthetic import sample_camera, synthesize
from embodied_pose.render.plots import write_plots
from embodied_pose.render.report import REPORT_FILE, write_report
from embodied_pose.scene import builtin_scene

SHARED_VIDEO = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "video" / "sports2d_demo" / "demo.mp4"
VOID = {"meta", "img", "source", "br", "hr", "link", "input", "col", "area", "base", "embed", "track", "wbr"}


class PageParser(HTMLParser):
    """Checks that every non-void element is closed in order; collects tags, attributes and text."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.tags: list[tuple[str, dict]] = []
        self.text: list[str] = []
        self.errors: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"unexpected </{tag}> with open {self.stack}")
        else:
            self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def parse(path: Path) -> PageParser:
    page = PageParser()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    assert not page.errors and not page.stack, (page.errors, page.stack)
    return page


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A real 30-frame estimate, its metrics and its plots in a run folder."""
    scene = builtin_scene("office")
    motion = place_in_scene(retarget_file(demo_clip_path()), scene)
    camera, _ = sample_camera(motion, np.random.default_rng(2), scene)
    kp = synthesize(motion, camera, scene, seed=2).keypoints.ep12()[:30]
    res = estimate_sequence(kp, camera, scene, motion.body, fps=motion.fps, init=motion.pose[0])
    series = plausibility_series(res, scene)
    out = tmp_path_factory.mktemp("run")
    plots = write_plots(out / "plots", res, scene, series)
    summary = {"frames": len(res), "failed_frames": int(res.failed.sum()), "coasted_frames": int(res.coasted.sum()),
               "skipped_frames": 0, "detector_fps": float("nan"), "estimator_fps": res.fps,
               "camera_source": "camera.json (synthetic)"}
    return out, plausibility_metrics(res, scene, series=series), summary, plots


def test_report_is_valid_self_contained_html_with_metrics_and_relative_links(run):
    out, metrics, summary, plots = run
    path = write_report(out, title="office walk", metrics=metrics, summary=summary, plots=plots,
                        videos=[out / "overlay.mp4"], notes=["2 frames skipped"])
    assert path == out / REPORT_FILE
    html = path.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>")
    page = parse(path)
    text = " ".join(page.text)
    for name, unit in PLAUSIBILITY_UNITS.items():
        assert f"<code>{name}</code>" in html and unit in text
    assert "office walk" in text and "2 frames skipped" in text and "camera.json (synthetic)" in text
    assert "estimator fps" in text and f"{summary['estimator_fps']:.4g}" in text
    images = [attrs["src"] for tag, attrs in page.tags if tag == "img"]
    assert images == [f"plots/{p.name}" for p in plots]
    for src in images:
        assert (out / unquote(src)).is_file()
    # nothing external, nothing to run: inline CSS, no scripts, no absolute or remote links
    assert not any(tag in ("script", "link", "iframe") for tag, _ in page.tags)
    links = [v for _, attrs in page.tags for k, v in attrs.items() if k in ("src", "href")]
    assert all(not v.startswith(("/", "http:", "https:", "file:", "//")) for v in links)
    assert any(tag == "style" for tag, _ in page.tags)
    assert "<video" not in html  # overlay.mp4 does not exist: left out


def test_nan_metrics_and_numbers_are_shown_like_the_text_tables(run, tmp_path):
    _, metrics, _, _ = run
    shown = dict(metrics, residual_force=float("nan"), frames=30.0, SR=1.0, accel=53.12, ground_pen_mm=0.166)
    page = parse(write_report(tmp_path, title="t", metrics=shown, summary={}, plots=[], videos=[]))
    cells = [t.strip() for t in page.text if t.strip()]
    after = {cells[i]: cells[i + 1] for i in range(len(cells) - 1)}
    assert after["residual_force"] == "-" and after["frames"] == "30" and after["SR"] == "1.000"
    assert after["accel"] == "53.1" and after["ground_pen_mm"] == "0.17"


def test_every_text_is_escaped_and_links_are_encoded(run, tmp_path):
    _, metrics, _, plots = run
    odd = tmp_path / "plots & <pics>"
    odd.mkdir()
    plot = odd / 'trajectory "top" view.png'
    shutil.copy(plots[0], plot)
    evil = "<script>alert('x')</script>"
    path = write_report(tmp_path, title=f"run {evil} & co", metrics={"my<metric>": 1.5, **metrics},
                        summary={"camera source": evil, "frames": 3}, plots=[plot, tmp_path / "missing.png"],
                        videos=[], notes=[evil, "a & b"])
    html = path.read_text(encoding="utf-8")
    assert "<script" not in html and "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;" in html
    assert "run &lt;script&gt;" in html and "&amp; co" in html and "my&lt;metric&gt;" in html
    page = parse(path)
    assert evil in " ".join(page.text)  # the text reads back exactly as given
    images = [attrs["src"] for tag, attrs in page.tags if tag == "img"]
    assert len(images) == 1 and " " not in images[0] and '"' not in images[0]  # missing.png left out
    assert (tmp_path / unquote(images[0])) == plot and plot.is_file()


@pytest.mark.skipif(not SHARED_VIDEO.is_file(), reason="shared video data not present")
def test_videos_are_embedded_with_controls(run, tmp_path):
    _, metrics, summary, _ = run
    videos = tmp_path / "videos"
    videos.mkdir()
    shutil.copy(SHARED_VIDEO, videos / "overlay.mp4")
    path = write_report(tmp_path / "report", title="with video", metrics=metrics, summary=summary, plots=[],
                        videos=[videos / "overlay.mp4", videos / "scene.mp4"])
    page = parse(path)
    tags = [(tag, attrs) for tag, attrs in page.tags if tag in ("video", "source")]
    assert [t for t, _ in tags] == ["video", "source"]  # scene.mp4 does not exist
    assert "controls" in tags[0][1]
    assert tags[1][1] == {"src": "../videos/overlay.mp4", "type": "video/mp4"}
    assert (path.parent / tags[1][1]["src"]).resolve() == (videos / "overlay.mp4").resolve()
