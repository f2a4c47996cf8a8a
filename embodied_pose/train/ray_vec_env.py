"""The controller's training environments as Ray actors, so the rollouts run on every machine of a cluster.

`RayVecEnv` is a Stable-Baselines3 `VecEnv`: each environment is one `ImitationEnv` in a Ray actor (one CPU);
a step sends every actor its action at once and waits for all of them; an environment whose episode ended is
reset inside its actor (as SB3's own vectorised environments do: the last observation goes into the info as
``terminal_observation``). The motion library must be readable at the same path on every machine of the
cluster (a shared file system, or a copy), and so must a target set. The PPO update itself runs in the driver.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from embodied_pose.parallel import connect_ray
from embodied_pose.train.controller_env import ImitationConfig, ImitationEnv


class _EnvironmentActor:
    """One ImitationEnv inside a Ray actor."""

    def __init__(self, library: str, split: str, config: ImitationConfig, clip_ids: list[str] | None,
                 targets: str | None) -> None:
        self.env = ImitationEnv(library, split, config, clip_ids, targets)

    def spaces(self) -> tuple[Any, Any]:
        return self.env.observation_space, self.env.action_space

    def reset(self, seed: int | None, options: dict | None) -> tuple[np.ndarray, dict]:
        return self.env.reset(seed=seed, options=options)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, dict, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["TimeLimit.truncated"] = truncated and not terminated
        reset_info: dict = {}
        if terminated or truncated:
            info["terminal_observation"] = obs
            obs, reset_info = self.env.reset()
        return obs, reward, terminated or truncated, info, reset_info

    def get(self, name: str) -> Any:
        return getattr(self.env, name)

    def set(self, name: str, value: Any) -> None:
        setattr(self.env, name, value)

    def call(self, name: str, args: tuple, kwargs: dict) -> Any:
        return getattr(self.env, name)(*args, **kwargs)


class RayVecEnv(VecEnv):
    """n_envs ImitationEnv actors on the Ray cluster at `address` (see the module docstring)."""

    def __init__(self, library: str, split: str, config: ImitationConfig, clip_ids: list[str] | None, n_envs: int,
                 address: str, targets: str | None = None) -> None:
        self._ray, self._owns_ray, _ = connect_ray(address)
        actor = self._ray.remote(num_cpus=1)(_EnvironmentActor)
        self.actors = [actor.remote(library, split, config, clip_ids, targets) for _ in range(n_envs)]
        observation_space, action_space = self._ray.get(self.actors[0].spaces.remote())
        super().__init__(n_envs, observation_space, action_space)
        self._pending: list[Any] = []

    def _targets(self, indices: VecEnvIndices) -> list[Any]:
        return [self.actors[i] for i in self._get_indices(indices)]

    def reset(self) -> np.ndarray:
        futures = [a.reset.remote(self._seeds[i], self._options[i]) for i, a in enumerate(self.actors)]
        results = self._ray.get(futures)
        self.reset_infos = [info for _, info in results]
        self._reset_seeds()
        self._reset_options()
        return np.stack([obs for obs, _ in results])

    def step_async(self, actions: np.ndarray) -> None:
        self._pending = [a.step.remote(action) for a, action in zip(self.actors, actions, strict=True)]

    def step_wait(self) -> VecEnvStepReturn:
        results = self._ray.get(self._pending)
        self._pending = []
        obs = np.stack([r[0] for r in results])
        rewards = np.array([r[1] for r in results], dtype=np.float32)
        dones = np.array([r[2] for r in results], dtype=bool)
        infos = [r[3] for r in results]
        self.reset_infos = [r[4] for r in results]
        return obs, rewards, dones, infos

    def close(self) -> None:
        for a in self.actors:
            self._ray.kill(a)
        self.actors = []
        if self._owns_ray:
            self._ray.shutdown()
            self._owns_ray = False

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._ray.get([a.get.remote(attr_name) for a in self._targets(indices)])

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._ray.get([a.set.remote(attr_name, value) for a in self._targets(indices)])

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        return self._ray.get([a.call.remote(method_name, method_args, method_kwargs) for a in self._targets(indices)])

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs
