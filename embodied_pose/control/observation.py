"""What the learned controller sees of one frame: the simulated state, the frame's target and the body.

One function (`controller_observation`) for the training environment and for run time, so the two cannot
drift apart. Everything positional is expressed in the pelvis' heading frame (the pelvis' yaw removed), so a
walk looks the same in whichever direction it goes; velocities are scaled to be of order one.

Layout (`OBSERVATION_DIM` = 331 numbers):

| part | size |
|---|---|
| pelvis height above the floor plane (m) | 1 |
| pelvis orientation in the heading frame (6D: first two columns of its rotation) | 6 |
| hinge angles (rad) | 69 |
| pelvis linear velocity (heading frame, m/s) and angular velocity (pelvis frame, rad/s) / 10 | 6 |
| hinge velocities (rad/s) / 10 | 69 |
| target hinge angles minus the current ones (wrapped to [-pi, pi)) | 69 |
| target hinge velocities (rad/s, finite difference previous target -> target) / 10 | 69 |
| target pelvis position minus the current one (heading frame, m) | 3 |
| target pelvis orientation relative to the current one (6D) | 6 |
| target pelvis velocity (heading frame, m/s) | 3 |
| body: height / 1.75 - 1, mass / 70 - 1, the 24 segment scales - 1 | 26 |
| contact (floor or furniture) of the left ankle, right ankle, left foot, right foot (0 / 1) | 4 |
"""

from __future__ import annotations

import mujoco
import numpy as np

from embodied_pose.body.skeleton import Body
from embodied_pose.control.simulation import Simulation
from embodied_pose.humanoid.qpos import wrap_angle

OBSERVATION_DIM = 331
#: the action's size per kind: "offsets": hinge-target offsets (23 x 3) + residual force (3) + residual torque
#: (3); "gains": a PD-gain factor per joint (23) + residual force (3) + residual torque (3)
ACTION_DIMS = {"offsets": 75, "gains": 29}
#: SMPL joints whose floor contact the controller sees: left / right ankle, left / right foot
CONTACT_JOINTS = (7, 8, 10, 11)
#: velocities are divided by this to be of order one
VELOCITY_SCALE = 10.0
BODY_FEATURE_DIM = 26


def body_features(body: Body) -> np.ndarray:
    """The body's shape as the controller sees it (no segment scales: all 1). -> (26,) float"""
    scale = np.ones(24) if body.segment_scale is None else np.asarray(body.segment_scale, dtype=float)
    return np.concatenate([[body.height / 1.75 - 1.0, body.mass / 70.0 - 1.0], scale - 1.0])


def _heading_rotation(pelvis: np.ndarray) -> np.ndarray:
    """World -> heading frame: the rotation about z that removes the pelvis' yaw (its x axis' direction in
    the ground plane). pelvis: (3, 3) -> (3, 3)"""
    yaw = np.arctan2(pelvis[1, 0], pelvis[0, 0])
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, q)
    return m.reshape(3, 3)


def controller_observation(sim: Simulation, target_qpos: np.ndarray, previous_target_qpos: np.ndarray,
                           body_part: np.ndarray) -> np.ndarray:
    """The observation of one frame (see the module docstring for the layout).

    sim: the simulation at the start of the frame; target_qpos / previous_target_qpos: (nq,) the frame's target
    and the previous frame's (on the first frame after a reset: the simulation's own qpos, as the model-based
    controller's target velocity takes it); body_part: (26,) `body_features`.
    -> (331,) float32
    """
    idx = sim.indices
    qpos, qvel = sim.data.qpos, sim.data.qvel
    r, d = idx.root_qpos, idx.root_dof
    hq = idx.hinge_qpos.ravel()
    hd = idx.hinge_dof.ravel()
    pelvis = _quat_matrix(qpos[r + 3:r + 7])
    target_pelvis = _quat_matrix(target_qpos[r + 3:r + 7])
    heading = _heading_rotation(pelvis)
    local = heading @ pelvis
    relative = pelvis.T @ target_pelvis
    fps = sim.fps
    target_velocity = wrap_angle(target_qpos[hq] - previous_target_qpos[hq]) * fps
    root_velocity = (target_qpos[r:r + 3] - previous_target_qpos[r:r + 3]) * fps
    contacts = sim.contacts().touching[list(CONTACT_JOINTS)].astype(float)
    return np.concatenate([
        [qpos[r + 2]],
        local[:, :2].T.ravel(),
        qpos[hq],
        heading @ qvel[d:d + 3] / VELOCITY_SCALE,
        qvel[d + 3:d + 6] / VELOCITY_SCALE,
        qvel[hd] / VELOCITY_SCALE,
        wrap_angle(target_qpos[hq] - qpos[hq]),
        target_velocity / VELOCITY_SCALE,
        heading @ (target_qpos[r:r + 3] - qpos[r:r + 3]),
        relative[:, :2].T.ravel(),
        heading @ root_velocity,
        body_part,
        contacts,
    ]).astype(np.float32)
