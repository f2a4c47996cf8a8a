"""PPO training of the learned humanoid controller (Stable-Baselines3), top to bottom.

1. Environments: `n_envs` copies of `ImitationEnv` on the library's train split, in worker processes
   (SB3's SubprocVecEnv; one process: in this one), or in Ray actors across machines (`ray_vec_env`,
   when a Ray address is given); VecMonitor counts episodes, VecNormalize normalises observations and rewards.
2. The policy: SB3's PPO with an MLP (`hidden` tanh layers, separate for the policy and the value) whose
   action head starts at nearly zero (SB3 initialises it with gain 0.01): training starts from the
   model-based controller, which already walks, and the exploration noise (`log_std_init`) is small.
3. Each rollout (`n_steps` per environment) the episodes' outcomes feed the hard-negative sampler
   (`hard_negatives`), whose drawing probabilities go to every environment before the next rollout.
4. Written to the run folder: ``log.csv`` (one row per rollout: steps, episodes, success, reward, joint error,
   residual force, PPO's losses, steps/s), TensorBoard events (``tb/``), ``checkpoint.zip`` + ``vecnormalize.pkl``
   + ``sampler.json`` (every `checkpoint_every_s` and at the end; ``--resume`` continues from them) and
   ``controller.npz`` (the numpy weights of the last checkpoint, what `estimate --controller PATH` runs),
   ``config.json``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecMonitor, VecNormalize

from embodied_pose.atomic_io import write_json_atomic, write_npz_atomic
from embodied_pose.control.learned import ControllerArchitecture, ControllerWeights
from embodied_pose.train.controller_env import ImitationConfig, ImitationEnv
from embodied_pose.train.hard_negatives import HardNegativeConfig, HardNegativeSampler

LOG_FIELDS = ("rollout", "steps", "episodes", "success", "clip_success", "clips_tried", "episode_frames",
              "reward_per_frame", "joint_error_mm",
              "residual_force", "policy_loss", "value_loss", "approx_kl", "entropy", "std", "steps_per_s", "wall_s")


@dataclass(frozen=True)
class TrainControllerConfig:
    """Every number of a training run (see the module docstring; PPO's names are SB3's)."""

    total_steps: int = 2_000_000
    n_envs: int = 2
    n_steps: int = 2048
    batch_size: int = 1024
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.95
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    max_grad_norm: float = 0.5
    target_kl: float = 0.05
    log_std_init: float = -0.7
    hidden: tuple[int, ...] = (256, 256)
    seed: int = 0
    checkpoint_every_s: float = 300.0
    torch_threads: int = 1
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    hard_negatives: HardNegativeConfig = field(default_factory=HardNegativeConfig)


def _make_env(library: str, config: ImitationConfig, clip_ids: list[str] | None,
              targets: str | None) -> ImitationEnv:
    return ImitationEnv(library, "train", config, clip_ids, targets)


def make_vec_env(library: str | Path, config: TrainControllerConfig, *, clip_ids: list[str] | None = None,
                 targets: str | Path | None = None, ray_address: str | None = None) -> VecEnv:
    """The training environments (see the module docstring, step 1), seeded with config.seed + i; targets: a
    target set (`estimator_targets`) as the reference instead of the library's train clips."""
    targets = str(targets) if targets is not None else None
    factories = [lambda: _make_env(str(library), config.imitation, clip_ids, targets)] * config.n_envs
    if ray_address:
        from embodied_pose.train.ray_vec_env import RayVecEnv

        venv: VecEnv = RayVecEnv(str(library), "train", config.imitation, clip_ids, config.n_envs, ray_address,
                                 targets)
    elif config.n_envs == 1:
        venv = DummyVecEnv(factories)
    else:
        venv = SubprocVecEnv(factories, start_method="spawn")
    venv.seed(config.seed)
    return VecMonitor(venv)


