"""The knee flip's sweep (quadc.gaits.transitions.flip_pieces) against the terrain."""

from __future__ import annotations

import math

from quadc.compiler import initial_stance
from quadc.gaits.builder import FREE_FOOT_CLEARANCE, REPLAY_CREEP, GaitBuilder
from quadc.gaits.motion import JointMove
from quadc.gaits.transitions import FLIP_ANGLES_DEG, FLIP_LIFTS, _flip_candidate, flip_pieces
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
