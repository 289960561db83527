"""Pieces' machinery: the surface normals the rolling feet use, and the compiled roll over a
slope's kink against the step-by-step NumPy loop it replaces."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadc.gaits.motion import SurfaceNormals, _roll_over_kinks
from quadc.mission import load_mission
from quadc.robot import cross
from quadc.terrain import Terrain

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


@pytest.fixture(scope="module")
def slopes() -> Terrain:
    return Terrain.from_mission(load_mission(MISSIONS / "slopes.yaml"))


def test_surface_normals_are_the_terrains_slope(slopes):
    normals = SurfaceNormals(*slopes.slope_pieces())
    starts, _ = slopes.slope_pieces()
    x = np.concatenate([np.linspace(-1.0, slopes.end_x + 1.0, 20001), starts[1:], [np.nan]])
    angle = np.asarray(slopes.slope_angle(x))
    expected = np.stack([-np.sin(angle), np.zeros_like(angle), np.cos(angle)], axis=-1)
    assert np.array_equal(normals(x), expected, equal_nan=True)
    assert np.allclose(np.linalg.norm(normals(x[:-1]), axis=-1), 1.0)


def test_compiled_roll_is_the_numpy_loop(slopes):
    normals = SurfaceNormals(*slopes.slope_pieces())
    kinks = [e for e in np.unique(slopes.slope_pieces()[0][1:]) if np.isfinite(e)]
    rng = np.random.default_rng(3)
    for x in kinks[:4]:
        feet0 = np.column_stack(
            [x + rng.uniform(-0.01, 0.01, 4), rng.uniform(-0.3, 0.3, 4), [0.0] * 4]
        )
        rolling = np.array([0.03, 0.0, 0.03, 0.03])  # one foot in the air
        steps = rng.normal(0.0, 0.01, (128, 4, 3))
        steps[:, :, 1] += 0.02  # turning about +y: the feet roll along x, across the kink
        feet = np.empty((129, 4, 3))
        feet[0] = feet0
        normal = normals(feet0[:, 0])
        r = rolling[:, None]
        for k, step in enumerate(steps, start=1):
            guess = feet[k - 1] + r * cross(step, normal)
            after = normals(guess[:, 0])
            feet[k] = feet[k - 1] + r * cross(step, 0.5 * (normal + after))
            normal = normals(feet[k, :, 0])
        rolled = _roll_over_kinks(feet0, rolling, steps, normals.starts, normals.normals)
        assert np.array_equal(rolled, feet)
        assert np.ptp(rolled[:, 0, 0]) > 0.05  # it did roll over the kink


def test_a_bowed_swing_leaves_and_lands_where_the_plain_one_does():
    from quadc.gaits.motion import bezier, bezier_swing

    start, end = np.array([0.3, -0.2, 0.03]), np.array([0.45, -0.2, 0.23])
    plain = bezier_swing(start, end, 0.3, 0.1)
    assert all(
        np.array_equal(a, b)
        for a, b in zip(plain, bezier_swing(start, end, 0.3, 0.1, 0.0), strict=True)
    )
    s = np.linspace(0.0, 1.0, 101)
    out = bezier(bezier_swing(start, end, 0.3, 0.1, 0.04), s)
    inward = bezier(bezier_swing(start, end, 0.3, 0.1, -0.04), s)
    assert np.allclose(out[[0, -1]], [start, end]) and np.allclose(inward[[0, -1]], [start, end])
    assert np.isclose(out[50, 1], start[1] - 0.03)  # a right foot bows out to -y, by 3/4 of it
    assert np.isclose(inward[50, 1], start[1] + 0.03)
    assert np.allclose(out[:, [0, 2]], bezier(plain, s)[:, [0, 2]])  # only sideways


def test_a_swing_that_rises_straight_first_is_c1_and_ends_where_the_curve_does():
    from quadc.gaits.motion import bezier, bezier_swing, swing_curve

    start, end = np.array([0.3, -0.2, 0.03]), np.array([0.55, -0.2, 0.23])
    plain = swing_curve(start, end, 0.3, 0.1)
    assert plain.rise == 0.0
    s = np.linspace(0.0, 1.0, 20001)
    assert np.array_equal(plain.at(s), bezier(bezier_swing(start, end, 0.3, 0.1), s))
    risen = swing_curve(start, end, 0.3, 0.1, 0.0, 0.21)
    path = risen.at(s)
    assert np.allclose(path[[0, -1]], [start, end], atol=1e-12)
    up = path[: np.argmax(path[:, 2] > start[2] + 0.21)]  # until the top of the rise
    assert len(up) > 100 and np.array_equal(up[:, :2], np.tile(start[:2], (len(up), 1)))
    assert np.isclose(risen.points[1][2], start[2] + 0.3)  # its control point: 0.3 above start
    # C¹ in s: the speed along the path is continuous through the join, no corner.
    speed = np.linalg.norm(np.diff(path, axis=0), axis=1) * (s.size - 1)
    assert np.abs(np.diff(speed)).max() < 1e-2 * speed.max()
    direction = np.diff(path, axis=0) / (speed[:, None] / (s.size - 1))
    assert np.abs(np.diff(direction, axis=0)).max() < 1e-2


def test_a_swing_that_rises_back_first_is_c1_leaves_at_45_degrees_and_ends_where_the_curve_does():
    from quadc.gaits.motion import swing_curve

    start, end = np.array([0.3, -0.2, 0.03]), np.array([0.55, -0.1, 0.23])
    back = 0.03
    risen = swing_curve(start, end, 0.3, 0.1, 0.0, 0.21, back)
    s = np.linspace(0.0, 1.0, 20001)
    path = risen.at(s)
    assert np.allclose(path[[0, -1]], [start, end], atol=1e-12)
    ahead = (end - start)[:2] / np.linalg.norm((end - start)[:2])
    k = int(np.argmax(path[:, 2] >= start[2] + 0.21 - 1e-9))  # the top of the rise
    assert np.allclose(path[k, :2], start[:2] - back * ahead, atol=1e-6)  # back along the swing
    along = (path[:, :2] - start[:2]) @ ahead
    assert along.min() == pytest.approx(-back, abs=1e-6)  # and never further back
    assert np.all(np.diff(along[: k + 1]) <= 1e-12)  # away from the face all the way up
    first = path[1] - path[0]
    assert np.hypot(*first[:2]) == pytest.approx(first[2], rel=1e-3)  # 45° back and up
    speed = np.linalg.norm(np.diff(path, axis=0), axis=1) * (s.size - 1)
    assert np.abs(np.diff(speed)).max() < 1e-2 * speed.max()
    direction = np.diff(path, axis=0) / (speed[:, None] / (s.size - 1))
    assert np.abs(np.diff(direction, axis=0)).max() < 1e-2


def test_a_swing_that_drops_straight_last_is_c1_and_comes_down_over_its_landing():
    from quadc.gaits.motion import swing_curve

    start, end = np.array([0.3, -0.2, 0.23]), np.array([0.55, -0.2, 0.03])
    for rise in (0.0, 0.05):  # alone, and after a rise
        dropped = swing_curve(start, end, 0.3, 0.3, 0.0, rise, 0.0, 0.21)
        assert dropped.drop == 0.21
        assert np.allclose(dropped.points[3], end + [0.0, 0.0, 0.21])  # the curve ends above
        assert np.isclose(dropped.points[2][2], end[2] + 0.3)  # its control point: 0.3 above end
        s = np.linspace(0.0, 1.0, 20001)
        path = dropped.at(s)
        assert np.allclose(path[[0, -1]], [start, end], atol=1e-12)
        top = np.flatnonzero(path[:, 2] >= end[2] + 0.21 - 1e-9)[-1]  # the top of the drop
        down = path[top:]
        assert len(down) > 100 and np.allclose(down[:, :2], end[:2], atol=1e-12)
        assert np.all(np.diff(down[:, 2]) < 0.0)  # straight down all the way
        speed = np.linalg.norm(np.diff(path, axis=0), axis=1) * (s.size - 1)
        assert np.abs(np.diff(speed)).max() < 1e-2 * speed.max()
        direction = np.diff(path, axis=0) / (speed[:, None] / (s.size - 1))
        assert np.abs(np.diff(direction, axis=0)).max() < 1e-2


def rotation_vector(rot):
    """Rotation vectors (..., 3) of rotation matrices (..., 3, 3), as NumPy computed them."""
    skew = 0.5 * np.stack(
        [
            rot[..., 2, 1] - rot[..., 1, 2],
            rot[..., 0, 2] - rot[..., 2, 0],
            rot[..., 1, 0] - rot[..., 0, 1],
        ],
        axis=-1,
    )
    sin = np.linalg.norm(skew, axis=-1)
    cos = 0.5 * (np.trace(rot, axis1=-2, axis2=-1) - 1.0)
    angle = np.arctan2(sin, cos)
    scale = np.where(sin > 1e-12, angle / np.maximum(sin, 1e-300), 1.0)
    return skew * scale[..., None]


def _numpy_turns(move, robot):
    """BodyMove's rolled turns as NumPy computed them before they were compiled."""
    from quadc.gaits.motion import _ROLL_GRID
    from quadc.robot import pitch_quat

    def shank_rotations(robot, pitch, joints):
        return robot.shank_rotations(pitch_quat(np.atleast_1d(pitch)), joints)

    sigma = _ROLL_GRID
    _, pitch = move.body_path(sigma)
    feet = np.broadcast_to(move.start.feet, (sigma.size, 4, 3)).copy()
    rolling = move.start.contacts.astype(float)[None, :, None] * robot.foot_radius
    for _ in range(move._ROLL_ITERATIONS):
        rot = shank_rotations(robot, pitch, move._ik(robot, sigma, feet))
        steps = rotation_vector(rot[1:] @ np.swapaxes(rot[:-1], -1, -2))
        turn = np.concatenate([np.zeros((1, 4, 3)), np.cumsum(steps, axis=0)])
        feet = move.start.feet + rolling * cross(turn, move.normals[None])
    return turn


