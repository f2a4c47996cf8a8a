"""`report.html`: one page that shows a run's videos, 3D view, plots, metrics, summary and notes.

The page needs nothing but a browser, and no network: the CSS is inline; videos (``<video controls>``) and
plots (``<img>``) are linked by paths relative to the report, so the run's folder can be moved or zipped as a
whole. Without the 3D view there is no JavaScript at all. With it (``viewer=``, the HTML of
`embodied_pose.render.viewer.viewer_section`) the page runs two local classic scripts, ``viewer/three.js``
(three.js, vendored) and ``viewer/viewer.js``, which `embodied_pose.render.viewer.write_viewer_assets` copies
next to the report; they work from ``file://`` (no ES modules, nothing fetched). The overlay video (the one
named ``overlay.*``) then gets ``id="ep-overlay-video"`` and the frame label ``#ep-overlay-frame`` beside it,
which the view keeps in sync. Every piece of text is escaped (`html.escape`) and every link is
percent-encoded, so file names and notes cannot break the markup. Videos and plots that do not exist are
left out of the page.
"""

from __future__ import annotations

import html
import math
import numbers
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from embodied_pose import __version__
from embodied_pose.metrics.evaluate import METRIC_DESCRIPTIONS, METRIC_UNITS, format_metric_value
from embodied_pose.metrics.plausibility import PLAUSIBILITY_DESCRIPTIONS, PLAUSIBILITY_UNITS

__all__ = ["OVERLAY_FRAME_ID", "OVERLAY_VIDEO_ID", "REPORT_FILE", "write_report"]

REPORT_FILE = "report.html"

_VIDEO_TYPES = {".mp4": "video/mp4", ".m4v": "video/mp4", ".webm": "video/webm", ".ogv": "video/ogg"}

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 0 auto;
       max-width: 1200px; padding: 1.5em; color: #222; background: #fafafa; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 1.6em; }
