"""The five configurations of Table II, their standard postures and the switch graph of Fig. 7.

The primitive is the knee direction of each leg (DESIGN §2): the four mammal configurations are
the four combinations of front and hind knee direction. Sprawling keeps outward_standing's
knees (front forward, hind backward) with the body lowered onto its wheels and the knees above
the body (Fig. 5), which is why Fig. 7 reaches it only through outward_standing.
"""

from __future__ import annotations

import enum
from collections import deque
from dataclasses import dataclass

import numpy as np

from quadc.ik import Knee, solve_legs
from quadc.robot import LEGS, Robot


class Configuration(enum.StrEnum):
    """Leg configurations of THU-QUAD II (Table II)."""

    OUTWARD = "outward_standing"
    INWARD = "inward_standing"
    FORWARD = "forward_standing"
    BACKWARD = "backward_standing"
    SPRAWLING = "sprawling"

    @property
    def is_mammal(self) -> bool:
        return self is not Configuration.SPRAWLING

    @property
    def knees(self) -> tuple[Knee, Knee, Knee, Knee]:
        """Knee directions in :data:`~quadc.robot.LEGS` order (LF, RF, LH, RH)."""
        front, hind = _KNEES[self]
        return (front, front, hind, hind)


CONFIGURATION_NAMES: tuple[str, ...] = tuple(c.value for c in Configuration)

_F, _B = Knee.FORWARD, Knee.BACKWARD
_KNEES: dict[Configuration, tuple[Knee, Knee]] = {
    Configuration.OUTWARD: (_F, _B),
    Configuration.INWARD: (_B, _F),
    Configuration.FORWARD: (_F, _F),
    Configuration.BACKWARD: (_B, _B),
    Configuration.SPRAWLING: (_F, _B),
}


def mammal_configuration(front: Knee, hind: Knee) -> Configuration:
    """The mammal configuration with these front and hind knee directions."""
    for config, knees in _KNEES.items():
        if config.is_mammal and knees == (front, hind):
            return config
    raise ValueError(f"no mammal configuration has knees {front}, {hind}")  # unreachable


# --- standard postures -------------------------------------------------------------------
#: Standard mammal stance: hip above foot centre, as a fraction of the leg's full span.
#: 0.75 × 0.6 m = 0.45 m leaves the knee bent 83° — room to rise by Rule 2 on stairs and to
#: lower the body, with the knee torque of a four-leg stance at about a third of 61 Nm.
STANCE_HEIGHT_FRACTION = 0.75
#: Sprawling: front feet this far ahead of the front hips, hind feet behind the hind hips, as
#: a fraction of the span: far enough for the feet to clear the body (Fig. 9) [-].
SPRAWL_REACH_FRACTION = 0.45


@dataclass(frozen=True)
class Posture:
    """A standard posture on level ground.

    Attributes:
        configuration: the configuration.
        base_height: height of the base frame above the ground [m].
        feet_in_base: foot centres in the base frame (4, 3), LEGS order [m].
        knees: knee directions (4,), +1 forward / -1 backward.
        body_contact: the body rests on its wheels.
        joints: the 12 joint angles, canonical order [rad].
    """

    configuration: Configuration
    base_height: float
    feet_in_base: np.ndarray
    knees: np.ndarray
    body_contact: bool
    joints: np.ndarray

    @property
    def base_in_world(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.base_height])


def stance_height(robot: Robot) -> float:
    """Standard mammal hip height above the foot centre [m]."""
    leg = robot.legs["LF"]
    return STANCE_HEIGHT_FRACTION * (leg.thigh + leg.shank)


def resting_height(robot: Robot) -> float:
    """Height of the base frame when the body rests on its wheels on level ground [m]."""
    return float(-robot.wheel_in_base[:, 2].max() + robot.wheel_radius)


def standard_posture(robot: Robot, configuration: Configuration | str) -> Posture:
    """The standard posture of a configuration on level ground at x = 0."""
    config = Configuration(configuration)
    knees = np.array([int(k) for k in config.knees])
    feet = np.zeros((4, 3))
    if config.is_mammal:
        height = stance_height(robot)
        for i, name in enumerate(LEGS):
            leg = robot.legs[name]
            feet[i] = leg.hip_in_base + np.array([0.0, leg.lateral, -height])
        base_height = height + robot.foot_radius
        body_contact = False
    else:
        base_height = resting_height(robot)
        for i, name in enumerate(LEGS):
            leg = robot.legs[name]
            reach = SPRAWL_REACH_FRACTION * (leg.thigh + leg.shank)
            feet[i] = leg.hip_in_base + np.array(
                [leg.end * reach, leg.lateral, robot.foot_radius - base_height]
            )
        body_contact = True
    joints = solve_legs(robot, feet, knees, context=f"standard {config.value} posture")[0]
    return Posture(config, base_height, feet, knees, body_contact, joints)


# --- the switch graph of Fig. 7 ------------------------------------------------------------
_MAMMALS = [c for c in Configuration if c.is_mammal]
SWITCH_GRAPH: dict[Configuration, tuple[Configuration, ...]] = {
    **{c: tuple(o for o in _MAMMALS if o is not c) for c in _MAMMALS},
    Configuration.SPRAWLING: (Configuration.OUTWARD,),
}
SWITCH_GRAPH[Configuration.OUTWARD] += (Configuration.SPRAWLING,)


def switch_path(start: Configuration | str, goal: Configuration | str) -> list[Configuration]:
    """Shortest chain of direct switches from ``start`` to ``goal`` (both included)."""
    first, last = Configuration(start), Configuration(goal)
    previous: dict[Configuration, Configuration | None] = {first: None}
    queue = deque([first])
    while queue:
        node = queue.popleft()
        if node is last:
            break
        for nxt in SWITCH_GRAPH[node]:
            if nxt not in previous:
                previous[nxt] = node
                queue.append(nxt)
    path = [last]
    while (prev := previous[path[-1]]) is not None:
        path.append(prev)
    return path[::-1]


__all__ = [
    "CONFIGURATION_NAMES",
    "SWITCH_GRAPH",
    "Configuration",
    "Posture",
    "mammal_configuration",
    "resting_height",
    "stance_height",
    "standard_posture",
    "switch_path",
]
