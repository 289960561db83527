"""Joint limits, speed and acceleration: one damaged joint per case, caught with its kind."""

from __future__ import annotations

import math

import numpy as np

from quadc.check import joints, run_checks
from quadc.check.context import CheckContext
from quadc.robot import JOINT_NAMES
from tests.check_tables import damaged, flat_terrain, kinds, shift_table
from tests.tables import packaged_robot


def joint_report(table):
    return joints.check(CheckContext(table, flat_terrain(), packaged_robot()))


def test_clean_table_passes_the_joint_checks() -> None:
    result = joint_report(shift_table())
    assert result.violations == []
    assert 0 < result.summary["max_speed_fraction"] < 1
    assert result.series["speed_fraction"].shape == (shift_table().n,)


def test_a_joint_past_its_limit_is_a_joint_limit_violation_and_nothing_else() -> None:
    table = shift_table()
    q = table.joints.copy()
    q[:, 0] += 2 * math.pi  # the same pose, but LF_HAA beyond its +180° stop
    report = run_checks(damaged(table, joints=q), flat_terrain(), packaged_robot())
    assert kinds(report) == {"joint_limit"}
    (v,) = report.violations
    assert v.joint == "LF_HAA"
    assert v.limit == packaged_robot().upper[0]
    assert v.value == q[:, 0].max()  # the worst sample
    assert (v.time, v.time_end, v.samples) == (0.0, table.duration, table.n)
    assert "outside its range" in v.message


def test_haa_is_not_wrapped_a_jump_over_180_deg_is_a_358_deg_move() -> None:
    table = shift_table()
    q = table.joints.copy()
    k = table.n // 2
    q[:k, 0] = math.radians(179.0)
    q[k:, 0] = math.radians(-179.0)
    result = joint_report(damaged(table, joints=q))
    speed = [v for v in result.violations if v.kind == "joint_speed"]
    assert [v.joint for v in speed] == ["LF_HAA"]
    assert math.isclose(speed[0].value, math.radians(358.0) * table.rate_hz)
    assert "358°" in speed[0].message
    assert "joint_limit" not in {v.kind for v in result.violations}


def test_a_fast_wiggle_is_a_speed_violation() -> None:
    table = shift_table()
    q = table.joints.copy()
    q[100:110, 2] += 0.03 * np.array([1, -1] * 5)  # ±0.03 rad per 10 ms: 6 rad/s
    result = joint_report(damaged(table, joints=q))
    speed = [v for v in result.violations if v.kind == "joint_speed"]
    assert [v.joint for v in speed] == ["LF_KFE"]
    assert speed[0].value > speed[0].limit == packaged_robot().velocity_limit[2]
    assert math.isclose(speed[0].time, table.time[99]) and speed[0].time_end == table.time[110]


def test_a_tremble_within_speed_but_not_acceleration_is_an_accel_violation_only() -> None:
    table = shift_table()
    q = table.joints.copy()
    q[100:140, 2] += 0.0005 * np.array([1, -1] * 20)  # 0.1 rad/s, but 20 rad/s²
    report = run_checks(damaged(table, joints=q), flat_terrain(), packaged_robot())
    assert kinds(report) == {"joint_accel"}
    (v,) = report.violations
    assert v.joint == "LF_KFE" and v.limit == 10.0 and v.value > 10.0
    assert report.summary["max_speed_fraction"] < 1.0


def test_a_table_that_starts_in_motion_breaks_the_acceleration_limit_at_its_first_row() -> None:
    table = shift_table().slice(100)  # starts in the middle of the shift, at speed
    result = joint_report(table)
    first = [v for v in result.violations if v.kind == "joint_accel" and v.time == 0.0]
    assert first and "starts and ends at rest" in first[0].message


def test_speed_exactly_at_the_limit_passes() -> None:
    table = shift_table()
    v_max = packaged_robot().velocity_limit[1]
    q = table.joints.copy()
    q[:, 1] = q[0, 1] + v_max * table.time  # LF_HFE at exactly 15 rpm throughout
    result = joint_report(damaged(table, joints=q))
    assert "joint_speed" not in {v.kind for v in result.violations}
    assert math.isclose(result.summary["max_speed_fraction"], 1.0)


def test_every_joint_is_named_in_canonical_order() -> None:
    table = shift_table()
    q = table.joints + 2 * math.pi
    result = joint_report(damaged(table, joints=q))
    assert [v.joint for v in result.violations if v.kind == "joint_limit"] == list(JOINT_NAMES)
