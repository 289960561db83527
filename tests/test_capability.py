"""quadc.capability: limits derived from the robot, and missions beyond them."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from quadc.capability import (
    CASE_HEIGHT_FRACTION,
    EDGE_MARGIN,
    GAP_FRACTION,
    MAX_STAIR_STEEPNESS,
    MAX_STONE_SIZE,
    MAX_STONES_CASE_HEIGHT,
    MIN_DOORSILL_DEPTH,
    STEP_RISE_FRACTION,
    capability,
    capability_violations,
    check_capability,
)
from quadc.exceptions import CapabilityError
from quadc.limits import DEFAULT_THRESHOLDS
from quadc.mission import load_mission, parse_mission
from quadc.robot import Robot
from quadc.terrain import Terrain

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot()


def test_limits_of_thu_quad2(robot):
    cap = capability(robot)
    assert cap.leg_span == pytest.approx(0.6)  # thigh and shank 0.3 m each (paper §III)
    assert cap.stance_height == pytest.approx(0.45)
    assert cap.max_step_rise.value == pytest.approx(STEP_RISE_FRACTION * 0.6) == 0.21
    assert cap.max_doorsill_height.value == pytest.approx(0.21)
    assert cap.min_doorsill_depth.value == MIN_DOORSILL_DEPTH == 0.20
    assert cap.max_stair_steepness.value == MAX_STAIR_STEEPNESS == 0.75
    assert cap.min_tread.value == pytest.approx(2 * (robot.foot_radius + EDGE_MARGIN))
    assert cap.max_gap_width.value == pytest.approx(GAP_FRACTION * 0.6) == 0.27
    assert cap.max_case_height.value == pytest.approx(CASE_HEIGHT_FRACTION * 0.6)
    assert cap.max_slope_angle.value == pytest.approx(math.atan(0.6) - math.radians(10))
    assert cap.max_stones_case_height.value == MAX_STONES_CASE_HEIGHT == 0.08
    assert cap.max_stone_size.value == MAX_STONE_SIZE == 0.04
    for limit in (
        cap.max_step_rise,
        cap.max_stair_steepness,
        cap.min_doorsill_depth,
        cap.min_tread,
        cap.max_slope_angle,
        cap.max_gap_width,
        cap.max_case_height,
        cap.max_stones_case_height,
        cap.max_stone_size,
        cap.max_doorsill_height,
    ):
        assert limit.value > 0 and limit.reason
    assert cap.max_slope_angle.unit == "rad"


def test_the_papers_obstacles_are_within_reach(robot):
    cap = capability(robot)
    assert cap.max_doorsill_height.value >= 0.15  # §V-A doorsill
    assert cap.min_doorsill_depth.value <= 0.20
    assert cap.max_step_rise.value >= 0.15 and cap.min_tread.value <= 0.20  # steep stairs
    assert cap.max_stair_steepness.value >= 0.15 / 0.20
    assert cap.max_case_height.value >= 0.07  # §V-B wooden cases
    assert cap.max_stones_case_height.value >= 0.07
    assert cap.max_stone_size.value >= 0.04  # §V-B stones


def test_less_friction_means_gentler_slopes(robot):
    slippery = DEFAULT_THRESHOLDS.tightened(friction=0.3)
    assert capability(robot, slippery).max_slope_angle.value == pytest.approx(
        math.atan(0.3) - math.radians(10)
    )
    assert capability(robot, DEFAULT_THRESHOLDS.tightened(friction=0.05)).max_slope_angle.value == 0


def _mission(*segments: str, extra: str = ""):
    text = "schema_version: 1\n" + extra + "terrain:\n  - {type: flat, length: 1.0}\n"
    text += "".join(f"  - {{{seg}}}\n" for seg in segments)
    mission = parse_mission(text, "reach.yaml")
    return mission, Terrain.from_mission(mission)


@pytest.mark.parametrize(
    ("segment", "where", "quantity", "value", "limit"),
    [
        (
            "type: doorsill, height: 0.25, depth: 0.2",
            "terrain.1 (doorsill)",
            "height",
            "0.25 m",
            "0.21 m",
        ),
        (
            "type: doorsill, height: 0.15, depth: 0.15",
            "terrain.1 (doorsill)",
            "depth",
            "0.15 m",
            "0.2 m",
        ),
        (
            "type: stairs, steps: 2, rise: 0.22, run: 0.3",
            "terrain.1 (stairs)",
            "rise",
            "0.22 m",
            "0.21 m",
        ),
        (
            "type: stairs, steps: 2, rise: -0.22, run: 0.3",
            "terrain.1 (stairs)",
            "rise",
            "0.22 m",
            "0.21 m",
        ),
        (
            "type: stairs, steps: 2, rise: 0.15, run: 0.16",
            "terrain.1 (stairs)",
            "steepness",
            "0.9375 (rise/run)",
            "0.75 (rise/run)",
        ),
        (
            "type: stairs, steps: 2, rise: 0.1, run: 0.08",
            "terrain.1 (stairs)",
            "run",
            "0.08 m",
            "0.15 m",
        ),
        (
            "type: slope, length: 1, angle_deg: 30",
            "terrain.1 (slope)",
            "angle",
            "30 deg",
            "20.9638 deg",
        ),
        ("type: slope, length: 1, rise: -1", "terrain.1 (slope)", "angle", "45 deg", "20.9638 deg"),
        ("type: gap, width: 0.28", "terrain.1 (gap)", "width", "0.28 m", "0.27 m"),
        (
            "type: sand, length: 1, height: 0.15, sink: 0.02",
            "terrain.1 (sand)",
            "height",
            "0.15 m",
            "0.12 m",
        ),
        (
            "type: stones, length: 1, height: 0.09, stone_size: 0.04",
            "terrain.1 (stones)",
            "height",
            "0.09 m",
            "0.08 m",
        ),
        (
            "type: stones, length: 1, height: 0.07, stone_size: 0.05",
            "terrain.1 (stones)",
            "stone_size",
            "0.05 m",
            "0.04 m",
        ),
    ],
)
def test_beyond_reach(robot, segment, where, quantity, value, limit):
    mission, terrain = _mission(segment)
    with pytest.raises(CapabilityError) as info:
        check_capability(mission, terrain, robot)
    err = info.value
    assert err.exit_code == 1
    assert (err.segment, err.quantity, err.line, err.col) == (where, quantity, 4, 5)
    assert str(err).startswith(f"reach.yaml:4:5: {where}: {quantity} {value} is beyond")
    assert f"the limit is {limit}" in str(err)


def test_adjacent_gaps_add_up(robot):
    mission, terrain = _mission("type: gap, width: 0.2", "type: gap, width: 0.2")
    (err,) = capability_violations(mission, terrain, robot)
    assert err.segment == "terrain.1 (gap)" and err.value == pytest.approx(0.4)
    assert "gaps after it" in err.reason


def test_a_value_written_at_its_limit_is_within_reach(robot):
    # 2 × (0.025 + 0.05) is 0.15000000000000002 and a gap's hole 0.27000000000000024 wide.
    mission, terrain = _mission(
        "type: stairs, steps: 2, rise: 0.1125, run: 0.15",
        "type: flat, length: 1",
        "type: gap, width: 0.27",
        "type: flat, length: 1",
        "type: doorsill, height: 0.21, depth: 0.2",
    )
    assert capability_violations(mission, terrain, robot) == []


def test_a_slippery_mission_tightens_its_own_slope_limit(robot):
    mission, terrain = _mission(
        "type: slope, length: 1, angle_deg: 20", extra="limits: {friction: 0.3}\n"
    )
    with pytest.raises(CapabilityError, match=r"atan\(0.3\)"):
        check_capability(mission, terrain, robot)


def test_every_violation_is_listed_in_course_order(robot):
    mission, terrain = _mission(
        "type: doorsill, height: 0.3, depth: 0.2",
        "type: flat, length: 1",
        "type: stairs, steps: 3, rise: 0.3, run: 0.05",
    )
    found = capability_violations(mission, terrain, robot)
    assert [(e.segment, e.quantity) for e in found] == [
        ("terrain.1 (doorsill)", "height"),
        ("terrain.3 (stairs)", "rise"),
        ("terrain.3 (stairs)", "run"),
        ("terrain.3 (stairs)", "steepness"),
    ]
    with pytest.raises(CapabilityError) as info:
        check_capability(mission, terrain, robot)
    assert info.value.segment == "terrain.1 (doorsill)"


@pytest.mark.parametrize("path", sorted(MISSIONS.glob("*.yaml")), ids=lambda p: p.name)
def test_reference_missions_are_within_reach(robot, path):
    mission = load_mission(path)
    assert capability_violations(mission, Terrain.from_mission(mission), robot) == []
