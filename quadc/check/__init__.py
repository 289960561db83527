"""The feasibility checker: one check per module, each returning structured violations.

``quadc check`` is the gate every table passes before it reaches the robot, including tables
edited by hand or made elsewhere, so it works from the Trajectory, the Terrain and the Robot
alone (DESIGN §1), never from the planner's intentions. :func:`run_checks` builds one
:class:`~quadc.check.context.CheckContext` and runs every check on it:

=================  ==========================================================================
module             kinds
=================  ==========================================================================
``joints``         ``joint_limit``, ``joint_speed``, ``joint_accel``
``stability``      ``stability``
``torque``         ``torque``, ``friction`` (the statics QP of :mod:`quadc.check.statics`)
``collision``      ``collision``
``slip``           ``slip``
``contact``        ``contact``
=================  ==========================================================================

Thresholds come from the URDF and :class:`quadc.limits.Thresholds` (the mission's
``limits``). The report's :meth:`CheckReport.to_json` is the document ``quadc check --json``
prints (DESIGN §5).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadc.check import collision, contact, context, joints, slip, stability, torque
from quadc.check.context import CheckContext
from quadc.check.violation import KINDS, CheckResult, Violation
from quadc.io.background import Background
from quadc.limits import DEFAULT_THRESHOLDS, Thresholds
from quadc.robot import Robot
from quadc.terrain import Terrain
from quadc.trajectory import Trajectory

#: The checks in the order they run: name → function of a context.
CHECKS: Mapping[str, Callable[[CheckContext], CheckResult]] = {
    "joints": joints.check,
    "stability": stability.check,
    "torque": torque.check,
    "collision": collision.check,
    "slip": slip.check,
    "contact": contact.check,
}

#: The per-sample quantities the checks share (:meth:`CheckContext.shared`) that cost the
#: most, by name: the statics QP and the collision distances. Each sample's rows are its own,
#: so ``quadc compile`` computes them piece by piece while the planner goes on, and gives
#: them to its check (:func:`per_sample`, :func:`run_checks` ``given``).
PER_SAMPLE: Mapping[str, Callable[[CheckContext], Any]] = {
    "statics": context.statics,
    "terrain_distances": collision.terrain_distances,
    "self_distances": collision.self_distances,
}


#: The checks that use none of :data:`PER_SAMPLE`'s quantities: ``quadc compile`` runs them
#: while the time law's process works out the last of those (:func:`report` ``done``).
WITHOUT_PER_SAMPLE = ("joints", "stability", "slip", "contact")


def per_sample(ctx: CheckContext) -> dict[str, Any]:
    """:data:`PER_SAMPLE`'s quantities of a context."""
    return {name: ctx.shared(name, compute) for name, compute in PER_SAMPLE.items()}


#: Checks that :func:`run_checks` with ``fork`` runs in a forked process while this one runs
#: the others, on a table of at least :data:`ALONGSIDE_SAMPLES` samples: the collision
#: distances and the light checks, about as much work as the torque check's statics QP
#: (course: about 0.6 s each). The report is the same either way.
ALONGSIDE = ("stability", "collision", "slip", "contact")
ALONGSIDE_SAMPLES = 5000


def _json_value(value: Any) -> Any:
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, dict):
        return {k: _json_value(v) for k, v in value.items()}
    return value


@dataclass(frozen=True)
class CheckReport:
    """The verdict on one table.

    Attributes:
        ok: no violation.
        samples: number of samples checked.
        violations: every violation, in time order (then by kind).
        summary: figures of the whole table: ``min_stability_margin`` [m],
            ``max_torque_fraction`` [-], ``max_speed_fraction`` [-], ``min_clearance`` [m]
            (the smallest leg–terrain distance, feet excluded), and the others the checks
            add (see each check); plus ``violations_by_kind``.
        series: per-sample curves (N,) for the report's figures, by name; ``time`` included.
    """

    ok: bool
    samples: int
    violations: list[Violation]
    summary: dict[str, Any]
    series: dict[str, np.ndarray]

    def to_json(self) -> dict[str, Any]:
        """``{"ok", "samples", "violations", "summary"}`` as DESIGN §5 prints it.

        Non-finite figures (a stance without any support has a margin of −inf) are null.
        """
        return {
            "ok": self.ok,
            "samples": self.samples,
            "violations": [v.to_json() for v in self.violations],
            "summary": _json_value(self.summary),
        }


def report(
    ctx: CheckContext,
    checks: Mapping[str, Callable[[CheckContext], CheckResult]] = CHECKS,
    *,
    fork: bool = False,
    done: Mapping[str, CheckResult] | None = None,
) -> CheckReport:
    """Run checks on a context and gather their results into one report; with ``fork``, on a
    long table, the checks of :data:`ALONGSIDE` run in a forked process meanwhile. ``done``:
    the results of some of the checks, already run on this context, by name."""
    results: dict[str, CheckResult] = dict(done or {})
    alongside = ALONGSIDE if fork and ctx.n >= ALONGSIDE_SAMPLES else ()
    background = Background(
        {
            name: functools.partial(f, ctx)
            for name, f in checks.items()
            if name in alongside and name not in results
        }
    )
    try:
        for name, function in checks.items():
            if name not in alongside and name not in results:
                results[name] = function(ctx)
        results.update(background.result())
    finally:
        background.cancel()
    violations: list[Violation] = []
    summary: dict[str, Any] = {}
    series: dict[str, np.ndarray] = {"time": ctx.time}
    for name in checks:
        result = results[name]
        violations += result.violations
        summary.update(result.summary)
        series.update(result.series)
    order = {kind: i for i, kind in enumerate(KINDS)}
    violations.sort(key=lambda v: (v.time, order.get(v.kind, len(order))))
    counts = {kind: 0 for kind in KINDS}
    for v in violations:
        counts[v.kind] = counts.get(v.kind, 0) + 1
    summary["violations_by_kind"] = {k: n for k, n in counts.items() if n}
    summary["duration"] = float(ctx.time[-1])
    return CheckReport(
        ok=not violations, samples=ctx.n, violations=violations, summary=summary, series=series
    )


def run_checks(
    trajectory: Trajectory,
    terrain: Terrain,
    robot: Robot,
    thresholds: Thresholds = DEFAULT_THRESHOLDS,
    *,
    fork: bool = False,
    given: Mapping[str, Any] | None = None,
) -> CheckReport:
    """Check a table on a terrain with a robot.

    Args:
        trajectory: the table.
        terrain: the terrain it runs on (the mission's).
        robot: the robot it drives (its URDF limits are the joint limits).
        thresholds: check thresholds, the mission's ``limits``.
        fork: run some checks in a forked process meanwhile (:data:`ALONGSIDE`; ``quadc
            check`` does, on two cores): the same report, sooner. Not for a program whose
            other threads a fork would leave behind.
        given: :data:`PER_SAMPLE` quantities already computed for this table, by name.

    Returns:
        The report; ``report.ok`` is the verdict.
    """
    return report(CheckContext(trajectory, terrain, robot, thresholds, given), fork=fork)


__all__ = [
    "ALONGSIDE",
    "ALONGSIDE_SAMPLES",
    "CHECKS",
    "PER_SAMPLE",
    "WITHOUT_PER_SAMPLE",
    "CheckContext",
    "CheckReport",
    "CheckResult",
    "Violation",
    "per_sample",
    "report",
    "run_checks",
]
