"""The imitation environment the learned controller is trained in (Gymnasium), around the project's own
humanoid, scene and model-based controller.

An episode: a reference clip of the motion library (drawn with the probabilities `set_clip_probabilities`
gives, the hard-negative sampler's), on the clip's own fitted body (height, mass, segment scales: the bodies
of the library); the simulation starts at a random frame's pose with the clip's velocity (reference-state
initialisation); each step is one video frame: the action (75,) in [-1, 1] is `control.learned.correction_of`
the model-based controller's hinge targets and residual wrench, the controller runs the frame's physics
substeps towards the clip's next pose (exactly `LearnedController.act`). It ends when the simulated joints
are on average more than `fail_distance` from the reference (terminated: a balance failure) or the clip or
`max_frames` ends (truncated: a success).

Reward (UHC, Luo et al. 2021, with its terms on the 24 SMPL joints), each term in (0, 1]:
w_pose exp(-k_pose sum of squared hinge-angle errors) + w_velocity exp(-k_velocity sum of squared hinge
velocity errors) + w_joints exp(-k_joints mean squared joint distance) + w_root exp(-k_root squared pelvis
distance), minus w_residual times the residual force (fraction of m g) the frame needed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from embodied_pose.body.kinematics import joint_positions
from embodied_pose.body.skeleton import Body
from embodied_pose.control.controller import ControllerConfig, ModelBasedController
from embodied_pose.control.learned import ActionScale, correction_of
from embodied_pose.control.observation import ACTION_DIMS, OBSERVATION_DIM, body_features, controller_observation
from embodied_pose.control.simulation import Simulation, SimulationError
from embodied_pose.dataset.library import MotionLibrary
from embodied_pose.humanoid.qpos import pose_to_qpos, wrap_angle
from embodied_pose.scene import builtin_scene
from embodied_pose.scene.io import scene_from_dict
from embodied_pose.train.estimator_targets import load_target_clip, read_target_set


@dataclass(frozen=True)
class ImitationConfig:
    """The episode and reward (see the module docstring); action: what the action corrects (`ACTION_DIMS`);
    scale: what an action of 1 means."""

    max_frames: int = 300
    fail_distance: float = 0.3
    w_pose: float = 0.3
    w_velocity: float = 0.1
    w_joints: float = 0.3
    w_root: float = 0.3
    w_residual: float = 0.3
    k_pose: float = 1.0
    k_velocity: float = 0.005
    k_joints: float = 300.0
    k_root: float = 100.0
    scene: str = "empty"
    physics_hz: float = 450.0
    action: str = "offsets"
    scale: ActionScale = ActionScale()
    controller: ControllerConfig = ControllerConfig()

    def __post_init__(self) -> None:
        if self.action not in ACTION_DIMS:
            raise ValueError(f"ImitationConfig.action must be one of {', '.join(ACTION_DIMS)}, got {self.action!r}")


@dataclass(frozen=True, eq=False)
class ReferenceClip:
    """One clip prepared for imitation: id, body, fps, pose (T, 75), qpos (T, nq), joints (T, 24, 3),
    hinge_velocity (T, 69) (backward differences q_t - q_{t-1}, as the controller's target velocity; the
    first repeated)."""

    id: str
    body: Body
    fps: float
    pose: np.ndarray
    qpos: np.ndarray
    joints: np.ndarray
    hinge_velocity: np.ndarray


def reference_clip(clip_id: str, pose: np.ndarray, body: Body, fps: float, sim: Simulation) -> ReferenceClip:
    """Everything an episode compares with, computed once per clip. pose: (T, 75), T >= 2."""
    idx = sim.indices
    qpos = pose_to_qpos(pose, idx)
    hinges = qpos[:, idx.hinge_qpos.ravel()]
    velocity = np.empty_like(hinges)
    velocity[1:] = wrap_angle(np.diff(hinges, axis=0)) * fps
    velocity[0] = velocity[1]
    return ReferenceClip(clip_id, body, fps, pose, qpos, joint_positions(body, pose), velocity)


class ImitationEnv(gym.Env):
    """Imitation of reference clips by the corrected model-based controller (see the module docstring).

    library: a built motion library; split: whose clips ("train"); clip_ids: a subset (None: all of the
    split with at least 2 frames); targets: a target set (`estimator_targets`) whose clips are the reference
    instead of the library's (each on its height-only body, in its room). `info` at an episode's end carries
    ``clip`` (its index) and ``success``.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, library: str | Path, split: str = "train", config: ImitationConfig | None = None,
                 clip_ids: list[str] | None = None, targets: str | Path | None = None) -> None:
        super().__init__()
        self.config = config if config is not None else ImitationConfig()
        self.targets = Path(targets) if targets is not None else None
        if self.targets is not None:
            self.library = None
            entries = [e for e in read_target_set(self.targets)["clips"] if int(e["frames"]) >= 2]
        else:
            self.library = MotionLibrary(library)
            entries = [e for e in self.library.clips(split) if int(e["frames"]) >= 2]
        if clip_ids is not None:
            wanted = set(clip_ids)
            entries = [e for e in entries if e["id"] in wanted]
        if not entries:
            raise ValueError(f"{targets or library}: no clips of the {split} split to imitate")
        self.entries = entries
        self.clip_ids = [e["id"] for e in entries]
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (OBSERVATION_DIM,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (ACTION_DIMS[self.config.action],), np.float32)
        self._probabilities = np.full(len(entries), 1.0 / len(entries))
        self._clips: dict[int, tuple[ReferenceClip, Simulation, np.ndarray]] = {}
        self.controller = ModelBasedController(self.config.controller)
        self._scene = builtin_scene(self.config.scene)
        self._clip: ReferenceClip | None = None
        self._sim: Simulation | None = None
        self._body_part = np.zeros(26)
        self._index = 0
        self._frame = 0
        self._frames = 0
        self._previous_target = np.zeros(0)

    # ------------------------------------------------------------------ sampling
    def set_clip_probabilities(self, probabilities: np.ndarray) -> None:
        """The hard-negative sampler's drawing probabilities (n_clips,)."""
        p = np.asarray(probabilities, dtype=float)
        if p.shape != (len(self.entries),) or not np.all(p >= 0) or not p.sum() > 0:
            raise ValueError(f"clip probabilities must be ({len(self.entries)},) non-negative, got {p.shape}")
        self._probabilities = p / p.sum()

    def _prepared(self, index: int) -> tuple[ReferenceClip, Simulation, np.ndarray]:
        if index not in self._clips:
            if self.library is not None:
                motion = self.library.load(self.entries[index])
                pose, body, fps, scene = motion.pose, motion.body, motion.fps, self._scene
            else:
                pose, body, fps, scene_json = load_target_clip(self.targets, self.entries[index])
                scene = scene_from_dict(json.loads(scene_json), source=f"{self.targets} {self.clip_ids[index]}")
            sim = Simulation(body, scene, fps=fps, physics_hz=self.config.physics_hz)
            clip = reference_clip(self.clip_ids[index], pose, body, fps, sim)
            self._clips[index] = (clip, sim, body_features(body))
        return self._clips[index]

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """options: {"clip": index, "frame": start} to choose the start (evaluation); else drawn."""
        super().reset(seed=seed)
        options = options or {}
        index = int(options["clip"]) if "clip" in options else int(self.np_random.choice(len(self.entries),
                                                                                          p=self._probabilities))
        clip, sim, body_part = self._prepared(index)
        start = int(options["frame"]) if "frame" in options else int(self.np_random.integers(0, len(clip.pose) - 1))
        if not 0 <= start <= len(clip.pose) - 2:
            raise ValueError(f"reset option frame {start}: clip {clip.id} starts at 0 to {len(clip.pose) - 2}")
        sim.reset(clip.pose[start], previous_pose=clip.pose[start - 1] if start > 0 else None)
        self.controller.reset()
        self._clip, self._sim, self._body_part, self._index = clip, sim, body_part, index
        self._frame, self._frames = start, 0
        self._previous_target = sim.data.qpos.copy()
        return self._observation(), {"clip": index, "frame": start}

    def _observation(self) -> np.ndarray:
        return controller_observation(self._sim, self._clip.qpos[self._frame + 1], self._previous_target,
                                      self._body_part)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        c, clip, sim = self.config, self._clip, self._sim
        t = self._frame + 1
        correction = correction_of(np.clip(action, -1.0, 1.0), c.scale, sim.weight, clip.body.height, c.action)
        try:
            info = self.controller.act(sim, clip.pose[t], clip.body, correction, clip.qpos[t])
        except SimulationError:
            return (np.zeros(OBSERVATION_DIM, np.float32), 0.0, True, False,
                    {"clip": self._index, "success": False, "residual_force": 0.0})
        self._previous_target = clip.qpos[t]
        self._frame, self._frames = t, self._frames + 1
        joints = sim.data.xpos[sim.indices.body_ids]
        distance = np.linalg.norm(joints - clip.joints[t], axis=-1)
        idx = sim.indices
        hq, hd = idx.hinge_qpos.ravel(), idx.hinge_dof.ravel()
        pose_err = float(np.sum(wrap_angle(sim.data.qpos[hq] - clip.qpos[t, hq]) ** 2))
        vel_err = float(np.sum((sim.data.qvel[hd] - clip.hinge_velocity[t]) ** 2))
        root_err = float(np.sum((joints[0] - clip.joints[t, 0]) ** 2))
        reward = (c.w_pose * np.exp(-c.k_pose * pose_err) + c.w_velocity * np.exp(-c.k_velocity * vel_err)
                  + c.w_joints * np.exp(-c.k_joints * float(np.mean(distance ** 2)))
                  + c.w_root * np.exp(-c.k_root * root_err) - c.w_residual * info.residual_force)
        terminated = bool(np.mean(distance) > c.fail_distance)
        truncated = not terminated and (t >= len(clip.pose) - 1 or self._frames >= c.max_frames)
        out = {"residual_force": info.residual_force, "joint_error": float(np.mean(distance))}
        if terminated or truncated:
            out.update(clip=self._index, success=not terminated)
            return self._observation_at_end(), float(reward), terminated, truncated, out
        return self._observation(), float(reward), False, False, out

    def _observation_at_end(self) -> np.ndarray:
        """The observation after the clip's last frame (its target repeated): what a value estimate of the
        truncated state bootstraps from."""
        t = min(self._frame + 1, len(self._clip.pose) - 1)
        return controller_observation(self._sim, self._clip.qpos[t], self._previous_target, self._body_part)
