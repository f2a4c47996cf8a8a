"""The learned policy's inputs and outputs: heading-frame features, the residual and its inverse."""

from __future__ import annotations

import numpy as np

from embodied_pose.body.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from embodied_pose.body.skeleton import Body
from embodied_pose.policy.features import (
    FEATURE_DIM,
    RESIDUAL_SCALE,
    body_features,
    compose_target,
    policy_features,
    residual_of,
)


def _pose(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(0.0, 0.3, 75)
    q[:3] = [rng.uniform(-2, 2), rng.uniform(-2, 2), 0.95]
    return q


def _turned(q: np.ndarray, yaw: float, shift: np.ndarray) -> np.ndarray:
    """The pose turned by `yaw` about the world z axis through the origin and shifted horizontally."""
    Rz = axis_angle_to_matrix(np.array([0.0, 0.0, yaw]))
    out = q.copy()
    out[:3] = Rz @ q[:3] + shift
    out[3:6] = matrix_to_axis_angle(Rz @ axis_angle_to_matrix(q[3:6]))
    return out


def test_a_zero_residual_is_the_proposal_and_residual_of_inverts_compose():
    rng = np.random.default_rng(0)
    proposal, heading = _pose(rng), 0.7
    assert np.allclose(compose_target(proposal, np.zeros(75), heading), proposal)
    residual = rng.uniform(-3, 3, 75).astype(np.float32)
    target = compose_target(proposal, residual, heading)
    assert np.allclose(residual_of(target, proposal, heading), residual, atol=1e-4)
    assert abs(target[0] - proposal[0]) > 0.0
    assert np.allclose(target[6:], proposal[6:] + residual[6:] * RESIDUAL_SCALE[6:])


def test_features_do_not_depend_on_where_the_person_is_or_faces():
    rng = np.random.default_rng(1)
    q, prev, prop = _pose(rng), _pose(rng), _pose(rng)
    prev[:3] = q[:3] - [0.03, 0.01, 0.0]
    body = body_features(Body(1.8), 30.0)
    centre, up = np.array([4.0, -3.0, 1.5]), np.array([0.0, 0.3, 0.95])
    x, h = policy_features(q, prev, prop, body, centre, up)
    shift = np.array([3.0, -1.0, 0.0])
    Rz = axis_angle_to_matrix(np.array([0.0, 0.0, 1.1]))
    xt, ht = policy_features(_turned(q, 1.1, shift), _turned(prev, 1.1, shift), _turned(prop, 1.1, shift), body,
                             Rz @ centre + shift, Rz @ up)
    assert x.shape == (FEATURE_DIM,) and np.allclose(x, xt, atol=1e-5)
    assert np.isclose(np.angle(np.exp(1j * (ht - h))), 1.1)


def test_a_residual_means_the_same_motion_in_every_heading():
    rng = np.random.default_rng(2)
    proposal = _pose(rng)
    residual = rng.uniform(-2, 2, 75)
    h = 0.3
    target = compose_target(proposal, residual, h)
    turned = compose_target(_turned(proposal, 0.9, np.zeros(3)), residual, h + 0.9)
    assert np.allclose(turned, _turned(target, 0.9, np.zeros(3)), atol=1e-6)