def export_weights(model: PPO, normalise: VecNormalize, config: TrainControllerConfig,
                   training: dict) -> ControllerWeights:
    """The policy's mean action as numpy arrays (`control.learned.policy_mean` computes what SB3's
    deterministic action is)."""
    policy = model.policy
    layers = [m for m in policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)] + [policy.action_net]
    arrays: dict[str, np.ndarray] = {"obs_mean": normalise.obs_rms.mean.astype(np.float32),
                                     "obs_var": normalise.obs_rms.var.astype(np.float32)}
    for i, layer in enumerate(layers):
        arrays[f"w{i}"] = layer.weight.detach().cpu().numpy().astype(np.float32)
        arrays[f"b{i}"] = layer.bias.detach().cpu().numpy().astype(np.float32)
    architecture = ControllerArchitecture(hidden=tuple(layer.out_features for layer in layers[:-1]),
                                          action_dim=layers[-1].out_features, action=config.imitation.action,
                                          observation_clip=float(normalise.clip_obs))
    return ControllerWeights(architecture, config.imitation.scale, arrays, training)


class _TrainingCallback(BaseCallback):
    """Per rollout: the sampler's records and probabilities, the log row, the progress bar, checkpoints."""

    def __init__(self, out: Path, config: TrainControllerConfig, sampler: HardNegativeSampler, rollout: int,
                 progress: Any, start_wall: float) -> None:
        super().__init__()
        self.out, self.config, self.sampler = out, config, sampler
        self.rollout, self.progress = rollout, progress
        self.wall0 = start_wall
        self.clock0 = time.monotonic()
        self.last_checkpoint = time.monotonic()

    def _reset_rollout(self) -> None:
        self.successes: list[bool] = []
        self.lengths: list[int] = []
        self.rewards: list[float] = []
        self.errors: list[float] = []
        self.forces: list[float] = []
        self.rollout_start = time.monotonic()
        self.rollout_steps0 = self.num_timesteps

    def _on_training_start(self) -> None:
        self.training_env.env_method("set_clip_probabilities", self.sampler.probabilities())
        self._reset_rollout()

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "joint_error" in info:  # not after a simulation blow-up
                self.errors.append(info["joint_error"])
                self.forces.append(info["residual_force"])
            if "success" in info:
                self.sampler.record(int(info["clip"]), bool(info["success"]))
                self.successes.append(bool(info["success"]))
            if "episode" in info:
                self.lengths.append(int(info["episode"]["l"]))
                self.rewards.append(float(info["episode"]["r"]))
        self.progress.update(self.training_env.num_envs)
        return True

    def _on_rollout_end(self) -> None:
        self.training_env.env_method("set_clip_probabilities", self.sampler.probabilities())

    def _on_training_end(self) -> None:
        if self.successes or self.errors:
            self._write_row()

    def _on_rollout_start(self) -> None:
        if self.successes or self.errors:
            self._write_row()
        if time.monotonic() - self.last_checkpoint >= self.config.checkpoint_every_s:
            save_checkpoint(self.out, self.model, self.sampler, self.config, self.rollout)
            self.last_checkpoint = time.monotonic()
        self._reset_rollout()

    def _write_row(self) -> None:
        self.rollout += 1
        values = self.model.logger.name_to_value
        steps = self.num_timesteps - self.rollout_steps0
        seconds = max(time.monotonic() - self.rollout_start, 1e-9)
        frames = float(np.sum(self.lengths)) if self.lengths else 0.0
        clip_success = self.sampler.success()
        tried = np.array([len(h) > 0 for h in self.sampler.history])
        # VecMonitor sits below VecNormalize: its episode rewards are the environment's own
        raw_reward = float(np.sum(self.rewards)) / frames if frames else float("nan")
        row = {
            "rollout": self.rollout, "steps": self.num_timesteps, "episodes": len(self.successes),
            "success": float(np.mean(self.successes)) if self.successes else float("nan"),
            # the mean over the tried clips of their recent success: what the drawn episodes' success (biased to
            # the hard clips by design) does not show
            "clip_success": float(np.mean(clip_success[tried])) if tried.any() else float("nan"),
            "clips_tried": int(tried.sum()),
            "episode_frames": float(np.mean(self.lengths)) if self.lengths else float("nan"),
            "reward_per_frame": raw_reward,
            "joint_error_mm": 1e3 * float(np.mean(self.errors)) if self.errors else float("nan"),
            "residual_force": float(np.mean(self.forces)) if self.forces else float("nan"),
            "policy_loss": values.get("train/policy_gradient_loss", float("nan")),
            "value_loss": values.get("train/value_loss", float("nan")),
            "approx_kl": values.get("train/approx_kl", float("nan")),
            "entropy": -values.get("train/entropy_loss", float("nan")),
            "std": values.get("train/std", float("nan")),
            "steps_per_s": steps / seconds,
            "wall_s": self.wall0 + time.monotonic() - self.clock0,
        }
        path = self.out / "log.csv"
        new = not path.exists()
        with path.open("a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=LOG_FIELDS)
            if new:
                writer.writeheader()
            writer.writerow({k: (round(v, 5) if isinstance(v, float) else v) for k, v in row.items()})
        for k in ("success", "clip_success", "joint_error_mm", "residual_force", "reward_per_frame"):
            self.logger.record(f"imitation/{k}", row[k])
        self.progress.set_postfix(clips=f"{row['clip_success']:.2f}", success=f"{row['success']:.2f}",
                                  err_mm=f"{row['joint_error_mm']:.0f}",
                                  force=f"{row['residual_force']:.3f}", refresh=False)


def save_checkpoint(out: Path, model: PPO, sampler: HardNegativeSampler, config: TrainControllerConfig,
                    rollout: int) -> None:
    """checkpoint.zip, vecnormalize.pkl, sampler.json and controller.npz, each written whole."""
    normalise = model.get_env()
    tmp = out / "checkpoint.tmp.zip"
    model.save(tmp)
    tmp.replace(out / "checkpoint.zip")
    tmp_norm = out / "vecnormalize.tmp.pkl"
    normalise.save(str(tmp_norm))
    tmp_norm.replace(out / "vecnormalize.pkl")
    training = {"steps": int(model.num_timesteps), "rollouts": rollout, "config": _config_dict(config),
                "algorithm": "PPO (stable-baselines3)"}
    write_npz_atomic(out / "controller.npz", export_weights(model, normalise, config, training).to_arrays())
    # last: its step count says which checkpoint the other files belong to
    write_json_atomic(out / "sampler.json", {"rollout": rollout, "steps": int(model.num_timesteps),
                                             "history": sampler.state()})


def _ppo_numbers(config: TrainControllerConfig) -> dict[str, Any]:
    """PPO's hyper-parameters from the config (for a new model, and over those of a run started from)."""
    return {"learning_rate": config.learning_rate, "n_steps": config.n_steps, "batch_size": config.batch_size,
            "n_epochs": config.n_epochs, "gamma": config.gamma, "gae_lambda": config.gae_lambda,
            "clip_range": config.clip_range, "max_grad_norm": config.max_grad_norm, "target_kl": config.target_kl}


def _config_dict(config: TrainControllerConfig) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(config)))


