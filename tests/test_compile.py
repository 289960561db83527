"""quadc compile as a library: every reference mission compiles, checks clean and follows the
paper's configuration rules where its terrain asks for them."""

from __future__ import annotations

import multiprocessing
import os

import numpy as np
import pytest

from quadc.check import run_checks
from quadc.check.context import take_rows
from quadc.compiler import compile_mission
from quadc.exceptions import CapabilityError, TableError
from quadc.gaits import crawling
from quadc.gaits.builder import REPLAY_CREEP, GaitBuilder, GaitError
from quadc.gaits.climbing import EDGE_MARGIN
from quadc.gaits.motion import PathPoints
from quadc.gaits.transitions import SPREAD
from quadc.io.csv import csv_bytes, parse_csv
from quadc.mission import parse_mission
from quadc.planner import SHANK_EDGE_CLEARANCE, creep_ahead
from quadc.robot import LEGS
from quadc.summary import configuration_sequence
from quadc.terrain import Terrain
from tests.missions import REFERENCE, compiled
from tests.test_capability_property import course_text


def test_there_are_reference_missions():
    assert {
        "doorsill_stairs",
        "stairs_slope",
        "sand_stones",
        "gap",
        "stairs_down",
        "slopes",
        "course",
    } <= set(REFERENCE)


@pytest.mark.parametrize("name", REFERENCE)
def test_every_reference_mission_compiles_and_checks_clean(name):
    result = compiled(name)
    assert result.report.ok, [v.message for v in result.report.violations[:5]]
    traj = result.trajectory
    assert np.isfinite(traj.joints).all() and np.isfinite(traj.base_position).all()
    assert traj.gait[0] == "stand" and traj.gait[-1] == "stand"
    rest = (
        np.abs(np.diff(traj.joints[:3], axis=0)).max(),
        np.abs(np.diff(traj.joints[-3:], axis=0)).max(),
    )
    assert max(rest) == 0.0  # the first and last rows are at rest
    # The body ends at the goal with its feet under it.
    assert traj.base_position[-1, 0] == pytest.approx(result.terrain.goal_x, abs=1e-9)
    summary = result.report.summary
    assert summary["min_stability_margin"] >= result.mission.limits.stability_margin
    assert summary["max_torque_fraction"] <= 1.0 and summary["max_speed_fraction"] <= 1.0


def test_a_table_read_back_checks_the_same():
    result = compiled("gap")
    table = parse_csv(csv_bytes(result.trajectory), "gap.csv")
    again = run_checks(table, result.terrain, result.robot, result.mission.limits)
    assert again.ok
    assert again.summary["max_torque_fraction"] == pytest.approx(
        result.report.summary["max_torque_fraction"], abs=1e-12
    )


def _labels_over(result, segment_type: str, which: str = "configuration") -> set[str]:
    """Labels of the samples whose body centre is over the segments of a type."""
    traj = result.trajectory
    x = traj.base_position[:, 0]
    labels = getattr(traj, which)
    found: set[str] = set()
    for placed in result.terrain.placed:
        if placed.segment.type == segment_type:
            over = (x > placed.x0) & (x < placed.x1)
            found |= set(labels[over].tolist())
    return found


def test_doorsill_then_stairs_follows_fig_15():
    """Backward, outward when the front feet are on the sill, forward when the hind feet
    are, backward again before the stairs (paper §V-A, Fig. 15)."""
    result = compiled("doorsill_stairs")
    assert configuration_sequence(result.trajectory) == [
        "backward_standing",
        "outward_standing",
        "forward_standing",
        "backward_standing",
    ]
    assert _labels_over(result, "stairs") <= {"backward_standing", "switching"}
    assert _labels_over(result, "stairs", "gait") <= {"climbing"}


def test_stairs_then_slope_down_follows_fig_17():
    """Backward up the stairs, forward on the platform for the slope down, no U-turn."""
    result = compiled("stairs_slope")
    sequence = configuration_sequence(result.trajectory)
    assert sequence[0] == "backward_standing" and sequence[-1] == "forward_standing"
    assert _labels_over(result, "stairs") <= {"backward_standing"}
    assert _labels_over(result, "slope") == {"forward_standing"}
    yaw = 2 * np.arctan2(result.trajectory.base_quat[:, 2], result.trajectory.base_quat[:, 3])
    assert np.abs(yaw).max() == 0.0  # no U-turn: the body never turns
    assert np.all(np.diff(result.trajectory.base_position[:, 0]) > -0.05)


def test_slopes_bend_the_knees_downhill():
    result = compiled("slopes")
    traj = result.trajectory
    x = traj.base_position[:, 0]
    for placed in result.terrain.placed:
        if placed.segment.type != "slope":
            continue
        over = (x > placed.x0 + 0.4) & (x < placed.x1 - 0.4)  # the whole body on the slope
        want = "backward_standing" if placed.segment.rise > 0 else "forward_standing"
        assert set(traj.configuration[over].tolist()) == {want}


