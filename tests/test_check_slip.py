"""Slip: loaded feet and a resting body stay where their stance began."""

from __future__ import annotations

import numpy as np

from quadc.check import run_checks, slip
from quadc.check.context import CheckContext
from tests.check_tables import damaged, flat_terrain, kinds, shift_table, sprawl_table
from tests.tables import packaged_robot


def test_clean_tables_do_not_slip() -> None:
    for table in (shift_table(), sprawl_table()):
        result = slip.check(CheckContext(table, flat_terrain(), packaged_robot()))
        assert result.violations == []
        # Rolling is integrated sample by sample (first order per step): well under a micron.
        assert result.summary["max_slip"] < 1e-5


def test_dragging_the_body_with_the_joints_unchanged_is_slip_of_every_foot() -> None:
    table = shift_table()
    base = table.base_position + np.linspace(0.0, 0.05, table.n)[:, None] * [1.0, 0.0, 0.0]
    report = run_checks(damaged(table, base_position=base), flat_terrain(), packaged_robot())
    assert kinds(report) == {"slip"}
    assert {v.leg for v in report.violations} == {"LF", "RF", "LH", "RH"}
    for v in report.violations:
        assert np.isclose(v.value, 0.05, atol=1e-5) and v.limit == 1e-3
        assert v.time_end == table.duration and "since its stance began at t = 0.000 s" in v.message


def test_a_slow_drag_adds_up() -> None:
    table = shift_table()
    creep = 0.4 * 1e-3 * np.arange(table.n)  # well under the tolerance per sample
    base = table.base_position + creep[:, None] * [0.0, 1.0, 0.0]
    result = slip.check(
        CheckContext(damaged(table, base_position=base), flat_terrain(), packaged_robot())
    )
    first = min(v.time for v in result.violations)
    assert np.isclose(first, table.time[3])  # 1.2 mm from the start at the fourth sample


def test_a_new_stance_starts_from_where_the_foot_lands() -> None:
    points = np.array([[0.0, 0, 0], [0.0, 0, 0], [0.5, 0, 0], [0.5, 0, 0], [0.5005, 0, 0]])
    loaded = np.array([True, True, False, True, True])
    moved, anchor = slip.stance_drift(points, loaded)
    assert np.allclose(moved, [0.0, 0.0, 0.0, 0.0, 0.0005])
    assert anchor[3:].tolist() == [3, 3]


def test_a_resting_body_that_moves_slides_on_its_wheels() -> None:
    table = sprawl_table()
    base = table.base_position + np.linspace(0.0, 0.02, table.n)[:, None] * [1.0, 0.0, 0.0]
    result = slip.check(
        CheckContext(damaged(table, base_position=base), flat_terrain(), packaged_robot())
    )
    body = [v for v in result.violations if v.leg == "body"]
    assert len(body) == 1 and np.isclose(body[0].value, 0.02)
    assert "resting on its wheels" in body[0].message
