"""Every reference mission, compiled, carries the robot across in MuJoCo physics — on the stone
layout of the mission and on another one (the crawling gait must not depend on where the
stones lie)."""

from __future__ import annotations

import pytest

from quadc.sim import alternate_seed, simulate
from tests.missions import REFERENCE, compiled


def _layouts(name: str) -> list[int | None]:
    result = compiled(name)
    has_stones = any(p.segment.type == "stones" for p in result.terrain.placed)
    return [None, alternate_seed(result.terrain)] if has_stones else [None]


@pytest.mark.parametrize("name", REFERENCE)
def test_every_reference_mission_succeeds_in_physics(name):
    result = compiled(name)
    for seed in _layouts(name):
        report = simulate(
            result.trajectory,
            result.terrain,
            result.robot,
            friction=result.mission.limits.friction,
            seed=seed,
        )
        assert report.ok, (seed, report.reasons)
        assert abs(report.goal_error) <= 0.15
        assert report.max_position_error <= 0.15 and report.max_attitude_error_deg <= 15.0
        assert not report.fell and not report.unexpected_contacts