def test_a_body_shift_keeps_more_margin_by_a_change_of_grade():
    """A robot that comes to a change of grade off its plan lands a foot higher or lower than
    planned: on three feet, one of them by where the 15° slopes begin or end, the CoM keeps
    SLOPE_MARGIN_MAX more than the mission's margin; away from there it comes nearer the
    edge."""
    from quadc.gaits.builder import GRADE_CHANGE_REACH, SLOPE_MARGIN_MAX

    result = compiled("slopes")
    traj = result.trajectory
    margin = result.report.series["stability_margin"]
    kin = result.robot.kinematics(traj.base_position, traj.base_quat, traj.joints)
    feet_x = np.stack([kin.positions[f"{leg}_FOOT"][:, 0] for leg in LEGS], axis=1)
    starts, grades = result.terrain.slope_pieces()
    kinks = starts[1:][np.abs(np.diff(grades)) > 0.2]
    assert kinks.size == 4
    reach = np.abs(feet_x[:, :, None] - kinks).min(axis=2)  # (N, 4) [m]
    tripod = traj.contacts.sum(axis=1) == 3
    near = tripod & (np.where(traj.contacts, reach, np.inf).min(axis=1) < GRADE_CHANGE_REACH - 0.02)
    away = tripod & (np.where(traj.contacts, reach, np.inf).min(axis=1) > GRADE_CHANGE_REACH + 0.1)
    assert near.sum() > 300 and away.sum() > 1000
    wanted = result.mission.limits.stability_margin + SLOPE_MARGIN_MAX
    assert margin[near].min() >= wanted
    assert margin[away].min() < wanted - 0.005


def test_the_body_climbing_steep_stairs_clears_the_treads_with_the_robot_off_its_plan():
    """After an 11.3° slope down the robot comes to steep stairs (0.208 m on 0.346 m) a few
    centimetres ahead of its plan. Pitched 27° up them, a wheel planned 18-24 mm above the
    next tread touched it in MuJoCo with the robot 2.9 cm ahead; a body shift now moves the
    CoM back until the body keeps BODY_TERRAIN_FLOOR with the robot REPLAY_CREEP ahead."""
    from quadc.gaits.builder import BODY_TERRAIN_FLOOR, GaitBuilder
    from quadc.gaits.motion import BodyMove

    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.2}\n"
        "  - {type: slope, length: 1.3, angle_deg: -11.3}\n  - {type: flat, length: 1.5}\n"
        "  - {type: stairs, steps: 4, rise: 0.208, run: 0.346}\n  - {type: flat, length: 1.5}\n"
    )
    result = compile_mission(parse_mission(text, "steep_stairs.yaml"))
    assert result.report.ok
    pieces = [t.piece for t in result.samples.pieces]
    b = GaitBuilder(result.robot, result.terrain, pieces[0].start, 0.03)
    # Where the wheels touched: the two lower treads' shifts.
    climbing = [
        p
        for p in pieces
        if isinstance(p, BodyMove) and p.gait == "climbing" and 4.3 < p.end.base[0] < 4.8
    ]
    assert len(climbing) >= 8
    assert min(b.body_terrain_clearance(p, REPLAY_CREEP) for p in climbing) >= BODY_TERRAIN_FLOOR
    assert min(b.body_terrain_clearance(p) for p in climbing) >= BODY_TERRAIN_FLOOR + 0.02


def test_sand_is_walked_and_stones_are_crawled_sprawling():
    """§V-B: the walking gait with a higher swing on sand, sprawling and crawling on stones."""
    result = compiled("sand_stones")
    assert _labels_over(result, "stones") <= {"sprawling", "switching"}
    assert "crawling" in _labels_over(result, "stones", "gait")
    assert _labels_over(result, "sand", "gait") <= {"walking", "transition"}
    assert "sprawling" not in _labels_over(result, "sand")
    sequence = configuration_sequence(result.trajectory)
    assert sequence.index("outward_standing") < sequence.index("sprawling")  # Fig. 7
    sand = next(s for s in result.plan.segments if s.segment.type == "sand")
    flat = next(s for s in result.plan.segments if s.segment.type == "flat")
    assert sand.clearance > flat.clearance  # "increased leg-swing height"


@pytest.mark.parametrize("name", ["sand_stones", "course"])
def test_crawling_wheels_rest_clear_of_the_case_edges(name):
    """The crawl's rests are planned at once so that every wheel jumps an edge's zone whole:
    a resting wheel's rim keeps the margin before an edge it has not reached and the larger
    one past an edge it has passed (a lagging crawl lands its wheels behind the plan)."""
    result = compiled(name)
    traj, robot = result.trajectory, result.robot
    still = np.r_[np.all(np.diff(traj.base_position, axis=0) == 0.0, axis=1), False]
    resting = (traj.gait == "crawling") & traj.body_contact.astype(bool) & still
    kin = robot.kinematics(
        traj.base_position[resting], traj.base_quat[resting], traj.joints[resting]
    )
    centres = kin.wheels()[:, :, 0]
    r = robot.wheel_radius
    for edge in result.terrain.edges:
        gap = centres - edge.x
        inside = (gap > -(r + crawling.WHEEL_EDGE_MARGIN_BEFORE) + 1e-6) & (
            gap < r + crawling.WHEEL_EDGE_MARGIN_PAST - 1e-6
        )
        assert not inside.any(), (edge.x, gap[inside].min())
    rests = np.unique(np.round(traj.base_position[resting, 0], 9))
    steps = np.diff(rests)
    assert steps[:-1].min() >= crawling.MIN_CRAWL_STRIDE - 1e-9
    assert steps.max() <= crawling.MAX_CRAWL_STRIDE + 1e-9


