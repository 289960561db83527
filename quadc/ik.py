"""Leg inverse kinematics for both knee branches, and the knee flip of Eq. (1).

A leg is HAA about x, then a lateral offset, then HFE and KFE about y (DESIGN §2). With
``D`` the signed lateral offset of the foot's plane from the HAA axis and ``l1, l2`` the thigh
and shank lengths — all read from the loaded :class:`~quadc.robot.Robot` — a foot target
``p`` relative to the HAA joint is solved in closed form:

* HAA: the foot's plane is at distance ``D`` from the HAA axis, so in the hip's y–z plane
  ``(p_y, p_z) = R_x(q1) (D, ∓s)`` with ``s = sqrt(p_y² + p_z² - D²)``; of the two solutions
  the one with HAA nearest zero is taken (the leg plane upright: every configuration of
  Table II, and continuous when a sprawled foot rises past its hip).
* KFE: ``cos q3 = (r² - l1² - l2²) / (2 l1 l2)`` with ``r`` the span in the leg plane; the
  sign of ``q3`` is the knee direction (DESIGN §2: KFE > 0 bends the knee forward).
* HFE: ``q2 = atan2(-x, -z) - atan2(l2 sin q3, l1 + l2 cos q3)`` with ``z = ∓s`` in the plane.

Unreachable targets raise :class:`~quadc.exceptions.UnreachableError`, answers outside the
joint limits :class:`~quadc.exceptions.JointLimitError`; nothing is clamped and no NaN leaves.
"""

from __future__ import annotations

import enum
import math
import weakref

import numpy as np

from quadc.exceptions import JointLimitError, UnreachableError
from quadc.jit import njit
from quadc.robot import LEGS, Leg, Robot

# Reach is tested with this slack so that a target computed by FK of a legal posture
# (a stretched leg, say) is not refused for a rounding error [m].
_REACH_SLACK = 1e-12


