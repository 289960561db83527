"""The time law as the compiler uses it: limits kept, rests at both ends and between samples,
the re-timing rounds' cache invisible in the result, only the pieces at a breaking sample timed
again and by as much as it breaks."""

from __future__ import annotations

import math
import pickle
from dataclasses import replace

import numpy as np
import pytest

from quadc.timing import (
    BASE_ACCEL,
    BODY_ACCEL_FLOOR,
    RETIME_SCALES,
    RETIME_TARGET,
    _derivatives,
    body_accel,
    limit_excess,
    limit_ratios,
    optimal_duration,
    own_excess,
    retime,
    retime_own,
    sample,
    time_piece,
)
from tests.missions import compiled


@pytest.mark.parametrize("name", ["gap", "doorsill_stairs"])
def test_retimed_samples_are_those_of_the_final_pieces_sampled_afresh(name):
    result = compiled(name)
    samples = result.samples
    fresh = sample(result.robot, list(samples.pieces), result.mission.rate_hz)
    for field in ("time", "base", "pitch", "joints", "contacts", "body_contact", "piece_index"):
        assert np.array_equal(getattr(fresh, field), getattr(samples, field)), field
    assert fresh.configuration.tolist() == samples.configuration.tolist()
    assert fresh.gait.tolist() == samples.gait.tolist()


@pytest.mark.parametrize("name", ["gap", "doorsill_stairs"])
def test_the_samples_keep_the_limits_and_rest_at_both_ends(name):
    result = compiled(name)
    samples = result.samples
    assert not limit_excess(samples, result.robot, result.mission.limits.joint_accel).any()
    assert np.array_equal(samples.joints[0], samples.joints[1])
    assert np.array_equal(samples.joints[-1], samples.joints[-2])
    assert samples.time[-1] >= samples.bound  # never faster than the joint-speed bound


def test_between_the_samples_a_walk_keeps_the_acceleration_limit():
    # The arc length maps to σ by a C¹ curve: the joints' speed has no jump at the time law's
    # grid points, which a 1 kHz sampling would see as spikes (50-60 rad/s² with a linear map).
    result = compiled("gap")
    accel = result.mission.limits.joint_accel
    worst = 0.0
    for timed in result.samples.pieces:
        t = np.arange(0.0, timed.duration, 0.001)
        q = timed.piece.evaluate(result.robot, timed.sigma_at(t)).joints
        worst = max(worst, float(np.abs(np.diff(q, 2, axis=0)).max()) / 0.001**2)
    assert 0.5 * accel < worst <= accel


def test_only_the_pieces_at_a_breaking_sample_are_timed_again_by_what_it_breaks():
    result = compiled("gap")
    robot, rate = result.robot, result.mission.rate_hz
    tighter = 0.9 * result.mission.limits.joint_accel  # the pieces are timed for 10 rad/s²
    timed = [time_piece(robot, t.piece, tighter / 0.9) for t in result.samples.pieces]
    before = sample(robot, timed, rate)
    ratios = limit_ratios(before, robot, tighter)
    breaking = np.flatnonzero(limit_excess(before, robot, tighter))
    assert breaking.size and np.all(ratios[breaking] > 1.0)
    worst: dict[int, float] = {}
    for row in breaking:  # the pieces whose samples enter the row's differences
        for k in before.piece_index[row - 1 : row + 2]:
            worst[int(k)] = max(worst.get(int(k), 0.0), float(ratios[row]))
    after = retime(robot, timed, rate, tighter, rounds=1)
    assert 0 < len(worst) < len(timed)
    for k, (old, new) in enumerate(zip(timed, after.pieces, strict=True)):
        assert new.piece is old.piece  # as sampled: stretched to whole sample periods
        if k not in worst:
            assert np.array_equal(new.times, old.on_grid(rate).times)
            continue
        scale = float(np.clip(RETIME_TARGET / worst[k], *RETIME_SCALES))
        assert scale > RETIME_SCALES[0]  # ~2 % over: scaled by less than the floor of 0.6
        again = time_piece(robot, old.piece, tighter, scale).on_grid(rate)
        assert np.array_equal(new.times, again.times) and new.duration > old.duration


