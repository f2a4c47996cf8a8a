"""A picture of synthetic training episodes: what the camera saw and where everything stood.

One row per episode, two panels: the camera's image (its true size and aspect; the exact skeleton of
three frames in grey, the corrupted keypoints of those frames coloured by confidence, missing ones left
out) and a top-down view in metres (the furniture's floor footprints, the pelvis path from start to end,
the camera and its horizontal field of view). The title says the clip, body height, speed, mirror, image
size, focal length and the share of missing keypoints. Why: a user checking their training data wants to
see that the people are in view, the rooms around them and the corruption plausible, not read arrays.
Drawn with matplotlib's object API (Agg), no global state.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from embodied_pose.dataset.episodes import Episode
from embodied_pose.render.overlay import EP12_EDGES
from embodied_pose.render.plots import primitive_footprint
from embodied_pose.scene.io import scene_from_dict

__all__ = ["PREVIEW_DPI", "write_episode_preview"]

PREVIEW_DPI = 100
_PANEL_IN = 4.2  # inches per panel


def _draw_image(ax, episode: Episode) -> None:
    w, h = episode.image_size
    T = len(episode)
    frames = sorted({0, T // 2, T - 1})
    norm = Normalize(0.0, 1.0)
    for k, t in enumerate(frames):
        clean = episode.clean[t]
        for i, j in EP12_EDGES:
            ax.plot(clean[[i, j], 0], clean[[i, j], 1], color="0.6", lw=1.2, alpha=0.5 + 0.25 * k)
        kp = episode.keypoints[t]
        seen = np.isfinite(kp[:, 0])
        sc = ax.scatter(kp[seen, 0], kp[seen, 1], c=kp[seen, 2], cmap="viridis", norm=norm, s=14, zorder=3)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_facecolor("#f4f4f4")
    ax.set_title(f"camera view {w}x{h}, frames {', '.join(str(t) for t in frames)}", fontsize=8)
    ax.tick_params(labelsize=6)
    bar = ax.figure.colorbar(sc, ax=ax, fraction=0.04, pad=0.02)
    bar.set_label("confidence", fontsize=7)
    bar.ax.tick_params(labelsize=6)


def _draw_top(ax, episode: Episode) -> None:
    scene = scene_from_dict(json.loads(episode.scene_json), "episode scene")
    prims = sorted(scene.primitives, key=lambda p: float(np.asarray(getattr(p, "center", (0, 0, 0)))[2]))
    for prim in prims:
        ax.add_patch(Polygon(primitive_footprint(prim), closed=True, facecolor="#c8a27a", edgecolor="#7a5a3a",
                             lw=0.6, alpha=0.8))
    pelvis = np.asarray(episode.joints[:, 0, :2], dtype=float)
    ax.plot(pelvis[:, 0], pelvis[:, 1], color="#1f77b4", lw=1.5, label="pelvis path")
    ax.plot(*pelvis[0], "o", color="#2ca02c", ms=5, label="start")
    ax.plot(*pelvis[-1], "s", color="#d62728", ms=5, label="end")
    cam = episode.camera()
    c = cam.center
    forward = cam.R[2]
    heading = np.arctan2(forward[1], forward[0])
    half_fov = np.arctan2(0.5 * cam.width, cam.K[0, 0])
    reach = 1.2 * float(np.linalg.norm(pelvis.mean(axis=0) - c[:2])) + 0.5
    wedge = [c[:2]] + [c[:2] + reach * np.array([np.cos(a), np.sin(a)]) for a in
                       np.linspace(heading - half_fov, heading + half_fov, 12)]
    ax.add_patch(Polygon(np.array(wedge), closed=True, facecolor="#ffdd55", edgecolor="#b8860b", alpha=0.25, lw=0.6))
    ax.plot(*c[:2], "^", color="#b8860b", ms=7, label=f"camera ({c[2]:.1f} m high)")
    pts = np.concatenate([pelvis, c[None, :2]] + [primitive_footprint(p) for p in scene.primitives])
    lo, hi = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_title(f"top view, {len(scene.primitives)} furniture primitives", fontsize=8)
    ax.tick_params(labelsize=6)
    ax.legend(fontsize=6, loc="best")


def write_episode_preview(episodes: Sequence[Episode], path: str | Path) -> Path:
    """Draw the episodes (one row each) into a PNG at ``path`` (written whole or not at all). -> path"""
    from embodied_pose.atomic_io import write_bytes_atomic

    if not episodes:
        raise ValueError("write_episode_preview: no episodes to draw")
    fig = Figure(figsize=(2.3 * _PANEL_IN, 1.1 * _PANEL_IN * len(episodes)), dpi=PREVIEW_DPI, layout="constrained")
    rows = fig.subfigures(len(episodes), 1, squeeze=False)[:, 0]
    for sub, ep in zip(rows, episodes, strict=True):
        image_ax, top_ax = sub.subplots(1, 2)
        _draw_image(image_ax, ep)
        _draw_top(top_ax, ep)
        missing = float(np.mean(~np.isfinite(ep.keypoints[..., 0])))
        sub.suptitle(f"{ep.clip} #{ep.index}: body {ep.body_height:.2f} m, speed {ep.speed:.2f}x"
                     f"{', mirrored' if ep.mirrored else ''}, focal {ep.camera_K[0, 0]:.0f} px, "
                     f"{missing:.0%} keypoints missing, {len(ep)} frames", fontsize=8, fontweight="bold")
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=PREVIEW_DPI)
    return write_bytes_atomic(path, buf.getvalue())