class Knee(enum.IntEnum):
    """The direction a knee bends: the sign of KFE (DESIGN §2)."""

    FORWARD = 1
    BACKWARD = -1

    @property
    def label(self) -> str:
        return self.name.lower()


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    wrapped = np.mod(angle + np.pi, 2 * np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


def leg_fk(leg: Leg, joints: np.ndarray) -> np.ndarray:
    """Foot centre relative to the HAA joint (N, 3) for leg joints (N, 3) [m]."""
    q = np.atleast_2d(joints)
    q1, q2, q3 = q[:, 0], q[:, 1], q[:, 2]
    l1, l2, d = leg.thigh, leg.shank, leg.lateral
    x = -l1 * np.sin(q2) - l2 * np.sin(q2 + q3)
    z = -l1 * np.cos(q2) - l2 * np.cos(q2 + q3)
    y_hip = d * np.cos(q1) - z * np.sin(q1)
    z_hip = d * np.sin(q1) + z * np.cos(q1)
    return np.stack([x, y_hip, z_hip], axis=1)


def leg_ik(
    leg: Leg,
    foot_in_hip: np.ndarray,
    knee: Knee | np.ndarray,
    *,
    context: str = "",
    check_limits: bool = True,
) -> np.ndarray:
    """Joint angles (N, 3) that put the foot centre at ``foot_in_hip`` (N, 3).

    Args:
        leg: the leg's geometry (``robot.legs[name]``).
        foot_in_hip: foot centre relative to the HAA joint, base axes [m].
        knee: the knee direction, one for all targets or one per target (+1/-1).
        context: prefix for error messages (e.g. the time or the plan step).
        check_limits: raise when an answer is outside the joint limits.

    Raises:
        UnreachableError: a target is outside the reach of the leg.
        JointLimitError: an answer is outside the joint limits.
    """
    p = np.atleast_2d(np.asarray(foot_in_hip, dtype=float))
    sign = np.broadcast_to(np.asarray(knee, dtype=float), (p.shape[0],))
    l1, l2, d = leg.thigh, leg.shank, leg.lateral
    r_min, r_max = leg.reach
    radial2 = p[:, 1] ** 2 + p[:, 2] ** 2 - d * d
    s = np.sqrt(np.maximum(radial2, 0.0))
    span = np.sqrt(p[:, 0] ** 2 + np.maximum(radial2, 0.0))
    bad = (radial2 < 0) | (span > r_max + _REACH_SLACK) | (span < r_min - _REACH_SLACK)
    bad |= ~np.isfinite(p).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        where = f"{context} (target {k})" if context and p.shape[0] > 1 else context
        span_k = float(span[k]) if radial2[k] >= 0 else float("nan")
        raise UnreachableError(leg.name, p[k], span_k, (r_min, r_max), context=where)
    # Two HAA solutions: the leg plane with the foot below the hip (in-plane z = -s) or above
    # it (+s). Take the one with HAA nearest zero: for feet in their standard lateral plane
    # it is continuous as a foot rises past its hip (sprawling), and it is the "below"
    # solution of every standing posture.
    below = _wrap(np.arctan2(p[:, 2], p[:, 1]) - np.arctan2(-s, d))
    above = _wrap(np.arctan2(p[:, 2], p[:, 1]) - np.arctan2(s, d))
    use_above = np.abs(above) < np.abs(below) - 1e-12
    q1 = np.where(use_above, above, below)
    z_leg = np.where(use_above, s, -s)
    cos3 = (span * span - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    q3 = sign * np.arccos(np.clip(cos3, -1.0, 1.0))  # |cos3| <= 1 holds by the reach test
    q2 = _wrap(np.arctan2(-p[:, 0], -z_leg) - np.arctan2(l2 * np.sin(q3), l1 + l2 * np.cos(q3)))
    out = np.stack([q1, q2, q3], axis=1)
    if check_limits:
        check_leg_limits(leg, out, context=context)
    return out


def check_leg_limits(leg: Leg, joints: np.ndarray, *, context: str = "") -> None:
    """Raise :class:`JointLimitError` for the first leg joint value outside its limits."""
    q = np.atleast_2d(joints)
    outside = (q < leg.lower - 1e-12) | (q > leg.upper + 1e-12)
    if outside.any():
        k, j = (int(v) for v in np.argwhere(outside)[0])
        where = f"{context} (target {k})" if context and q.shape[0] > 1 else context
        raise JointLimitError(
            leg.joints[j],
            float(q[k, j]),
            (float(leg.lower[j]), float(leg.upper[j])),
            context=where,
        )


def knee_flip(hfe: np.ndarray, kfe: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (1) of the paper: the other knee branch for the same foot position.

    θ2' = θ2 + θ3, θ3' = -θ3. Exact for equal thigh and shank (THU-QUAD II: both 0.3 m, the
    "rhombus" of Fig. 8); :func:`knee_flip_general` holds for any lengths.
    """
    hfe = np.asarray(hfe, dtype=float)
    kfe = np.asarray(kfe, dtype=float)
    return _wrap(hfe + kfe), -kfe


def knee_flip_general(leg: Leg, hfe: np.ndarray, kfe: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The other knee branch for any thigh and shank lengths: θ2' = θ2 + 2γ, θ3' = -θ3.

    γ = atan2(l2 sin θ3, l1 + l2 cos θ3) is the angle between the thigh and the hip–foot line;
    for l1 = l2 it is θ3 / 2 and this is Eq. (1).
    """
    hfe = np.asarray(hfe, dtype=float)
    kfe = np.asarray(kfe, dtype=float)
    gamma = np.arctan2(leg.shank * np.sin(kfe), leg.thigh + leg.shank * np.cos(kfe))
    return _wrap(hfe + 2 * gamma), -kfe


def knee_of(kfe: np.ndarray) -> np.ndarray:
    """Knee direction (+1 forward, -1 backward) of KFE angles; a straight knee counts forward."""
    return np.where(np.asarray(kfe) >= 0, 1, -1)


@njit(cache=True)
def _wrap_scalar(angle: float) -> float:
    wrapped = (angle + math.pi) % (2 * math.pi) - math.pi
    return math.pi if wrapped == -math.pi else wrapped


@njit(cache=True)
def _solve_feet(
    feet: np.ndarray, knees: np.ndarray, legs: np.ndarray, slack: float
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`leg_ik` for the four legs of N samples at once, compiled.

    ``legs`` (4, 14) holds each leg's HAA position in the base (3), thigh, shank, lateral
    offset, shortest and longest reach, then its joints' lower (3) and upper (3) limits.
    Returns the angles (N, 12) and which targets are out of reach or have an answer outside
    the limits (N, 4), for :func:`solve_legs` to report.
    """
    n = feet.shape[0]
    out = np.empty((n, 12))
    bad = np.zeros((n, 4), dtype=np.bool_)
    for k in range(n):
        for i in range(4):
            x = feet[k, i, 0] - legs[i, 0]
            y = feet[k, i, 1] - legs[i, 1]
            z = feet[k, i, 2] - legs[i, 2]
            l1, l2, d, r_min, r_max = legs[i, 3], legs[i, 4], legs[i, 5], legs[i, 6], legs[i, 7]
            radial2 = y * y + z * z - d * d
            s = math.sqrt(max(radial2, 0.0))
            span = math.sqrt(x * x + max(radial2, 0.0))
            finite = math.isfinite(x) and math.isfinite(y) and math.isfinite(z)
            if radial2 < 0 or span > r_max + slack or span < r_min - slack or not finite:
                bad[k, i] = True
                out[k, 3 * i : 3 * i + 3] = 0.0
                continue
            below = _wrap_scalar(math.atan2(z, y) - math.atan2(-s, d))
            above = _wrap_scalar(math.atan2(z, y) - math.atan2(s, d))
            if abs(above) < abs(below) - 1e-12:
                q1, z_leg = above, s
            else:
                q1, z_leg = below, -s
            cos3 = (span * span - l1 * l1 - l2 * l2) / (2 * l1 * l2)
            q3 = knees[k, i] * math.acos(min(max(cos3, -1.0), 1.0))
            q2 = _wrap_scalar(
                math.atan2(-x, -z_leg) - math.atan2(l2 * math.sin(q3), l1 + l2 * math.cos(q3))
            )
            out[k, 3 * i], out[k, 3 * i + 1], out[k, 3 * i + 2] = q1, q2, q3
            for j, q in enumerate((q1, q2, q3)):
                if q < legs[i, 8 + j] - 1e-12 or q > legs[i, 11 + j] + 1e-12:
                    bad[k, i] = True
    return out, bad


def solve_legs(
    robot: Robot,
    feet_in_base: np.ndarray,
    knees: np.ndarray,
    *,
    context: str = "",
) -> np.ndarray:
    """Canonical joint angles (N, 12) for foot centres in the base frame (N, 4, 3).

    The closed form of :func:`leg_ik` for all four legs in one compiled pass; a target out of
    reach or an answer outside the joint limits raises as :func:`leg_ik` does.

    Args:
        robot: the robot.
        feet_in_base: foot centres, legs in :data:`~quadc.robot.LEGS` order [m].
        knees: knee directions, (4,) or (N, 4), +1 forward / -1 backward.
        context: prefix for error messages.
    """
    feet = np.asarray(feet_in_base, dtype=float)
    if feet.ndim == 2:
        feet = feet[None]
    knees = np.broadcast_to(np.asarray(knees, dtype=float), (feet.shape[0], 4))
    out, bad = _solve_feet(
        np.ascontiguousarray(feet), np.ascontiguousarray(knees), _leg_table(robot), _REACH_SLACK
    )
    if bad.any():  # the leg-by-leg solver raises with its message
        for i, name in enumerate(LEGS):
            leg = robot.legs[name]
            leg_ik(leg, feet[:, i] - leg.hip_in_base, knees[:, i], context=context)
        raise AssertionError("the compiled IK refused a target that leg_ik solves")
    return out


_LEG_TABLES: weakref.WeakKeyDictionary[Robot, np.ndarray] = weakref.WeakKeyDictionary()


def _leg_table(robot: Robot) -> np.ndarray:
    """The legs' geometry as :func:`_solve_feet` takes it (4, 14), one per robot."""
    table = _LEG_TABLES.get(robot)
    if table is None:
        table = np.array(
            [
                [*robot.legs[name].hip_in_base, robot.legs[name].thigh, robot.legs[name].shank]
                + [robot.legs[name].lateral, *robot.legs[name].reach]
                + [*robot.legs[name].lower, *robot.legs[name].upper]
                for name in LEGS
            ],
            dtype=float,
        )
        _LEG_TABLES[robot] = table
    return table


__all__ = [
    "Knee",
    "check_leg_limits",
    "knee_flip",
    "knee_flip_general",
    "knee_of",
    "leg_fk",
    "leg_ik",
    "solve_legs",
]