def test_the_body_accelerates_less_on_a_slope_by_the_friction_left_there():
    assert body_accel(0.6, 0.0) == BASE_ACCEL
    steep = math.radians(20.9)  # the capability's steepest slope at μ = 0.6, about
    assert body_accel(0.6, steep) == pytest.approx(0.51, abs=0.005)
    assert body_accel(0.6, -steep) == body_accel(0.6, steep)  # up or down
    assert body_accel(0.6, math.atan(0.6)) == BASE_ACCEL * BODY_ACCEL_FLOOR  # nothing left
    result = compiled("slopes")
    friction = result.mission.limits.friction
    on_slopes = 0
    for timed in result.samples.pieces:
        feet = np.concatenate([timed.piece.start.feet[:, 0], timed.piece.end.feet[:, 0]])
        slope = float(np.abs(result.terrain.slope_angle(feet)).max())
        assert timed.base_accel == body_accel(friction, slope)
        on_slopes += slope > 0.1
    assert on_slopes > 20


def test_the_path_derivatives_are_numpys_gradients_bit_for_bit():
    """The time law's derivatives along the arc are np.gradient's, twice, to the bit: evenly
    spaced grids (NumPy's own case) and uneven ones, two grid points and many."""
    rng = np.random.default_rng(5)
    for trial in range(300):
        m, k = int(rng.integers(2, 120)), int(rng.integers(1, 17))
        q = rng.normal(size=(m, k)) * 10.0 ** float(rng.integers(-6, 3))
        if trial % 3 == 0:
            arc = np.arange(m) * rng.uniform(1e-4, 0.1)
        else:
            arc = np.concatenate([[0.0], np.cumsum(rng.uniform(1e-6, 0.1, m - 1))])
        d1, d2 = _derivatives(q, arc)
        expected = np.gradient(q, arc, axis=0)
        assert d1.tobytes() == expected.tobytes()
        assert d2.tobytes() == np.gradient(expected, arc, axis=0).tobytes()


def test_samples_pickle_to_the_same_values_bit_for_bit_with_their_timed_pieces():
    """Samples pickle their timed pieces' grids joined and their labels as runs (the time-law
    process hands them over so); unpickled, every field, piece and label is as it was."""
    samples = compiled("gap").samples
    back = pickle.loads(pickle.dumps(samples, pickle.HIGHEST_PROTOCOL))
    for field in ("time", "base", "pitch", "joints", "contacts", "body_contact", "piece_index"):
        mine, theirs = getattr(samples, field), getattr(back, field)
        assert mine.dtype == theirs.dtype and mine.tobytes() == theirs.tobytes(), field
    assert back.bound == samples.bound
    for field in ("configuration", "gait"):
        assert getattr(back, field).dtype == object
        assert getattr(back, field).tolist() == getattr(samples, field).tolist()
    assert len(back.pieces) == len(samples.pieces) > 50
    for mine, theirs in zip(samples.pieces, back.pieces, strict=True):
        for name in ("sigma", "arc", "times", "speeds"):
            a, b = getattr(mine, name), getattr(theirs, name)
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
        for name in ("duration", "base_accel", "touchdown", "scale"):
            assert getattr(theirs, name) == getattr(mine, name), name
            assert type(getattr(theirs, name)) is type(getattr(mine, name)), name
        assert theirs.piece.gait == mine.piece.gait
        assert theirs.piece.configuration == mine.piece.configuration
    # A table whose labels change at every sample, and one of a single sample.
    rows = np.arange(samples.time.size) % 3
    varied = replace(samples, gait=np.array(["walk", "stand", "swing"], dtype=object)[rows])
    assert pickle.loads(pickle.dumps(varied)).gait.tolist() == varied.gait.tolist()
    one = replace(samples, configuration=samples.configuration[:1], gait=samples.gait[:1])
    assert pickle.loads(pickle.dumps(one)).gait.tolist() == one.gait.tolist()


def test_the_arc_length_maps_to_sigma_through_its_grid_points_monotonically_and_c1():
    from quadc.timing import _pchip

    rng = np.random.default_rng(3)
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.001, 0.02, 80))])
    y = np.concatenate([[0.0], np.cumsum(rng.uniform(0.0, 0.03, 80))])  # flat stretches too
    assert np.allclose(_pchip(x, y, x), y, rtol=0.0, atol=1e-15)
    fine = np.linspace(0.0, x[-1], 20001)
    values = _pchip(x, y, fine)
    assert np.all(np.diff(values) >= -1e-15)  # never back along the path
    # The slopes on either side of every inner grid point agree: no jump in the joints' speed.
    eps = 1e-8
    inner = x[1:-1]
    left = (_pchip(x, y, inner) - _pchip(x, y, inner - eps)) / eps
    right = (_pchip(x, y, inner + eps) - _pchip(x, y, inner)) / eps
    linear_jump = np.abs(np.diff(np.diff(y) / np.diff(x))).max()  # a linear map's, here
    assert linear_jump > 1.0
    assert np.abs(left - right).max() < 1e-3


