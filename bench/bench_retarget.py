"""Retarget every CMU clip in ``shared/data/mocap/cmu`` and print per-clip figures.

    python bench/bench_retarget.py [--json PATH] [--fps 30] [--only 01_01,05_06]

For each clip (every ``.bvh``, and each ``NN.asf`` with its ``NN_01.amc``): skeleton family, output
frames, estimated height (and the stature of the segment-scaled body), mean / max landmark error
(cm), mean distance of the standing feet from the floor (cm), mean height of the stance ankles
above the body's rest ankle height (cm; the lower foot, horizontal speed < 0.2 m/s; ~0 for flat
feet, see ``retarget.stance_ankle_height``), the toe-base pitch calibration (deg, left / right),
floor tilt removed (deg) and the wall-clock seconds of the whole retarget (reading excluded).
``shared`` is found next to the repository.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from embodied_pose.motion.asf_amc import read_asf_amc
from embodied_pose.motion.bvh import read_bvh
from embodied_pose.motion.retarget import retarget, retarget_error

CMU = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "mocap" / "cmu"


def clips(folder: Path) -> list[tuple[str, list[Path]]]:
    """(name, files) for every BVH and every ASF with its first AMC."""
    out = [(p.stem, [p]) for p in sorted(folder.glob("*.bvh"))]
    for asf in sorted(folder.glob("*.asf")):
        amc = folder / f"{asf.stem}_01.amc"
        if amc.is_file():
            out.append((f"{asf.stem}_01.amc", [asf, amc]))
    return out


def read(files: list[Path]):
    """The SkeletalMotion of a clip (BVH frame rate corrected where the reader suggests one)."""
    if len(files) == 2:
        return read_asf_amc(files[0], files[1])
    sk = read_bvh(files[0])
    if sk.meta.get("fps_suggested"):
        sk.fps = float(sk.meta["fps_suggested"])
    return sk


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", type=Path, help="write the figures to this JSON file")
    parser.add_argument("--fps", type=float, default=30.0, help="output frame rate")
    parser.add_argument("--only", help="comma-separated clip names to run (e.g. 01_01,05_06)")
    args = parser.parse_args()
    folder = CMU.resolve()
    if not folder.is_dir():
        raise SystemExit(f"no CMU data at {folder}")
    todo = clips(folder)
    if args.only:
        keep = set(args.only.split(","))
        todo = [(n, f) for n, f in todo if n in keep or n.split(".")[0] in keep]
    rows = []
    for name, files in tqdm(todo, desc="clips", unit="clip"):
        sk = read(files)
        t0 = time.perf_counter()
        motion = retarget(sk, fps_out=args.fps)
        seconds = time.perf_counter() - t0
        err = retarget_error(sk, motion)
        pelvis = motion.pose[:, :2]
        speed = float(np.linalg.norm(pelvis[-1] - pelvis[0]) / max(motion.duration, 1e-9))
        rows.append({
            "clip": name,
            "family": motion.meta["family"],
            "frames": len(motion),
            "frames_dropped": len(motion.meta["frames_dropped"]),
            "fps_in": motion.meta["fps_in"],
            "height": motion.body.height,
            "stature": motion.meta["stature"],
            "landmark_error_mean_cm": 100 * err["landmark_error_mean"],
            "landmark_error_max_cm": 100 * err["landmark_error_max"],
            "foot_floor_cm": 100 * err["foot_floor_distance"],
            "foot_floor_signed_cm": 100 * err["foot_floor"]["signed_mean"],
            "stance_ankle_cm": 100 * err["stance_ankle_height"],
            "stance_ankle_left_cm": 100 * err["stance_ankle"]["left"],
            "stance_ankle_right_cm": 100 * err["stance_ankle"]["right"],
            "toe_pitch_offset_deg": motion.meta["toe_pitch_offset_deg"],
            "floor_tilt_deg": motion.meta["floor_tilt_deg"],
            "net_speed_m_s": speed,
            "seconds": seconds,
        })
    head = (f"{'clip':<12} {'family':<9} {'frames':>6} {'drop':>4} {'height':>6} {'stature':>7} "
            f"{'err cm':>6} {'max cm':>6} {'feet cm':>7} {'stance ankle cm':>15} {'toe deg L/R':>11} "
            f"{'tilt':>5} {'m/s':>5} {'s':>5}")
    print(head)
    print("-" * len(head))
    for r in rows:
        toe = "{:.0f}/{:.0f}".format(*r["toe_pitch_offset_deg"])
        print(f"{r['clip']:<12} {r['family']:<9} {r['frames']:>6} {r['frames_dropped']:>4} {r['height']:>6.3f} "
              f"{r['stature']:>7.3f} {r['landmark_error_mean_cm']:>6.2f} {r['landmark_error_max_cm']:>6.1f} "
              f"{r['foot_floor_cm']:>7.2f} {r['stance_ankle_cm']:>15.2f} {toe:>11} "
              f"{r['floor_tilt_deg']:>5.2f} {r['net_speed_m_s']:>5.2f} {r['seconds']:>5.2f}")
    total = sum(r["seconds"] for r in rows)
    print(f"{len(rows)} clips, {sum(r['frames'] for r in rows)} frames, {total:.1f} s")
    if args.json:
        args.json.write_text(json.dumps({"fps_out": args.fps, "clips": rows}, indent=2))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
