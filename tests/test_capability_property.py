"""Property: a random well-formed course within the documented capability compiles and checks
clean (issue: the compiler). The courses are the capability's own domain: obstacles of every
kind drawn up to the limits of :mod:`quadc.capability`, each followed by flat ground."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadc.capability import (
    MAX_STAIR_STEEPNESS,
    MAX_STONE_SIZE,
    MAX_STONES_CASE_HEIGHT,
    MIN_DOORSILL_DEPTH,
    capability,
    capability_violations,
)
from quadc.compiler import compile_mission
from quadc.mission import parse_mission
from quadc.terrain import Terrain
from tests.tables import packaged_robot

#: Courses per run: each compiles and checks in 2-8 s. ``QUADC_PROPERTY_EXAMPLES=80`` (and
#: ``HYPOTHESIS_PROFILE=dev``, random draws) explores more.
EXAMPLES = int(os.environ.get("QUADC_PROPERTY_EXAMPLES", "12"))

CAP = capability(packaged_robot())


def _round(x: float) -> float:
    return round(x, 3)


@st.composite
def stairs(draw: st.DrawFn) -> str:
    rise = draw(st.floats(0.05, CAP.max_step_rise.value))
    run = draw(st.floats(max(CAP.min_tread.value, rise / MAX_STAIR_STEEPNESS) + 0.001, 0.35))
    sign = draw(st.sampled_from((1, -1)))
    steps = draw(st.integers(1, 4))
    return f"{{type: stairs, steps: {steps}, rise: {sign * _round(rise)}, run: {_round(run)}}}"


@st.composite
def doorsill(draw: st.DrawFn) -> str:
    height = draw(st.floats(0.03, CAP.max_doorsill_height.value))
    depth = draw(st.floats(MIN_DOORSILL_DEPTH, 0.40))
    return f"{{type: doorsill, height: {_round(height)}, depth: {_round(depth)}}}"


@st.composite
def slope(draw: st.DrawFn) -> str:
    limit = float(CAP.max_slope_angle.value) * 57.29577951308232 - 0.05
    angle = draw(st.floats(3.0, limit)) * draw(st.sampled_from((1, -1)))
    length = draw(st.floats(0.8, 1.6))
    return f"{{type: slope, length: {_round(length)}, angle_deg: {round(angle, 2)}}}"


@st.composite
def gap(draw: st.DrawFn) -> str:
    return f"{{type: gap, width: {_round(draw(st.floats(0.05, CAP.max_gap_width.value)))}}}"


@st.composite
def sand(draw: st.DrawFn) -> str:
    height = draw(st.floats(0.03, CAP.max_case_height.value))
    sink = draw(st.floats(0.0, min(0.03, height - 0.01)))
    length = draw(st.floats(0.8, 1.6))
    return (
        f"{{type: sand, length: {_round(length)}, height: {_round(height)}, sink: {_round(sink)}}}"
    )


@st.composite
def stones(draw: st.DrawFn) -> str:
    height = draw(st.floats(0.03, MAX_STONES_CASE_HEIGHT))
    size = draw(st.floats(0.02, MAX_STONE_SIZE))
    length = draw(st.floats(0.8, 1.6))
    seed = draw(st.integers(0, 1000))
    return (
        f"{{type: stones, length: {_round(length)}, height: {_round(height)}, "
        f"stone_size: {_round(size)}, seed: {seed}}}"
    )


OBSTACLE = st.one_of(stairs(), doorsill(), slope(), gap(), sand(), stones())


def course_text(obstacles: list[str]) -> str:
    """1.2 m of flat, then each obstacle followed by 1.5 m of flat (room to switch)."""
    lines = ["schema_version: 1", "name: property", "terrain:", "  - {type: flat, length: 1.2}"]
    for obstacle in obstacles:
        lines += [f"  - {obstacle}", "  - {type: flat, length: 1.5}"]
    return "\n".join(lines) + "\n"


@settings(max_examples=EXAMPLES, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(OBSTACLE, min_size=1, max_size=2))
def test_a_course_within_the_capability_compiles_and_checks_clean(obstacles):
    text = course_text(obstacles)
    mission = parse_mission(text, "property.yaml")
    robot = packaged_robot()
    assert capability_violations(mission, Terrain.from_mission(mission), robot) == [], text
    result = compile_mission(mission, robot=robot)
    assert result.report.ok, (text, [v.message for v in result.report.violations][:5])
