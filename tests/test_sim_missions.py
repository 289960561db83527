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
from tests.test_compile import LOW_SILL_AFTER_A_SLOPE, STONES_EXIT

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


def _course(*obstacles: str) -> str:
    """A course as the property test draws them: 1.2 m of flat, then each obstacle followed by
    1.5 m of flat."""
    lines = ["schema_version: 1", "terrain:", "  - {type: flat, length: 1.2}"]
    for obstacle in obstacles:
        lines += [f"  - {obstacle}", "  - {type: flat, length: 1.5}"]
    return "\n".join(lines) + "\n"


#: Courses within the capability that once failed in physics (most from
#: bench/random_courses.py --simulate), each with what it did and what changed.
FOUND_IN_PHYSICS = {
    # One step down, then a doorsill near the height limit. The body walks ~2 cm ahead of its
    # plan after the step (forward_standing creeps ~1.5 cm per metre on the servos'
    # compliance), and a foot whose swing curved forward 1.1 cm from the sill's face met it
    # and the robot fell at t = 183 s; the feet now rise past the face first.
    "a_high_doorsill_after_a_step_down": _course(
        "{type: stairs, steps: 1, rise: -0.15, run: 0.3}",
        "{type: doorsill, height: 0.202, depth: 0.308}",
    ),
    # Out of a 6.6 cm sand case, too low for the knee rule: LF, its knee backward, landed 7.5
    # cm past the far wall with its shank 9 mm over the wall's corner as planned; the body,
    # 1.4 cm behind its plan, landed the foot as much short and the shank lay on the wall for
    # 1.7 s. A landed leg now keeps 1.5 cm where a nudged foothold allows it.
    "a_leg_stepping_out_of_a_sand_case": _course(
        "{type: sand, length: 1.087, height: 0.066, sink: 0.009}"
    ),
    # Sprawled front feet stepping off a stones case leaned their shanks on its stones
    # (tests/test_compile.py, STONES_EXIT).
    "sprawled_front_feet_off_a_stones_case": STONES_EXIT,
    # Knees backward, stepping down off a low doorsill after a slope up laid two shanks on
    # its corner (tests/test_compile.py, LOW_SILL_AFTER_A_SLOPE).
    "a_low_doorsill_after_a_slope_up": LOW_SILL_AFTER_A_SLOPE,
    # A gentle slope down, then a doorsill (seed 12): forward_standing down the slope and
    # across the flat, the body walked 3.5 cm ahead of its plan; RF, planned 2.8 cm from the
    # sill's face when it lifted (its foot had rolled 2 cm towards it), stood against the
    # face and dragged up it for 0.47 s. A foot rising past a face now moves back from it
    # first, to rise 6 cm from it.
    "a_foot_lifting_off_against_a_doorsills_face": _course(
        "{type: slope, length: 0.914, angle_deg: -3.67}",
        "{type: doorsill, height: 0.176, depth: 0.4}",
    ),
    # Two 4.6 cm sand cases, backward_standing all the way (seed 15): 5 m into the course the
    # body was 3.7 cm behind its plan, and out of the second case RF landed 3.4 cm short; its
    # shank, planned 18 mm over the wall, lay on it for 2.3 s. A walking step's landed leg
    # now keeps clear with the robot 3.5 cm off its plan either way.
    "two_low_sand_cases_knees_backward": _course(
        "{type: sand, length: 1.358, height: 0.046, sink: 0.001}",
        "{type: sand, length: 1.358, height: 0.046, sink: 0.001}",
    ),
    # A gentle slope down, then a high doorsill (seed 16): after 3 m in forward_standing the
    # body was 5 cm ahead of its plan when the front knees flipped backward before the sill.
    # RF's low sweep, planned 1.6 cm from the sill's corner, met its face and the robot fell
    # at t = 173 s. A flip now sweeps clear with the robot 3.5 cm off its plan either way.
    "a_knee_flip_before_a_doorsill_after_a_slope_down": _course(
        "{type: slope, length: 0.97, angle_deg: -5.26}",
        "{type: doorsill, height: 0.172, depth: 0.228}",
    ),
    # Stones, then a high sand case (seed 24): the crawl left the body 4.7 cm behind its plan
    # and turned, and out of the case the front feet came down 5.5 cm short, on its wall. A
    # swing now allows for CRAWL_CREEP more once the robot has crawled, and the front feet land
    # further out.
    "a_sand_case_after_stones": _course(
        "{type: stones, length: 0.854, height: 0.08, stone_size: 0.039, seed: 200}",
        "{type: sand, length: 0.937, height: 0.096, sink: 0.025}",
    ),
    # 1.5 m after 1.3 m of stones the body was 5.7 cm behind its plan (a crawl lags): RF's
    # shank touched a sand case's near wall as it landed, and LH's, standing, lay on it for
    # 1.1 s. Landed legs allowed for 3.5 cm; after a crawl they now allow 6.5 cm, as swinging
    # feet did.
    "a_landed_leg_at_a_sand_case_after_stones": _course(
        "{type: stones, length: 1.29, height: 0.04, stone_size: 0.032, seed: 177}",
        "{type: sand, length: 1.52, height: 0.056, sink: 0.01}",
    ),
    # A 4° slope down and 1.5 m of flat, knees forward: the body came to a doorsill 6.5 cm
    # ahead of its plan, and the knee flips just before it (backward, as a sill asks) brought
    # RF's foot onto the sill's face; the robot fell (seed 27). The knees now turn backward as
    # soon as the whole robot stands on the flat.
    "a_doorsill_after_a_slope_down_and_its_creep": _course(
        "{type: slope, length: 1.44, angle_deg: -3.99}",
        "{type: doorsill, height: 0.171, depth: 0.2}",
    ),
    # A 12.5° slope up, then a 9.8 cm sand case, knees backward all the way (seed 28): 4.8 m
    # into the course the body was 4.5 cm behind its plan, and LF's foot, stepping out over the
    # case's far wall, met it in its swing. The creep allowed for behind now grows with the
    # walk knees backward (builder.BACKWARD_CREEP_RATE): the feet land 3.5-4 cm further out.
    "a_foot_stepping_out_of_a_sand_case_after_a_slope_up": _course(
        "{type: slope, length: 1.379, angle_deg: 12.48}",
        "{type: sand, length: 1.186, height: 0.098, sink: 0.03}",
    ),
    # Four stairs down and 1.5 m of flat, knees forward: the body came to the stones case
    # 5.3 cm ahead of its plan, and going down onto its wheels, then moving its feet out, both
    # front shanks met the case's stones and wall, on both layouts (seed 18). The robot now
    # sprawls REPLAY_CREEP further back after walking knees forward, and the sprawled front
    # feet keep that much more from the case.
    "a_stones_case_after_stairs_down": _course(
        "{type: stairs, steps: 4, rise: -0.068, run: 0.203}",
        "{type: stones, length: 1.454, height: 0.048, stone_size: 0.037, seed: 382}",
    ),
    # Stones up to 3.3 cm in an 8 cm case, on this layout (bench/stones_physics.py): the body
    # rested on stones higher than planned, the feet placed from it lifted it less, and the
    # crawl fell 0.5 m behind its plan; the robot stood up on the case's end and fell
    # (t = 93 s). With the wheels 0.065 m off the centre line instead of 0.06 (a wider
    # rectangle to rest on, robot/README.md) it keeps within 5.4 cm of its plan.
    "a_crawl_that_stalled_on_tall_stones": _course(
        "{type: stones, length: 1.339, height: 0.079, stone_size: 0.033, seed: 375}"
    ),
    # 1 m of a 3° slope down, then 9 m of flat, knees forward all the way: the body ended 17.9
    # cm ahead of its plan (goal +0.176 m). Knees forward turn backward on a long flat now
    # (compiler.LONG_FLAT): 0.060 m.
    "a_long_flat_after_a_slope_down": (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.0}\n"
        "  - {type: slope, length: 1.0, angle_deg: -3}\n  - {type: flat, length: 9.0}\n"
    ),
}


