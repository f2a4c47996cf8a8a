"""The learned controller's training: the imitation environment, PPO end to end on a tiny library (logs,
checkpoints, --resume, the numpy export equal to SB3's deterministic action), Ray actors as environments, CLI."""

from __future__ import annotations

import csv
import pickle
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from click.testing import CliRunner  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402

from embodied_pose.cli import main  # noqa: E402
from embodied_pose.control.learned import ActionScale, ControllerWeights, LearnedController, policy_mean  # noqa: E402
from embodied_pose.control.observation import OBSERVATION_DIM  # noqa: E402
from embodied_pose.train.controller_env import ImitationConfig, ImitationEnv  # noqa: E402
from embodied_pose.train.controller_trainer import LOG_FIELDS, TrainControllerConfig, train_controller  # noqa: E402

TINY = TrainControllerConfig(total_steps=128, n_envs=1, n_steps=64, batch_size=32, n_epochs=2, hidden=(32, 32),
                             imitation=ImitationConfig(max_frames=40))


def test_the_environment_follows_a_clip_with_the_model_based_controller(walk_library):
    env = ImitationEnv(walk_library.path)
    assert len(env.clip_ids) == len(walk_library.clips("train"))
    obs, info = env.reset(seed=0, options={"clip": 0, "frame": 0})
    assert obs.shape == (OBSERVATION_DIM,) and info == {"clip": 0, "frame": 0}
    rewards, done, steps = [], False, 0
    while not done:
        obs, reward, terminated, truncated, info = env.step(np.zeros(75, np.float32))
        rewards.append(reward)
        done, steps = terminated or truncated, steps + 1
    assert steps == min(ImitationConfig().max_frames, len(env._clip.pose) - 1)
    assert info["success"] and not terminated and info["clip"] == 0
    assert 0.7 < np.mean(rewards) <= 1.0 and info["joint_error"] < 0.05


def test_a_wild_action_fails_the_episode(walk_library):
    env = ImitationEnv(walk_library.path, config=ImitationConfig(scale=ActionScale(hinge=1.0, force=0.5, torque=0.5)))
    env.reset(seed=0, options={"clip": 0, "frame": 5})
    for _ in range(60):
        _, _, terminated, truncated, info = env.step(np.ones(75, np.float32))
        if terminated or truncated:
            break
    assert terminated and info["success"] is False


def test_clip_probabilities_steer_the_draw(walk_library):
    env = ImitationEnv(walk_library.path)
    p = np.zeros(len(env.clip_ids))
    p[2] = 1.0
    env.set_clip_probabilities(p)
    assert {env.reset(seed=s)[1]["clip"] for s in range(5)} == {2}
    with pytest.raises(ValueError, match="clip probabilities"):
        env.set_clip_probabilities(np.ones(len(env.clip_ids) + 1))


def test_training_writes_logs_and_weights_and_resumes(walk_library, tmp_path):
    out = tmp_path / "run"
    summary = train_controller(walk_library.path, out, TINY)
    assert summary["steps"] >= 128
    for name in ("log.csv", "checkpoint.zip", "vecnormalize.pkl", "sampler.json", "controller.npz", "config.json"):
        assert (out / name).is_file(), name
    assert list((out / "tb").iterdir())
    weights = ControllerWeights.load(out / "controller.npz")
    assert weights.architecture.hidden == (32, 32) and weights.training["steps"] == summary["steps"]
    # the numpy export computes SB3's deterministic action
    model = PPO.load(out / "checkpoint.zip", device="cpu")
    with (out / "vecnormalize.pkl").open("rb") as f:
        normalise = pickle.load(f)
    rng = np.random.default_rng(0)
    raw = (normalise.obs_rms.mean + rng.normal(size=(4, OBSERVATION_DIM)) * np.sqrt(normalise.obs_rms.var))
    raw = raw.astype(np.float32)
    expected, _ = model.predict(normalise.normalize_obs(raw), deterministic=True)
    np.testing.assert_allclose(np.stack([policy_mean(weights, o) for o in raw]), expected, atol=1e-5)
    with (out / "log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert rows and list(rows[0]) == list(LOG_FIELDS)
    with (out / "log.csv").open("a") as f:  # a row written after the checkpoint, then interrupted
        f.write("99" + "," * (len(LOG_FIELDS) - 1) + "\n")
    resumed = train_controller(walk_library.path, out, replace(TINY, total_steps=256), resume=True)
    assert resumed["steps"] >= 256
    with (out / "log.csv").open() as f:
        rollouts = [int(r["rollout"]) for r in csv.DictReader(f)]
    assert rollouts == list(range(1, len(rollouts) + 1)) and 99 not in rollouts
    assert isinstance(LearnedController(ControllerWeights.load(out / "controller.npz")), LearnedController)


def test_resume_without_a_checkpoint_is_refused(walk_library, tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing to resume"):
        train_controller(walk_library.path, tmp_path / "none", TINY, resume=True)


def test_environments_as_ray_actors(walk_library, ray_address):
    from embodied_pose.train.ray_vec_env import RayVecEnv

    venv = RayVecEnv(str(walk_library.path), "train", ImitationConfig(max_frames=5), None, 2, ray_address)
    try:
        venv.seed(3)
        obs = venv.reset()
        assert obs.shape == (2, OBSERVATION_DIM)
        ids = ImitationEnv(walk_library.path).clip_ids
        assert venv.get_attr("clip_ids") == [ids] * 2
        venv.env_method("set_clip_probabilities", np.eye(len(ids))[1])
        ends = []
        for _ in range(12):
            obs, rewards, dones, infos = venv.step(np.zeros((2, 75), np.float32))
            ends += [info for info, done in zip(infos, dones, strict=True) if done]
        assert obs.shape == (2, OBSERVATION_DIM) and rewards.shape == (2,)
        assert ends and all("terminal_observation" in i and "success" in i for i in ends)
        assert {venv.get_attr("_index")[0], venv.get_attr("_index")[1]} == {1}  # the resets drew clip 1
    finally:
        venv.close()


def test_training_on_ray_actors(walk_library, ray_address, tmp_path):
    summary = train_controller(walk_library.path, tmp_path / "ray", replace(TINY, n_envs=2), ray_address=ray_address)
    assert summary["steps"] >= 128 and (tmp_path / "ray" / "controller.npz").is_file()


def test_train_controller_cli(walk_library, tmp_path):
    out = tmp_path / "cli"
    result = CliRunner().invoke(main, ["train", "controller", "--library", str(walk_library.path), "--out", str(out),
                                       "--steps", "64", "--envs", "1", "--json", str(tmp_path / "s.json")])
    assert result.exit_code == 0, result.output
    assert "controller.npz" in result.output and (out / "controller.npz").is_file()
    again = CliRunner().invoke(main, ["train", "controller", "--library", str(walk_library.path), "--out",
                                      str(tmp_path / "nothing"), "--resume"])
    assert again.exit_code != 0 and "nothing to resume" in again.output
