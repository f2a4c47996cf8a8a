"""`embodied-pose run VIDEO... --out DIR`: many videos, each in its own sub-folder, in parallel.

Each video runs the whole `run_video` pipeline in a worker of the project's parallel executor (local processes,
or a Ray cluster with ``--ray-address``) and gets ``DIR/<video name>/``. A video whose folder already holds a
``run.json`` made from the same input (name, size, content hash) and the same options is skipped on a re-run; a
video that fails is reported in one line and the others carry on. When all have finished, ``DIR`` gets
``summary.csv`` and ``summary.json`` (one row per video) and ``index.html`` linking every report.
"""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from embodied_pose.atomic_io import write_text_atomic
from embodied_pose.json_output import json_ready, write_json
from embodied_pose.parallel import ExecutorConfig, ParallelExecutor, TaskFailure
from embodied_pose.run import RunError, RunOptions
from embodied_pose.video.frames import IMAGE_SUFFIXES, VIDEO_SUFFIXES

__all__ = ["BatchSummary", "RUN_RECORD", "batch_inputs", "run_batch"]

#: written last into a video's folder: what it was made from, so a re-run can skip it
RUN_RECORD = "run.json"
RUN_RECORD_KIND = "embodied-pose run record"
#: the columns of summary.csv, in order
SUMMARY_COLUMNS = ("video", "folder", "status", "frames", "detected_frames", "init_frame", "coasted_frames",
                   "coasted_after_start", "failed_frames", "estimator_fps", "detector_fps", "seconds", "report",
                   "message")


def batch_inputs(paths: Sequence[str | Path]) -> list[Path] | None:
    """The videos of a batch run, or None when `paths` is one video (a video file or a folder of images).

    A single folder that holds video files and no images is a batch of those videos (name order); several
    paths are a batch of them (each a video file or an image folder). Raises RunError for a folder with both
    videos and images, or none of either."""
    if not paths:
        raise RunError("give at least one video file or folder")
    if len(paths) > 1:
        return [Path(p) for p in paths]
    path = Path(paths[0])
    if not path.is_dir():
        return None
    files = [p for p in path.iterdir() if p.is_file()]
    videos = sorted(p for p in files if p.suffix.lower() in VIDEO_SUFFIXES)
    images = [p for p in files if p.suffix.lower() in IMAGE_SUFFIXES]
    if videos and images:
        raise RunError(f"{path}: holds both videos ({len(videos)}) and images ({len(images)}); a folder is either "
                       "one video's frames or a set of videos")
    if videos:
        return videos
    return None  # an image folder (open_frames says so when it holds no images either)


def folder_names(videos: Sequence[Path]) -> list[str]:
    """One sub-folder name per video: its name without the suffix, made unique with '-2', '-3'. -> names"""
    names: list[str] = []
    seen: dict[str, int] = {}
    for video in videos:
        base = (video.stem if video.is_file() or video.suffix.lower() in VIDEO_SUFFIXES else video.name) or "video"
        key = base.lower()
        seen[key] = seen.get(key, 0) + 1
        names.append(base if seen[key] == 1 else f"{base}-{seen[key]}")
    return names


def _options_record(options: RunOptions) -> dict:
    """The options that change a run's outputs (progress does not), JSON-ready."""
    record = asdict(options)
    record.pop("progress")
    return json_ready(record)


def _record(video: Path, options: RunOptions) -> dict:
    from embodied_pose.detect.cache import input_fingerprint

    return {"kind": RUN_RECORD_KIND, "input": input_fingerprint(video), "options": _options_record(options)}


def finished_run(video: Path, folder: Path, options: RunOptions) -> dict | None:
    """The stored row of a video already run into `folder` from the same input and options, else None."""
    path = folder / RUN_RECORD
    try:
        stored = json.loads(path.read_text())
        wanted = _record(video, options)
    except (OSError, ValueError):
        return None
    same = all(json.dumps(stored.get(k), sort_keys=True) == json.dumps(wanted[k], sort_keys=True) for k in wanted)
    return stored.get("row") if same and isinstance(stored.get("row"), dict) else None


@dataclass(frozen=True)
class _Job:
    video: Path
    folder: Path


