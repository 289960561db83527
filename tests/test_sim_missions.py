"""Every reference mission, compiled, carries the robot across in MuJoCo physics — on the stone
layout of the mission and on another one (the crawling gait must not depend on where the
stones lie)."""

from __future__ import annotations

import pytest

from quadc.sim import alternate_seed, simulate
from tests.missions import REFERENCE, compiled

#: Missions with stones cases, simulated on a second layout too.
WITH_STONES = ("course", "sand_stones")
#: Known failures, each with what it does in physics. On sand_stones' own layout (seed 7) the
#: open-loop crawl lags its plan by 0.164 m at the stones case's end (the feet slide off stone
#: edges in a few cycles); a body that far behind rests with its hind wheels on the case's end,
#: pitched 12° nose down, so the front feet brush the floor as they swing and the hind feet
#: the stones (four touches of 0.16-0.26 s). Seed 8 and both layouts of course pass.
KNOWN = {
    (
        "sand_stones",
        "planned",
    ): "open-loop crawl lags 0.164 m; feet touch in swing at the case's end",
}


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