def _bang_bang(travel: float, speed: float, accel: float) -> float:
    """Least rest-to-rest time of one coordinate over ``travel`` [s]."""
    if travel >= speed * speed / accel:
        return travel / speed + speed / accel
    return 2.0 * math.sqrt(travel / accel)


def test_the_optimal_duration_stops_only_where_the_path_turns():
    from quadc.gaits.motion import JointMove

    result = compiled("gap")
    robot, accel = result.robot, result.mission.limits.joint_accel
    speed = float(robot.velocity_limit[1])
    stance = result.samples.pieces[0].piece.start
    q0 = stance.solve(robot)

    def move(start, q_start, joint, travel):
        q = q_start.copy()
        q[joint] += travel
        piece = JointMove(
            start, q, start.feet, start.knees, gait="transition", start_joints=q_start
        )
        return time_piece(robot, piece, accel), q

    first, q1 = move(stance, q0, 1, 0.5)
    on, _ = move(first.piece.end, q1, 1, 0.5)  # the same joint on, the same way
    turn, _ = move(first.piece.end, q1, 2, 0.5)  # another joint: a right angle
    alone = _bang_bang(0.5, speed, accel)
    assert optimal_duration(robot, [first], accel) == pytest.approx(alone, rel=0.01)
    # Straight on, no stop at the junction; around the corner, one (the grid errs a little
    # fast there).
    assert optimal_duration(robot, [first, on], accel) == pytest.approx(
        _bang_bang(1.0, speed, accel), rel=0.01
    )
    assert 0.95 * 2 * alone <= optimal_duration(robot, [first, turn], accel) <= 2 * alone
    # The time law stops between pieces in any case, and keeps its safety factors.
    assert first.duration + turn.duration > optimal_duration(robot, [first, turn], accel)
    # Blended, a piece starts and ends at full speed: travel / speed, corner or not.
    for pair in ([first, on], [first, turn]):
        blended = optimal_duration(robot, pair, accel, blended=True)
        assert blended == pytest.approx(1.0 / speed, rel=0.01)


@pytest.mark.parametrize("name", ["gap", "slopes"])
def test_a_table_lies_above_its_paths_optimal_durations_and_the_pure_speed_bound(name):
    result = compiled(name)
    samples = result.samples
    accel = result.mission.limits.joint_accel
    optimal = optimal_duration(result.robot, list(samples.pieces), accel)
    blended = optimal_duration(result.robot, list(samples.pieces), accel, blended=True)
    assert samples.bound < blended < optimal < result.trajectory.duration


def test_a_foot_comes_down_on_a_slope_gently():
    """On a slope a swing's feet come their last TOUCHDOWN_REACH at TOUCHDOWN_ACCEL of the
    acceleration limits (landing at full acceleration kicks the robot down the slope); on
    flat ground and stairs at full acceleration."""
    from quadc.gaits.motion import FeetMove
    from quadc.timing import TOUCHDOWN_ACCEL, TOUCHDOWN_REACH

    result = compiled("slopes")
    robot, accel = result.robot, result.mission.limits.joint_accel
    pieces = list(result.samples.pieces)
    slope = result.terrain.slope_angle
    for t in pieces:
        feet_x = np.concatenate([t.piece.start.feet[:, 0], t.piece.end.feet[:, 0]])
        assert t.touchdown == bool(np.any(slope(feet_x) != 0.0))
    swings = [t for t in pieces if t.touchdown and isinstance(t.piece, FeetMove)]
    assert len(swings) > 20
    assert not any(t.touchdown for t in compiled("stairs_down").samples.pieces)
    swing = max(swings, key=lambda t: t.duration)
    hard = time_piece(robot, swing.piece, accel, base_accel=swing.base_accel)
    assert hard.duration < swing.duration
    # Sampled at 100 Hz, as a table is: the joints' accelerations while the foot is within
    # TOUCHDOWN_REACH of its landing point, against the full law's.
    leg = int(np.flatnonzero(swing.piece.moving)[0])

    def landing_accel(timed) -> float:
        dt = 0.01
        t = np.arange(0.0, timed.duration + dt, dt)
        sigma = timed.sigma_at(t)
        q = timed.piece.evaluate(robot, sigma).joints
        qdd = np.abs(q[2:] - 2 * q[1:-1] + q[:-2]).max(axis=1) / dt**2
        foot = timed.piece.foot_paths(sigma[1:-1])[:, leg]
        near = np.linalg.norm(foot - foot[-1], axis=1) < TOUCHDOWN_REACH * 0.9
        return float(qdd[near].max())

    assert landing_accel(swing) <= TOUCHDOWN_ACCEL * accel
    assert landing_accel(hard) > 2 * TOUCHDOWN_ACCEL * accel