#: What a course with a stones case may fail by in physics: the crawl's heading drift. On its
#: own layout, whether a crawl turns its heading by a few tenths of a degree or by two, and so
#: ends some 8 or 17 cm to the side, hangs on the table's last digits: the table of
#: a_landed_leg_at_a_sand_case_after_stones, moved by a slow random walk of 1e-4 rad (0.006°)
#: on each joint, went 0.074, 0.079, 0.083 and 0.173 m off its plan in MuJoCo;
#: a_stones_case_after_stairs_down's, moved by 1e-9 rad of noise, 0.123, 0.140, 0.166 and
#: 0.166 m. What these courses were found for (a fall, a shank against the case or a wall)
#: must not come back; their tracking is measured over many courses and layouts instead
#: (bench/random_courses.py --simulate).
STONES_DRIFT = ("position tracking", "attitude tracking")


@pytest.mark.parametrize("name", sorted(FOUND_IN_PHYSICS))
def test_courses_that_once_failed_in_physics_carry_the_robot_across(name):
    text = FOUND_IN_PHYSICS[name]
    report = _simulated(text, f"{name}.yaml")
    assert not report.fell and not report.unexpected_contacts, report.reasons
    if "type: stones" in text:
        assert all(reason.startswith(STONES_DRIFT) for reason in report.reasons), report.reasons
    else:
        assert report.ok, report.reasons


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
