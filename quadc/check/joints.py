"""Joint limits: position, speed and acceleration of the sampled table (DESIGN §6).

- ``joint_limit``: a joint outside its URDF position range. Angles are never wrapped: the
  HAA's 360° range has hard stops at ±180°, so +179° to −179° is a 358° move (and, in one
  sample period, a ``joint_speed`` violation), not a 2° one.
- ``joint_speed``: the finite difference of two consecutive rows above the URDF velocity
  limit (15 rpm), with :attr:`~quadc.limits.Thresholds.speed_tolerance`. A sample is
  flagged when either interval next to it is too fast.
- ``joint_accel``: the second difference above :attr:`~quadc.limits.Thresholds.joint_accel`.
  The robot is at rest before the first row and after the last (DESIGN §4), so the table is
  padded with a copy of its first and last rows: a table that starts or ends in motion shows
  as an acceleration violation there.
"""

from __future__ import annotations

import math

import numpy as np

from quadc.check.context import CheckContext
from quadc.check.violation import CheckResult, Violation, grouped

KINDS = ("joint_limit", "joint_speed", "joint_accel")


def _rpm(speed: float) -> float:
    return speed * 60.0 / (2.0 * math.pi)


def check(ctx: CheckContext) -> CheckResult:
    """Check position, speed and acceleration limits of every joint."""
    q = ctx.trajectory.joints
    robot, th, time, dt = ctx.robot, ctx.thresholds, ctx.time, ctx.dt
    names = robot.joint_names
    lower, upper = robot.lower, robot.upper
    v_max = robot.velocity_limit
    a_max = th.joint_accel

    step = np.diff(q, axis=0)  # (N-1, 12) [rad]
    speed_interval = np.abs(step) / dt
    speed = np.zeros_like(q)
    speed[1:] = speed_interval
    speed[:-1] = np.maximum(speed[:-1], speed_interval)
    jump = np.zeros_like(q)  # the larger step next to each sample [rad], for messages
    jump[1:] = np.abs(step)
    jump[:-1] = np.maximum(jump[:-1], np.abs(step))

    padded = np.concatenate([q[:1], q, q[-1:]])
    accel = np.abs(padded[2:] - 2.0 * padded[1:-1] + padded[:-2]) / (dt * dt)

    outside = np.maximum(lower - q, q - upper)  # > 0 outside the range [rad]
    violations: list[Violation] = []
    for j, name in enumerate(names):
        lo, hi = float(lower[j]), float(upper[j])

        def limit_message(
            k: int, j: int = j, name: str = name, lo: float = lo, hi: float = hi
        ) -> str:
            value = float(q[k, j])
            return (
                f"{name} at {math.degrees(value):+.1f}° ({value:+.4f} rad) is outside its range "
                f"{math.degrees(lo):+.1f}..{math.degrees(hi):+.1f}° (angles are not wrapped)"
            )

        mask = outside[:, j] > 0
        violations += grouped(
            "joint_limit",
            time,
            mask,
            q[:, j],
            np.where(q[:, j] < lo, lo, hi),
            limit_message,
            joint=name,
            severity=outside[:, j],
        )

        limit_v = float(v_max[j]) * (1.0 + th.speed_tolerance)

        def speed_message(k: int, j: int = j, name: str = name) -> str:
            text = (
                f"{name} moves at {speed[k, j]:.3f} rad/s ({_rpm(speed[k, j]):.1f} rpm); the "
                f"limit is {v_max[j]:.4f} rad/s ({_rpm(v_max[j]):.0f} rpm)"
            )
            if jump[k, j] > math.pi:
                text += (
                    f"; a jump of {math.degrees(jump[k, j]):.0f}° in one sample (joints have "
                    "hard stops and are never wrapped)"
                )
            return text

        violations += grouped(
            "joint_speed",
            time,
            speed[:, j] > limit_v,
            speed[:, j],
            float(v_max[j]),
            speed_message,
            joint=name,
        )

        def accel_message(k: int, j: int = j, name: str = name) -> str:
            text = f"{name} accelerates at {accel[k, j]:.2f} rad/s²; the limit is {a_max:g} rad/s²"
            if k in (0, ctx.n - 1):
                text += " (a table starts and ends at rest)"
            return text

        violations += grouped(
            "joint_accel",
            time,
            accel[:, j] > a_max * (1.0 + th.accel_tolerance),
            accel[:, j],
            a_max,
            accel_message,
            joint=name,
        )

    margin = np.minimum(q - lower, upper - q).min(axis=1)
    speed_fraction = (speed / v_max).max(axis=1)
    accel_fraction = accel.max(axis=1) / a_max
    return CheckResult(
        violations=violations,
        summary={
            "max_speed_fraction": float(speed_fraction.max()),
            "max_accel_fraction": float(accel_fraction.max()),
            "min_joint_limit_margin": float(margin.min()),
        },
        series={
            "speed_fraction": speed_fraction,
            "accel_fraction": accel_fraction,
            "joint_limit_margin": margin,
        },
    )


__all__ = ["KINDS", "check"]
