"""What the learned kinematic policy sees and what it predicts, in the body's heading frame.

The inputs of one frame (``policy_features``, FEATURE_DIM numbers), all relative to the simulated state q_t
with its heading h (the yaw of the pelvis) turned away, so a policy learns one walk, not one per direction:

* the state: root height (1), root orientation without its heading as the first two columns of its
  rotation matrix (6), the 23 joint rotations (69);
* the MPG's proposal q_t + phi_t relative to q_t: horizontal root step in the heading frame (2), vertical
  step (1), root rotation step rotvec(R_mpg R_t^T) in the heading frame (3), joint steps (69);
* the state's own motion q_t - q_{t-1} in the same form (75): the simulated body's velocity;
* the body: (height - 1.7) / 0.15 and segment scales - 1 (25), and the frame time x 30 (1);
* the camera: the unit ray from the camera centre to the pelvis (3) and the camera's up axis (3) in the
  heading frame, the distance / 5 m (1): where depth is ambiguous, so a policy can learn along which line.

The output is a residual on the MPG's proposal (``RESIDUAL_DIM`` = 75, in units of ``RESIDUAL_SCALE``):
horizontal root step in the heading frame, vertical step, a root rotation in the heading frame applied on
the left, joint steps; ``compose_target`` turns it into the target q~_{t+1} and ``residual_of`` is its
inverse (the training label of a ground-truth pose). A zero residual is the model-based target q_t + phi_t.
"""

from __future__ import annotations

import math

import numpy as np

from embodied_pose.body.rotations import rotation_of, rotvec_of, z_rotation_of
from embodied_pose.body.skeleton import NUM_JOINTS, POSE_DIM, Body

FEATURE_DIM = 1 + 6 + 69 + 75 + 75 + 1 + NUM_JOINTS + 1 + 7  # 259
RESIDUAL_DIM = POSE_DIM
#: the residual's unit per dof: metres for the root translation, radians for rotations
RESIDUAL_SCALE = np.concatenate([np.full(3, 0.05), np.full(3, 0.05), np.full(69, 0.1)]).astype(np.float32)
#: largest residual a label may ask for, in RESIDUAL_SCALE units (a ground truth far from the proposal is
#: a failed episode, not something to imitate)
RESIDUAL_CLIP = 10.0


def state_heading(state: np.ndarray) -> float:
    """Heading (rad) of a pose's pelvis. state (75,)"""
    R = rotation_of(state[3:6])
    return math.atan2(R[1, 0], R[0, 0])


def pose_step(later: np.ndarray, earlier: np.ndarray, heading: float) -> np.ndarray:
    """The step from pose `earlier` to `later` (75,) in the heading frame: horizontal root step (2), vertical
    (1), root rotation rotvec(R_later R_earlier^T) turned by -heading (3), joint differences (69). -> (75,)"""
    yaw_inv = z_rotation_of(-heading)
    out = np.empty(POSE_DIM)
    out[:3] = yaw_inv @ (later[:3] - earlier[:3])
    rel = rotation_of(later[3:6]) @ rotation_of(earlier[3:6]).T
    out[3:6] = yaw_inv @ rotvec_of(rel)
    out[6:] = later[6:] - earlier[6:]
    return out


def body_features(body: Body, fps: float) -> np.ndarray:
    """(height - 1.7) / 0.15, segment scales - 1 (24,), 30 / fps. -> (26,)"""
    scale = np.asarray(body.segment_scale, dtype=float) if body.segment_scale is not None else np.ones(NUM_JOINTS)
    return np.concatenate([[(body.height - 1.7) / 0.15], scale - 1.0, [30.0 / fps]])


def policy_features(state: np.ndarray, previous_state: np.ndarray, proposal: np.ndarray, body_part: np.ndarray,
                    camera_centre: np.ndarray, camera_up: np.ndarray) -> tuple[np.ndarray, float]:
    """The policy's input for one frame (see the module docstring).

    state, previous_state, proposal (75,): q_t, q_{t-1} (q_t itself at a start), q_t + phi_t;
    body_part (26,) from `body_features`; camera_centre (3,) world; camera_up (3,) the camera's up axis in
    the world (-R[1]). -> (features (FEATURE_DIM,) float32, heading of q_t (rad))
    """
    heading = state_heading(state)
    yaw_inv = z_rotation_of(-heading)
    local = yaw_inv @ rotation_of(state[3:6])
    ray = np.asarray(state[:3], dtype=float) - camera_centre
    distance = float(np.linalg.norm(ray))
    x = np.concatenate([
        [state[2]], local[:, 0], local[:, 1], state[6:],
        pose_step(proposal, state, heading), pose_step(state, previous_state, heading), body_part,
        yaw_inv @ (ray / max(distance, 1e-6)), yaw_inv @ camera_up, [distance / 5.0],
    ])
    return x.astype(np.float32), heading


def compose_target(proposal: np.ndarray, residual: np.ndarray, heading: float) -> np.ndarray:
    """The target pose: the proposal (75,) moved by the residual (75,) in RESIDUAL_SCALE units. -> (75,)"""
    r = np.asarray(residual, dtype=float) * RESIDUAL_SCALE
    yaw = z_rotation_of(heading)
    target = np.array(proposal, dtype=float)
    target[:3] += yaw @ r[:3]
    target[3:6] = rotvec_of(rotation_of(yaw @ r[3:6]) @ rotation_of(proposal[3:6]))
    target[6:] += r[6:]
    return target


def residual_of(target: np.ndarray, proposal: np.ndarray, heading: float) -> np.ndarray:
    """Inverse of `compose_target`: the residual (75,) in RESIDUAL_SCALE units, clipped to ±RESIDUAL_CLIP.
    target, proposal (75,)"""
    r = pose_step(np.asarray(target, dtype=float), np.asarray(proposal, dtype=float), heading) / RESIDUAL_SCALE
    return np.clip(r, -RESIDUAL_CLIP, RESIDUAL_CLIP).astype(np.float32)
