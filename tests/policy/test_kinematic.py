import numpy as np
import pytest

from embodied_pose.policy import KinematicPolicy, ModelBasedPolicy, PolicyConfig


def test_model_based_policy_adds_the_increment():
    policy = ModelBasedPolicy()
    assert isinstance(policy, KinematicPolicy)
    state, phi = np.arange(75.0), np.full(75, 0.5)
    np.testing.assert_array_equal(policy.step(state, phi, np.zeros((16, 16, 16))), state + phi)


def test_smoothing_filters_the_increment_and_reset_clears_it():
    policy = ModelBasedPolicy(PolicyConfig(smoothing=0.5))
    state = np.zeros(75)
    np.testing.assert_allclose(policy.step(state, np.ones(75), None), 0.5)
    np.testing.assert_allclose(policy.step(state, np.ones(75), None), 0.75)
    policy.reset()
    np.testing.assert_allclose(policy.step(state, np.ones(75), None), 0.5)


def test_bad_smoothing():
    with pytest.raises(ValueError, match="smoothing"):
        PolicyConfig(smoothing=1.0)


def test_alpha_beta_root_filter_follows_a_constant_walk_without_lag_and_damps_jitter():
    from embodied_pose.policy import ModelBasedPolicy, PolicyConfig

    rng = np.random.default_rng(3)
    policy = ModelBasedPolicy(PolicyConfig(root_alpha=0.3, root_beta=0.05))
    raw_err, filtered_err = [], []
    for t in range(200):
        truth = np.array([0.04 * t, 0.0, 0.9])  # 1.2 m/s at 30 fps
        measured = truth + rng.normal(0.0, 0.05, 3)
        target = policy.step(np.zeros(75), np.concatenate([measured, np.zeros(72)]), None)
        if t >= 60:  # after the filter has settled
            raw_err.append(measured - truth)
            filtered_err.append(target[:3] - truth)
    filtered = np.array(filtered_err)
    assert np.abs(filtered.mean(axis=0)).max() < 0.02  # no steady lag at constant speed
    assert filtered.std(axis=0).mean() < 0.7 * np.array(raw_err).std(axis=0).mean()
    policy.reset()
    out = policy.step(np.zeros(75), np.concatenate([[5.0, 0.0, 0.9], np.zeros(72)]), None)
    np.testing.assert_allclose(out[:3], [5.0, 0.0, 0.9])  # a reset starts at the measurement
