"""The whole check: good tables pass, the report's JSON is DESIGN §5's, violations are grouped."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from quadc.check import CHECKS, run_checks
from quadc.check.violation import KINDS, Violation, grouped, runs
from quadc.terrain import Terrain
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


@pytest.mark.parametrize(
    ("make", "terrain"),
    [
        (shift_table, flat_terrain),
        (sprawl_table, flat_terrain),
        (slope_table, lambda: Terrain.from_mission(mission(slope_mission_text(20)))),
    ],
    ids=["body_shift", "sprawling", "slope"],
)
def test_good_tables_pass_every_check(make, terrain) -> None:
    report = run_checks(make(), terrain(), packaged_robot())
    assert report.ok, [v.message for v in report.violations]
    assert report.samples == make().n
    for key in (
        "min_stability_margin",
        "max_torque_fraction",
        "max_speed_fraction",
        "min_clearance",
    ):
        assert math.isfinite(report.summary[key])
    for name, curve in report.series.items():
        assert curve.shape == (report.samples,), name


def test_json_document_is_designs() -> None:
    table = shift_table()
    q = table.joints.copy()
    q[:, 0] += 2 * math.pi
    doc = run_checks(damaged(table, joints=q), flat_terrain(), packaged_robot()).to_json()
    text = json.dumps(doc, allow_nan=False)  # finite numbers only
    assert set(json.loads(text)) == {"ok", "samples", "violations", "summary"}
    assert doc["ok"] is False and doc["samples"] == table.n
    (v,) = doc["violations"]
    assert {"kind", "time", "joint", "value", "limit", "message"} <= set(v)
    assert "leg" not in v and v["kind"] in KINDS
    for key in (
        "min_stability_margin",
        "max_torque_fraction",
        "max_speed_fraction",
        "min_clearance",
    ):
        assert isinstance(doc["summary"][key], float)


def test_violations_are_sorted_by_time() -> None:
    table = shift_table()
    flags = table.contacts.copy()
    flags[150:, 0] = False
    q = table.joints.copy()
    q[20:30, 11] += 0.0005 * np.array([1, -1] * 5)
    report = run_checks(damaged(table, contacts=flags, joints=q), flat_terrain(), packaged_robot())
    times = [v.time for v in report.violations]
    assert times == sorted(times) and len(set(v.kind for v in report.violations)) > 1


def test_consecutive_samples_make_one_violation_with_the_worst_value() -> None:
    time = np.arange(8) / 10
    value = np.array([0.0, 2.0, 5.0, 3.0, 0.0, 4.0, 0.0, 0.0])
    found = grouped("slip", time, value > 1.0, value, 1.0, lambda k: f"at {k}", leg="LF")
    assert found == [
        Violation("slip", 0.1, 0.3, "LF", None, 5.0, 1.0, "at 2", 3),
        Violation("slip", 0.5, 0.5, "LF", None, 4.0, 1.0, "at 5", 1),
    ]
    starts, stops = runs(np.array([True, True, False, True]))
    assert starts.tolist() == [0, 3] and stops.tolist() == [2, 4]


def test_every_kind_has_a_check() -> None:
    from quadc.check import collision, contact, joints, slip, stability, torque

    modules = (joints, stability, torque, collision, slip, contact)
    assert sorted(k for m in modules for k in m.KINDS) == sorted(KINDS)
    assert list(CHECKS) == ["joints", "stability", "torque", "collision", "slip", "contact"]


def test_forked_on_a_long_table_some_checks_run_in_another_process_and_report_alike(
    monkeypatch,
):
    import os

    import quadc.check as check
    from quadc.check import CheckContext, report
    from quadc.check.violation import CheckResult
    from tests.missions import compiled

    result = compiled("gap")
    assert result.trajectory.n >= check.ALONGSIDE_SAMPLES

    def context() -> CheckContext:
        return CheckContext(result.trajectory, result.terrain, result.robot, result.mission.limits)

    forked = report(context(), fork=True)
    in_turn = report(context())
    assert forked.ok == in_turn.ok and forked.violations == in_turn.violations
    assert list(forked.series) == list(in_turn.series)  # the checks' order kept
    assert list(forked.summary) == list(in_turn.summary)
    for name, curve in forked.series.items():
        # The statics QP warm-starts from the last solve in this process: ~1e-11 apart.
        assert np.allclose(curve, in_turn.series[name], rtol=0.0, atol=1e-9), name
    # Which checks ran where.
    monkeypatch.setattr(check, "ALONGSIDE_SAMPLES", 0)
    pid = {name: (lambda _ctx: CheckResult(summary={"pid": os.getpid()})) for name in CHECKS}
    ran = {}
    for name in CHECKS:
        ran[name] = report(context(), {name: pid[name]}, fork=True).summary["pid"]
    for name in CHECKS:
        assert (ran[name] != os.getpid()) == (name in check.ALONGSIDE), name


def test_the_costliest_quantities_of_parts_of_a_table_join_into_the_wholes():
    # quadc compile computes them piece by piece (compiler.TimeLaw): each sample's rows are
    # its own, so the parts' quantities joined are the whole table's.
    import dataclasses
    import itertools

    from quadc.check import PER_SAMPLE, CheckContext, per_sample, report
    from quadc.check.context import join_rows, take_rows
    from tests.missions import compiled

    result = compiled("gap")
    traj = result.trajectory
    ctx = CheckContext(traj, result.terrain, result.robot, result.mission.limits)
    whole = per_sample(ctx)
    assert set(whole) == set(PER_SAMPLE)
    cuts = [0, 700, 702, 2900, traj.n]
    parts = [
        per_sample(
            CheckContext(traj.slice(a, b), result.terrain, result.robot, result.mission.limits)
        )
        for a, b in itertools.pairwise(cuts)
    ]
    for name, value in whole.items():
        joined = join_rows([p[name] for p in parts])
        again = join_rows([take_rows(value, slice(a, b)) for a, b in itertools.pairwise(cuts)])
        fields = [f.name for f in dataclasses.fields(value)]
        for f in fields:
            x, y, z = (getattr(v, f) if f else v for v in (joined, value, again))
            assert x.shape == y.shape and z.tobytes() == y.tobytes(), (name, f)
            if f in ("forces", "torques"):
                continue  # the least-torque forces are not unique (four feet share a load)
            if x.dtype == object:
                assert x.tolist() == y.tolist(), (name, f)
            else:
                assert np.allclose(x, y, rtol=0.0, atol=1e-8, equal_nan=True), (name, f)
    # Given to the check, they are what it uses.
    given = run_checks(traj, result.terrain, result.robot, result.mission.limits, given=whole)
    assert given.to_json() == report(ctx).to_json()


def test_the_checks_before_the_quantities_need_none_and_the_report_is_the_same():
    # quadc compile runs WITHOUT_PER_SAMPLE's checks while the time law's process works out
    # the last of PER_SAMPLE's quantities, and the others once they are given.
    from quadc.check import WITHOUT_PER_SAMPLE, CheckContext, CheckResult, per_sample, report

    def refuse(name, compute):
        raise AssertionError(f"{name} asked for before it was given")

    table = shift_table()
    q = table.joints.copy()
    q[5:9, 0] += 2 * math.pi  # joint limit, speed and acceleration violations
    for traj in (table, damaged(table, joints=q)):
        args = (traj, flat_terrain(), packaged_robot())
        early = CheckContext(*args)
        early.shared = refuse
        done = {name: CHECKS[name](early) for name in WITHOUT_PER_SAMPLE}
        for name in set(CHECKS) - set(WITHOUT_PER_SAMPLE):
            with pytest.raises(AssertionError, match="asked for before it was given"):
                CHECKS[name](early)
        del early.shared
        quantities = per_sample(CheckContext(*args))
        early.give(quantities)
        assert report(early, done=done).to_json() == run_checks(*args, given=quantities).to_json()
    # What is done is not done again.
    marker = CheckResult(summary={"marker": 1.0})
    assert report(CheckContext(*args), done={"joints": marker}).summary["marker"] == 1.0
