"""Benchmark the motion data pipeline: library build time on 1 and 2 workers, local processes and Ray (scaling
ratio, the same bytes on every backend), and the episode generation rate (frames/s per core).

    .venv/bin/python bench/bench_dataset.py --mocap ../shared/data/mocap/cmu_amc --ray --json bench/dataset.json
    .venv/bin/python bench/bench_dataset.py --library LIB --episodes-only     # episode rate on a built library

Every build goes into a fresh temporary folder (nothing cached). The Ray runs start a local head on 127.0.0.1
(`ray start --head`, the [scale] extra) and stop it afterwards.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from embodied_pose.dataset.episode_job import make_episode_shards  # noqa: E402
from embodied_pose.dataset.library import MotionLibrary, build_library  # noqa: E402
from embodied_pose.json_output import write_json  # noqa: E402
from embodied_pose.parallel import ExecutorConfig  # noqa: E402


def _digest(lib: Path) -> str:
    h = hashlib.sha256()
    for p in sorted((lib / "clips").rglob("*.npz")):
        h.update(p.relative_to(lib).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def bench_build(mocap: list[str], configs: list[tuple[str, ExecutorConfig]], scratch: Path) -> list[dict]:
    rows = []
    for name, config in configs:
        lib = scratch / f"lib_{name}"
        t0 = time.perf_counter()
        report = build_library(mocap, lib, executor=config, progress=False)
        seconds = time.perf_counter() - t0
        summary = MotionLibrary(lib).summary()
        frames = sum(c["frames"] for c in MotionLibrary(lib).entries)
        rows.append({"config": name, "backend": config.backend, "workers": config.workers, "seconds": seconds,
                     "clips": summary["clips"], "failed": len(report.failed), "minutes": summary["minutes"],
                     "frames": frames, "frames_per_s": frames / seconds, "digest": _digest(lib)})
        print(f"{name:>8}: {summary['clips']} clips ({summary['minutes']:.1f} min, {frames} frames at 30 fps), "
              f"{len(report.failed)} failed, {seconds:.1f} s, {frames / seconds:.0f} frames/s, "
              f"bytes {rows[-1]['digest']}", flush=True)
    return rows


def bench_episodes(library: MotionLibrary, count: int, scratch: Path, workers: list[int]) -> list[dict]:
    rows = []
    for w in workers:
        out = scratch / f"episodes_{w}"
        report = make_episode_shards(library, "train", count, out, seed=0, shard_size=max(1, count // (4 * w)),
                                     executor=ExecutorConfig(workers=w), progress=False)
        gen = report.generation_frames_per_second
        rows.append({"workers": w, "episodes": report.episodes, "frames": report.frames, "seconds": report.seconds,
                     "load_seconds": report.load_seconds, "frames_per_s": report.frames_per_second,
                     "generation_frames_per_s": gen, "generation_frames_per_s_per_core": gen / w})
        print(f"episodes on {w} worker(s): {report.episodes} episodes, {report.frames} frames in "
              f"{report.seconds:.1f} s ({report.load_seconds:.1f} s loading the clips and starting the workers): "
              f"{gen:.0f} frames/s generating, {gen / w:.0f} per core", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--mocap", nargs="*", default=[], help="mocap folders for the build benchmark")
    parser.add_argument("--ray", action="store_true", help="also build through a local Ray head (2 workers)")
    parser.add_argument("--library", help="a built library for the episode benchmark (default: the 2-worker build)")
    parser.add_argument("--episodes", type=int, default=256, help="episodes for the generation rate")
    parser.add_argument("--episodes-only", action="store_true")
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    out: dict = {"command": " ".join(sys.argv)}
    with tempfile.TemporaryDirectory(prefix="ep-bench-dataset-") as tmp:
        scratch = Path(tmp)
        if not args.episodes_only:
            if not args.mocap:
                raise SystemExit("--mocap FOLDER... is needed for the build benchmark")
            configs = [("local1", ExecutorConfig(workers=1)), ("local2", ExecutorConfig(workers=2))]
            rows = bench_build(args.mocap, configs, scratch)
            if args.ray:
                from ray_cluster import local_ray_head

                with local_ray_head(num_cpus=2) as address:
                    rows += bench_build(args.mocap, [("ray2", ExecutorConfig(workers=2, ray_address=address))],
                                        scratch)
            by = {r["config"]: r for r in rows}
            out["build"] = rows
            out["scaling_local_2_over_1"] = by["local1"]["seconds"] / by["local2"]["seconds"]
            print(f"scaling, local 2 workers over 1: {out['scaling_local_2_over_1']:.2f}x")
            if "ray2" in by:
                out["scaling_ray_2_over_local_1"] = by["local1"]["seconds"] / by["ray2"]["seconds"]
                print(f"scaling, Ray 2 workers over local 1: {out['scaling_ray_2_over_local_1']:.2f}x")
            out["same_bytes"] = len({r["digest"] for r in rows}) == 1
            print(f"same clip bytes on every backend and worker count: {out['same_bytes']}")
        lib_path = Path(args.library) if args.library else scratch / "lib_local2"
        library = MotionLibrary(lib_path)
        if library.clips("train"):
            out["episodes"] = bench_episodes(library, args.episodes, scratch, [1, 2])
        else:
            print("no train clips in the library: episode benchmark skipped")
    if args.json:
        write_json(args.json, out)
        print(json.dumps({"written": args.json}))


if __name__ == "__main__":
    main()
