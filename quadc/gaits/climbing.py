"""The climbing gait (paper §IV-B): the walking gait plus body height and pitch from the feet.

The climbing gait is the walking gait of :mod:`quadc.gaits.walking` whose body pose follows the
footholds by the paper's two rules, applied at every body shift with the feet then planted —
so that the parameters (h, Δh1, Δh2, d) adapt cycle by cycle to the stairs and slopes:

* Rule 1: the body's pitch is parallel to the "virtual slope" through the front and hind
  feet: α = arctan(h / L), with h the height of the front feet over the hind feet and L their
  horizontal distance (Eq. 2).
* Rule 2: the body's height is the standard height plus the mean height of the feet.

On level ground both rules give the standard posture, so the walking gait uses them too.
Footholds (:func:`choose_foothold`) keep a margin from every edge and hole and never skip a
tread, a doorsill top or a case: each is stepped on, which is what the paper's robot does.
"""

from __future__ import annotations

import math

import numpy as np

from quadc.configurations import stance_height
from quadc.mission import Slope
from quadc.robot import Robot
from quadc.terrain import Terrain

#: Least horizontal distance from a foot centre to an edge or a hole's rim [m]: the foot
#: sphere's radius plus this. A planted foot rolls as its shank turns (up to ~2.5 cm over a
#: stance of a whole stride, :class:`~quadc.gaits.motion.BodyMove`), so the margin covers
#: that and still keeps the sphere a centimetre or two off a riser when it lifts.
EDGE_MARGIN = 0.05


def body_pose(robot: Robot, feet: np.ndarray) -> tuple[float, float]:
    """Base height [m] and pitch [rad] of the body over planted feet by Rules 1 and 2.

    Args:
        robot: the robot (its standard stance height).
        feet: foot centres in the world (4, 3), LEGS order (LF, RF, LH, RH).

    Returns:
        (base_z, pitch): pitch is the REP-103 rotation about +y, so a body facing uphill has a
        negative pitch (α = -pitch).
    """
    front = feet[:2].mean(axis=0)
    hind = feet[2:].mean(axis=0)
    h = float(front[2] - hind[2])
    # L "is the same as that in the standard configuration" (§IV-B): the hips' spacing.
    length = float(robot.legs["LF"].hip_in_base[0] - robot.legs["LH"].hip_in_base[0])
    alpha = math.atan2(h, length)  # Rule 1, Eq. (2)
    base_z = stance_height(robot) + float(feet[:, 2].mean())  # Rule 2
    return base_z, -alpha


def foothold_intervals(terrain: Terrain, robot: Robot) -> list[tuple[float, float]]:
    """Where a foot centre may stand: the terrain's safe footholds for this robot's feet.

    Also a foot radius from every slope kink: a planted foot rolls as its shank turns, and a
    sphere on a kink touches two faces, so it can roll along neither (on a convex kink it
    leaves the surface, in a concave one it slides).
    """
    margin = robot.foot_radius + EDGE_MARGIN
    safe = [(f.x0, f.x1) for f in terrain.safe_footholds(margin) if f.x1 > f.x0]
    kinks = sorted(
        {x for p in terrain.placed if isinstance(p.segment, Slope) for x in (p.x0, p.x1)}
    )
    r = robot.foot_radius
    out = []
    for x0, x1 in safe:
        start = x0
        for k in kinks:
            if k + r <= start or k - r >= x1:
                continue
            if k - r > start:
                out.append((start, k - r))
            start = max(start, k + r)
        if x1 > start:
            out.append((start, x1))
    return out


def choose_foothold(
    intervals: list[tuple[float, float]],
    current: float,
    desired: float,
    max_step: float,
) -> float | None:
    """The x of the next foothold of a foot now at ``current`` that wants to go to ``desired``.

    The foot lands at ``desired`` when that is safe; otherwise at the nearest safe x. It never
    skips a whole safe interval (each tread, doorsill top and case is stepped on), never goes
    back more than a centimetre and never steps further than ``max_step``. None when no
    foothold is within reach.
    """
    lo, hi = current - 0.01, current + max_step
    candidates: list[float] = []
    for x0, x1 in intervals:
        a, b = max(x0, lo), min(x1, hi)
        if a > b:
            continue
        if x0 > current + 1e-9 and x1 < desired:
            # A whole interval between here and the wish: step on it, as far as it allows.
            return b
        candidates.append(min(max(desired, a), b))
    if not candidates:
        return None
    return min(candidates, key=lambda x: (abs(x - desired), -x))


__all__ = ["EDGE_MARGIN", "body_pose", "choose_foothold", "foothold_intervals"]
