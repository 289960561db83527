"""The time law as the compiler uses it: limits kept, rests at both ends, the re-timing rounds'
cache invisible in the result."""

from __future__ import annotations

import numpy as np
import pytest

from quadc.timing import limit_excess, sample
from tests.missions import compiled


@pytest.mark.parametrize("name", ["gap", "doorsill_stairs"])
def test_retimed_samples_are_those_of_the_final_pieces_sampled_afresh(name):
    result = compiled(name)
    samples = result.samples
    fresh = sample(result.robot, list(samples.pieces), result.mission.rate_hz)
    for field in ("time", "base", "pitch", "joints", "contacts", "body_contact", "piece_index"):
        assert np.array_equal(getattr(fresh, field), getattr(samples, field)), field
    assert fresh.configuration.tolist() == samples.configuration.tolist()
    assert fresh.gait.tolist() == samples.gait.tolist()


@pytest.mark.parametrize("name", ["gap", "doorsill_stairs"])
def test_the_samples_keep_the_limits_and_rest_at_both_ends(name):
    result = compiled(name)
    samples = result.samples
    assert not limit_excess(samples, result.robot, result.mission.limits.joint_accel).any()
    assert np.array_equal(samples.joints[0], samples.joints[1])
    assert np.array_equal(samples.joints[-1], samples.joints[-2])
    assert samples.time[-1] >= samples.bound  # never faster than the joint-speed bound
