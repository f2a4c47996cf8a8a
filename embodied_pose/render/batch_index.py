"""``index.html`` of a batch run: one table row per video with its status, figures and a link to its report.

Like ``report.html`` it needs nothing but a browser (inline CSS, no script, relative percent-encoded links), and
every piece of text is escaped.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import quote

from embodied_pose import __version__
from embodied_pose.atomic_io import write_text_atomic

__all__ = ["write_index"]

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 0 auto;
       max-width: 1400px; padding: 1.5em; color: #222; background: #fafafa; }
table { border-collapse: collapse; background: #fff; }
th, td { border: 1px solid #ddd; padding: 0.3em 0.7em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.failed td { background: #fde8e8; }
tr.skipped td { color: #555; }
td.msg { font-size: 0.85em; color: #555; max-width: 40em; }
footer { margin-top: 2em; font-size: 0.8em; color: #888; }
""".strip()

_NUMBERS = (("frames", "frames"), ("detected_frames", "detected"), ("coasted_frames", "coasted"),
            ("failed_frames", "balance lost"), ("estimator_fps", "estimator frames/s"), ("seconds", "seconds"))


def _esc(value: object) -> str:
    return html.escape(str(value), quote=True)


def _number(value: object) -> str:
    if value is None or value == "":
        return "-"
    if isinstance(value, float):
        return "-" if value != value else f"{value:.4g}"
    return _esc(value)


def index_html(rows: Sequence[dict], title: str = "embodied-pose batch run") -> str:
    """The page's text. rows: `run_batch`'s summary rows."""
    counts = {s: sum(1 for r in rows if r.get("status") == s) for s in ("done", "skipped", "failed")}
    head = "".join(f"<th>{_esc(h)}</th>" for h in ("video", "status", *(label for _, label in _NUMBERS),
                                                      "report", "notes or error"))
    body = []
    for row in rows:
        status = str(row.get("status", ""))
        report = row.get("report") or ""
        link = f"<a href=\"{_esc(quote(report))}\">report</a>" if report else "-"
        cells = [f"<td>{_esc(Path(str(row.get('video', ''))).name)}</td>", f"<td>{_esc(status)}</td>"]
        cells += [f"<td class=\"num\">{_number(row.get(key))}</td>" for key, _ in _NUMBERS]
        cells += [f"<td>{link}</td>", f"<td class=\"msg\">{_esc(row.get('message') or '')}</td>"]
        body.append(f"<tr class=\"{_esc(status)}\">{''.join(cells)}</tr>")
    summary = ", ".join(f"{n} {s}" for s, n in counts.items())
    return "\n".join([
        "<!DOCTYPE html>", "<html lang=\"en\">", "<head>", "<meta charset=\"utf-8\">",
        f"<title>{_esc(title)}</title>", f"<style>\n{_CSS}\n</style>", "</head>", "<body>",
        f"<h1>{_esc(title)}</h1>", f"<p>{len(rows)} videos: {_esc(summary)}. Figures in "
        "<a href=\"summary.csv\">summary.csv</a> and <a href=\"summary.json\">summary.json</a>.</p>",
        f"<table>\n<tr>{head}</tr>", *body, "</table>",
        f"<footer>embodied-pose {_esc(__version__)}</footer>", "</body>", "</html>", "",
    ])


def write_index(path: str | Path, rows: Sequence[dict]) -> Path:
    """Write `index_html` to path (whole or not at all). -> path"""
    return write_text_atomic(path, index_html(rows))