#: Found in physics (random courses, seed 18): after four stairs down and 1.5 m of flat the
#: body came to the stones case 5.3 cm ahead of its plan, knees forward.
STAIRS_DOWN_THEN_STONES = """schema_version: 1
name: stairs_down_then_stones
terrain:
  - {type: flat, length: 1.2}
  - {type: stairs, steps: 4, rise: -0.068, run: 0.203}
  - {type: flat, length: 1.5}
  - {type: stones, length: 1.454, height: 0.048, stone_size: 0.037, seed: 382}
  - {type: flat, length: 1.5}
"""


@pytest.mark.parametrize(
    "name, creep", [("stairs_down_then_stones", REPLAY_CREEP), ("sand_stones", 0.0)]
)
def test_the_robot_goes_down_onto_its_wheels_allowing_for_its_creep_ahead(name, creep):
    """Before a stones case the feet stand SHANK_EDGE_CLEARANCE, and the sprawled front feet
    EDGE_MARGIN, from the case, with the robot as far ahead of its plan as it may have crept:
    REPLAY_CREEP after stairs down (where it came 5.3 cm ahead, and the front shanks lay on the
    case's stones and wall), nothing after a sand case, which it leaves knees backward."""
    if name == "sand_stones":
        result = compiled(name)
    else:
        result = compile_mission(parse_mission(STAIRS_DOWN_THEN_STONES, f"{name}.yaml"))
        assert result.report.ok
    traj, robot, terrain = result.trajectory, result.robot, result.terrain
    xs = np.arange(0.0, terrain.goal_x, 0.001)
    case = float(xs[terrain.kind_in(xs, ("stones",))][0])
    assert creep_ahead(terrain, case) == creep
    (sprawl,) = [a for a in result.plan.actions if a.kind == "to_sprawling"]
    assert sprawl.creep == creep
    hip_x = float(robot.legs["LF"].hip_in_base[0])
    offset = hip_x + SPREAD + SHANK_EDGE_CLEARANCE + creep
    assert case - sprawl.x == pytest.approx(offset, abs=1e-9)
    feet = robot.kinematics(traj.base_position, traj.base_quat, traj.joints).feet()[:, :2, 0]
    # The crawl's first sample: the robot at rest, sprawled, its feet where the switch left them.
    sprawled = np.flatnonzero((traj.configuration == "sprawling") & (traj.gait == "crawling"))
    margin = robot.foot_radius + EDGE_MARGIN + creep
    assert case - feet[sprawled[0]].max() == pytest.approx(margin, abs=1e-6)


@pytest.mark.parametrize(
    "obstacles, creep",
    [
        ([], 0.0),
        (["{type: stairs, steps: 3, rise: -0.1, run: 0.3}"], REPLAY_CREEP),
        (["{type: slope, length: 1.0, angle_deg: -8}"], REPLAY_CREEP),
        (["{type: doorsill, height: 0.1, depth: 0.25}"], REPLAY_CREEP),  # stepped off
        (["{type: slope, length: 1.0, angle_deg: 8}"], 0.0),
        (
            [
                "{type: slope, length: 1.0, angle_deg: -8}",
                "{type: stairs, steps: 2, rise: 0.1, run: 0.3}",
            ],
            0.0,
        ),
        (
            [
                "{type: slope, length: 1.0, angle_deg: -8}",
                "{type: sand, length: 0.8, height: 0.05, sink: 0.01}",
            ],
            0.0,
        ),
        (["{type: slope, length: 1.0, angle_deg: -8}", "{type: gap, width: 0.15}"], REPLAY_CREEP),
    ],
)
def test_the_robot_may_arrive_ahead_of_its_plan_after_it_walked_knees_forward(obstacles, creep):
    lines = ["schema_version: 1", "terrain:", "  - {type: flat, length: 1.2}"]
    for obstacle in obstacles:
        lines += [f"  - {obstacle}", "  - {type: flat, length: 1.5}"]
    lines += ["  - {type: flat, length: 1.0}"]
    terrain = Terrain.from_mission(parse_mission("\n".join(lines) + "\n", "c.yaml"))
    assert creep_ahead(terrain, terrain.goal_x - 0.5) == creep


def test_the_knees_turn_backward_as_soon_as_the_robot_stands_on_the_flat_before_a_doorsill():
    """After a slope down the robot walks knees forward, creeping ahead of its plan; before a
    doorsill it must stand knees backward. It turns them as soon as all four feet stand a
    thigh past the slope's end, not within a thigh of the sill, where a flipping knee's foot,
    the body 6.5 cm ahead, met the sill's face (seed 27). Knees backward stay so until a
    descent (stairs_down's table turns forward at the stairs)."""
    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.2}\n"
        "  - {type: slope, length: 1.44, angle_deg: -3.99}\n  - {type: flat, length: 1.5}\n"
        "  - {type: doorsill, height: 0.171, depth: 0.2}\n  - {type: flat, length: 1.5}\n"
    )
    result = compile_mission(parse_mission(text, "slope_then_sill.yaml"))
    assert result.report.ok
    traj, robot = result.trajectory, result.robot
    slope = next(p for p in result.terrain.placed if p.segment.type == "slope")
    sill = next(p for p in result.terrain.placed if p.segment.type == "doorsill")
    cfg = traj.configuration
    row = next(
        k for k in range(1, traj.n) if cfg[k] == "switching" and cfg[k - 1] == "forward_standing"
    )
    feet = robot.kinematics(traj.base_position[[row]], traj.base_quat[[row]], traj.joints[[row]])
    x = feet.feet()[0, :, 0]
    thigh = robot.legs["LF"].thigh
    assert x[2:].min() >= slope.x1 + thigh - 1e-9
    assert sill.x0 - x[:2].max() > thigh + 0.15  # 0.31 m when it switched at the sill
    assert configuration_sequence(traj)[-1] == "forward_standing"  # stepped off the sill