def _standing(robot):
    from quadc.configurations import standard_posture
    from quadc.gaits.motion import Stance

    posture = standard_posture(robot, "backward_standing")
    return Stance(
        posture.base_in_world,
        0.0,
        posture.feet_in_base + posture.base_in_world,
        posture.knees,
        np.array([True, True, True, False]),  # RH in the air: it does not roll
        False,
        "backward_standing",
    )


def test_the_compiled_rolling_is_the_numpy_fixed_point():
    from quadc.gaits.motion import BodyMove
    from tests.tables import packaged_robot

    robot = packaged_robot()
    start = _standing(robot)
    tilted = np.array([[-np.sin(0.2), 0.0, np.cos(0.2)]] * 4)
    move = BodyMove(
        start,
        start.base + np.array([0.08, 0.03, -0.04]),
        -0.25,  # a shift with a pitch change: the shanks turn about two axes
        gait="walking",
        robot=robot,
        normals=tilted,
    )
    turns = move._turns(robot)
    expected = _numpy_turns(move, robot)
    assert np.abs(turns - expected).max() < 1e-13
    assert np.abs(turns[-1]).max() > 0.05  # the shanks turned
    rolled = np.linalg.norm(move.end.feet - start.feet, axis=1)
    assert rolled[:3].min() > 1e-3 and rolled[3] == 0.0  # RH, in the air, does not roll


