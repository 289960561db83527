"""Every reference mission, compiled, carries the robot across in MuJoCo physics — on the stone
layout of the mission and on another one (the crawling gait must not depend on where the
stones lie)."""

from __future__ import annotations

import pytest

from quadc.sim import alternate_seed, simulate
from tests.missions import REFERENCE, compiled

#: Missions with stones cases, simulated on a second layout too.
WITH_STONES = ("course", "sand_stones")
#: Known failures, each with what it does in physics (none at present). sand_stones' own
#: layout (seed 7) failed while the crawl chose its steps one at a time: a wheel was laid on
#: the stones case's end, and the lagging body rested its hind wheels on the corner, pitched
#: 12° nose down, its front feet brushing the floor in swing (0.164 m behind its plan).
KNOWN: dict[tuple[str, str], str] = {}


def _cases() -> list:
    cases = []
    for name in REFERENCE:
        for layout in ("planned", "other") if name in WITH_STONES else ("planned",):
            marks = []
            if (name, layout) in KNOWN:
                marks = [pytest.mark.xfail(reason=KNOWN[name, layout], strict=True)]
            cases.append(pytest.param(name, layout, id=f"{name}-{layout}", marks=marks))
    return cases


def test_the_stones_missions_are_named():
    for name in REFERENCE:
        has_stones = any(p.segment.type == "stones" for p in compiled(name).terrain.placed)
        assert has_stones == (name in WITH_STONES), name


@pytest.mark.parametrize(("name", "layout"), _cases())
def test_every_reference_mission_succeeds_in_physics(name, layout):
    result = compiled(name)
    seed = alternate_seed(result.terrain) if layout == "other" else None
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