@pytest.mark.parametrize(("flat", "last"), [(9.0, "backward_standing"), (2.0, "forward_standing")])
def test_knees_walking_forward_turn_backward_on_a_long_flat(flat, last):
    """After a descent the robot walks knees forward, creeping ahead of its plan by about
    1.5 cm a metre; where LONG_FLAT or more of flat lies ahead, it turns them backward once it
    stands on the flat. On less it keeps them forward (the flips would cost more than they
    save)."""
    from quadc.compiler import LONG_FLAT

    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.0}\n"
        f"  - {{type: slope, length: 1.0, angle_deg: -3}}\n  - {{type: flat, length: {flat}}}\n"
    )
    result = compile_mission(parse_mission(text, "long_flat.yaml"))
    assert result.report.ok
    traj = result.trajectory
    slope = next(p for p in result.terrain.placed if p.segment.type == "slope")
    sequence = configuration_sequence(traj)
    assert sequence[-1] == last
    assert "forward_standing" in sequence
    if last == "backward_standing":
        x = traj.base_position[:, 0]
        turned = next(
            k
            for k in range(1, traj.n)
            if traj.configuration[k - 1] == "forward_standing"
            and traj.configuration[k] == "switching"
        )
        assert slope.x1 < x[turned] < result.terrain.goal_x - LONG_FLAT + 1.0


def test_stairs_down_bend_the_knees_forward():
    result = compiled("stairs_down")
    x = result.trajectory.base_position[:, 0]
    down = next(
        p for p in result.terrain.placed if p.segment.type == "stairs" and p.segment.rise < 0
    )
    over = (x > down.x0 + 0.2) & (x < down.x1 - 0.2)
    assert set(result.trajectory.configuration[over].tolist()) == {"forward_standing"}


def test_a_gap_is_crossed_with_footholds_on_both_sides():
    result = compiled("gap")
    traj = result.trajectory
    kin = result.robot.kinematics(traj.base_position, traj.base_quat, traj.joints)
    feet = kin.feet()
    hole = result.terrain.holes[0]
    for leg in range(4):
        planted = feet[traj.contacts[:, leg], leg, 0]
        assert not ((planted > hole[0]) & (planted < hole[1])).any()
        assert (planted < hole[0]).any() and (planted > hole[1]).any()


def test_compiling_twice_gives_identical_tables():
    first = csv_bytes(compiled("gap").trajectory)
    again = csv_bytes(compile_mission(compiled("gap").mission).trajectory)
    assert first == again


def test_the_time_law_done_in_another_process_meanwhile_gives_the_same_table(monkeypatch):
    # quadc compile times and samples the pieces in a forked process as the planner settles
    # them; the table is the same, and its pieces are the planner's own objects.
    from quadc import compiler

    builders = []
    build = compiler.build_pieces

    def keep(*args, **kwargs):
        builders.append(build(*args, **kwargs))
        return builders[-1]

    def where(trajectory, robot):
        return b"%d %d" % (os.getpid(), trajectory.n)

    streams = []

    class Kept(compiler.Stream):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            streams.append(self)

    reference = compiled("sand_stones")
    monkeypatch.setattr(compiler, "build_pieces", keep)
    monkeypatch.setattr(compiler, "Stream", Kept)
    encoders = {"pid": where, "csv": lambda trajectory, robot: csv_bytes(trajectory)}
    forked = compile_mission(reference.mission, encoders=encoders, fork=True)
    assert csv_bytes(forked.trajectory) == csv_bytes(reference.trajectory)
    # The files are made meanwhile, each in a process of its own: neither this one nor the
    # time law's, which handed the samples over before it was done.
    files = forked.files.result()
    assert list(files) == ["pid", "csv"] and files["csv"] == csv_bytes(reference.trajectory)
    pid, rows = map(int, files["pid"].split())
    (stream,) = streams
    assert pid not in (os.getpid(), stream._process.pid) and rows == reference.trajectory.n
    assert multiprocessing.active_children() == []
    assert forked.report.ok and forked.samples.bound == reference.samples.bound
    # The checks' costliest quantities were computed there too, piece by piece: the same
    # verdict (the statics QP warm-starts from its last solve in a process: ~1e-9 apart).
    assert forked.report.violations == reference.report.violations
    assert forked.report.summary.keys() == reference.report.summary.keys()
    for name, curve in reference.report.series.items():
        assert np.allclose(forked.report.series[name], curve, rtol=0.0, atol=1e-8), name
    (builder,) = builders
    assert builder._settled == len(builder.pieces)  # every piece was handed over
    mine = {id(p) for p in builder.pieces}
    assert all(id(t.piece) in mine for t in forked.samples.pieces)


