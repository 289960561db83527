"""Good tables for the checker's tests, their terrains, and damage to one thing at a time.

Every table here passes the whole check (``tests/test_check_report.py`` holds them to it);
each test then breaks exactly one thing — a joint, the body's height, a flag, the robot's
effort limit, the mission's margin or friction — and asserts that the checker names it.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import numpy as np

from quadc.check import CheckReport
from quadc.configurations import standard_posture
from quadc.mission import Mission, parse_mission
from quadc.robot import Robot, pitch_quat
from quadc.terrain import Terrain
from quadc.trajectory import TableMeta, Trajectory
from tests.tables import body_shift_table, packaged_robot

FLAT_MISSION = """\
schema_version: 1
name: body_shift
terrain:
  - {type: flat, length: 2.0}
"""


def mission(text: str) -> Mission:
    """A mission from its YAML text (its file name is only used in messages)."""
    return parse_mission(text, Path(__file__).parent / "mission.yaml")


@functools.cache
def flat_terrain() -> Terrain:
    """Flat ground from x = 0 to 2 m (and the ground around it)."""
    return Terrain.from_mission(mission(FLAT_MISSION))


def slope_mission_text(angle_deg: float, limits: str = "") -> str:
    """1 m flat, a 2 m slope of ``angle_deg``, 1 m flat; ``limits`` a YAML mapping or ''."""
    extra = f"limits: {limits}\n" if limits else ""
    return (
        f"schema_version: 1\nname: slope\n{extra}terrain:\n  - {{type: flat, length: 1.0}}\n"
        f"  - {{type: slope, length: 2.0, angle_deg: {angle_deg}}}\n"
        "  - {type: flat, length: 1.0}\n"
    )


@functools.cache
def shift_table() -> Trajectory:
    """The body-shift table: backward_standing, the body moved with the feet planted."""
    return body_shift_table()


def meta(robot: Robot, name: str = "test") -> TableMeta:
    return TableMeta(mission=name, robot=robot.name, urdf_sha256=robot.urdf_sha256, rate_hz=100)


def hold_table(
    robot: Robot,
    base: np.ndarray,
    quat: np.ndarray,
    joints: np.ndarray,
    *,
    samples: int = 31,
    **labels: Any,
) -> Trajectory:
    """One pose held still for ``samples`` samples at 100 Hz."""
    return Trajectory.from_samples(
        meta(robot),
        base_position=np.tile(base, (samples, 1)),
        base_quat=np.tile(quat, (samples, 1)),
        joints=np.tile(joints, (samples, 1)),
        **labels,
    )


def slope_table(robot: Robot | None = None, angle_deg: float = 20.0) -> Trajectory:
    """backward_standing on the slope of :func:`slope_mission_text`, the body parallel to it.

    The standard posture in the body frame (Rule 1, paper §IV-B: the pitch follows the slope),
    the body centre 1 m up the slope, all four feet on it.
    """
    robot = robot or packaged_robot()
    posture = standard_posture(robot, "backward_standing")
    a = math.radians(angle_deg)
    x = 2.0
    surface = np.array([x, 0.0, (x - 1.0) * math.tan(a)])
    normal = np.array([-math.sin(a), 0.0, math.cos(a)])
    base = surface + normal * posture.base_height
    quat = pitch_quat(np.array([-a]))[0]  # nose up: a negative pitch
    return hold_table(
        robot,
        base,
        quat,
        posture.joints,
        contacts=True,
        configuration="backward_standing",
        gait="stand",
    )


def sprawl_table(robot: Robot | None = None) -> Trajectory:
    """The standard sprawling posture held, the body on its wheels and the feet down."""
    robot = robot or packaged_robot()
    posture = standard_posture(robot, "sprawling")
    return hold_table(
        robot,
        posture.base_in_world,
        np.array([0.0, 0.0, 0.0, 1.0]),
        posture.joints,
        contacts=True,
        body_contact=True,
        configuration="sprawling",
        gait="crawling",
    )


def damaged(table: Trajectory, **arrays: Any) -> Trajectory:
    """The table with some of its arrays replaced (time and metadata kept)."""
    fields = {
        name: getattr(table, name)
        for name in (
            "base_position",
            "base_quat",
            "joints",
            "contacts",
            "body_contact",
            "configuration",
            "gait",
        )
    }
    fields.update(arrays)
    return Trajectory(time=table.time, meta=table.meta, **fields)


def kinds(report: CheckReport) -> set[str]:
    """The kinds of violation a report holds."""
    return {v.kind for v in report.violations}


__all__ = [
    "FLAT_MISSION",
    "damaged",
    "flat_terrain",
    "hold_table",
    "kinds",
    "meta",
    "mission",
    "shift_table",
    "slope_mission_text",
    "slope_table",
    "sprawl_table",
]
