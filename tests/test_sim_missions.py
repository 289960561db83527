"""Every reference mission, compiled, carries the robot across in MuJoCo physics — on the stone
layout of the mission and on another one (the crawling gait must not depend on where the
stones lie)."""

from __future__ import annotations

import math

import pytest

from quadc.capability import capability
from quadc.compiler import compile_mission
from quadc.limits import DEFAULT_THRESHOLDS
from quadc.mission import parse_mission
from quadc.sim import SimReport, alternate_seed, simulate
from tests.missions import REFERENCE, compiled
from tests.tables import packaged_robot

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


def _simulated(text: str, file: str) -> SimReport:
    """Compile a course (it must check clean) and replay it in physics on its own layout."""
    result = compile_mission(parse_mission(text, file))
    assert result.report.ok, [v.message for v in result.report.violations[:5]]
    return simulate(
        result.trajectory,
        result.terrain,
        result.robot,
        friction=result.mission.limits.friction,
    )


#: One step down, then a doorsill near the height limit. The body walks ~2 cm ahead of its
#: plan after the step (forward_standing creeps ~1.5 cm per metre on the servos'
#: compliance), and a foot whose swing curved forward 1.1 cm from the sill's face met it and
#: the robot fell at t = 183 s; the feet now rise straight up past the face.
STEP_DOWN_THEN_SILL = """schema_version: 1
name: step_down_then_sill
terrain:
  - {type: flat, length: 1.2}
  - {type: stairs, steps: 1, rise: -0.15, run: 0.3}
  - {type: flat, length: 1.5}
  - {type: doorsill, height: 0.202, depth: 0.308}
  - {type: flat, length: 1.5}
"""


def test_a_high_doorsill_after_a_step_down_is_climbed_in_physics():
    report = _simulated(STEP_DOWN_THEN_SILL, "sill.yaml")
    assert report.ok, report.reasons
    assert not report.fell and not report.unexpected_contacts


@pytest.mark.parametrize("sign", [1, -1], ids=["up", "down"])
def test_the_steepest_slope_within_the_capability_is_walked_in_physics(sign):
    """The capability's slope limit is calibrated in physics, not by compiling alone: at 26.9°
    (the limit of a 4° friction margin) the feet slipped downhill and the body slid 0.6 m."""
    limit = math.degrees(capability(packaged_robot(), DEFAULT_THRESHOLDS).max_slope_angle.value)
    text = (
        "schema_version: 1\nname: steepest\nterrain:\n  - {type: flat, length: 1.2}\n"
        f"  - {{type: slope, length: 1.6, angle_deg: {sign * (limit - 0.05):.2f}}}\n"
        "  - {type: flat, length: 1.5}\n"
    )
    report = _simulated(text, "steepest.yaml")
    assert report.ok, report.reasons
    assert report.max_position_error <= 0.12  # 0.061 m up, 0.091 m down when calibrated


#: Out of a 6.6 cm sand case, too low for the knee rule: LF, its knee backward, landed 7.5
#: cm past the far wall with its shank 9 mm over the wall's corner as planned; the body, 1.4
#: cm behind its plan, landed the foot as much short and the shank lay on the wall for 1.7 s.
#: A landed leg now keeps 1.5 cm where a nudged foothold allows it.
SAND_EXIT = """schema_version: 1
name: sand_exit
terrain:
  - {type: flat, length: 1.2}
  - {type: sand, length: 1.087, height: 0.066, sink: 0.009}
  - {type: flat, length: 1.5}
"""


def test_a_leg_stepping_out_of_a_sand_case_keeps_off_its_wall_in_physics():
    report = _simulated(SAND_EXIT, "sand_exit.yaml")
    assert report.ok, report.reasons
    assert not report.unexpected_contacts


def test_sprawled_front_feet_off_a_stones_case_keep_their_shanks_off_the_stones_in_physics():
    from tests.test_compile import STONES_EXIT

    report = _simulated(STONES_EXIT, "stones_exit.yaml")
    assert report.ok, report.reasons
    assert not report.unexpected_contacts


def test_a_low_doorsill_after_a_slope_up_is_stepped_off_clear_of_its_corner_in_physics():
    from tests.test_compile import LOW_SILL_AFTER_A_SLOPE

    report = _simulated(LOW_SILL_AFTER_A_SLOPE, "low_sill.yaml")
    assert report.ok, report.reasons
    assert not report.unexpected_contacts


#: A gentle slope down, then a doorsill (seed 12 of bench/random_courses.py): forward_standing
#: down the slope and across the flat, the body walked 3.5 cm ahead of its plan; RF, planned
#: 2.8 cm from the sill's face when it lifted (its foot had rolled 2 cm towards it), stood
#: against the face in MuJoCo and dragged up it for 0.47 s. A foot rising past a face now
#: moves back from it first, to rise 6 cm from it.
SLOPE_DOWN_THEN_SILL = """schema_version: 1
name: slope_down_then_sill
terrain:
  - {type: flat, length: 1.2}
  - {type: slope, length: 0.914, angle_deg: -3.67}
  - {type: flat, length: 1.5}
  - {type: doorsill, height: 0.176, depth: 0.4}
  - {type: flat, length: 1.5}
"""


def test_a_foot_lifting_off_against_a_doorsills_face_comes_away_from_it_in_physics():
    report = _simulated(SLOPE_DOWN_THEN_SILL, "slope_down_then_sill.yaml")
    assert report.ok, report.reasons
    assert not report.unexpected_contacts
