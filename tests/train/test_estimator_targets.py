"""The estimator's targets as reference clips (the controller's second stage): the set on disk and an
environment that follows it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from embodied_pose.dataset.episodes import EpisodeConfig
from embodied_pose.parallel import ExecutorConfig
from embodied_pose.train.estimator_targets import (
    TargetSetConfig,
    load_target_clip,
    make_target_set,
    pieces,
    read_target_set,
)


def test_pieces_are_cut_at_broken_frames():
    broken = np.zeros(100, bool)
    broken[[40, 45]] = True
    assert pieces(broken, 10) == [(0, 40), (46, 100)]  # 41..45 is too short
    assert pieces(np.zeros(5, bool), 10) == []


def test_a_target_set_is_written_and_followed(walk_library, tmp_path):
    config = replace(TargetSetConfig(), count=2, min_frames=10, episodes=replace(EpisodeConfig(), frames=40))
    index = make_target_set(walk_library, tmp_path / "set", config, executor=ExecutorConfig(workers=1))
    assert read_target_set(tmp_path / "set")["clips"] == index["clips"] and index["clips"]
    assert index["frames_estimated"] == 80
    target, body, fps, scene = load_target_clip(tmp_path / "set", index["clips"][0])
    assert target.shape[1] == 75 and len(target) >= 10 and np.isfinite(target).all()
    assert body.segment_scale is None and fps == 30.0 and scene.startswith("{")

    pytest.importorskip("gymnasium")
    from embodied_pose.train.controller_env import ImitationEnv

    env = ImitationEnv(walk_library.path, targets=tmp_path / "set")
    assert env.clip_ids == [c["id"] for c in index["clips"]]
    env.reset(seed=0, options={"clip": 0, "frame": 0})
    _, reward, terminated, _, info = env.step(np.zeros(75, np.float32))
    assert np.isfinite(reward) and not terminated and info["joint_error"] < 0.3


def test_a_folder_that_is_no_target_set_is_refused(tmp_path):
    with pytest.raises(ValueError, match="no readable target-set index"):
        read_target_set(tmp_path)
    (tmp_path / "index.json").write_text('{"format": "other"}')
    with pytest.raises(ValueError, match="field 'format'"):
        read_target_set(tmp_path)
