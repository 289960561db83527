"""Where the body must stand for the centre of mass to sit where the gait wants it.

The centre of mass is not fixed in the body: the legs carry 32 of the robot's 45 kg, so moving
the body over planted feet moves the CoM by less than the body moves. :func:`base_for_com`
finds the base position that puts the CoM's ground projection on a target by a short
fixed-point iteration (the map is a contraction: the CoM moves about 0.7 as far as the base).
"""

from __future__ import annotations

import numpy as np

from quadc.geometry import convex_hull, polygon_margin
from quadc.ik import solve_legs
from quadc.robot import Robot, quat_to_matrix

_ITERATIONS = 30
_TOLERANCE = 1e-10  # [m]


def com_of_stance(
    robot: Robot,
    base_in_world: np.ndarray,
    quat: np.ndarray,
    feet_in_world: np.ndarray,
    knees: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """CoM (3,) and joints (12,) of the robot with its base at a pose and feet at world points."""
    rot = quat_to_matrix(quat[None])[0]
    feet_in_base = (feet_in_world - base_in_world) @ rot
    joints = solve_legs(robot, feet_in_base, knees)[0]
    kin = robot.kinematics(base_in_world[None], quat[None], joints[None])
    return robot.com(kin)[0], joints


def base_for_com(
    robot: Robot,
    base_in_world: np.ndarray,
    quat: np.ndarray,
    feet_in_world: np.ndarray,
    knees: np.ndarray,
    com_xy: np.ndarray,
) -> np.ndarray:
    """Base position (3,) at the given height and attitude whose CoM projects onto ``com_xy``."""
    base = np.array(base_in_world, dtype=float)
    for _ in range(_ITERATIONS):
        com, _ = com_of_stance(robot, base, quat, feet_in_world, knees)
        error = np.asarray(com_xy) - com[:2]
        base[:2] += error
        if np.abs(error).max() < _TOLERANCE:
            break
    return base


def inset_point(support_xy: np.ndarray, point: np.ndarray, margin: float) -> np.ndarray:
    """The point nearest ``point`` whose margin over the support polygon is at least ``margin``.

    Moves ``point`` perpendicular to the edges it is too close to (a few projections onto the
    inset half-planes, which is exact for one violated edge and converges for two).
    """
    hull = convex_hull(support_xy)
    p = np.asarray(point, dtype=float).copy()
    a = hull
    b = np.roll(hull, -1, axis=0)
    edge = b - a
    normal = np.stack([-edge[:, 1], edge[:, 0]], axis=1) / np.linalg.norm(edge, axis=1)[:, None]
    for _ in range(50):
        signed = np.einsum("ij,ij->i", normal, p - a)
        short = margin - signed
        worst = int(np.argmax(short))
        if short[worst] <= 1e-12:
            break
        p = p + short[worst] * normal[worst]
    if polygon_margin(hull, p) < margin - 1e-9:
        raise ValueError(f"no point has a margin of {margin} m over this support polygon")
    return p


__all__ = ["base_for_com", "com_of_stance", "inset_point"]
