import numpy as np
import pytest

from embodied_pose.motion.resample import gaussian_smooth


def test_gaussian_smooth_keeps_a_straight_walk_with_odd_ends_and_damps_noise():
    t = np.arange(60, dtype=float)
    line = np.stack([0.04 * t, 1.0 - 0.01 * t], axis=1)
    np.testing.assert_allclose(gaussian_smooth(line, 5.0, ends="odd"), line, atol=1e-12)
    edge = gaussian_smooth(line, 5.0, ends="edge")
    assert abs(edge[0, 0] - line[0, 0]) > 0.01  # repeated end values pull the start along
    noisy = line + np.random.default_rng(0).normal(0.0, 0.05, line.shape)
    assert np.std(gaussian_smooth(noisy, 3.0, "odd") - line) < 0.5 * np.std(noisy - line)


def test_gaussian_smooth_leaves_short_or_unsmoothed_input_alone():
    x = np.array([[1.0, 2.0], [3.0, 5.0]])
    np.testing.assert_array_equal(gaussian_smooth(x, 0.0), x)
    np.testing.assert_array_equal(gaussian_smooth(x[:1], 4.0), x[:1])
    with pytest.raises(ValueError, match="ends"):
        gaussian_smooth(x, 1.0, ends="wrap")
