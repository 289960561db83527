"""Table II configurations, standard postures and their torque and stability claims, Fig. 7."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from quadc.check.statics import solve_statics
from quadc.configurations import (
    CONFIGURATION_NAMES,
    SWITCH_GRAPH,
    Configuration,
    standard_posture,
    switch_path,
)
from quadc.gaits.balance import base_for_com, com_of_stance, inset_point
from quadc.geometry import support_margin
from quadc.ik import Knee
from quadc.robot import LEGS, Robot

ROBOT = Robot()
MAMMALS = [c for c in Configuration if c.is_mammal]
F, B = Knee.FORWARD, Knee.BACKWARD
UP = np.array([0.0, 0.0, 0.0, 1.0])


def test_table_two_knee_directions():
    assert Configuration.OUTWARD.knees == (F, F, B, B)  # front forward, hind backward
    assert Configuration.INWARD.knees == (B, B, F, F)
    assert Configuration.FORWARD.knees == (F, F, F, F)
    assert Configuration.BACKWARD.knees == (B, B, B, B)
    assert Configuration.SPRAWLING.knees == Configuration.OUTWARD.knees
    assert len({c.knees for c in MAMMALS}) == 4  # the four combinations
    assert set(CONFIGURATION_NAMES) == {c.value for c in Configuration}


def test_standard_postures_have_their_knees_and_feet():
    for config in Configuration:
        posture = standard_posture(ROBOT, config)
        assert np.array_equal(np.sign(posture.joints[2::3]), [int(k) for k in config.knees])
        kin = ROBOT.kinematics(posture.base_in_world[None], UP[None], posture.joints[None])
        feet = kin.feet()[0]
        assert np.allclose(feet[:, 2], ROBOT.foot_radius, atol=1e-12)  # standing on z = 0
    sprawl = standard_posture(ROBOT, "sprawling")
    kin = ROBOT.kinematics(sprawl.base_in_world[None], UP[None], sprawl.joints[None])
    assert np.allclose(ROBOT.wheel_contacts(kin)[0, :, 2], 0.0, atol=1e-12)  # on its wheels
    body_top = sprawl.base_height + ROBOT.body_size[2] / 2
    assert np.all(kin.knees()[0, :, 2] > body_top)  # "knees above body" (Table II)
    feet_x = kin.feet()[0, :, 0]
    assert np.all(np.abs(feet_x) > ROBOT.body_size[0] / 2 + ROBOT.foot_radius)  # clear of it


def _statics(posture_base, joints, loaded_feet):
    kin = ROBOT.kinematics(posture_base[None], UP[None], joints[None])
    loaded = np.zeros((1, 8), dtype=bool)
    loaded[0, :4] = loaded_feet
    normals = np.tile([0.0, 0.0, 1.0], (1, 8, 1))
    return kin, solve_statics(ROBOT, kin, loaded, normals, friction=0.6)


@pytest.mark.parametrize("config", MAMMALS, ids=lambda c: c.value)
def test_standard_mammal_posture_holds_on_four_legs(config):
    posture = standard_posture(ROBOT, config)
    kin, res = _statics(posture.base_in_world, posture.joints, [True] * 4)
    assert res.balanced[0]
    assert np.abs(res.torques[0]).max() <= 61.0
    margin = support_margin(res.contact_points[0, :4, :2], ROBOT.com(kin)[0, :2])
    assert margin >= 0.03


@pytest.mark.parametrize(
    ("config", "lifted"),
    list(itertools.product(MAMMALS, range(4))),
    ids=lambda v: v.value if isinstance(v, Configuration) else LEGS[v],
)
def test_standard_mammal_posture_holds_on_any_three_legs(config, lifted):
    """The CoM moved inside the three-leg triangle by 0.03 m (the walking gait's body shift)."""
    posture = standard_posture(ROBOT, config)
    feet = posture.feet_in_base + posture.base_in_world
    support = [k for k in range(4) if k != lifted]
    com, _ = com_of_stance(ROBOT, posture.base_in_world, UP, feet, posture.knees)
    target = inset_point(feet[support, :2], com[:2], 0.03)
    base = base_for_com(ROBOT, posture.base_in_world, UP, feet, posture.knees, target)
    com, joints = com_of_stance(ROBOT, base, UP, feet, posture.knees)
    assert np.allclose(com[:2], target, atol=1e-9)
    loaded = [k != lifted for k in range(4)]
    kin, res = _statics(base, joints, loaded)
    assert res.balanced[0], res.failure[0]
    margin = support_margin(res.contact_points[0, support, :2], ROBOT.com(kin)[0, :2])
    assert margin == pytest.approx(0.03, abs=1e-9)
    assert np.abs(res.torques[0]).max() <= 61.0


def test_fig7_switch_graph():
    for a in MAMMALS:
        for b in MAMMALS:
            if a is not b:
                assert b in SWITCH_GRAPH[a]  # mammal <-> mammal directly
    assert SWITCH_GRAPH[Configuration.SPRAWLING] == (Configuration.OUTWARD,)
    neighbours = [c for c in Configuration if Configuration.SPRAWLING in SWITCH_GRAPH[c]]
    assert neighbours == [Configuration.OUTWARD]


def test_switch_paths():
    assert switch_path("backward_standing", "forward_standing") == [
        Configuration.BACKWARD,
        Configuration.FORWARD,
    ]
    assert switch_path("backward_standing", "sprawling") == [
        Configuration.BACKWARD,
        Configuration.OUTWARD,
        Configuration.SPRAWLING,
    ]
    assert switch_path("sprawling", "inward_standing") == [
        Configuration.SPRAWLING,
        Configuration.OUTWARD,
        Configuration.INWARD,
    ]
    assert switch_path("sprawling", "sprawling") == [Configuration.SPRAWLING]
    for a, b in itertools.product(Configuration, repeat=2):
        path = switch_path(a, b)
        assert path[0] is a and path[-1] is b
        for x, y in itertools.pairwise(path):
            assert y in SWITCH_GRAPH[x]
