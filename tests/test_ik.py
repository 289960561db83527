"""Leg IK for both knee branches and the knee flip of Eq. (1)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from quadc.exceptions import JointLimitError, UnreachableError
from quadc.ik import Knee, knee_flip, knee_flip_general, knee_of, leg_fk, leg_ik, solve_legs
from quadc.robot import LEGS, Robot

ROBOT = Robot()

angles = st.tuples(
    st.floats(-np.pi + 1e-6, np.pi - 1e-6),
    st.floats(-2.87, 2.87),
    st.floats(0.05, 2.87),
)


@given(leg=st.sampled_from(LEGS), q=angles, knee=st.sampled_from(list(Knee)))
def test_ik_then_fk_returns_the_target_on_both_branches(leg, q, knee):
    geo = ROBOT.legs[leg]
    joints = np.array([[q[0], q[1], q[2] * int(knee)]])
    target = leg_fk(geo, joints)
    # Both branches of every reachable target; the other branch may leave the HFE range.
    for branch in Knee:
        try:
            solution = leg_ik(geo, target, branch)
        except JointLimitError as err:
            assert err.joint == f"{leg}_HFE"
            continue
        assert np.abs(leg_fk(geo, solution) - target).max() < 1e-9
        assert np.all(knee_of(solution[:, 2]) == int(branch))
        assert np.all(solution >= geo.lower - 1e-12) and np.all(solution <= geo.upper + 1e-12)


@given(leg=st.sampled_from(LEGS), q=angles, knee=st.sampled_from(list(Knee)))
def test_eq1_keeps_the_foot_and_flips_the_knee(leg, q, knee):
    geo = ROBOT.legs[leg]
    joints = np.array([[q[0], q[1], q[2] * int(knee)]])
    hfe, kfe = knee_flip(joints[:, 1], joints[:, 2])
    flipped = np.stack([joints[:, 0], hfe, kfe], axis=1)
    assert np.abs(leg_fk(geo, flipped) - leg_fk(geo, joints)).max() < 1e-12
    assert np.all(np.sign(kfe) == -np.sign(joints[:, 2]))
    general = knee_flip_general(geo, joints[:, 1], joints[:, 2])
    assert np.allclose(general[0], hfe, atol=1e-12) and np.allclose(general[1], kfe)


def test_ik_is_deterministic_and_batched():
    geo = ROBOT.legs["RH"]
    rng = np.random.default_rng(3)
    # Feet below the HAA axis: the branch quadc's IK takes for HAA.
    q = rng.uniform([-0.5, -0.8, 0.3], [0.5, 0.8, 1.5], size=(1000, 3))
    target = leg_fk(geo, q)
    first = leg_ik(geo, target, Knee.FORWARD)
    again = leg_ik(geo, target, Knee.FORWARD)
    assert np.array_equal(first, again)
    assert np.allclose(first, q, atol=1e-9)


def test_unreachable_target_names_the_leg_target_and_reach():
    geo = ROBOT.legs["LF"]
    with pytest.raises(UnreachableError) as info:
        leg_ik(geo, [0.0, geo.lateral, -0.65], Knee.BACKWARD)
    err = info.value
    assert err.leg == "LF" and err.reach == geo.reach
    text = str(err)
    assert "LF" in text and "-0.6500" in text and "0.6000" in text
    with pytest.raises(UnreachableError):  # inside the shortest fold: the KFE stop
        leg_ik(geo, [0.0, geo.lateral, -0.05], Knee.BACKWARD)
    with pytest.raises(UnreachableError) as info:  # inside the lateral offset
        leg_ik(geo, [0.0, 0.01, 0.0], Knee.BACKWARD)
    assert "nan" not in str(info.value) and "sideways offset" in str(info.value)
    with pytest.raises(UnreachableError):
        leg_ik(geo, [np.nan, 0.0, -0.4], Knee.BACKWARD)


def test_answer_outside_the_hfe_range_is_refused_not_wrapped():
    geo = ROBOT.legs["LF"]
    # Foot ahead of the hip at its height, knee folded forward past 150°: HFE would have to
    # pass -165° into the dead zone around the thigh pointing straight up.
    target = np.array([[0.12, geo.lateral, 0.0]])
    with pytest.raises(JointLimitError) as info:
        leg_ik(geo, target, Knee.FORWARD)
    assert info.value.joint == "LF_HFE"
    assert "range" in str(info.value)


def test_solve_legs_uses_each_legs_branch():
    feet = np.array(
        [ROBOT.legs[leg].hip_in_base + [0.05, ROBOT.legs[leg].lateral, -0.45] for leg in LEGS]
    )
    knees = np.array([1, 1, -1, -1])
    joints = solve_legs(ROBOT, feet, knees)
    assert np.array_equal(np.sign(joints[0, 2::3]), knees)


def test_solve_legs_is_leg_ik_on_every_leg_and_raises_as_it_does():
    """solve_legs is compiled for speed: the same angles as leg_ik, leg by leg, on random
    targets of both branches, and the same errors for a target out of reach or a limit."""
    rng = np.random.default_rng(3)
    n = 2000
    feet = np.empty((n, 4, 3))
    knees = rng.choice([-1, 1], size=(n, 4))
    for i, leg in enumerate(LEGS):
        geo = ROBOT.legs[leg]
        q = np.stack(
            [rng.uniform(-0.6, 0.6, n), rng.uniform(-1.5, 1.5, n), rng.uniform(0.2, 2.6, n)], 1
        )
        q[:, 2] *= knees[:, i]
        feet[:, i] = leg_fk(geo, q) + geo.hip_in_base
    joints = solve_legs(ROBOT, feet, knees)
    for i, leg in enumerate(LEGS):
        geo = ROBOT.legs[leg]
        expected = leg_ik(geo, feet[:, i] - geo.hip_in_base, knees[:, i])
        assert np.allclose(joints[:, 3 * i : 3 * i + 3], expected, atol=1e-12, rtol=0.0)
    far = feet.copy()
    far[7, 2] += [0.0, 0.0, -1.0]  # LH's foot a metre lower
    with pytest.raises(UnreachableError) as info:
        solve_legs(ROBOT, far, knees, context="t = 1 s")
    assert info.value.leg == "LH" and "t = 1 s (target 7)" in str(info.value)
    high = ROBOT.legs["LF"].hip_in_base + leg_fk(ROBOT.legs["LF"], np.array([[0.0, 3.0, 0.2]]))
    over = feet[:1].copy()
    over[0, 0] = high[0]
    with pytest.raises(JointLimitError) as info:  # HFE 3.0 rad is past its stop
        solve_legs(ROBOT, over, np.array([1, 1, 1, 1]))
    assert info.value.joint == "LF_HFE"