def run_one(options: RunOptions, job: _Job) -> dict:
    """Task of one video: `run_video` into its folder, its messages to ``run.log``, then ``run.json``.
    Input errors (RunError, VideoError, ...: ValueError, OSError) become a failed row. -> summary row"""
    from embodied_pose.run import run_video

    lines: list[str] = []
    start = time.perf_counter()
    row: dict[str, Any] = {"video": str(job.video), "folder": job.folder.name}
    try:
        summary = run_video(job.video, job.folder, options, echo=lines.append)
    except (ValueError, OSError) as exc:
        lines.append(f"error: {exc}")
        write_text_atomic(job.folder / "run.log", "\n".join(lines) + "\n")
        return {**row, "status": "failed", "message": str(exc), "seconds": time.perf_counter() - start}
    lines += [f"note: {note}" for note in summary.notes]
    write_text_atomic(job.folder / "run.log", "\n".join(lines) + "\n")
    row.update(status="done", frames=summary.frames, detected_frames=summary.detected_frames,
               init_frame=summary.init_frame, coasted_frames=summary.coasted_frames,
               coasted_after_start=summary.coasted_after_start,
               failed_frames=summary.failed_frames, estimator_fps=summary.estimator_fps,
               detector_fps=summary.detector_fps, seconds=time.perf_counter() - start,
               report=f"{job.folder.name}/report.html" if "report" in summary.files else "",
               message="; ".join(summary.notes))
    write_json(job.folder / RUN_RECORD, {**_record(job.video, options), "row": row})
    return row


@dataclass
class BatchSummary:
    """Rows of a batch run (one per video, in input order) and where the summaries went."""

    rows: list[dict]
    files: dict[str, str] = field(default_factory=dict)

    def count(self, status: str) -> int:
        """Videos with this status ('done', 'skipped' or 'failed')."""
        return sum(1 for r in self.rows if r["status"] == status)

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return json_ready({"videos": len(self.rows), "done": self.count("done"), "skipped": self.count("skipped"),
                           "failed": self.count("failed"), "rows": self.rows, "files": self.files})


def summary_csv(rows: Sequence[dict]) -> str:
    """summary.csv's text: SUMMARY_COLUMNS, one row per video (floats to 4 significant digits)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(SUMMARY_COLUMNS)
    for row in rows:
        writer.writerow([f"{v:.4g}" if isinstance(v, float) else ("" if v is None else v)
                         for v in (row.get(c) for c in SUMMARY_COLUMNS)])
    return buf.getvalue()


def run_batch(videos: Sequence[Path], out_dir: str | Path, options: RunOptions | None = None, *,
              executor: ExecutorConfig | None = None, progress: bool = True,
              echo: Callable[[str], None] = print) -> BatchSummary:
    """Run every video into out_dir/<name>/ in parallel; skip finished ones; report failures and carry on.
    -> BatchSummary (also written as out_dir/summary.json, summary.csv and index.html)"""
    from tqdm import tqdm

    from embodied_pose.render.batch_index import write_index

    opts = RunOptions(**{**asdict(options or RunOptions()), "progress": False})  # workers draw no bars
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [_Job(Path(v), out / name) for v, name in zip(videos, folder_names(videos), strict=True)]
    rows: list[dict | None] = [None] * len(jobs)
    todo: list[int] = []
    for i, job in enumerate(jobs):
        done = finished_run(job.video, job.folder, opts)
        if done is not None:
            rows[i] = {**done, "status": "skipped"}
        else:
            todo.append(i)
    skipped = len(jobs) - len(todo)
    if skipped:
        echo(f"{skipped} of {len(jobs)} videos already done with these options: skipped")
    with ParallelExecutor(executor or ExecutorConfig()) as ex, \
            tqdm(total=len(todo), unit="video", desc="videos", disable=not progress, dynamic_ncols=True) as bar:
        for k, result in ex.map_unordered(run_one, [jobs[i] for i in todo], shared=opts):
            i = todo[k]
            if isinstance(result, TaskFailure):
                result = {"video": str(jobs[i].video), "folder": jobs[i].folder.name, "status": "failed",
                          "message": result.line()}
            rows[i] = result
            if result["status"] == "failed":
                bar.write(f"failed: {jobs[i].video}: {result['message']}")
            bar.update(1)
    summary = BatchSummary([r for r in rows if r is not None])
    summary.files = {"summary_json": "summary.json", "summary_csv": "summary.csv", "index": "index.html"}
    write_text_atomic(out / "summary.csv", summary_csv(summary.rows))
    write_json(out / "summary.json", summary.to_dict())
    write_index(out / "index.html", summary.rows)
    return summary
