"""Real tables for the report's tests: the gap mission compiled once, and one damage to it.

The compile (~4 s) is cached for the whole test session, so ``test_plots.py`` and
``test_cli_report.py`` share it. Reports are made clean or damaged on purpose, so that the
figure tests do not depend on today's verdict of every check on the compiled table.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np

from quadc.check import CheckReport, run_checks
from quadc.compiler import Compiled, compile_mission
from quadc.robot import JOINT_NAMES
from quadc.trajectory import Trajectory

ROOT = Path(__file__).resolve().parent.parent
GAP_MISSION = ROOT / "missions" / "gap.yaml"

#: The damage: LF_KFE held past its upper limit over these samples (20.00–20.99 s at 100 Hz).
DAMAGED_JOINT = "LF_KFE"
DAMAGED_SAMPLES = slice(2000, 2100)
DAMAGED_ANGLE = 2.95  # [rad]; the URDF's upper limit is 2.880 rad (165°)


@functools.cache
def gap_compiled() -> Compiled:
    """The gap mission, compiled (and checked) once per session."""
    return compile_mission(GAP_MISSION)


def relabelled(trajectory: Trajectory, **arrays: np.ndarray) -> Trajectory:
    """The same table with some arrays replaced (``joints``, ``configuration`` ...)."""
    fields = {f.name: getattr(trajectory, f.name) for f in dataclasses.fields(trajectory)}
    fields.update(arrays)
    return Trajectory(**fields)


@functools.cache
def damaged_table() -> Trajectory:
    """The gap table with :data:`DAMAGED_JOINT` past its limit over :data:`DAMAGED_SAMPLES`."""
    good = gap_compiled().trajectory
    q = good.joints.copy()
    q[DAMAGED_SAMPLES, JOINT_NAMES.index(DAMAGED_JOINT)] = DAMAGED_ANGLE
    return relabelled(good, joints=q)


@functools.cache
def damaged_report() -> CheckReport:
    """The checker's report on :func:`damaged_table`."""
    compiled = gap_compiled()
    return run_checks(damaged_table(), compiled.terrain, compiled.robot, compiled.mission.limits)


@functools.cache
def clean_report() -> CheckReport:
    """The compiled table's report with every violation taken out: nothing to mark."""
    report = gap_compiled().report
    summary = {**report.summary, "violations_by_kind": {}}
    return dataclasses.replace(report, ok=True, violations=[], summary=summary)