def test_every_piece_starts_on_a_sample_at_rest_and_its_samples_are_its_own():
    result = compiled("gap")
    samples, rate = result.samples, result.mission.rate_hz
    pieces = list(samples.pieces)
    for timed in pieces:
        assert timed.duration * rate == pytest.approx(round(timed.duration * rate), abs=1e-9)
    # Each piece's first row is its start stance, at rest: the junction with the one before.
    rows_of = samples.piece_rows()
    assert rows_of[0].start == 0 and rows_of[-1].stop == samples.time.size
    for k in range(1, len(pieces)):
        row = rows_of[k].start
        assert rows_of[k - 1].stop == row
        assert samples.piece_index[row] == k and samples.piece_index[row - 1] == k - 1
        start = pieces[k].piece.evaluate(result.robot, np.array([0.0])).joints[0]
        assert np.array_equal(samples.joints[row], start)
    # A piece's samples do not depend on what lies before it.
    k = len(pieces) // 2
    later = sample(result.robot, pieces[k - 3 :], rate)
    rows = samples.piece_index == k
    assert np.array_equal(later.joints[later.piece_index == 3], samples.joints[rows])


def test_a_piece_is_stretched_to_whole_sample_periods_at_most_one_more():
    result = compiled("gap")
    rate = result.mission.rate_hz
    timed = time_piece(result.robot, result.samples.pieces[5].piece, 3.0)
    grid = timed.on_grid(rate)
    assert timed.duration <= grid.duration < timed.duration + 1.0 / rate
    assert grid.duration * rate == pytest.approx(round(grid.duration * rate), abs=1e-9)
    stretch = grid.duration / timed.duration
    assert np.allclose(grid.times, timed.times * stretch) and grid.on_grid(rate) is grid
    t = np.linspace(0.0, timed.duration, 50)
    assert np.allclose(grid.sigma_at(t * stretch), timed.sigma_at(t), atol=1e-12)


@pytest.mark.parametrize("name", ["doorsill_stairs", "stairs_slope"])
def test_pieces_retimed_on_their_own_rows_give_the_table_the_whole_retime_gives(name):
    # quadc compile re-times each piece for the samples that are its own as the planner
    # settles it (retime_own); the table's retime then finds only the junctions left. Where
    # only a piece's own samples break a limit (these missions: 2 pieces and 1), the table is
    # the one the table's retime alone gives, bit for bit.
    result = compiled(name)
    robot, rate = result.robot, result.mission.rate_hz
    accel = result.mission.limits.joint_accel
    timed = [
        time_piece(robot, t.piece, accel, base_accel=t.base_accel, touchdown=t.touchdown)
        for t in result.samples.pieces
    ]
    whole = retime(robot, timed, rate, accel)
    own = [retime_own(robot, t, rate, accel)[0] if t.duration > 0 else t for t in timed]
    scaled = [k for k, t in enumerate(own) if t.scale < 1.0]
    assert scaled and scaled == [k for k, t in enumerate(whole.pieces) if t.scale < 1.0]
    for samples in (retime(robot, own, rate, accel), result.samples):
        for field in ("time", "base", "pitch", "joints", "contacts", "body_contact"):
            assert np.array_equal(getattr(samples, field), getattr(whole, field)), field
        assert [t.scale for t in samples.pieces] == [t.scale for t in whole.pieces]


def test_a_piece_retimed_on_its_own_rows_keeps_the_limits_there_and_the_table_keeps_them():
    result = compiled("gap")
    robot, rate = result.robot, result.mission.rate_hz
    tighter = 0.9 * result.mission.limits.joint_accel  # the pieces are timed for 10 rad/s²
    timed = [time_piece(robot, t.piece, tighter / 0.9) for t in result.samples.pieces]
    own = [retime_own(robot, t, rate, tighter) for t in timed if t.duration > 0]
    assert sum(t.scale < 1.0 for t, _, _ in own) > 5
    for t, local, points in own:
        assert own_excess(points.joints, rate, robot, tighter) == 0.0
        stretched = t.on_grid(rate)
        assert np.array_equal(
            points.joints, t.piece.evaluate(robot, stretched.sigma_at(local)).joints
        )
        assert local.size == round(stretched.duration * rate)
    # Junctions can still break a limit (here many do): the table's retime sees to them.
    table = retime(robot, [t for t, _, _ in own], rate, tighter)
    assert not limit_excess(table, robot, tighter).any()
