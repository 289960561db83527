"""Small, valid tables built from the standard postures, for tests that need a Trajectory.

The compiler does not exist yet, so these are made by hand: :func:`body_shift_table` holds the
backward_standing posture, moves the body (forward, sideways, down, and a small pitch) with the
feet fixed on the ground, solving the leg IK at every sample, and holds the end pose. All four
feet bear load throughout, the labels are valid and the first and last rows are at rest. The
golden files under ``tests/golden/`` are made from it (``python -m tests.regen_golden``).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from hypothesis import strategies as st

from quadc.configurations import standard_posture
from quadc.gaits.motion import BodyMove, Stance
from quadc.robot import Robot, pitch_quat
from quadc.trajectory import CONFIG_LABELS, GAITS, TIME_TOLERANCE, TableMeta, Trajectory


@functools.cache
def packaged_robot() -> Robot:
    """The packaged THU-QUAD II, loaded once per test session."""
    return Robot()


def _smoothstep(s: np.ndarray) -> np.ndarray:
    """Quintic 0→1 with zero speed and acceleration at both ends."""
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def body_shift_table(
    robot: Robot | None = None,
    *,
    rate_hz: int = 100,
    hold_s: float = 0.25,
    move_s: float = 1.5,
    shift_m: tuple[float, float, float] = (0.04, -0.02, -0.03),
    pitch_rad: float = 0.05,
    mission: str = "body_shift",
) -> Trajectory:
    """backward_standing, then a body shift with the feet planted, then a hold.

    Args:
        robot: the robot (the packaged one when None).
        rate_hz: sample rate [Hz].
        hold_s: rest at the start and at the end [s].
        move_s: duration of the shift [s].
        shift_m: body displacement in the world frame (x, y, z) [m].
        pitch_rad: body pitch at the end, positive nose down [rad].
        mission: the table's mission name.
    """
    robot = robot or packaged_robot()
    posture = standard_posture(robot, "backward_standing")
    hold = round(hold_s * rate_hz)
    move = round(move_s * rate_hz)
    n = 2 * hold + move + 1
    k = np.arange(n)
    s = _smoothstep(np.clip((k - hold) / move, 0.0, 1.0))
    base = posture.base_in_world + s[:, None] * np.asarray(shift_m)
    quat = pitch_quat(pitch_rad * s)
    # The planner's own body move: the planted feet roll (a sphere fixed to its shank cannot
    # keep its centre still as the shank turns without sliding its sole).
    start = Stance(
        posture.base_in_world,
        0.0,
        posture.feet_in_base + posture.base_in_world,
        posture.knees,
        np.ones(4, dtype=bool),
        False,
        "backward_standing",
    )
    move = BodyMove(
        start,
        base[-1],
        pitch_rad,
        gait="stand",
        robot=robot,
        normals=np.tile([0.0, 0.0, 1.0], (4, 1)),
    )
    joints = move.evaluate(robot, s).joints
    meta = TableMeta(
        mission=mission, robot=robot.name, urdf_sha256=robot.urdf_sha256, rate_hz=rate_hz
    )
    return Trajectory.from_samples(
        meta,
        base_position=base,
        base_quat=quat,
        joints=joints,
        contacts=True,
        body_contact=False,
        configuration="backward_standing",
        gait="stand",
    )


#: Floats that printing and parsing get wrong first: subnormals, signed zero, values with no
#: short decimal form, extremes.
AWKWARD_FLOATS = (
    0.0,
    -0.0,
    1e-300,
    -1e-300,
    5e-324,
    2.2250738585072014e-308,
    0.1 + 0.2,
    1.0 / 3.0,
    math.pi,
    -math.e,
    1e300,
    -1.7976931348623157e308,
    123456789.12345679,
)


def finite_floats() -> st.SearchStrategy[float]:
    """Any finite double, with the awkward ones drawn often."""
    return st.one_of(
        st.sampled_from(AWKWARD_FLOATS),
        st.floats(allow_nan=False, allow_infinity=False),
    )


@st.composite
def unit_quaternions(draw: st.DrawFn) -> list[float]:
    """Unit quaternions x, y, z, w, including signed zeros and exact axes."""
    exact = draw(st.booleans())
    if exact:
        axis = draw(st.integers(0, 3))
        sign = draw(st.sampled_from([1.0, -1.0]))
        q = [draw(st.sampled_from([0.0, -0.0])) for _ in range(4)]
        q[axis] = sign
        return q
    raw = draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
    norm = math.sqrt(sum(v * v for v in raw))
    if norm < 0.1:
        raw, norm = [0.0, 0.0, 0.0, 1.0], 1.0
    return [v / norm for v in raw]


@st.composite
def trajectories(draw: st.DrawFn, urdf_sha256: str | None = None) -> Trajectory:
    """Small valid Trajectories with arbitrary finite values (not physically meaningful).

    Args:
        urdf_sha256: the tables' robot hash (the packaged robot's when None), so that they can
            be written to MCAP with that robot.
    """
    n = draw(st.integers(2, 6))
    rate = draw(st.sampled_from([1, 3, 10, 30, 100, 333, 1000]))
    time = np.arange(n, dtype=np.float64) / rate
    if draw(st.booleans()):  # off the grid, within the tolerance: kept bit for bit
        jitter = draw(
            st.lists(
                st.floats(-0.5 * TIME_TOLERANCE, 0.5 * TIME_TOLERANCE),
                min_size=n - 1,
                max_size=n - 1,
            )
        )
        time[1:] += np.asarray(jitter)
    values = st.lists(finite_floats(), min_size=n * 15, max_size=n * 15)
    floats = np.asarray(draw(values), dtype=np.float64).reshape(n, 15)
    mission = draw(
        st.text(
            st.characters(codec="utf-8", categories=("L", "N", "P", "S", "Zs")),
            min_size=1,
            max_size=12,
        ).filter(lambda s: s == s.strip() and s.isprintable())
    )
    meta = TableMeta(
        mission=mission,
        robot="thu_quad2",
        urdf_sha256=urdf_sha256 or packaged_robot().urdf_sha256,
        rate_hz=rate,
    )

    def many(strategy: st.SearchStrategy[Any]) -> np.ndarray:
        return np.asarray(draw(st.lists(strategy, min_size=n, max_size=n)))

    return Trajectory(
        time=time,
        base_position=floats[:, :3],
        base_quat=many(unit_quaternions()),
        joints=floats[:, 3:],
        contacts=many(st.lists(st.booleans(), min_size=4, max_size=4)),
        body_contact=many(st.booleans()),
        configuration=many(st.sampled_from(CONFIG_LABELS)),
        gait=many(st.sampled_from(GAITS)),
        meta=meta,
    )


__all__ = [
    "AWKWARD_FLOATS",
    "body_shift_table",
    "finite_floats",
    "packaged_robot",
    "trajectories",
    "unit_quaternions",
]
