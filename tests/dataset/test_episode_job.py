"""Episodes from a library split through the parallel executor: same shards on every backend."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import embodied_pose
from embodied_pose.dataset.episode_job import clip_weights, make_episode_shards
from embodied_pose.dataset.episodes import EpisodeConfig, iter_episodes
from embodied_pose.dataset.library import MotionLibrary, build_library
from embodied_pose.parallel import ExecutorConfig

WALK = Path(embodied_pose.__file__).parent / "data" / "mocap" / "cmu_02_01_walk.bvh"
SHORT = EpisodeConfig(frames=40)


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    root = tmp_path_factory.mktemp("mocap")
    for name in ("anna_walk.bvh", "ben_walk.bvh"):
        (root / "mine").mkdir(exist_ok=True)
        shutil.copy(WALK, root / "mine" / name)
    lib = tmp_path_factory.mktemp("lib")
    build_library([root / "mine"], lib, executor=ExecutorConfig(workers=1), progress=False)
    return MotionLibrary(lib)


def _shards(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.glob("shard_*.npz"))}


def test_shards_are_the_same_bytes_for_one_and_two_workers(library, tmp_path):
    split = library.entries[0]["split"]
    one = make_episode_shards(library, split, 6, tmp_path / "one", seed=3, shard_size=4, config=SHORT,
                              executor=ExecutorConfig(workers=1), progress=False)
    two = make_episode_shards(library, split, 6, tmp_path / "two", seed=3, shard_size=4, config=SHORT,
                              executor=ExecutorConfig(workers=2), progress=False)
    assert one.episodes == two.episodes == 6 and one.shards == 2 and one.frames == two.frames
    assert _shards(tmp_path / "one") == _shards(tmp_path / "two")
    episodes = list(iter_episodes(tmp_path / "one"))
    assert [e.index for e in episodes] == list(range(6)) and all(len(e) <= 40 for e in episodes)
    manifest = json.loads((tmp_path / "one" / "manifest.json").read_text())
    assert manifest["split"] == split and manifest["count"] == 6
    assert manifest["clips"] == [e["id"] for e in library.clips(split)]


def test_ray_shards_equal_local_ones(library, tmp_path, ray_address):
    split = library.entries[0]["split"]
    make_episode_shards(library, split, 5, tmp_path / "local", seed=1, shard_size=2, config=SHORT,
                        executor=ExecutorConfig(workers=2), progress=False)
    report = make_episode_shards(library, split, 5, tmp_path / "ray", seed=1, shard_size=2, config=SHORT,
                                 executor=ExecutorConfig(workers=2, ray_address=ray_address), progress=False)
    assert report.backend == "ray" and report.shards == 3
    assert _shards(tmp_path / "local") == _shards(tmp_path / "ray")


def test_empty_split_and_bad_counts_are_refused(library, tmp_path):
    empty = next(s for s in ("train", "validation", "test") if not library.clips(s))
    with pytest.raises(ValueError, match=f"the {empty} split has no clips"):
        make_episode_shards(library, empty, 2, tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="--count must be at least 1"):
        make_episode_shards(library, "train", 0, tmp_path / "x", progress=False)


def test_category_weighting_balances_categories():
    entries = [{"seconds": 600.0, "category": "idle"}, {"seconds": 300.0, "category": "idle"},
               {"seconds": 10.0, "category": "walk"}]
    w = clip_weights(entries, "category")
    np.testing.assert_allclose(w, [1 / 3, 1 / 6, 1 / 2])
    np.testing.assert_allclose(clip_weights(entries, "duration"), [600 / 910, 300 / 910, 10 / 910])
    with pytest.raises(ValueError, match="unknown clip weighting"):
        clip_weights(entries, "length")