@pytest.mark.parametrize("failing", ["first", "second"])
def test_an_encoder_that_fails_raises_its_error_and_leaves_nothing_running(failing):
    def bad(trajectory, robot):
        raise TableError("gap.csv", "cannot encode")

    def good(trajectory, robot):
        return b"x"

    encoders = {"first": good, "second": good}
    encoders[failing] = bad
    result = compile_mission(compiled("gap").mission, encoders=encoders, fork=True)
    assert result.report.ok
    with pytest.raises(TableError, match="cannot encode"):
        result.files.result()
    assert multiprocessing.active_children() == []


def test_without_fork_the_files_are_encoded_here_when_taken():
    calls = []

    def where(trajectory, robot):
        calls.append(trajectory.n)
        return b"%d" % os.getpid()

    result = compile_mission(compiled("gap").mission, encoders={"pid": where})
    assert calls == [] and result.files.names == ("pid",)
    assert result.files.result() == {"pid": b"%d" % os.getpid()}
    assert calls == [result.trajectory.n]
    with pytest.raises(RuntimeError, match="cancelled"):  # taken once: let go
        result.files.result()


def test_a_settled_piece_cannot_be_taken_back():
    result = compiled("gap")
    b = GaitBuilder(result.robot, result.terrain, result.samples.pieces[0].piece.start, 0.03)
    got = []
    b.on_settled = got.append
    mark = b.mark()
    b.pieces.append(result.samples.pieces[0].piece)
    b.settle()
    b.settle()  # nothing new: nothing handed over again
    assert got == [result.samples.pieces[0].piece]
    with pytest.raises(RuntimeError, match="settled"):
        b.undo(mark)


def test_a_mission_beyond_reach_fails_naming_the_segment():
    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.0}\n"
        "  - {type: doorsill, height: 0.5, depth: 0.2}\n"
    )
    with pytest.raises(CapabilityError) as info:
        compile_mission(parse_mission(text, "high.yaml"))
    assert "terrain.1 (doorsill)" in str(info.value) and "high.yaml:4" in str(info.value)


def test_a_body_that_cannot_rest_on_its_wheels_fails_naming_where():
    """Stones 0.3 m after a gap: where the robot would go down onto its wheels, its hind pair
    hangs over the gap. A clear refusal naming x, not a leg target of NaN span."""
    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.2}\n"
        "  - {type: gap, width: 0.15}\n  - {type: flat, length: 0.3}\n"
        "  - {type: stones, length: 1.11, height: 0.076, stone_size: 0.028, seed: 191}\n"
        "  - {type: flat, length: 1.5}\n"
    )
    with pytest.raises(GaitError, match=r"x = 1\.440 m: the body cannot rest on its wheels"):
        compile_mission(parse_mission(text, "gap_then_stones.yaml"))


#: A slope up, then a doorsill lower than the knee rule's 8 cm for a step up (seed 11 of
#: bench/random_courses.py). Stepping down off it with their knees backward, RF's and RH's
#: shanks lay on the sill's corner in MuJoCo: planned 24 and 11 mm off, with the body 3 cm
#: behind its plan. A drop off a doorsill or a stair of 4 cm now bends the knee forward.
LOW_SILL_AFTER_A_SLOPE = """schema_version: 1
name: low_sill
terrain:
  - {type: flat, length: 1.2}
  - {type: slope, length: 0.98, angle_deg: 11.46}
  - {type: flat, length: 1.5}
  - {type: doorsill, height: 0.066, depth: 0.3}
  - {type: flat, length: 1.5}
"""


def test_a_low_doorsill_is_stepped_off_with_the_knees_forward_and_a_sand_case_is_not():
    result = compile_mission(parse_mission(LOW_SILL_AFTER_A_SLOPE, "low_sill.yaml"))
    assert result.report.ok, [v.message for v in result.report.violations[:5]]
    traj, terrain = result.trajectory, result.terrain
    sill = next(p for p in terrain.placed if p.segment.type == "doorsill")
    feet = result.robot.kinematics(traj.base_position, traj.base_quat, traj.joints).feet()
    # Every foot that stands past the sill, on the flat below it, has its knee forward.
    past = (
        traj.contacts
        & (feet[..., 0] > sill.x1)
        & (traj.base_position[:, 0] < sill.x1 + 0.6)[:, None]
    )
    assert past.any()
    assert set(traj.configuration[past.all(axis=1)]) <= {"forward_standing"}
    assert "forward_standing" in configuration_sequence(traj)
    # A 7 cm sand case's rim is stepped off as it was stepped onto: no flip.
    sand = LOW_SILL_AFTER_A_SLOPE.replace(
        "{type: slope, length: 0.98, angle_deg: 11.46}", "{type: flat, length: 0.98}"
    ).replace(
        "{type: doorsill, height: 0.066, depth: 0.3}",
        "{type: sand, length: 1.0, height: 0.07, sink: 0.02}",
    )
    sequence = configuration_sequence(compile_mission(parse_mission(sand, "sand.yaml")).trajectory)
    assert sequence == ["backward_standing"], sequence