table { border-collapse: collapse; background: #fff; }
th, td { border: 1px solid #ddd; padding: 0.3em 0.7em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.desc { color: #555; font-size: 0.9em; }
.notes li { background: #fff4d6; border-left: 4px solid #e0a800; margin: 0.3em 0; padding: 0.3em 0.6em;
            list-style: none; }
.notes { padding-left: 0; }
figure { margin: 0 0 1.2em 0; }
figcaption { font-size: 0.9em; color: #555; }
video, img { max-width: 100%; height: auto; background: #fff; border: 1px solid #ddd; }
.videos { display: flex; flex-wrap: wrap; gap: 1em; }
.videos figure { flex: 1 1 480px; }
footer { margin-top: 2em; font-size: 0.8em; color: #888; }
.ep-frame { font-variant-numeric: tabular-nums; margin-left: 0.6em; color: #333; }
.ep-viewer canvas { display: block; width: 100%; aspect-ratio: 16 / 9; max-height: 80vh; background: #f3f4f6;
                    border: 1px solid #ddd; touch-action: none; outline: none; }
.ep-controls { display: flex; align-items: center; gap: 0.8em; margin-top: 0.4em; }
.ep-controls input[type=range] { flex: 1 1 auto; }
.ep-controls button { min-width: 5em; }
.ep-legend { font-size: 0.85em; color: #555; margin: 0.3em 0 0 0; }
.ep-key { display: inline-block; width: 0.9em; height: 0.9em; margin: 0 0.3em 0 0.8em; vertical-align: -0.1em; }
.ep-key:first-child { margin-left: 0; }
.ep-body { background: #e0782e; }
.ep-unobserved { background: #8a84d6; }
.ep-trajectory { background: #2e8b57; }
.ep-camera { background: #333; }
""".strip()

#: the id of the overlay video's element and of the frame label beside it (used by viewer/viewer.js)
OVERLAY_VIDEO_ID = "ep-overlay-video"
OVERLAY_FRAME_ID = "ep-overlay-frame"


def _escape(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _href(path: Path, out_dir: Path) -> str:
    """A relative, percent-encoded, attribute-escaped link from out_dir to path."""
    rel = Path(os.path.relpath(path.resolve(), out_dir.resolve())).as_posix()
    return _escape(quote(rel))


def _existing(paths: Sequence[Path | str]) -> list[Path]:
    return [Path(p) for p in paths if Path(p).is_file()]


def _summary_value(value: Any) -> str:
    """A summary entry: whole numbers as integers, other numbers to 4 significant digits, NaN/None as "-"."""
    if value is None:
        return "-"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return str(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    v = float(value)
    if math.isnan(v):
        return "-"
    return f"{v:.0f}" if v.is_integer() and abs(v) < 1e15 else f"{v:.4g}"


def _metrics_table(metrics: Mapping[str, Any]) -> str:
    units = {**METRIC_UNITS, **PLAUSIBILITY_UNITS}
    descriptions = {**METRIC_DESCRIPTIONS, **PLAUSIBILITY_DESCRIPTIONS}
    rows = []
    for name, value in metrics.items():
        unit = units.get(name, "")
        text = format_metric_value(value, unit)
        rows.append(f"<tr><td><code>{_escape(name)}</code></td><td class=\"num\">{_escape(text)}"
                    f"</td><td>{_escape(unit)}</td><td class=\"desc\">{_escape(descriptions.get(name, ''))}</td></tr>")
    head = "<tr><th>metric</th><th>value</th><th>unit</th><th>definition</th></tr>"
    return f"<table class=\"metrics\">\n{head}\n" + "\n".join(rows) + "\n</table>"


def _summary_table(summary: Mapping[str, Any]) -> str:
    rows = []
    for key, value in summary.items():
        kind = "num" if isinstance(value, numbers.Real) and not isinstance(value, bool) else "text"
        rows.append(f"<tr><th>{_escape(str(key).replace('_', ' '))}</th>"
                    f"<td class=\"{kind}\">{_escape(_summary_value(value))}</td></tr>")
    return "<table class=\"summary\">\n" + "\n".join(rows) + "\n</table>"


def _videos(videos: list[Path], out_dir: Path, *, frame_label: bool = False) -> str:
    """The videos side by side; the first one named overlay.* gets OVERLAY_VIDEO_ID (and, with frame_label,
    an empty OVERLAY_FRAME_ID label in its caption, filled by the 3D view's script)."""
    items = []
    overlay = next((p for p in videos if p.stem == "overlay"), None)
    for path in videos:
        kind = _VIDEO_TYPES.get(path.suffix.lower(), "video/mp4")
        href = _href(path, out_dir)
        ident = f" id=\"{OVERLAY_VIDEO_ID}\"" if path is overlay else ""
        label = f"<span class=\"ep-frame\" id=\"{OVERLAY_FRAME_ID}\"></span>" if path is overlay and frame_label else ""
        items.append(
            f"<figure><video{ident} controls preload=\"metadata\"><source src=\"{href}\" type=\"{kind}\">"
            f"<a href=\"{href}\">{_escape(path.name)}</a></video>"
            f"<figcaption><a href=\"{href}\">{_escape(path.name)}</a>{label}</figcaption></figure>"
        )
    return "<div class=\"videos\">\n" + "\n".join(items) + "\n</div>"


def _plots(plots: list[Path], out_dir: Path) -> str:
    items = []
    for path in plots:
        href = _href(path, out_dir)
        caption = path.stem.replace("_", " ")
        items.append(f"<figure><a href=\"{href}\"><img src=\"{href}\" alt=\"{_escape(caption)}\"></a>"
                     f"<figcaption>{_escape(caption)}</figcaption></figure>")
    return "\n".join(items)


def write_report(
    out_dir: Path,
    *,
    title: str,
    metrics: Mapping[str, Any],
    summary: Mapping[str, Any],
    plots: Sequence[Path],
    videos: Sequence[Path],
    notes: Sequence[str] = (),
    viewer: str | None = None,
) -> Path:
    """Write out_dir/report.html (out_dir created) and return its path.

    title: page heading; metrics: {name: value}, e.g. `plausibility_metrics` (units and definitions from
    METRIC_UNITS / PLAUSIBILITY_UNITS, NaN or None shown as "-"); summary: {label: value} shown as is
    (frames, failed/coasted/skipped frames, detector and estimator FPS, camera source, ...); plots, videos:
    file paths (absolute or relative to the current directory), linked relative to out_dir; those that
    do not exist are left out; notes: warnings shown at the top (e.g. skipped frames); viewer: the HTML of
    the 3D view (`embodied_pose.render.viewer.viewer_section`, inserted as is under "3D view", after the
    videos), or None for a page without it and without any script. The viewer's scripts must be in
    out_dir / "viewer" (`embodied_pose.render.viewer.write_viewer_assets`).
    -> out_dir / "report.html"
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plot_files, video_files = _existing(plots), _existing(videos)
    parts = [
        "<!DOCTYPE html>",
        "<html lang=\"en\">",
        "<head>",
        "<meta charset=\"utf-8\">",
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">",
        f"<title>{_escape(title)}</title>",
        f"<style>\n{_CSS}\n</style>",
        "</head>",
        "<body>",
        f"<h1>{_escape(title)}</h1>",
    ]
    if notes:
        parts += ["<h2>Notes</h2>", "<ul class=\"notes\">"]
        parts += [f"<li>{_escape(note)}</li>" for note in notes]
        parts.append("</ul>")
    parts += ["<h2>Summary</h2>", _summary_table(summary)]
    if video_files:
        parts += ["<h2>Videos</h2>", _videos(video_files, out_dir, frame_label=viewer is not None)]
    if viewer is not None:
        parts += ["<h2>3D view</h2>", viewer]
    parts += ["<h2>Metrics</h2>", _metrics_table(metrics)]
    if plot_files:
        parts += ["<h2>Plots</h2>", _plots(plot_files, out_dir)]
    parts += [f"<footer>embodied-pose {_escape(__version__)}</footer>", "</body>", "</html>", ""]
    path = out_dir / REPORT_FILE
    from embodied_pose.atomic_io import write_text_atomic

    write_text_atomic(path, "\n".join(parts))
    return path
