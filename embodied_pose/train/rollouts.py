"""Rollouts of dynamics-regulated training (Luo et al. 2022, Algorithm 1): the estimator itself, run on a
synthetic episode from its ground-truth first pose, with the policy being trained; each step's policy
inputs are kept with the residual that would have hit the ground truth.

The loop is `Estimator.step`, unchanged: the MPG from the simulated state, the policy, the foot stages, the
controller and MuJoCo. The episode stops early when the simulated body's joints are on average further than
`deviation_m` from the truth. The body given to the estimator is what a user has (a height: the
anthropometric proportions) in most episodes and the true one in the others, so the policy learns both.
No torch here: workers run the numpy network.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from embodied_pose.body.skeleton import Body
from embodied_pose.dataset.episodes import Episode
from embodied_pose.estimator import Estimator, EstimatorConfig, EstimatorError, lift_out_of_support
from embodied_pose.policy.features import residual_of
from embodied_pose.policy.learned import LearnedPolicy
from embodied_pose.policy.network import PolicyWeights


@dataclass(frozen=True)
class RolloutConfig:
    """true_body_probability: how often the estimator gets the episode's true body instead of its height
    alone; deviation_m: mean joint distance (m) from the truth that ends an episode; estimator: its config."""

    true_body_probability: float = 0.25
    deviation_m: float = 0.75
    estimator: EstimatorConfig = EstimatorConfig()


def rollout_body(episode: Episode, rng: np.random.Generator, config: RolloutConfig) -> Body:
    """The body the estimator is given: the true one with `true_body_probability`, else the height alone."""
    if rng.random() < config.true_body_probability:
        return episode.body()
    return Body(float(episode.body_height))


def rollout(episode: Episode, weights: PolicyWeights, seed: int, config: RolloutConfig) -> dict:
    """One episode through the estimator with the policy `weights`.

    -> dict: features (n, F) float32, occupancy (n, 16^3) uint8 (x 255), labels (n, 75) float32 residuals
    towards the truth, resets (n,) bool (GRU state cleared before the frame), and figures: frames (n),
    length (episode frames - 1), stopped (ended by deviation), mpjpe_mm (mean joint distance from the truth
    over the frames run), failures (balance resets), clip, true_body.
    """
    rng = np.random.default_rng(seed)
    body = rollout_body(episode, rng, config)
    fps = float(episode.fps)
    camera = episode.camera()
    est = Estimator(camera, episode.scene(), body, config.estimator, fps=fps,
                    policy=LearnedPolicy(weights, body, fps, camera))
    est.policy.record = records = []
    truth_joints = np.asarray(episode.joints, dtype=float)
    truth_pose = np.asarray(episode.pose, dtype=float)
    keypoints = np.asarray(episode.keypoints, dtype=float)
    errors: list[float] = []
    labels: list[np.ndarray] = []
    failures = 0
    stopped = False
    try:
        est.reset(lift_out_of_support(body, truth_pose[0], est.support))
    except EstimatorError:
        records.clear()
    else:
        for t in range(1, len(episode)):
            frame = est.step(keypoints[t])
            rec = records[-1]
            labels.append(residual_of(truth_pose[t], rec.proposal, rec.heading))
            failures += int(frame.failed)
            errors.append(float(np.linalg.norm(frame.joints - truth_joints[t], axis=-1).mean()))
            if errors[-1] > config.deviation_m:
                stopped = True
                break
    n = len(labels)
    occ_size = weights.architecture.occupancy_n ** 3
    empty = np.zeros(occ_size, np.uint8)
    return {
        "features": np.array([r.features for r in records[:n]], np.float32).reshape(n, -1),
        "occupancy": np.array([empty if r.occupancy is None else r.occupancy for r in records[:n]],
                              np.uint8).reshape(n, occ_size),
        "labels": np.array(labels, np.float32).reshape(n, 75),
        "resets": np.array([r.reset for r in records[:n]], dtype=bool),
        "frames": n, "length": len(episode) - 1, "stopped": stopped,
        "mpjpe_mm": 1000.0 * float(np.mean(errors)) if errors else float("nan"), "failures": failures,
        "clip": episode.clip, "true_body": body.segment_scale is not None,
    }


def rollout_task(shared: dict, item: tuple[Episode, int]) -> dict:
    """Worker task (`parallel.ParallelExecutor`): shared = {"weights": arrays, "config": RolloutConfig};
    item = (episode, seed)."""
    weights = PolicyWeights.from_arrays(shared["weights"], "policy being trained")
    episode, seed = item
    return rollout(episode, weights, seed, shared["config"])