#: Two steps of 0.125 m down, then a 0.219 m gap (from the property test's random draws):
#: knees forward, the body shift before LF's swing over the gap lowered the body 2.8 cm, and
#: RH's thigh, a stance leg flexed 0.80 rad, came 0.3 mm into its wheel; the compiler refused
#: its own table. A body shift held only legs flexed past 1 rad against the body; it now
#: holds every leg, and raises the body where one would meet it.
STEPS_DOWN_THEN_A_GAP = course_text(
    ["{type: stairs, steps: 2, rise: -0.125, run: 0.281}", "{type: gap, width: 0.219}"]
)


def test_a_body_shift_keeps_every_leg_clear_of_the_body():
    result = compile_mission(parse_mission(STEPS_DOWN_THEN_A_GAP, "property.yaml"))
    assert result.report.ok, [v.message for v in result.report.violations[:5]]
    assert result.report.summary["min_self_clearance"] > 0.0
    assert "forward_standing" in configuration_sequence(result.trajectory)


#: A gap, then a 0.076 m case of 0.04 m stones. Crawling off the case, both sprawled front
#: feet came down just past its end, where their shanks slant back over the stones: the
#: planner held them only against the case floor, and in MuJoCo they leaned on stones for
#: 0.4 s on both layouts. A loaded foot off the case must clear the largest stone with its
#: shank; these front feet now stay on the case for one more cycle.
STONES_EXIT = """schema_version: 1
name: stones_exit
terrain:
  - {type: flat, length: 1.2}
  - {type: gap, width: 0.138}
  - {type: flat, length: 1.5}
  - {type: stones, length: 0.832, height: 0.076, stone_size: 0.04, seed: 250}
  - {type: flat, length: 1.5}
"""


def test_a_loaded_foot_off_a_stones_case_keeps_its_shank_over_the_largest_stone():
    from quadc.gaits.builder import LEG_TERRAIN_CLEARANCE, SHANK_RADIUS
    from quadc.robot import LEGS

    result = compile_mission(parse_mission(STONES_EXIT, "stones_exit.yaml"))
    assert result.report.ok, [v.message for v in result.report.violations[:5]]
    traj, terrain, robot = result.trajectory, result.terrain, result.robot
    case = next(p for p in terrain.placed if p.segment.type == "stones")
    worst_top = case.segment.height + case.segment.stone_size
    kin = robot.kinematics(traj.base_position, traj.base_quat, traj.joints)
    s = np.linspace(0.0, 1.0, 41)[None, :, None]
    nearest = np.inf
    off_case_loaded = 0
    for k, leg in enumerate(LEGS):
        foot = kin.positions[f"{leg}_FOOT"]
        knee = kin.positions[f"{leg}_SHANK"]
        off = traj.contacts[:, k] & ~((foot[:, 0] >= case.x0) & (foot[:, 0] <= case.x1))
        shank = knee[off][:, None] + s * (foot[off] - knee[off])[:, None]
        over = (shank[..., 0] >= case.x0) & (shank[..., 0] <= case.x1)
        off_case_loaded += int(over.any(axis=1).sum())
        if over.any():
            nearest = min(nearest, float((shank[..., 2][over] - SHANK_RADIUS).min() - worst_top))
    assert off_case_loaded > 0  # shanks do reach over the case from feet beside it
    assert nearest >= LEG_TERRAIN_CLEARANCE - 1e-9, nearest


