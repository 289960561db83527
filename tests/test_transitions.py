"""The knee flip's sweep (quadc.gaits.transitions.flip_pieces) against the terrain."""

from __future__ import annotations

import math

import numpy as np

from quadc.compiler import initial_stance
from quadc.gaits.builder import FREE_FOOT_CLEARANCE, REPLAY_CREEP, GaitBuilder
from quadc.gaits.motion import JointMove
from quadc.gaits.transitions import (
    FLIP_ANGLES_DEG,
    FLIP_LIFTS,
    _flip_candidate,
    _wheel_support,
    flip_pieces,
    resting_poses,
    wheel_x,
)
from quadc.mission import parse_mission
from quadc.terrain import Terrain
from tests.tables import packaged_robot

#: forward_standing, LF's foot 0.3 m before a 0.172 m doorsill's face (x = 0.6).
SILL_AHEAD = """schema_version: 1
start: {x: 0.0, configuration: forward_standing}
terrain:
  - {type: flat, length: 0.6}
  - {type: doorsill, height: 0.172, depth: 0.228}
  - {type: flat, length: 1.0}
"""


def _sweep_gap(b: GaitBuilder, pieces, shift: float) -> float:
    """Least gap of LF's foot to the terrain while it sweeps (off the ground) [m]."""
    return min(b.foot_clearance(p, [0], shift) for p in pieces if isinstance(p, JointMove))


def test_a_knee_flip_sweeps_clear_of_a_face_with_the_robot_off_its_plan():
    mission = parse_mission(SILL_AHEAD, "sill.yaml")
    terrain = Terrain.from_mission(mission)
    robot = packaged_robot()
    b = GaitBuilder(robot, terrain, initial_stance(robot, terrain, mission), 0.03)
    stance = b.stance
    # The lowest, flattest sweep that clears the sill as planned passes 18.9 mm from its
    # corner: with the robot 3.5 cm ahead of its plan the foot would meet the face.
    height = float(stance.base[2] - stance.feet[0, 2])
    angle = -robot.legs["LF"].end * math.radians(FLIP_ANGLES_DEG[0])
    low = _flip_candidate(b, stance, 0, angle, FLIP_LIFTS[0] * height, "here")
    assert low is not None
    assert _sweep_gap(b, low, 0.0) >= FREE_FOOT_CLEARANCE
    assert _sweep_gap(b, low, REPLAY_CREEP) < 0.0
    # The flip takes a sweep that keeps its 4 mm either way.
    pieces = flip_pieces(b, stance, 0, "here")
    assert int(pieces[-1].end.knees[0]) == -int(stance.knees[0])
    for shift in (-REPLAY_CREEP, 0.0, REPLAY_CREEP):
        assert _sweep_gap(b, pieces, shift) >= FREE_FOOT_CLEARANCE


#: An 8 cm stones case (stones up to 3.9 cm) between flats.
STONES_CASE = """schema_version: 1
terrain:
  - {type: flat, length: 1.2}
  - {type: stones, length: 0.997, height: 0.078, stone_size: 0.039, seed: 826}
  - {type: flat, length: 1.5}
"""


def test_a_rest_over_a_case_end_is_still_or_refused():
    """Where the body pitches over a case's end its wheels move along x, onto the wall's corner
    and off it: every rest returned is a fixed point (the pitch its wheels' supports give),
    else NaN. 52 of these 1501 rests were not (a wheel up to 2.9 cm off its support)."""
    robot = packaged_robot()
    mission = parse_mission(STONES_CASE, "stones_case.yaml")
    terrain = Terrain.from_mission(mission)
    b = GaitBuilder(robot, terrain, initial_stance(robot, terrain, mission), 0.03)
    wheels = robot.wheel_in_base
    front = next(k for k in range(4) if wheels[k, 0] > 0)
    hind = next(k for k in range(4) if wheels[k, 0] < 0)
    span = wheels[front, 0] - wheels[hind, 0]
    x = np.linspace(1.0, 2.5, 1501)
    _z, pitch = resting_poses(b, x)
    still = np.isfinite(pitch)
    assert still.mean() > 0.9
    hf = _wheel_support(b, wheel_x(b, front, x[still], pitch[still]))
    hh = _wheel_support(b, wheel_x(b, hind, x[still], pitch[still]))
    assert np.abs(np.sin(pitch[still]) - (hh - hf) / span).max() < 1e-5
