"""The orientation TCN's trainer on a few real episodes: it learns, logs, writes weights and resumes."""

from __future__ import annotations

import csv
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

pytest.importorskip("torch")

import embodied_pose  # noqa: E402
from embodied_pose.dataset.episodes import EpisodeConfig, generate_episodes, write_shards  # noqa: E402
from embodied_pose.motion.retarget import retarget_file  # noqa: E402
from embodied_pose.orientation_tcn import TCNArchitecture, TCNWeights  # noqa: E402
from embodied_pose.train.tcn_trainer import TrainTCNConfig, train_tcn  # noqa: E402

WALK = Path(embodied_pose.__file__).parent / "data" / "mocap" / "cmu_02_01_walk.bvh"


def test_training_lowers_the_error_and_resumes(tmp_path):
    motion = retarget_file(WALK)
    config = EpisodeConfig(frames=40)
    write_shards(generate_episodes([("walk", motion)], 12, 0, config), tmp_path / "train", shard_size=6)
    write_shards(generate_episodes([("walk", motion)], 3, 1, config), tmp_path / "val")
    tiny = TrainTCNConfig(epochs=6, batch_size=4, learning_rate=3e-3, architecture=TCNArchitecture(channels=16))
    out = tmp_path / "run"
    row = train_tcn(tmp_path / "train", tmp_path / "val", out, tiny, progress=False)
    with (out / "log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6 and float(rows[-1]["train_loss"]) < float(rows[0]["train_loss"])
    weights = TCNWeights.load(out / "tcn.npz")
    assert weights.training["epochs_done"] == 6 and row["val_heading_median_deg"] >= 0.0
    train_tcn(tmp_path / "train", tmp_path / "val", out, replace(tiny, epochs=8), resume=True, progress=False)
    assert TCNWeights.load(out / "tcn.npz").training["epochs_done"] == 8
    shutil.rmtree(out)