def _truncate_log(path: Path, rollout: int) -> None:
    """Drop log rows after `rollout` (a resumed run repeats what came after the checkpoint)."""
    if not path.exists():
        return
    with path.open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if int(r["rollout"]) <= rollout]
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=LOG_FIELDS)
        writer.writeheader()
        writer.writerows(rows)


def train_controller(library: str | Path, out: str | Path, config: TrainControllerConfig | None = None, *,
                     resume: bool = False, clip_ids: list[str] | None = None, ray_address: str | None = None,
                     targets: str | Path | None = None, start_from: str | Path | None = None,
                     progress: Any = None) -> dict:
    """Train (or with `resume` continue) a controller in folder `out`. targets: follow a target set (the second
    stage) instead of the library's clips; start_from: another run folder whose policy and normalisation this
    run starts from (its step count restarts at 0); progress: a tqdm-like bar (update, set_postfix) or None.
    -> summary dict (steps, rollouts, wall_s, the last log row)"""
    config = config if config is not None else TrainControllerConfig()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.torch_threads)
    checkpoint = out / "checkpoint.zip"
    if resume and not checkpoint.exists():
        raise FileNotFoundError(f"{checkpoint}: nothing to resume (train without --resume first)")
    if start_from is not None and not resume and not (Path(start_from) / "checkpoint.zip").exists():
        raise FileNotFoundError(f"{Path(start_from) / 'checkpoint.zip'}: no run to start from")
    venv = make_vec_env(library, config, clip_ids=clip_ids, targets=targets, ray_address=ray_address)
    n_clips = len(venv.get_attr("clip_ids", [0])[0])
    sampler = HardNegativeSampler(n_clips, config.hard_negatives)
    rollout, wall0 = 0, 0.0
    if resume:
        venv = VecNormalize.load(str(out / "vecnormalize.pkl"), venv)
        state = json.loads((out / "sampler.json").read_text())
        # a new seed per resumption: the environments and the action noise do not replay the run's start
        model = PPO.load(checkpoint, env=venv, device="cpu", seed=config.seed + int(state["rollout"]))
        if int(state["steps"]) != model.num_timesteps:
            raise ValueError(f"{out}: checkpoint.zip is at step {model.num_timesteps}, sampler.json at "
                             f"{state['steps']} (a save was interrupted); restore one or start afresh")
        sampler.load_state(state["history"])
        rollout = int(state["rollout"])
        _truncate_log(out / "log.csv", rollout)
        wall0 = _last_wall(out / "log.csv")
    elif start_from is not None:
        (out / "log.csv").unlink(missing_ok=True)
        venv = VecNormalize.load(str(Path(start_from) / "vecnormalize.pkl"), venv)
        venv.gamma = config.gamma
        model = PPO.load(Path(start_from) / "checkpoint.zip", env=venv, device="cpu", seed=config.seed,
                         **_ppo_numbers(config))
        model.num_timesteps = 0
    else:
        (out / "log.csv").unlink(missing_ok=True)
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=config.gamma)
        model = PPO(
            "MlpPolicy", venv, **_ppo_numbers(config),
            policy_kwargs={"net_arch": {"pi": list(config.hidden), "vf": list(config.hidden)},
                           "activation_fn": torch.nn.Tanh, "log_std_init": config.log_std_init},
            seed=config.seed, device="cpu", verbose=0)
    write_json_atomic(out / "config.json", _config_dict(config))
    model.set_logger(configure(str(out / "tb"), ["tensorboard"]))
    remaining = max(config.total_steps - int(model.num_timesteps), 0)
    if progress is None:
        progress = _NoProgress()
    progress.update(int(model.num_timesteps))
    callback = _TrainingCallback(out, config, sampler, rollout, progress, wall0)
    venv.env_method("set_clip_probabilities", sampler.probabilities())  # before learn's first reset
    t0 = time.monotonic()
    try:
        if remaining > 0:
            model.learn(remaining, callback=callback, reset_num_timesteps=False, progress_bar=False)
        save_checkpoint(out, model, sampler, config, callback.rollout)
    finally:
        venv.close()
    return {"steps": int(model.num_timesteps), "rollouts": callback.rollout, "wall_s": wall0 + time.monotonic() - t0,
            "last": _last_row(out / "log.csv")}


def _last_row(path: Path) -> dict:
    if not path.exists():
        return {}
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return rows[-1] if rows else {}


def _last_wall(path: Path) -> float:
    try:
        return float(_last_row(path).get("wall_s", 0.0))
    except ValueError:
        return 0.0


class _NoProgress:
    def update(self, n: int) -> None:
        pass

    def set_postfix(self, **kwargs: Any) -> None:
        pass