#: Courses the property test (tests/test_capability_property.py) once found infeasible.
FOUND = {
    # A doorsill, 1.5 m of flat, then four steep stairs (0.177/0.249 m): with the knees turned
    # backward as soon as the robot stood on the flat, its feet came to the stairs where RF
    # could not swing clear from the third tread to the fourth. The compiler then builds the
    # plan again with the knees turning at the stairs, which fits (seed 28).
    "steep_stairs_after_a_doorsill": (
        "{type: doorsill, height: 0.101, depth: 0.318}\n  - {type: flat, length: 1.5}\n"
        "  - {type: stairs, steps: 4, rise: 0.177, run: 0.249}"
    ),
    # A short sand case: a steep shank's cylinder reached over the far wall's corner, beside
    # the points the planner sampled straight below it (the corners are checked now).
    "sand_wall_corner": "{type: sand, length: 0.865, height: 0.088, sink: 0.015}",
    # A high drop, then a steep slope: the feet roll as the shanks pitch and turn at once;
    # taken as one finite rotation the rolling slid the sole 1.02 mm (now summed in steps).
    # Out of a 8.6 cm sand case that sinks 2.3 cm: the foothold is only 6.3 cm lower, but the
    # foot steps down over the rim, and a knee bent backward laid its shank on the wall.
    "sand_exit_over_the_rim": "{type: sand, length: 1.1, height: 0.086, sink: 0.023}",
    # A foot planted on a slope's kink touches two faces and can roll along neither: at the
    # foot of a 21.7° slope it slid 1.2 mm, at the top of a 24.2° one it rose 2.5 mm off the
    # surface. Feet keep a foot radius from kinks now. (Both slopes are 20.9° here, within
    # the 21° that physics supports at friction 0.6; the kinks are the same at any angle.)
    "kink_at_the_foot_of_a_slope": "{type: slope, length: 1.271, angle_deg: -20.9}",
    "kink_at_the_top_of_a_slope": "{type: slope, length: 0.893, angle_deg: 20.9}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: doorsill, height: 0.087, depth: 0.2}",
    # Off the stones the robot stands outward (knees forward in front); a front knee bent
    # forward overhung a 0.21 m doorsill's face. Before a doorsill the robot stands backward.
    "stones_then_a_high_doorsill": "{type: stones, length: 0.928, height: 0.05, "
    "stone_size: 0.031, seed: 1000}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: doorsill, height: 0.21, depth: 0.356}",
    # Down steep stairs Rule 1 pitched the body 25° and brought its hind wheels within 1 mm of
    # the landing above; the front legs, stretched down the stairs, could not lift it. The body
    # now turns further nose-down, about its centre, until its wheels clear by 2 cm.
    "hind_wheels_over_the_landing": "{type: stairs, steps: 3, rise: -0.186, run: 0.32}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: doorsill, height: 0.03, depth: 0.272}",
    # Resting pitched over a stones case's end, the body sat 2 mm low: its wheels' centres are
    # a radius above their rims' lowest points, not a radius turned by the pitch.
    "resting_pitched_over_a_case_end": "{type: gap, width: 0.227}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: stones, length: 1.5, height: 0.08, stone_size: 0.032, seed: 298}",
    "drop_then_slope": "{type: stairs, steps: 1, rise: -0.204, run: 0.35}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: slope, length: 1.213, angle_deg: 18.66}",
    # Up steep stairs with the body shifted 7 cm aside and pitched 27° nose-up, RF's foot
    # lifted beside the body brought its thigh 0.4 mm into the body's box: swings now keep
    # their thighs and shanks clear of the body, bowing their path sideways if they must.
    "thigh_into_the_body_up_steep_stairs": "{type: stairs, steps: 2, rise: 0.203, run: 0.312}",
    # Up three steep steps, the front feet on the landing and LH still on the first tread,
    # the CoM carried forward for LH's swing brought the hind wheels 22 mm into the riser
    # ahead of them: the planner measured a wheel only against the tread below its centre.
    # It now measures the body against the terrain's profile and sets the CoM further back
    # in the support triangle.
    "hind_wheels_into_a_riser_up_steep_stairs": "{type: stairs, steps: 3, rise: 0.203, run: 0.344}",
    # Up four steep steps, RF stepping just past a riser with its knee backward laid its shank
    # across the riser's edge, however high the foot rose: a swing that cannot clear the
    # terrain now tries the nudged footholds, as a leg meeting the terrain does.
    "shank_across_a_riser_up_steep_stairs": "{type: stairs, steps: 4, rise: 0.203, run: 0.312}",
    # Up steep stairs, a front foot lifting off 3 cm behind a riser rose beside it and grazed
    # its corner (1.7 mm inside, between samples of the foot's width) after it had cleared
    # the tread: a swing now keeps 4 mm from the terrain, measured exactly, between lifting
    # off and coming down.
    # Crawling to a stones case, the front feet's footholds were held back by its edge to 12 cm
    # ahead of their hips (the walk had ended 2.5 cm past the plan's x for the switch to
    # sprawling); lifting them over the case by 5 cm there took LF_HFE past its stop. The body
    # now moves back to the plan's x before it goes down, and phase 4 accepts down to 3 cm of
    # clearance where 5 cm is beyond the legs' range (a 0.079 m case of 0.039 m stones).
    "front_feet_near_their_hips_before_a_stones_case": "{type: sand, length: 1.051, "
    "height: 0.113, sink: 0.0}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: stones, length: 1.5, height: 0.072, stone_size: 0.032, seed: 294}",
    # Flipping a knee beside the first riser of a flight (after a doorsill), the leg's sweep
    # passed its foot 0.3 mm from the riser's corner; in a sand case (after stones), 1.7 mm
    # over the sand: a flip's sweep was held against the terrain by its thigh and shank only.
    # The foot keeps 4 mm now, as a swinging one does.
    "front_feet_near_their_hips_before_high_stones": "{type: sand, length: 0.97, "
    "height: 0.099, sink: 0.0}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: stones, length: 1.067, height: 0.079, stone_size: 0.039, seed: 677}",
    # Down a second steep flight (3 steps of 0.193/0.272 m, after another), LF would step from
    # the first tread to the second while the hind feet stood on the landing: no body pose
    # reached both. A step whose foothold is out of reach now tries the far end of the tread
    # the foot stands on first.
    "a_front_foot_two_treads_below_the_hind_feet": "{type: stairs, steps: 3, rise: -0.193, "
    "run: 0.272}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: stairs, steps: 3, rise: -0.193, run: 0.272}",
    "foot_past_a_riser_on_a_knee_flip": "{type: doorsill, height: 0.094, depth: 0.302}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: stairs, steps: 4, rise: 0.152, run: 0.274}",
    "foot_past_a_case_wall_on_a_knee_flip": "{type: stones, length: 1.0, height: 0.065, "
    "stone_size: 0.022, seed: 28}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: sand, length: 1.568, height: 0.091, sink: 0.026}",
    # Down four steps of 0.158/0.276 m, Rule 2 lowered the body with the front feet while RH
    # stood on the tread above: its thigh, folded, came 0.7 mm into the body's box for 2.3 s
    # (the compiler refused its own table). A body shift now rises 1 cm at a time until every
    # leg clears the body (it passes physics, 0.052 m).
    "a_hind_thigh_folded_into_the_body_down_stairs": "{type: stairs, steps: 4, rise: -0.158, "
    "run: 0.276}",
    # Down three steps of 0.21/0.29 m (the riser limit), the front feet at the far end of the
    # second tread and the hind feet on the first, a front foot stepping to the floor where
    # the body would carry it (2.03 m) stretched LF to -172.5 deg of hip flexion, and its
    # tread had no shorter step left: the compiler refused the course. The shorter step now
    # also tries the near end of the next tread (1.855 m). It passes physics, no contacts.
    "a_front_foot_at_the_end_of_its_tread_down_steep_stairs": "{type: stairs, steps: 3, "
    "rise: -0.21, run: 0.29}",
    "foot_grazing_a_riser_up_steep_stairs": "{type: gap, width: 0.065}\n"
    "  - {type: flat, length: 1.5}\n"
    "  - {type: stairs, steps: 4, rise: 0.183, run: 0.25}",
}


