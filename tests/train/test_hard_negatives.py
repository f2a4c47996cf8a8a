"""Hard-negative mining: clips that fail are drawn more often, the memory is the last `window` tries, newest first."""

from __future__ import annotations

import numpy as np
import pytest

from embodied_pose.train.hard_negatives import HardNegativeConfig, HardNegativeSampler


def test_failing_clips_are_drawn_more_often():
    s = HardNegativeSampler(3, HardNegativeConfig(window=50, decay=1.0, temperature=0.5))
    np.testing.assert_allclose(s.probabilities(), 1 / 3)  # nothing tried: uniform
    for _ in range(10):
        s.record(0, True)
        s.record(1, False)
    np.testing.assert_allclose(s.success(), [1.0, 0.0, 0.0])
    p = s.probabilities()
    assert p.sum() == pytest.approx(1.0)
    assert p[1] == pytest.approx(p[2]) and p[1] / p[0] == pytest.approx(np.exp(2.0))


def test_the_newest_tries_weigh_most_and_the_window_forgets():
    s = HardNegativeSampler(1, HardNegativeConfig(window=3, decay=0.5))
    for ok in (False, False, False, True):
        s.record(0, ok)
    assert list(s.history[0]) == [0.0, 0.0, 1.0]  # the first failure is forgotten
    assert s.success()[0] == pytest.approx(1.0 / (1.0 + 0.5 + 0.25))


def test_state_round_trip_and_mismatch():
    s = HardNegativeSampler(2)
    s.record(1, False)
    t = HardNegativeSampler(2)
    t.load_state(s.state())
    np.testing.assert_array_equal(t.probabilities(), s.probabilities())
    with pytest.raises(ValueError, match="holds 2 clips, this run has 3"):
        HardNegativeSampler(3).load_state(s.state())


@pytest.mark.parametrize("field, value", [("window", 0), ("decay", 0.0), ("temperature", -1.0)])
def test_bad_config_is_refused(field, value):
    with pytest.raises(ValueError, match=field):
        HardNegativeConfig(**{field: value})
