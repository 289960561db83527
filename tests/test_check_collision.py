"""Collision: links against the terrain (exact below the band), legs against legs and the body."""

from __future__ import annotations

import coal
import numpy as np
import pytest

from quadc.check import Violation, collision, contact, run_checks
from quadc.check.context import CheckContext
from quadc.terrain import Terrain
from quadc.trajectory import Trajectory
from tests.check_tables import (
    damaged,
    flat_terrain,
    mission,
    shift_table,
    slope_mission_text,
    slope_table,
    sprawl_table,
)
from tests.tables import packaged_robot


def collisions(table, terrain=None):
    return collision.check(CheckContext(table, terrain or flat_terrain(), packaged_robot()))


@pytest.mark.parametrize("make", [shift_table, sprawl_table], ids=["standing", "sprawling"])
def test_good_tables_collide_with_nothing(make) -> None:
    result = collisions(make())
    assert result.violations == []
    assert 0 < result.summary["min_clearance"] < collision.CLEARANCE_CAP
    assert result.summary["min_self_clearance"] > 0


def test_sinking_the_body_into_the_ground_is_a_collision_of_the_shanks() -> None:
    table = shift_table()
    base = table.base_position - np.array([0.0, 0.0, 0.1])
    report = run_checks(damaged(table, base_position=base), flat_terrain(), packaged_robot())
    found = [v for v in report.violations if v.kind == "collision"]
    assert {v.leg for v in found} == {"LF", "RF", "LH", "RH"}
    for v in found:
        assert v.value < 0 and v.limit == 0.0 and "SHANK penetrates" in v.message
    assert report.summary["min_clearance"] < 0


def _brute_force(ctx: CheckContext) -> np.ndarray:
    """Smallest coal distance of any hip, thigh or shank to any solid box, per sample."""
    geom = ctx.robot_geometry
    boxes = ctx.terrain_geometry.solid.coal_objects
    request = coal.DistanceRequest()
    out = np.full(ctx.n, np.inf)
    for g in geom.indices("HIP", "THIGH", "SHANK").tolist():
        where = ctx.shape_poses[g]
        for k in range(ctx.n):
            tf = coal.Transform3s(where.rotation[k], where.origin[k])
            for box, box_tf in boxes:
                d = coal.distance(
                    geom.shapes[g].geometry, tf, box, box_tf, request, coal.DistanceResult()
                )
                out[k] = min(out[k], d)
    return out


def test_clearance_is_exact_below_the_band_and_a_lower_bound_above() -> None:
    table = shift_table().slice(0, 60)
    lower = np.linspace(0.0, 0.06, table.n)  # the shanks sweep down through the band
    sunk = damaged(table, base_position=table.base_position - lower[:, None] * [0, 0, 1])
    ctx = CheckContext(sunk, flat_terrain(), packaged_robot())
    clearance = collision.check(ctx).series["clearance"]
    truth = _brute_force(ctx)
    band = ctx.thresholds.clearance + collision.NARROW_BAND
    exact = truth < band
    assert exact.any() and (~exact).any()
    assert np.allclose(clearance[exact], truth[exact], atol=1e-7)
    assert (clearance[~exact] <= truth[~exact] + 1e-9).all()
    assert (clearance[~exact] >= band).all()


def test_a_leg_through_the_body_is_a_collision_naming_both() -> None:
    table = shift_table()
    q = table.joints.copy()
    q[:, 0] = -np.pi / 2  # LF_HAA swings the leg sideways through the body
    found = [v for v in collisions(damaged(table, joints=q)).violations]
    assert any(v.leg == "LF" and "LF_THIGH and base" in v.message for v in found)


def test_crossed_legs_are_a_leg_against_leg_collision() -> None:
    table = shift_table()
    q = table.joints.copy()
    q[:, 1:3] = (0.9, 0.0)  # LF straight, swung back
    q[:, 7:9] = (-0.9, 0.0)  # LH straight, swung forward: the shanks cross
    found = collisions(damaged(table, joints=q)).violations
    assert any("LF_SHANK and LH_SHANK overlap" in v.message for v in found)


def test_the_body_may_enter_the_terrain_only_while_resting_or_sprawling() -> None:
    table = sprawl_table()
    sunk = damaged(table, base_position=table.base_position - [0.0, 0.0, 0.01])
    assert collisions(sunk).violations == []  # resting: the contact check judges the wheels
    resting_label_only = damaged(sunk, body_contact=np.zeros(table.n, dtype=bool))
    assert collisions(resting_label_only).violations == []  # still labelled sprawling
    standing = damaged(resting_label_only, configuration=np.full(table.n, "outward_standing"))
    found = collisions(standing).violations
    assert found and {v.leg for v in found} == {"body"}
    assert any("WHEEL penetrates" in v.message for v in found)
    touching = damaged(standing, base_position=table.base_position)
    assert collisions(touching).violations == []  # touching: the contact check's business
    assert {v.leg for v in contacts_check(touching)} == {"body"}


def contacts_check(table: Trajectory) -> list[Violation]:
    return contact.check(CheckContext(table, flat_terrain(), packaged_robot())).violations