@pytest.mark.parametrize("name", sorted(FOUND))
def test_courses_the_property_test_found_compile_clean(name):
    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.2}\n"
        f"  - {FOUND[name]}\n  - {{type: flat, length: 1.5}}\n"
    )
    result = compile_mission(parse_mission(text, f"{name}.yaml"))
    assert result.report.ok, [v.message for v in result.report.violations[:5]]


def test_the_time_law_works_out_quantities_when_idle_and_hands_the_samples_over_first():
    # Pieces waiting (no idle call): timed only, up to CHECK_BACKLOG rows; idle: a batch once
    # CHECK_BATCH rows wait. finish hands the samples over before the last quantities, and
    # they are the same whichever way the batches fell.
    from quadc import compiler
    from quadc.check import PER_SAMPLE

    result = compiled("sand_stones")
    pieces = [t.piece for t in result.samples.pieces]
    args = (result.robot, result.terrain, result.mission, result.mission.rate_hz)
    eager, lazy = compiler.TimeLaw(*args, checks=True), compiler.TimeLaw(*args, checks=True)
    for piece in pieces:
        eager.add(piece)
        eager.idle()
        lazy.add(piece)
        assert lazy._pending_rows() < compiler.CHECK_BACKLOG
    assert len(eager._batches) > len(lazy._batches) >= 1
    assert eager._pending_rows() < compiler.CHECK_BATCH
    handed = []
    samples, given = lazy.finish(handed.append)
    assert handed == [samples]
    again, reference = eager.finish()
    assert again.joints.tobytes() == samples.joints.tobytes()
    assert set(given) == set(reference) == set(PER_SAMPLE)
    assert np.array_equal(given["self_distances"].least, reference["self_distances"].least)
    assert np.array_equal(
        given["terrain_distances"].distance, reference["terrain_distances"].distance
    )
    assert np.allclose(
        given["statics"].torque_fraction, reference["statics"].torque_fraction, atol=1e-8
    )


def test_the_time_law_gives_the_check_quantities_of_the_whole_table_whatever_its_last_piece():
    # The last piece shorter than the rest hold after it (its rows then lie among the hold's
    # -1s in piece_index), and quantities asked for a single row.
    from quadc.check import PER_SAMPLE, CheckContext, per_sample
    from quadc.compiler import TimeLaw

    result = compiled("gap")
    pieces = [t.piece for t in result.samples.pieces]
    short = next(k for k, t in enumerate(result.samples.pieces) if t.duration < 0.15)
    law = TimeLaw(result.robot, result.terrain, result.mission, result.mission.rate_hz, checks=True)
    for piece in pieces[: short + 1]:
        law.add(piece)
    samples, given = law.finish()
    assert set(given) == set(PER_SAMPLE) and given["statics"].solved.shape == samples.time.shape
    from quadc import compiler

    traj = compiler.table_of(samples, result.trajectory.meta)
    whole = per_sample(CheckContext(traj, result.terrain, result.robot, result.mission.limits))
    assert np.allclose(
        given["statics"].torque_fraction, whole["statics"].torque_fraction, atol=1e-8
    )
    assert np.array_equal(given["terrain_distances"].distance, whole["terrain_distances"].distance)
    assert np.array_equal(given["self_distances"].least, whole["self_distances"].least)
    # What was kept to make them is let go.
    assert not law.points and not law._parts and not law._batches
    rows = samples.piece_rows()[3]
    for asked in (rows, slice(rows.start, rows.start + 1)):
        points = PathPoints(
            samples.base[asked],
            samples.pitch[asked],
            samples.joints[asked],
            samples.contacts[asked],
            samples.body_contact[asked],
        )
        one = law._quantities([(points, samples.configuration[asked], samples.gait[asked])])
        assert one["statics"].solved.shape[0] == points.joints.shape[0]
        assert np.array_equal(
            one["terrain_distances"].distance, take_rows(whole["terrain_distances"], asked).distance
        )
