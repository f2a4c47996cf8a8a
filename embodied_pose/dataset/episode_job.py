"""Episodes from a library split, made in parallel shards: `embodied-pose dataset episodes LIB ...`.

The driver loads the split's clips once and sends them to every worker (one ``shared`` object per worker
of :class:`~embodied_pose.parallel.ParallelExecutor`); a task makes one shard (a pure function of the seed
and its episode indices), so the shards are the same bytes whatever the backend and worker count. The
driver writes each shard atomically as it arrives and the manifest last.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from embodied_pose.atomic_io import npz_bytes
from embodied_pose.dataset.episodes import EpisodeConfig, generate_shard, write_manifest, write_shard_bytes
from embodied_pose.dataset.library import MotionLibrary
from embodied_pose.parallel import ExecutorConfig, ParallelExecutor, TaskFailure

__all__ = ["CLIP_WEIGHTINGS", "EpisodeJobReport", "clip_weights", "make_episode_shards"]

#: How the clip of an episode is drawn: 'category' (every motion category equally often, within one by
#: duration: ReActIdle's 47 min of standing would otherwise be most episodes), 'duration', 'clip' (uniform).
CLIP_WEIGHTINGS = ("category", "duration", "clip")


def clip_weights(entries: list[dict[str, Any]], weighting: str = "category") -> np.ndarray:
    """One weight per library entry (sums to 1). -> (N,)"""
    if weighting not in CLIP_WEIGHTINGS:
        raise ValueError(f"unknown clip weighting {weighting!r} (one of {', '.join(CLIP_WEIGHTINGS)})")
    seconds = np.array([float(e["seconds"]) for e in entries])
    if weighting == "clip":
        w = np.ones(len(entries))
    elif weighting == "duration":
        w = seconds
    else:
        cats = [e["category"] for e in entries]
        total = {c: sum(s for s, k in zip(seconds, cats, strict=True) if k == c) for c in set(cats)}
        w = np.array([s / total[c] for s, c in zip(seconds, cats, strict=True)])
    return w / w.sum()


@dataclass(frozen=True)
class EpisodeJobReport:
    """What was written: episodes, frames, shards, seconds (all; load_seconds of them loading the clips and
    starting the workers), workers and backend, the clips drawn from."""

    out: str
    episodes: int
    frames: int
    shards: int
    seconds: float
    workers: int
    backend: str
    clips: int
    split: str
    load_seconds: float = 0.0

    @property
    def frames_per_second(self) -> float:
        """Episode frames per second of the whole job."""
        return self.frames / self.seconds if self.seconds > 0 else float("nan")

    @property
    def generation_frames_per_second(self) -> float:
        """Episode frames per second once the clips are loaded and the workers started."""
        busy = self.seconds - self.load_seconds
        return self.frames / busy if busy > 0 else float("nan")


def _shard_task(shared: dict[str, Any], item: tuple[int, int]) -> dict[str, Any]:
    """Worker: one shard's npz bytes and its figures. item: (first episode index, count)."""
    first, count = item
    t0 = time.perf_counter()
    arrays = generate_shard(shared["clips"], shared["seed"], first, count, shared["config"], shared["bodies"],
                            shared["weights"])
    return {"npz": npz_bytes(arrays), "count": count, "frames": int(len(arrays["pose"])), "first_index": first,
            "seconds": time.perf_counter() - t0}


def make_episode_shards(
    library: MotionLibrary,
    split: str,
    count: int,
    out: str | Path,
    *,
    seed: int = 0,
    shard_size: int = 64,
    config: EpisodeConfig | None = None,
    weighting: str = "category",
    executor: ExecutorConfig | None = None,
    progress: bool = True,
    echo: Callable[[str], None] | None = None,
) -> EpisodeJobReport:
    """Write ``count`` episodes of the library's ``split`` to ``out`` (shard_*.npz + manifest.json).

    Bodies for the proportion augmentation are the train split's fitted bodies (their span), whatever the
    split. Raises ValueError for no clips, a bad count or shard size.
    """
    if count < 1:
        raise ValueError(f"--count must be at least 1, got {count}")
    if shard_size < 1:
        raise ValueError(f"--shard-size must be at least 1, got {shard_size}")
    entries = library.clips(split)
    if not entries:
        raise ValueError(f"{library.path}: the {split} split has no clips")
    config = config or EpisodeConfig()
    t0 = time.perf_counter()
    clips = [(e["id"], library.load(e)) for e in entries]
    bodies = library.bodies("train") or [m.body for _, m in clips]
    shared = {"clips": clips, "seed": int(seed), "config": config, "bodies": bodies,
              "weights": clip_weights(entries, weighting)}
    items = [(first, min(shard_size, count - first)) for first in range(0, count, shard_size)]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "manifest.json").unlink(missing_ok=True)  # the folder reads as incomplete until the end
    results: dict[int, dict[str, Any]] = {}
    bar = None
    executor = executor or ExecutorConfig()
    frames = 0
    load_seconds = None
    with ParallelExecutor(executor) as ex:
        workers = min(ex.workers, len(items))
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=count, unit="episode", desc=f"episodes ({split})", dynamic_ncols=True)
        for i, result in ex.map_unordered(_shard_task, items, shared=shared):
            if isinstance(result, TaskFailure):
                raise RuntimeError(f"shard {i} failed: {result.line()}\n{result.traceback}")
            if load_seconds is None:  # the first shard's own time is counted as generation
                load_seconds = max(0.0, time.perf_counter() - t0 - result["seconds"])
            path = out / f"shard_{i:05d}.npz"
            results[i] = write_shard_bytes(result["npz"], path, count=result["count"], frames=result["frames"],
                                           first_index=result["first_index"])
            frames += result["frames"]
            if bar is not None:
                bar.update(result["count"])
                bar.set_postfix_str(f"{frames / (time.perf_counter() - t0):.0f} frames/s")
    if bar is not None:
        bar.close()
    seconds = time.perf_counter() - t0
    write_manifest(out, [results[i] for i in range(len(items))], config=config, seed=seed,
                   extra={"library": str(library.path), "split": split, "weighting": weighting,
                          "clips": [e["id"] for e in entries]})
    return EpisodeJobReport(str(out), count, frames, len(items), seconds, workers, executor.backend, len(clips), split,
                            load_seconds or 0.0)