def _on_stones(stone_size: float):
    stones = mission(
        "schema_version: 1\nterrain:\n  - {type: flat, length: 0.5}\n"
        f"  - {{type: stones, length: 1.5, height: 0.01, stone_size: {stone_size}, seed: 3}}\n"
        "  - {type: flat, length: 1.0}\n"
    )
    table = shift_table()
    on_floor = damaged(table, base_position=table.base_position + [1.25, 0.0, 0.01])
    return run_checks(on_floor, Terrain.from_mission(stones), packaged_robot())


def test_loose_stones_may_touch_the_shank_of_a_foot_on_the_case() -> None:
    # Feet planted on the case floor among 8 cm stones: the shanks meet stones nobody can know.
    report = _on_stones(0.08)
    assert report.ok, [v.message for v in report.violations]


def test_laid_stones_are_solid_for_the_thighs_and_the_case_floor_for_all() -> None:
    # The body sunk 0.3 m over the stones: thighs among the stones collide, foot on the case or
    # not; shanks collide with the case floor, but never count a loose stone.
    stones = mission(
        "schema_version: 1\nterrain:\n  - {type: flat, length: 0.5}\n"
        "  - {type: stones, length: 1.5, height: 0.01, stone_size: 0.08, seed: 3}\n"
        "  - {type: flat, length: 1.0}\n"
    )
    table = shift_table()
    sunk = damaged(table, base_position=table.base_position + [1.25, 0.0, -0.3])
    report = run_checks(sunk, Terrain.from_mission(stones), packaged_robot())
    hits = [v.message for v in report.violations if v.kind == "collision"]
    assert any("_THIGH" in m for m in hits)
    shanks = [m for m in hits if "_SHANK" in m]
    assert shanks and not any("stone of" in m for m in shanks)


def test_a_slope_is_measured_on_its_pitched_box() -> None:
    terrain = Terrain.from_mission(mission(slope_mission_text(20)))
    result = collisions(slope_table(angle_deg=20.0), terrain)
    assert result.violations == []
    assert 0 < result.summary["min_clearance"] < 0.1


def _sand(height: float, sink: float) -> Terrain:
    return Terrain.from_mission(
        mission(
            "schema_version: 1\nterrain:\n  - {type: flat, length: 0.2}\n"
            f"  - {{type: sand, length: 1.6, height: {height}, sink: {sink}}}\n"
            "  - {type: flat, length: 1.0}\n"
        )
    )


def test_sand_yields_to_a_shank_down_to_its_loaded_surface_not_further() -> None:
    # Feet on the loaded surface of sand that sinks 6 cm: the shanks' ends are 2.9 cm below
    # the rim, in sand that gives way to them as to the feet; 1 cm lower they are not.
    table = shift_table()
    on_loaded = damaged(table, base_position=table.base_position + [1.0, 0.0, 0.08 - 0.06])
    assert collisions(on_loaded, _sand(0.08, 0.06)).violations == []
    firm = collisions(on_loaded, _sand(0.08, 0.0)).violations  # the same place, no sink
    assert {v.leg for v in firm} == {"LF", "RF", "LH", "RH"}
    assert all(
        v.message.startswith(f"{v.leg}_SHANK penetrates terrain.1 (sand) by 28.") for v in firm
    )
    deeper = damaged(on_loaded, base_position=on_loaded.base_position - [0.0, 0.0, 0.04])
    found = collisions(deeper, _sand(0.08, 0.06)).violations
    assert {v.leg for v in found} == {"LF", "RF", "LH", "RH"}
    assert all(
        v.message.startswith(f"{v.leg}_SHANK penetrates terrain.1 (sand) by 8.") for v in found
    )


def test_pair_gaps_measure_every_pair_as_pair_bounds_and_pair_distances_do_one_by_one() -> None:
    """The planner's batched self-clearance (:func:`collision.pair_gaps`): for every kind of
    pair the robot has (a cylinder against the body's box, against a wheel, a hip against a
    shank), at joint sets that bring links near, into and far from each other, the numbers of
    :func:`collision.pair_bounds` from no bound with the exact distance below the cutoff."""
    from quadc.check.geometry import RobotGeometry

    robot = packaged_robot()
    geom = RobotGeometry(robot)
    rng = np.random.default_rng(5)
    n = 400
    joints = rng.uniform(-np.pi, np.pi, (n, 12))
    kin = robot.kinematics(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), joints)
    pairs = [tuple(int(g) for g in p) for p in geom.self_pairs]
    placed = dict(enumerate(geom.poses(kin)))
    for cutoff in (0.001, 0.05):
        batched = collision.pair_gaps(geom, pairs, placed, cutoff)
        for p, (i, j) in enumerate(pairs):
            alone = collision.pair_bounds(
                geom, i, j, placed[i], placed[j], np.full(n, -np.inf), cutoff
            )
            near = np.flatnonzero(alone < cutoff)
            alone[near] = collision.pair_distances(
                geom,
                np.full(near.size, i),
                np.full(near.size, j),
                placed[i].rows(near),
                placed[j].rows(near),
            )
            assert np.array_equal(batched[p], alone), (i, j, cutoff)
    kinds = {tuple(sorted((geom.shapes[i].kind, geom.shapes[j].kind))) for i, j in pairs}
    assert {("box", "cylinder"), ("cylinder", "cylinder")} <= kinds
    assert (batched < 0.0).any() and (batched > 0.05).any()  # into and far from each other
