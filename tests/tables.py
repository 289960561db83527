"""Small, valid tables built from the standard postures, for tests that need a Trajectory.

The compiler does not exist yet, so these are made by hand: :func:`body_shift_table` holds the
backward_standing posture, moves the body (forward, sideways, down, and a small pitch) with the
feet fixed on the ground, solving the leg IK at every sample, and holds the end pose. All four
feet bear load throughout, the labels are valid and the first and last rows are at rest. The
golden files under ``tests/golden/`` are made from it (``python -m tests.regen_golden``).
"""

from __future__ import annotations

import functools

import numpy as np

from quadc.configurations import standard_posture
from quadc.ik import solve_legs
from quadc.robot import Robot, pitch_quat, quat_to_matrix
from quadc.trajectory import TableMeta, Trajectory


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
    feet_in_world = posture.feet_in_base + posture.base_in_world  # identity start pose
    rot = quat_to_matrix(quat)
    feet_in_base = np.einsum("nji,nlj->nli", rot, feet_in_world[None] - base[:, None, :])
    joints = solve_legs(robot, feet_in_base, posture.knees, context="body_shift_table")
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


__all__ = ["body_shift_table", "packaged_robot"]
