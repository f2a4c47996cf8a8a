"""PNG plots of one estimate: top-down trajectory in the room and per-frame plausibility over time.

`write_plots` draws with matplotlib's object API (`matplotlib.figure.Figure`, rendered by Agg), never
through pyplot, so it keeps no global state and needs no display. The files (`PLOT_FILES`, in order):

- ``trajectory.png``: top-down view, metres, equal aspect: the pelvis path coloured by time, start and
  end marked, the facing direction every second, failed and coasted frames marked, over the floor
  footprints of the scene's primitives (each primitive's exact projection onto the floor, drawn from
  low to high so a table top covers its legs, shaded by height) and the scene's bounding rectangle;
- ``joint_heights.png``: height above the floor of the pelvis, head, ankles and wrists;
- ``contacts.png``: raster of the left/right foot floor contacts, and foot skating below it;
- ``penetration.png``: deepest floor and scene penetration per frame, and the deepest overlap of a left and a
  right limb capsule (`metrics.self_penetration`);
- ``residual_force.png``: residual root force as a fraction of body weight, with the controller's bound;
- ``acceleration.png``: mean joint acceleration (mm/frame^2, m/s^2 on the right axis).

Every time plot has the time in seconds (frame / fps_input) and shades the frames where balance was
lost (and, lighter, the coasted frames). Sizes in pixels are `TRAJECTORY_SIZE_PX` and `TIME_PLOT_SIZE_PX`.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from scipy.spatial import ConvexHull

from embodied_pose.atomic_io import write_bytes_atomic
from embodied_pose.body.rotations import axis_angle_to_matrix
from embodied_pose.metrics.penetration import PENETRATION_THRESHOLD
from embodied_pose.metrics.self_penetration import LIMB_OVERLAP_TOLERANCE
from embodied_pose.metrics.smoothness import contact_heights
from embodied_pose.result import SequenceResult
from embodied_pose.scene.primitives import Box, Capsule, Cylinder, Primitive, Scene, Sphere

__all__ = [
    "DPI", "PLOT_FILES", "TIME_PLOT_SIZE_PX", "TRAJECTORY_SIZE_PX", "PlotError", "primitive_footprint",
    "write_plots",
]

DPI = 100
TRAJECTORY_SIZE_PX = (900, 800)  #: width, height of trajectory.png
TIME_PLOT_SIZE_PX = (1100, 420)  #: width, height of every time plot
PLOT_FILES: tuple[str, ...] = (
    "trajectory.png", "joint_heights.png", "contacts.png", "penetration.png", "residual_force.png",
    "acceleration.png",
)

#: joints drawn in joint_heights.png: (label, left or single joint, right joint or None, colour)
_HEIGHT_JOINTS = (("pelvis", 0, None, "C0"), ("head", 15, None, "C1"), ("ankle", 7, 8, "C2"),
                  ("wrist", 20, 21, "C3"))
_SERIES_KEYS = ("ground_pen_mm", "scene_pen_mm", "limb_overlap_mm", "left_foot_contact", "right_foot_contact",
                "foot_skate_mm", "accel", "residual_force", "failed", "coasted")
_CIRCLE = 72  # points per circle of a footprint
_FAILED_COLOUR = "tab:red"
_COASTED_COLOUR = "0.55"


class PlotError(ValueError):
    """Inputs that cannot be plotted (the message names the field and its shape)."""


# --------------------------------------------------------------------------------------------
# scene footprints (pure geometry)
# --------------------------------------------------------------------------------------------


def _circle(center: np.ndarray, radius: float, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """_CIRCLE points of the circle centre + r (cos e1 + sin e2). -> (_CIRCLE, 3)"""
    theta = np.linspace(0.0, 2.0 * np.pi, _CIRCLE, endpoint=False)
    return center + radius * (np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2)


def primitive_footprint(primitive: Primitive) -> np.ndarray:
    """The primitive's orthographic projection onto the floor, as a convex polygon.

    Every primitive is convex, so its shadow is the convex hull of the projected outline points: a box's
    8 corners (exact, any rotation), a cylinder's two rim circles, a sphere's equator, a capsule's two end
    circles (all circles sampled with 72 points). -> (N, 2) metres, counter-clockwise
    """
    if isinstance(primitive, Box):
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        pts = np.asarray(primitive.center) + (signs * np.asarray(primitive.half_size)) @ primitive.rotation().T
    elif isinstance(primitive, Cylinder):
        R = primitive.rotation()
        c, u = np.asarray(primitive.center), R[:, 2] * primitive.half_height
        pts = np.concatenate([_circle(c + s * u, primitive.radius, R[:, 0], R[:, 1]) for s in (-1.0, 1.0)])
    elif isinstance(primitive, Sphere):
        pts = _circle(np.asarray(primitive.center), primitive.radius, np.eye(3)[0], np.eye(3)[1])
    elif isinstance(primitive, Capsule):
        pts = np.concatenate([_circle(np.asarray(end), primitive.radius, np.eye(3)[0], np.eye(3)[1])
                              for end in (primitive.a, primitive.b)])
    else:
        raise PlotError(f"primitive_footprint: unsupported primitive type {type(primitive).__name__}")
    xy = pts[:, :2]
    return xy[ConvexHull(xy).vertices]


def _group_key(primitive: Primitive, index: int) -> str:
    """The piece of furniture a primitive belongs to: its name up to the first '_' ("desk_leg0" -> "desk")."""
    return primitive.name.split("_")[0] if primitive.name else f"{primitive.kind} {index}"


def _group_label(names: list[str]) -> str:
    """The common part of a group's names, cut at a '_' ("coffee_table_top", "coffee_table_leg0" ->
    "coffee table")."""
    prefix = os.path.commonprefix(names)
    if prefix not in names and "_" in prefix:
        prefix = prefix[: prefix.rfind("_")]
    return prefix.strip("_").replace("_", " ") or names[0]


# --------------------------------------------------------------------------------------------
# shared pieces of the time plots
# --------------------------------------------------------------------------------------------


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True as (start, stop) frame index pairs, stop exclusive. flags (T,) bool"""
    f = np.concatenate([[False], np.asarray(flags, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(f.astype(np.int8)))
    return list(zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True))


def _shade_flags(ax: Axes, failed: np.ndarray, coasted: np.ndarray, fps: float, *, labels: bool = True) -> None:
    """Shade the failed (and, lighter, the coasted) frames over the whole height of a time axis."""
    half = 0.5 / fps
    for flags, colour, alpha, label in ((coasted, _COASTED_COLOUR, 0.18, "coasted (too few keypoints)"),
                                        (failed, _FAILED_COLOUR, 0.25, "balance lost (failed)")):
        for k, (start, stop) in enumerate(_runs(flags)):
            ax.axvspan(start / fps - half, (stop - 1) / fps + half, color=colour, alpha=alpha, lw=0,
                       label=label if k == 0 and labels else None)


def _time_figure(rows: int = 1, height_ratios: Sequence[float] | None = None) -> tuple[Figure, list[Axes]]:
    """A figure of TIME_PLOT_SIZE_PX with `rows` axes sharing the time axis."""
    fig = Figure(figsize=(TIME_PLOT_SIZE_PX[0] / DPI, TIME_PLOT_SIZE_PX[1] / DPI), dpi=DPI, layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False, gridspec_kw={"height_ratios": height_ratios})[:, 0]
    return fig, list(axes)


def _finish_time_axes(axes: list[Axes], t: np.ndarray, fps: float) -> None:
    """Time label on the bottom axis, limits over the whole sequence, light grid everywhere."""
    half = 0.5 / fps
    for ax in axes:
        ax.set_xlim(t[0] - half, t[-1] + half)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")


def _legend(ax: Axes, **kwargs: object) -> None:
    """A legend outside the axes on the right, when there is anything to list."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
                  **kwargs)


def _no_data(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=11, color="0.4")


# --------------------------------------------------------------------------------------------
# the plots
# --------------------------------------------------------------------------------------------


def _plot_trajectory(result: SequenceResult, scene: Scene, t: np.ndarray, failed: np.ndarray,
                     coasted: np.ndarray) -> Figure:
    fig = Figure(figsize=(TRAJECTORY_SIZE_PX[0] / DPI, TRAJECTORY_SIZE_PX[1] / DPI), dpi=DPI, layout="constrained")
    ax = fig.subplots()
    root = np.asarray(result.joints, dtype=float)[:, 0, :]
    ok = np.all(np.isfinite(root), axis=1)
    xy = root[:, :2]

    # scene: footprints from low to high (seen from above, a table top hides its legs)
    prims = list(scene.primitives)
    tops = [float(p.aabb()[1][2]) for p in prims]
    shade = Normalize(vmin=0.0, vmax=max([2.0, *tops]))
    groups: dict[str, list[np.ndarray]] = {}
    group_names: dict[str, list[str]] = {}
    group_top: dict[str, float] = {}
    for i in np.argsort(tops, kind="stable"):
        poly = primitive_footprint(prims[i])
        grey = 0.85 - 0.45 * shade(tops[i])
        ax.add_patch(Polygon(poly, closed=True, facecolor=(grey, grey, grey), edgecolor="0.25", lw=0.8, zorder=1,
                             label="furniture footprint (darker = taller)" if not groups else None))
        key = _group_key(prims[i], int(i))
        groups.setdefault(key, []).append(poly)
        group_names.setdefault(key, []).append(prims[i].name or key)
        group_top[key] = max(group_top.get(key, 0.0), tops[i])
    for key, polys in groups.items():
        pts = np.concatenate(polys)
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        label = _group_label(group_names[key])
        ax.text(centre[0], centre[1], f"{label}\n{group_top[key]:.2f} m high", ha="center", va="center",
                fontsize=8, zorder=5, bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.7})
    extent = [xy[ok]] if ok.any() else []
    if prims:
        lo, hi = scene.bounds()
        ax.add_patch(Rectangle(tuple(lo[:2]), *(hi[:2] - lo[:2]), fill=False, ls="--", ec="0.4", lw=1.0, zorder=1,
                               label="scene bounds"))
        extent.append(np.array([lo[:2], hi[:2]]))

    # the pelvis path, coloured by time
    norm = Normalize(vmin=float(t[0]), vmax=float(max(t[-1], t[0] + 1e-9)))
    seg_ok = ok[1:] & ok[:-1]
    segments = np.stack([xy[:-1], xy[1:]], axis=1)[seg_ok]
    line = LineCollection(segments, cmap="viridis", norm=norm, lw=2.5, zorder=3)
    line.set_array(0.5 * (t[:-1] + t[1:])[seg_ok])
    ax.add_collection(line)
    fig.colorbar(line, ax=ax, label="time [s]", shrink=0.8)
    if ok.any():
        first, last = np.flatnonzero(ok)[[0, -1]]
        ax.plot(*xy[first], "o", ms=11, mfc="tab:green", mec="k", zorder=6, label="start")
        ax.plot(*xy[last], "s", ms=10, mfc="tab:orange", mec="k", zorder=6, label="end")
        # facing direction (the root's x axis) once per second
        fps = float(result.fps_input)
        every = np.arange(0, len(t), max(1, int(round(fps))))
        every = every[ok[every] & np.all(np.isfinite(result.pose[every, 3:6]), axis=1)]
        forward = axis_angle_to_matrix(np.asarray(result.pose[every, 3:6], dtype=float))[:, :2, 0]
        forward /= np.maximum(np.linalg.norm(forward, axis=1, keepdims=True), 1e-9)
        ax.quiver(xy[every, 0], xy[every, 1], forward[:, 0], forward[:, 1], angles="xy", scale_units="xy",
                  scale=1 / 0.3, width=0.004, color="k", zorder=4, label="facing (every 1 s)")
    if (coasted & ok).any():
        ax.plot(*xy[coasted & ok].T, ".", ms=7, color=_COASTED_COLOUR, zorder=5,
                label=f"coasted ({int(coasted.sum())} frames)")
    if (failed & ok).any():
        ax.plot(*xy[failed & ok].T, "x", ms=10, mew=2.5, color=_FAILED_COLOUR, zorder=7,
                label=f"balance lost ({int(failed.sum())} frames)")

    if extent:  # everything plus 0.5 m; the axes then fill the figure, one range widened for equal aspect
        pts = np.concatenate(extent)
        ax.update_datalim(np.array([pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5]))
    ax.margins(0.0)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    length = float(steps[np.isfinite(steps)].sum())
    name = f"'{scene.name}'" if scene.name else "(unnamed scene)"
    ax.set_title(f"Top-down view of scene {name}: pelvis trajectory\n"
                 f"{len(t)} frames, {t[-1] - t[0]:.1f} s, path length {length:.2f} m")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=4, fontsize=8, frameon=False)
    return fig


def _plot_joint_heights(result: SequenceResult, t: np.ndarray, failed: np.ndarray, coasted: np.ndarray) -> Figure:
    fig, (ax,) = _time_figure()
    fps = float(result.fps_input)
    joints = np.asarray(result.joints, dtype=float)
    _shade_flags(ax, failed, coasted, fps)
    for label, left, right, colour in _HEIGHT_JOINTS:
        if right is None:
            ax.plot(t, joints[:, left, 2], color=colour, lw=1.6, label=label)
        else:
            ax.plot(t, joints[:, left, 2], color=colour, lw=1.4, label=f"left {label}")
            ax.plot(t, joints[:, right, 2], color=colour, lw=1.4, ls="--", label=f"right {label}")
    ax.axhline(0.0, color="k", lw=1.0, label="floor")
    ankle_contact = float(contact_heights(result.body)[0])
    ax.axhline(ankle_contact, color="C2", lw=0.9, ls=":", label=f"ankle contact height ({100 * ankle_contact:.1f} cm)")
    ax.set_ylabel("height above floor [m]")
    ax.set_title("Joint heights")
    _finish_time_axes([ax], t, fps)
    _legend(ax)
    return fig


def _plot_contacts(series: dict[str, np.ndarray], t: np.ndarray, fps: float) -> Figure:
    fig, (top, bottom) = _time_figure(2, (1.0, 2.0))
    failed, coasted = series["failed"], series["coasted"]
    half = 0.5 / fps
    _shade_flags(top, failed, coasted, fps, labels=False)
    _shade_flags(bottom, failed, coasted, fps)
    for row, (key, colour) in enumerate((("right_foot_contact", "C1"), ("left_foot_contact", "C0"))):
        bars = [(start / fps - half, (stop - start) / fps) for start, stop in _runs(series[key])]
        top.broken_barh(bars, (row - 0.35, 0.7), facecolors=colour, alpha=0.85)
    top.set_yticks([0, 1], ["right foot", "left foot"])
    top.set_ylim(-0.6, 1.6)
    frac = [100 * float(np.mean(series[k])) for k in ("left_foot_contact", "right_foot_contact")]
    top.set_title(f"Foot contact with the floor (left {frac[0]:.0f} %, right {frac[1]:.0f} % of frames) "
                  "and foot skating")
    skate = series["foot_skate_mm"]
    if np.isfinite(skate).any():
        bottom.plot(t, skate, ".-", color="C4", lw=1.2, ms=4, label="horizontal motion of the\nfoot joints in contact")
        bottom.set_ylim(bottom=0.0)
    else:
        _no_data(bottom, "no foot joint in contact in two consecutive frames")
    bottom.set_ylabel("skate [mm/frame]")
    _finish_time_axes([top, bottom], t, fps)
    _legend(bottom)
    return fig


def _plot_penetration(series: dict[str, np.ndarray], t: np.ndarray, fps: float) -> Figure:
    fig, (ax,) = _time_figure()
    _shade_flags(ax, series["failed"], series["coasted"], fps)
    ground, scene, limbs = series["ground_pen_mm"], series["scene_pen_mm"], series["limb_overlap_mm"]
    ax.plot(t, ground, color="C5", lw=1.5, label="floor")
    ax.plot(t, scene, color="C9", lw=1.5, label="scene (furniture)")
    ax.plot(t, limbs, color="C6", lw=1.0, alpha=0.8, label="a left into a right limb capsule")
    peak = float(np.nanmax(np.concatenate([ground, scene, [0.0]])))
    limb_peak = float(np.nanmax(np.r_[limbs, 0.0]))
    threshold_mm = 1000.0 * PENETRATION_THRESHOLD
    tolerance_mm = 1000.0 * LIMB_OVERLAP_TOLERANCE
    if peak > 0.5 * threshold_mm:
        ax.axhline(threshold_mm, color="k", ls="--", lw=1.0, label=f"frequency threshold ({threshold_mm:.0f} mm)")
    if limb_peak > 0.5 * tolerance_mm:
        ax.axhline(tolerance_mm, color="C6", ls="--", lw=1.0, label=f"limb overlap tolerance ({tolerance_mm:.0f} mm)")
    top = max(1.0, 1.1 * peak, 1.1 * limb_peak, 1.1 * threshold_mm if peak > 0.5 * threshold_mm else 0.0)
    ax.set_ylim(0.0, top)
    ax.set_ylabel("deepest penetration [mm]")
    ax.set_title(f"Penetration of the body surface (max floor {np.nanmax(np.r_[ground, 0.0]):.1f} mm, "
                 f"max scene {np.nanmax(np.r_[scene, 0.0]):.1f} mm, limbs {limb_peak:.0f} mm)")
    _finish_time_axes([ax], t, fps)
    _legend(ax)
    return fig


def _plot_residual_force(result: SequenceResult, series: dict[str, np.ndarray], t: np.ndarray,
                         fps: float) -> Figure:
    fig, (ax,) = _time_figure()
    _shade_flags(ax, series["failed"], series["coasted"], fps)
    force = series["residual_force"]
    controller = result.config.get("controller") if isinstance(result.config, dict) else None
    bound = controller.get("max_force") if isinstance(controller, dict) else None
    if np.isfinite(force).any():
        ax.plot(t, force, color="C3", lw=1.5, label="residual root force")
        ax.axhline(float(np.nanmean(force)), color="C3", ls=":", lw=1.0, label=f"mean {np.nanmean(force):.3f}")
        top = float(np.nanmax(force))
        if bound is not None:
            ax.axhline(float(bound), color="k", ls="--", lw=1.0, label=f"bound (max_force {float(bound):g})")
            top = max(top, float(bound))
        ax.set_ylim(0.0, max(0.05, 1.15 * top))
        ax.set_title("Residual (non-physical) root force")
    else:
        _no_data(ax, "no residual force: estimated without physics")
        ax.set_title("Residual (non-physical) root force")
    ax.set_ylabel("force [fraction of body weight]")
    _finish_time_axes([ax], t, fps)
    _legend(ax)
    return fig


def _plot_acceleration(series: dict[str, np.ndarray], t: np.ndarray, fps: float) -> Figure:
    fig, (ax,) = _time_figure()
    _shade_flags(ax, series["failed"], series["coasted"], fps)
    accel = series["accel"]
    if np.isfinite(accel).any():
        ax.plot(t, accel, color="C0", lw=1.5, label="mean over 24 joints")
        ax.axhline(float(np.nanmean(accel)), color="C0", ls=":", lw=1.0,
                   label=f"mean {np.nanmean(accel):.1f} mm/frame²")
        ax.set_ylim(bottom=0.0)
    else:
        _no_data(ax, "fewer than 3 frames")
    scale = fps * fps / 1000.0  # mm/frame^2 -> m/s^2
    ax.secondary_yaxis("right", functions=(lambda a: a * scale, lambda a: a / scale)).set_ylabel("acceleration [m/s²]")
    ax.set_ylabel("acceleration [mm/frame²]")
    ax.set_title("Joint acceleration ||x[t+1] - 2 x[t] + x[t-1]||")
    _finish_time_axes([ax], t, fps)
    _legend(ax, borderaxespad=4.0)
    return fig


def _check_series(series: dict[str, np.ndarray], T: int) -> dict[str, np.ndarray]:
    out = {}
    for key in _SERIES_KEYS:
        if key not in series:
            raise PlotError(f"series has no {key!r} (give the dict of plausibility_series)")
        arr = np.asarray(series[key])
        if arr.shape != (T,):
            raise PlotError(f"series {key!r} must be (T,) = ({T},), got {arr.shape}")
        out[key] = arr.astype(bool) if key in ("failed", "coasted", "left_foot_contact", "right_foot_contact") \
            else arr.astype(float)
    return out


def write_plots(out_dir: Path, result: SequenceResult, scene: Scene, series: dict[str, np.ndarray]) -> list[Path]:
    """Draw the plots of one estimate into out_dir (created), e.g. DIR/plots of a run.

    result: the estimate, T frames (joints (T, 24, 3), pose (T, 75), fps_input, config); scene: its room;
    series: `plausibility_series(result, scene)`, every entry (T,). -> the PNG paths, PLOT_FILES order
    Raises PlotError when the series do not fit the result.
    """
    joints = np.asarray(result.joints)
    if joints.ndim != 3 or joints.shape[1:] != (24, 3) or len(joints) == 0:
        raise PlotError(f"result field 'joints' must be (T, 24, 3) with T >= 1, got {joints.shape}")
    T = len(joints)
    if np.shape(result.pose) != (T, 75):
        raise PlotError(f"result field 'pose' must be (T, 75) = ({T}, 75), got {np.shape(result.pose)}")
    fps = float(result.fps_input)
    if not (np.isfinite(fps) and fps > 0):
        raise PlotError(f"result field 'fps_input' must be a positive number, got {result.fps_input}")
    s = _check_series(series, T)
    t = np.arange(T) / fps
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = {
        "trajectory.png": lambda: _plot_trajectory(result, scene, t, s["failed"], s["coasted"]),
        "joint_heights.png": lambda: _plot_joint_heights(result, t, s["failed"], s["coasted"]),
        "contacts.png": lambda: _plot_contacts(s, t, fps),
        "penetration.png": lambda: _plot_penetration(s, t, fps),
        "residual_force.png": lambda: _plot_residual_force(result, s, t, fps),
        "acceleration.png": lambda: _plot_acceleration(s, t, fps),
    }
    paths = []
    for name in PLOT_FILES:
        path = out_dir / name
        buf = io.BytesIO()
        figures[name]().savefig(buf, dpi=DPI, format="png")
        write_bytes_atomic(path, buf.getvalue())  # whole or not at all
        paths.append(path)
    return paths
