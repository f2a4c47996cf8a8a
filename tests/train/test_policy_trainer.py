"""Dynamics-regulated training end to end on a tiny library: rollouts through the estimator, the fit, logs,
checkpoints and --resume."""

from __future__ import annotations

import csv
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("torch")

from embodied_pose.dataset.episodes import EpisodeConfig, generate_episodes  # noqa: E402
from embodied_pose.parallel import ExecutorConfig  # noqa: E402
from embodied_pose.policy.network import PolicyWeights  # noqa: E402
from embodied_pose.train.policy_trainer import LOG_FIELDS, TrainPolicyConfig, chunk_index, train_policy  # noqa: E402
from embodied_pose.train.rollouts import RolloutConfig, rollout  # noqa: E402
from tests.policy.test_learned import random_weights  # noqa: E402

TINY = TrainPolicyConfig(iterations=1, warmup_episodes=3, warmup_epochs=2, episodes_per_iteration=2, epochs=2,
                         chunk=12, burn_in=4, batch_size=4,
                         episodes=EpisodeConfig(frames=24))


@pytest.fixture(scope="module")
def library(walk_library):
    return walk_library


def test_chunks_cover_every_frame_once_with_a_loss():
    chunks = chunk_index([30, 5, 0], chunk=12, burn_in=4)
    covered = {0: [], 1: []}
    for e, start, first in chunks:
        n = min(start + 12, (30, 5)[e]) - start
        covered[e].extend(range(start + first, start + n))
    assert sorted(covered[0]) == list(range(30)) and sorted(covered[1]) == list(range(5))


def test_a_rollout_runs_the_estimator_and_labels_the_truth(library):
    clips = [(e["id"], library.load(e)) for e in library.clips("train")]
    episode = next(generate_episodes(clips, 1, 0, EpisodeConfig(frames=20)))
    out = rollout(episode, random_weights(zero_mean=True), 0, RolloutConfig())
    n = out["frames"]
    assert 0 < n <= 19 and out["features"].shape == (n, 259) and out["labels"].shape == (n, 75)
    assert out["occupancy"].shape == (n, 16 ** 3) and out["resets"][0]
    assert np.all(np.isfinite(out["labels"])) and np.abs(out["labels"]).max() <= 10.0
    strict = rollout(episode, random_weights(zero_mean=True), 0, replace(RolloutConfig(), deviation_m=0.0))
    assert strict["frames"] == 1 and strict["stopped"]


def test_training_writes_logs_and_weights_and_resumes(library, tmp_path):
    out = tmp_path / "run"
    row = train_policy(library, out, TINY, executor=ExecutorConfig(workers=1), progress=False, echo=lambda s: None)
    assert row["iteration"] == 0 and row["frames"] > 0 and np.isfinite(row["loss_end"])
    for name in ("log.csv", "checkpoint.pt", "policy.npz", "config.json", "summary.json"):
        assert (out / name).is_file(), name
    first = PolicyWeights.load(out / "policy.npz")
    assert np.any(first.arrays["prim_w2"][:, :75] != 0.0)  # the fit moved the mean layers
    assert first.arrays["feature_std"].min() > 0.0
    with (out / "log.csv").open("a") as f:  # a row of an iteration run after the checkpoint, then interrupted
        f.write("1" + "," * (len(LOG_FIELDS) - 1) + "\n")
    row = train_policy(library, out, replace(TINY, iterations=2), resume=True, executor=ExecutorConfig(workers=1),
                       progress=False, echo=lambda s: None)
    assert row["iteration"] == 1
    with (out / "log.csv").open() as f:
        assert [r["iteration"] for r in csv.DictReader(f)] == ["0", "1"]
    second = PolicyWeights.load(out / "policy.npz")
    assert second.training["iterations_done"] == 2
    assert not np.allclose(second.arrays["prim_w2"], first.arrays["prim_w2"])
    with pytest.raises(ValueError, match="no checkpoint"):
        train_policy(library, tmp_path / "empty", TINY, resume=True, progress=False, echo=lambda s: None)


def test_the_velocity_term_counts_only_pairs_without_a_reset():
    import torch

    from embodied_pose.train.policy_trainer import policy_loss

    labels = torch.zeros(1, 3, 75)
    pred = torch.zeros(1, 3, 75)
    pred[0, 2] = 1.0  # frame 2 off by one everywhere: per-frame L1 1/3, the change 1 -> 2 off by one
    mask = torch.ones(1, 3)
    no_reset = torch.zeros(1, 3, dtype=torch.bool)
    assert float(policy_loss(pred, labels, mask, no_reset, 0.0)) == pytest.approx(1 / 3)
    assert float(policy_loss(pred, labels, mask, no_reset, 1.0)) == pytest.approx(1 / 3 + 1 / 2)
    reset = no_reset.clone()
    reset[0, 2] = True  # the GRU restarted at frame 2: that change is no motion
    assert float(policy_loss(pred, labels, mask, reset, 1.0)) == pytest.approx(1 / 3)


def test_rollouts_run_on_a_ray_cluster(library, tmp_path, ray_address):
    config = replace(TINY, warmup_episodes=2)
    row = train_policy(library, tmp_path / "ray", config, executor=ExecutorConfig(workers=2, ray_address=ray_address),
                       progress=False, echo=lambda s: None)
    assert row["episodes"] == 2 and row["frames"] > 0
    assert PolicyWeights.load(tmp_path / "ray" / "policy.npz").training["iterations_done"] == 1
