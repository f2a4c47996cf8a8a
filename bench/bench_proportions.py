"""Benchmark the body proportions read from the observations against the true bodies of unseen subjects.

Episodes of the library's validation split (reshaped bodies, random cameras, corrupted keypoints, as in
training); the first `--seconds` are estimated kinematically with the anthropometric body of the true height
(init auto), then `body_proportions.estimate_proportions` reads the segment scales. Per bone: the mean
absolute error of the scale (percent of the true length) with the anthropometric body (scale 1) and with the
estimate.

Usage::

    OPENBLAS_NUM_THREADS=1 python bench/bench_proportions.py --library out/library [--count 48] [--json P]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from embodied_pose.body.skeleton import Body
from embodied_pose.body_proportions import BONES, estimate_proportions
from embodied_pose.dataset.episode_job import clip_weights
from embodied_pose.dataset.episodes import EpisodeConfig, generate_episodes
from embodied_pose.dataset.library import MotionLibrary
from embodied_pose.estimator import EstimatorConfig, estimate_sequence
from embodied_pose.json_output import write_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--library", required=True, type=Path)
    parser.add_argument("--count", type=int, default=48)
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    library = MotionLibrary(args.library)
    entries = library.clips("validation")
    clips = [(e["id"], library.load(e)) for e in entries]
    config = replace(EpisodeConfig(), frames=int(round(args.seconds * 30)), reshape_probability=1.0)
    episodes = list(generate_episodes(clips, args.count, args.seed, config, library.bodies("train"),
                                      weights=clip_weights(entries, "category")))
    errors = {"anthropometric": {b: [] for b in BONES}, "estimated": {b: [] for b in BONES}}
    for ep in tqdm(episodes, unit="episode", desc="proportions"):
        body = Body(float(ep.body_height))
        kp = np.asarray(ep.keypoints, dtype=float)
        res = estimate_sequence(kp, ep.camera(), ep.scene(), body, fps=ep.fps,
                                config=replace(EstimatorConfig(), physics=False))
        est = estimate_proportions(kp, ep.camera(), res.keypoints3d, ep.body_height)
        true = ep.body().offsets
        default = body.offsets
        mine = est.body(ep.body_height).offsets
        for bone, (_, joints) in BONES.items():
            j = list(joints)
            length = np.linalg.norm(true[j], axis=-1)
            for name, offsets in (("anthropometric", default), ("estimated", mine)):
                errors[name][bone].append(float(np.mean(np.abs(np.linalg.norm(offsets[j], axis=-1) / length - 1))))
    table = {k: {b: 100.0 * float(np.mean(v)) for b, v in d.items()} for k, d in errors.items()}
    for k in table:
        table[k]["mean"] = float(np.mean(list(table[k].values())))
    print(f"{len(episodes)} validation episodes, first {args.seconds:.0f} s, height given; "
          "bone length error (% of true):")
    print(f"{'body':<16}" + "".join(f"{b:>11}" for b in table["estimated"]))
    for k, row in table.items():
        print(f"{k:<16}" + "".join(f"{v:>10.1f}%" for v in row.values()))
    if args.json:
        write_json(args.json, {"table": table, "count": len(episodes), "seconds": args.seconds})


if __name__ == "__main__":
    main()
