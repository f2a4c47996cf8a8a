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