def test_a_body_move_out_of_reach_says_which_leg():
    from quadc.exceptions import UnreachableError
    from quadc.gaits.motion import BodyMove
    from tests.tables import packaged_robot

    robot = packaged_robot()
    start = _standing(robot)
    with pytest.raises(UnreachableError, match=r"LF|RF|LH|RH"):
        BodyMove(
            start,
            start.base + np.array([0.0, 0.0, 0.6]),  # the body 0.6 m up: no leg reaches
            0.0,
            gait="walking",
            robot=robot,
            normals=np.tile([0.0, 0.0, 1.0], (4, 1)),
        )


def test_the_compiled_shank_rotations_are_the_kinematics_bit_for_bit():
    from quadc.robot import _chain_poses, _shank_rotations
    from tests.tables import packaged_robot

    robot = packaged_robot()
    rng = np.random.default_rng(1)
    quat = rng.normal(size=(50, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    joints = rng.uniform(-2.0, 2.0, (50, 12))
    _, rot, _ = _chain_poses(np.zeros((50, 3)), quat, joints, *robot.chain)
    shanks = _shank_rotations(quat, joints, robot.chain[2])
    for leg in range(4):
        assert np.array_equal(shanks[:, leg], rot[3 + 3 * leg])


def test_the_compiled_bezier_is_the_numpy_expression():
    # Bit for bit where NumPy's power is the C library's (this machine's AVX2); with SVML's
    # (AVX-512) the cubes may differ in their last bit.
    import math

    from quadc.gaits.motion import bezier

    rng = np.random.default_rng(11)
    for _ in range(300):
        p0, p1, p2, p3 = (rng.uniform(-1.0, 1.0, 3) for _ in range(4))
        s = np.concatenate([rng.uniform(0.0, 1.0, 40), np.linspace(0.0, 1.0, 33)])
        t = s[:, None]
        expected = (
            (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3
        )
        got = bezier((p0, p1, p2, p3), s)
        cubes = np.concatenate([(1 - s) ** 3, s**3])
        if cubes.tolist() == [math.pow(x, 3.0) for x in np.concatenate([1 - s, s]).tolist()]:
            assert np.array_equal(got, expected)
        else:
            np.testing.assert_allclose(got, expected, rtol=0.0, atol=2e-15)
