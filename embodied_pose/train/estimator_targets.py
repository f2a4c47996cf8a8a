"""The estimator's own targets as reference motion: the controller's second training stage.

The first stage imitates clean motion capture; at run time the controller follows the kinematic policy's
targets, which float, sink, jitter and are not physically consistent. Here synthetic episodes of the library's
train split (`dataset.episodes`: augmentation, random rooms, random cameras, corrupted 2D keypoints) run through
the estimator as a user runs it (height-only body, auto initialisation, model-based policy and controller), and
each episode's target sequence becomes a reference clip: the environment then asks the controller to follow
those targets, in the episode's room, on the height-only body. The frames where the model-based controller lost
balance stay in: they are what the learned controller has to do better (the model-based policy's targets start
from the previous target, not from the simulated state, so a failure does not break the target sequence).
Recorded once with the model-based controller in the loop (the targets depend on the simulated state, so this
is an approximation of closed-loop training that costs one estimator run per episode, not one per PPO step).

A target set is a folder: ``index.json`` (format, the clips: id, file, frames) and one npz per clip
(``target`` (T, 75), ``height``, ``fps``, ``scene`` (JSON text), ``episode``, ``clip``), each written whole.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from embodied_pose.atomic_io import write_json_atomic, write_npz_atomic
from embodied_pose.body.skeleton import Body
from embodied_pose.dataset.episode_job import clip_weights
from embodied_pose.dataset.episodes import Episode, EpisodeConfig, generate_episodes
from embodied_pose.dataset.library import MotionLibrary
from embodied_pose.estimator import EstimatorConfig, estimate_sequence
from embodied_pose.parallel import ExecutorConfig, ParallelExecutor, TaskFailure

FORMAT = "embodied-pose-target-set"
VERSION = 1


@dataclass(frozen=True)
class TargetSetConfig:
    """count: episodes; seed: of the episodes; min_frames: shortest piece kept (between non-finite targets);
    episodes: how episodes are made; estimator: how they are estimated (the model-based stages by default)."""

    count: int = 64
    seed: int = 7000
    min_frames: int = 30
    episodes: EpisodeConfig = field(default_factory=EpisodeConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)


def pieces(broken: np.ndarray, min_frames: int) -> list[tuple[int, int]]:
    """[start, stop) runs of frames between broken ones, at least min_frames long. broken: (T,) bool"""
    starts = [0, *(np.flatnonzero(broken) + 1).tolist()]
    stops = [*np.flatnonzero(broken).tolist(), len(broken)]
    return [(a, b) for a, b in zip(starts, stops, strict=True) if b - a >= min_frames]


def target_task(shared: dict, episode: Episode) -> dict[str, Any]:
    """Worker: one episode through the estimator. -> the target pieces and what the environment needs"""
    body = Body(float(episode.body_height))  # what a user has: the height
    result = estimate_sequence(np.asarray(episode.keypoints, dtype=float), episode.camera(), episode.scene(), body,
                               fps=episode.fps, config=shared["estimator"], init="auto")
    target = np.asarray(result.target_pose, dtype=float)
    broken = ~np.isfinite(target).all(axis=1)
    return {"episode": int(episode.index), "clip": episode.clip, "height": float(episode.body_height),
            "fps": float(episode.fps), "scene": episode.scene_json, "frames": len(target),
            "pieces": [target[a:b] for a, b in pieces(broken, shared["min_frames"]) if not broken[a:b].any()],
            "failures": int(np.asarray(result.failed).sum())}


def make_target_set(library: MotionLibrary, out: str | Path, config: TargetSetConfig | None = None, *,
                    executor: ExecutorConfig | None = None, progress: Any = None) -> dict[str, Any]:
    """Estimate `config.count` train-split episodes and write their target pieces into folder `out`.
    progress: a tqdm-like bar (update) or None. -> the index (also written as index.json)"""
    config = config if config is not None else TargetSetConfig()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries = library.clips("train")
    clips = [(e["id"], library.load(e)) for e in entries]
    episodes = list(generate_episodes(clips, config.count, config.seed, config.episodes, library.bodies("train"),
                                      weights=clip_weights(entries, "category")))
    index: dict[str, Any] = {"format": FORMAT, "version": VERSION, "library": str(library.path),
                             "count": config.count, "seed": config.seed, "clips": [], "skipped": [],
                             "estimator_failures": 0, "frames_estimated": 0}
    shared = {"estimator": config.estimator, "min_frames": config.min_frames}
    with ParallelExecutor(executor or ExecutorConfig()) as ex:
        for i, r in ex.map_unordered(target_task, episodes, shared=shared):
            if progress is not None:
                progress.update(1)
            if isinstance(r, TaskFailure):
                index["skipped"].append({"episode": episodes[i].index, "reason": r.line()})
                continue
            index["estimator_failures"] += r["failures"]
            index["frames_estimated"] += r["frames"]
            for k, piece in enumerate(r["pieces"]):
                name = f"episode_{r['episode']:05d}_{k}.npz"
                write_npz_atomic(out / name, {"target": piece, "height": r["height"], "fps": r["fps"],
                                              "scene": np.array(r["scene"]), "episode": r["episode"],
                                              "clip": np.array(r["clip"])})
                index["clips"].append({"id": f"{r['clip']}#{r['episode']}.{k}", "file": name,
                                       "frames": len(piece), "source_clip": r["clip"]})
    index["clips"].sort(key=lambda c: c["file"])
    write_json_atomic(out / "index.json", index)
    return index


def read_target_set(folder: str | Path) -> dict[str, Any]:
    """The index of a target set; ValueError in one line when it is not one."""
    path = Path(folder) / "index.json"
    try:
        index = json.loads(path.read_text())
    except (OSError, ValueError):
        raise ValueError(f"{path}: no readable target-set index (make one with `train targets`)") from None
    if not isinstance(index, dict) or index.get("format") != FORMAT or index.get("version") != VERSION:
        raise ValueError(f"{path}: field 'format' is not {FORMAT!r} version {VERSION}")
    if not index.get("clips"):
        raise ValueError(f"{path}: the target set holds no clips")
    return index


def load_target_clip(folder: str | Path, entry: dict[str, Any]) -> tuple[np.ndarray, Body, float, str]:
    """One clip of a target set. -> (target (T, 75), the height-only body, fps, the room's scene JSON)"""
    with np.load(Path(folder) / entry["file"], allow_pickle=False) as data:
        return (np.asarray(data["target"], dtype=float), Body(float(data["height"])), float(data["fps"]),
                str(data["scene"]))
