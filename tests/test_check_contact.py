"""Contact flags against the geometry: loaded on the surface, free off it, lift-off excused."""

from __future__ import annotations

import numpy as np

from quadc.check import contact, run_checks
from quadc.check.context import CheckContext
from quadc.configurations import standard_posture
from quadc.ik import solve_legs
from quadc.terrain import Terrain
from quadc.trajectory import Trajectory
from tests.check_tables import (
    damaged,
    flat_terrain,
    kinds,
    meta,
    mission,
    shift_table,
    sprawl_table,
)
from tests.tables import packaged_robot


def contacts_of(table: Trajectory, terrain: Terrain | None = None):
    return contact.check(CheckContext(table, terrain or flat_terrain(), packaged_robot()))


def swing_table(lift: float = 0.05, free_early: int = 0) -> Trajectory:
    """backward_standing; RF lifts ``lift`` and sets down again with a smooth time law.

    RF is flagged free from the first sample its foot moves (``free_early`` samples sooner)
    until it is back down.
    """
    robot = packaged_robot()
    posture = standard_posture(robot, "backward_standing")
    n_hold, n_swing = 20, 50
    s = np.linspace(0.0, 1.0, n_swing + 1)
    height = lift * np.sin(np.pi * s) ** 2 * (1 - 0 * s)  # up and down, zero speed at the ends
    profile = np.concatenate([np.zeros(n_hold), height, np.zeros(n_hold)])
    feet = np.repeat(posture.feet_in_base[None], profile.size, axis=0)
    feet[:, 1, 2] += profile
    joints = solve_legs(robot, feet, posture.knees)
    contacts = np.ones((profile.size, 4), dtype=bool)
    contacts[n_hold - free_early : n_hold + n_swing + 1, 1] = False
    return Trajectory.from_samples(
        meta(robot),
        base_position=np.tile(posture.base_in_world, (profile.size, 1)),
        base_quat=np.tile([0.0, 0.0, 0.0, 1.0], (profile.size, 1)),
        joints=joints,
        contacts=contacts,
        configuration="backward_standing",
        gait="walking",
    )


def test_clean_tables_have_consistent_flags() -> None:
    for table in (shift_table(), sprawl_table(), swing_table()):
        result = contacts_of(table)
        assert result.violations == [], [v.message for v in result.violations]


def test_declaring_a_standing_foot_lifted_is_a_contact_violation() -> None:
    table = shift_table()
    flags = table.contacts.copy()
    flags[50:120, 1] = False
    report = run_checks(damaged(table, contacts=flags), flat_terrain(), packaged_robot())
    found = [v for v in report.violations if v.kind == "contact"]
    assert [(v.leg, v.time, v.time_end) for v in found] == [("RF", 0.5, 1.19)]
    assert "flagged free but rests on the surface" in found[0].message


def test_a_foot_flagged_free_before_it_lifts_is_caught_but_lift_off_is_not() -> None:
    found = contacts_of(swing_table(free_early=5)).violations
    assert [(v.leg, v.samples) for v in found] == [("RF", 5)]


def test_loaded_feet_in_the_air_are_contact_violations() -> None:
    table = shift_table()
    raised = damaged(table, base_position=table.base_position + [0.0, 0.0, 0.01])
    report = run_checks(raised, flat_terrain(), packaged_robot())
    assert kinds(report) == {"contact"}
    assert {v.leg for v in report.violations} == {"LF", "RF", "LH", "RH"}
    for v in report.violations:
        assert np.isclose(v.value, 0.01) and np.isclose(v.limit, 0.002)
        assert "flagged loaded but is 10.0 mm above the surface" in v.message


def test_a_foot_flagged_free_below_the_surface_is_inside_the_terrain() -> None:
    table = shift_table()
    flags = table.contacts.copy()
    flags[:, 0] = False
    sunk = damaged(table, contacts=flags, base_position=table.base_position - [0, 0, 0.01])
    found = [v for v in contacts_of(sunk).violations if v.leg == "LF"]
    assert found and all("inside the terrain" in v.message for v in found)


SAND = """\
schema_version: 1
terrain:
  - {type: flat, length: 0.2}
  - {type: sand, length: 1.6, height: 0.07, sink: 0.02}
  - {type: flat, length: 1.0}
"""


def test_on_sand_a_loaded_foot_rests_between_the_loaded_surface_and_the_rim() -> None:
    sand = Terrain.from_mission(mission(SAND))
    table = shift_table()
    loaded_surface = table.base_position + [1.0, 0.0, 0.05]  # 0.07 - 0.02 sink
    assert contacts_of(damaged(table, base_position=loaded_surface), sand).violations == []
    rim = loaded_surface + [0.0, 0.0, 0.02]
    assert contacts_of(damaged(table, base_position=rim), sand).violations == []
    above = rim + [0.0, 0.0, 0.01]
    assert {v.leg for v in contacts_of(damaged(table, base_position=above), sand).violations} == {
        "LF",
        "RF",
        "LH",
        "RH",
    }
    flags = table.contacts.copy()
    flags[:, 2] = False  # LH free but in the sand, below its unloaded surface
    found = contacts_of(damaged(table, base_position=loaded_surface, contacts=flags), sand)
    assert [v.leg for v in found.violations] == ["LH"]
    assert "inside the terrain" in found.violations[0].message


def test_the_body_flags_follow_the_wheels() -> None:
    table = sprawl_table()
    lifted_flag = damaged(table, body_contact=np.zeros(table.n, dtype=bool))
    (v,) = contacts_of(lifted_flag).violations
    assert v.leg == "body" and "the body is flagged lifted but rests on the surface" in v.message
    raised = damaged(
        table,
        base_position=table.base_position + [0.0, 0.0, 0.01],
        contacts=np.zeros_like(table.contacts),
    )
    found = contacts_of(raised).violations
    assert {v.leg for v in found} == {"body"} and len(found) == 4  # one per wheel
    assert all("wheel is flagged resting but is 10.0 mm above" in v.message for v in found)


def test_a_wheel_beside_a_stones_case_must_rest_on_the_floor_not_in_the_cases_band() -> None:
    # The front wheels 1 cm short of a 12 cm stones case: the stones' band (a wheel may sit
    # anywhere between the case floor and the stone tops) lies over the case, not beside it.
    beside = mission(
        "schema_version: 1\nterrain:\n  - {type: flat, length: 0.28}\n"
        "  - {type: stones, length: 1.5, height: 0.12, stone_size: 0.04, seed: 3}\n"
        "  - {type: flat, length: 1.0}\n"
    )
    table = sprawl_table()
    resting = contacts_of(table, Terrain.from_mission(beside)).violations
    assert [v for v in resting if v.leg == "body"] == []  # (the sprawled front feet are in it)
    hovering = damaged(table, base_position=table.base_position + [0.0, 0.0, 0.04])
    found = contacts_of(hovering, Terrain.from_mission(beside)).violations
    wheels = sorted(v.message.split()[2] for v in found if v.leg == "body")
    assert wheels == ["LF", "LH", "RF", "RH"]
