"""Retarget every mocap file in ``shared/data/mocap/**`` (every rig) and print one row per clip.

    python bench/bench_retarget_rigs.py [--max-seconds 20] [--json out.json] [--only reactidle,sfu_accad]

Clips: those ``embodied_pose.dataset.library.discover_clips`` finds (every ``.bvh``; every ``.amc``
with its ASF: ``NN.asf`` for ``NN_TT.amc``, ``HDM_<actor>.asf`` for HDM05), duplicated trials included.
Columns: file, the landmark table
used (``auto`` for rigs read from their joint tree), unit and up axis detected by the reader, mean
landmark error (cm), mean distance of the standing feet from the floor (cm, ``retarget_error``),
seconds (read + retarget). A clip that cannot be retargeted prints its one-line reason. The summary
gives per folder the clips ok / failed and the median and max of the mean landmark errors.
``--max-seconds`` retargets only the first seconds of each clip (the IK costs ~100 output frames
per second on one core).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from embodied_pose.dataset.library import discover_clips
from embodied_pose.json_output import write_json
from embodied_pose.motion.asf_amc import read_asf_amc
from embodied_pose.motion.bvh import read_bvh
from embodied_pose.motion.retarget import retarget, retarget_error

MOCAP = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "mocap"


def run_clip(files: list[Path], max_seconds: float | None, fps: float) -> dict:
    """Read and retarget one clip -> its row."""
    t0 = time.perf_counter()
    row: dict = {"file": str(files[-1].relative_to(MOCAP.resolve()))}
    try:
        if len(files) == 1 and files[0].suffix == ".amc":
            raise ValueError("no ASF skeleton found for this AMC")
        sk = read_asf_amc(files[0], files[1]) if len(files) == 2 else read_bvh(files[0])
        if sk.meta.get("fps_suggested"):
            sk.fps = float(sk.meta["fps_suggested"])
        row.update(unit=str(sk.meta.get("unit", "")), up=str(sk.meta.get("up", "")))
        if max_seconds:
            sk = sk.subset(slice(0, max(2, int(round(max_seconds * sk.fps)))))
        motion = retarget(sk, fps_out=fps)
        err = retarget_error(sk, motion)
        row.update(
            ok=True,
            family=motion.meta["family"],
            frames=len(motion),
            landmark_error_cm=100 * motion.meta["landmark_error_mean"],
            landmark_error_max_cm=100 * motion.meta["landmark_error_max"],
            foot_floor_cm=100 * err["foot_floor_distance"],
            height=motion.meta["height"],
            position_channels=sk.meta.get("position_channels", ""),
        )
    except Exception as exc:  # noqa: BLE001 - a bench row records any failure as its reason
        row.update(ok=False, error=f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
    row["seconds"] = time.perf_counter() - t0
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--max-seconds", type=float, default=None, help="retarget only the first seconds of a clip")
    parser.add_argument("--json", type=Path, help="write the rows and the summary to this JSON file")
    parser.add_argument("--fps", type=float, default=30.0, help="output frame rate")
    parser.add_argument("--only", help="comma-separated folders (e.g. reactidle,sfu_accad)")
    parser.add_argument("--every", type=int, default=1, help="take every n-th clip of each folder")
    args = parser.parse_args()
    root = MOCAP.resolve()
    if not root.is_dir():
        raise SystemExit(f"no mocap data at {root}")
    # the library's own discovery: every BVH, every AMC with its ASF (duplicated trials included here)
    todo = [(c.source, [c.asf, c.path] if c.asf is not None else [c.path]) for c in discover_clips([root])]
    if args.only:
        keep = set(args.only.split(","))
        todo = [c for c in todo if c[0] in keep]
    if args.every > 1:
        by: dict[str, int] = {}
        picked = []
        for folder, files in todo:
            if by.get(folder, 0) % args.every == 0:
                picked.append((folder, files))
            by[folder] = by.get(folder, 0) + 1
        todo = picked
    rows = []
    for folder, files in tqdm(todo, desc="retarget", unit="clip"):
        row = run_clip(files, args.max_seconds, args.fps)
        row["folder"] = folder
        rows.append(row)
    print(f"{'file':48s} {'family':8s} {'unit':6s} {'up':2s} {'err cm':>7s} {'feet cm':>8s} {'s':>6s}")
    for r in rows:
        if r["ok"]:
            print(
                f"{r['file']:48s} {r['family']:8s} {r['unit']:6s} {r['up']:2s} {r['landmark_error_cm']:7.2f} "
                f"{r['foot_floor_cm']:8.2f} {r['seconds']:6.1f}"
            )
        else:
            print(f"{r['file']:48s} FAILED {r['error']}")
    summary = {}
    print(f"\n{'folder':12s} {'ok':>4s} {'failed':>6s} {'median cm':>9s} {'max cm':>7s} families")
    for folder in sorted({r["folder"] for r in rows}):
        rs = [r for r in rows if r["folder"] == folder]
        ok = [r for r in rs if r["ok"]]
        e = np.array([r["landmark_error_cm"] for r in ok]) if ok else np.array([np.nan])
        fams = sorted({r["family"] for r in ok})
        summary[folder] = {
            "ok": len(ok), "failed": len(rs) - len(ok), "median_error_cm": float(np.median(e)),
            "max_error_cm": float(np.max(e)), "families": fams,
        }  # fmt: skip
        print(f"{folder:12s} {len(ok):4d} {len(rs) - len(ok):6d} {np.median(e):9.2f} {np.max(e):7.2f} {','.join(fams)}")
    if args.json:
        write_json(args.json, {"rows": rows, "summary": summary, "max_seconds": args.max_seconds})


if __name__ == "__main__":
    main()
