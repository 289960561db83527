"""The crawling gait (paper §IV-C, Fig. 13), in the sprawling configuration.

One cycle has the paper's four phases, all feet moving together:

1. the feet push down and lift the body off its wheels;
2. the body moves forward by the walking distance ``d`` on the four feet;
3. the feet lay the body back on its wheels;
4. the feet move forward by ``d`` through the air, while the body rests.

The support alternates between the rectangle of the four feet and the rectangle of the four
wheels, both wide. The stones are unknown to the planner (DESIGN §3), so it plans for the
worst: the body is lifted to clear the case floor plus the largest stone, and the feet aim at
the case floor — they reach below the nominal surface rather than above it, so a foot that
meets a stone early simply stops on it (position control), and the gait does not depend on
where the stones lie.
"""

from __future__ import annotations

import numpy as np

from quadc.gaits.builder import GaitBuilder, GaitError
from quadc.gaits.climbing import EDGE_MARGIN, choose_foothold
from quadc.gaits.transitions import feet_in_the_air, resting_pose
from quadc.mission import Stones
from quadc.robot import LEGS, pitch_quat

#: Walking distance d of one crawling cycle [m].
CRAWL_STRIDE = 0.15
#: Clearance of the lifted body and wheels over the worst-case terrain top [m].
BODY_CLEARANCE = 0.025
#: How far behind its plan a crawling robot may be, for the wheels' lift [m].
CRAWL_LAG = 0.15
#: Least horizontal gap between a resting wheel's rim and an edge [m].
WHEEL_EDGE_MARGIN = 0.05
#: Closest a crawling foot comes to its hip, along x [m] (see :func:`crawl_to`).
CRAWL_NEAR = 0.2
#: A crawling foot aims this fraction of stone_size above a stones case floor [-].
STONE_LOW = 0.5
#: Clearance of the feet in phase 4 over the worst-case top [m].
FEET_CLEARANCE = 0.05


def _lift_height(b: GaitBuilder, x0: float, x1: float) -> float:
    """Lowest base height that carries the body and wheels clear from x0 to x1 [m]."""
    robot = b.robot
    half = robot.body_size[0] / 2
    xs = np.linspace(x0 - half, x1 + half, 200)
    need = float(b.terrain.top(xs).max()) + robot.body_size[2] / 2 + BODY_CLEARANCE
    r = robot.wheel_radius
    for wheel in robot.wheel_in_base:
        # Clear of what lies up to CRAWL_LAG behind the planned path too: a crawl over stones
        # slips back a little each cycle (MuJoCo: 10 cm over a 1.5 m case), and a wheel still
        # over the case's end must not drag into it.
        xs = np.linspace(x0 + wheel[0] - r - CRAWL_LAG, x1 + wheel[0] + r, 100)
        drop = -wheel[2] + r
        need = max(need, float(b.terrain.top(xs).max()) + drop + BODY_CLEARANCE)
    return need


def _wheels_clear_of_edges(b: GaitBuilder, x: float) -> bool:
    """No wheel rests against an edge when the body rests with its centre at x."""
    z, pitch = resting_pose(b, x)
    kin = b.robot.kinematics(
        np.array([[x, 0.0, z]]), pitch_quat(np.array([pitch])), np.zeros((1, 12))
    )
    centres = kin.wheels()[0]
    r = b.robot.wheel_radius + WHEEL_EDGE_MARGIN
    return not any(abs(c[0] - e.x) < r for c in centres for e in b.terrain.edges)


#: A crawling foot keeps this much further from an edge than a walking one [m].
CRAWL_EDGE_EXTRA = 0.05

#: Longest crawling step the wheel placement may stretch to [m].
MAX_CRAWL_STRIDE = 0.2


def _step_length(b: GaitBuilder, x: float, wanted: float, goal_x: float) -> float:
    """The step nearest ``wanted`` after which no wheel rests against an edge.

    Shorter or longer steps are tried, so that the wheels land before an edge and then jump
    it whole; when none is clear (a course that packs edges tighter than a wheel), ``wanted``.
    """
    last = goal_x - x
    candidates = np.arange(0.04, min(MAX_CRAWL_STRIDE, last) + 1e-9, 0.01)
    if last <= MAX_CRAWL_STRIDE:
        candidates = np.append(candidates, last)
    for d in sorted(candidates, key=lambda d: (abs(d - wanted), -d)):
        if _wheels_clear_of_edges(b, x + d):
            return float(d)
    return wanted


def _aim(b: GaitBuilder, leg: int, x: float) -> np.ndarray:
    """Where a crawling foot aims at x: the support surface, or among stones the lowest top.

    Stones stand half to all of ``stone_size`` high: a foot aimed at the lowest top meets a
    stone at most half a size early (a foot pushed into a stone drives its servos to the
    effort limit), and over a hole hangs at most that much above the case floor.
    """
    p = b.foot_on_ground(leg, x)
    seg = int(b.terrain.segment_at(x))
    if seg >= 0 and isinstance(b.terrain.segments[seg], Stones):
        p[2] += STONE_LOW * b.terrain.segments[seg].stone_size
    return p


def crawl_to(b: GaitBuilder, goal_x: float, stride: float = CRAWL_STRIDE) -> None:
    """Crawl until the body centre rests at ``goal_x`` (it starts resting, feet planted).

    Each cycle starts with phase 4 — the feet forward while the body rests — so that a foot
    always travels where it is far from its hip: the front feet between NEAR and NEAR + d
    ahead of their hips, the hind feet between NEAR and NEAR + d behind theirs. A foot rising
    close to its hip would need the thigh past the HFE range, straight up.
    """
    # Feet keep further from edges than walking feet: a sprawled shank slants low over the
    # edge its foot stepped past, and a crawl on stones lags its plan by centimetres.
    margin = b.robot.foot_radius + EDGE_MARGIN + CRAWL_EDGE_EXTRA
    intervals = [(f.x0, f.x1) for f in b.terrain.safe_footholds(margin) if f.x1 > f.x0]
    for _cycle in range(1000):
        x = float(b.stance.base[0])
        if x >= goal_x - 1e-9:
            return
        d = _step_length(b, x, min(stride, goal_x - x), goal_x)
        x_new = x + d
        where = f"x = {x:.3f} m (crawling)"
        targets = {}
        for leg in range(4):
            geo = b.robot.legs[LEGS[leg]]
            offset = CRAWL_NEAR + d if geo.end > 0 else -CRAWL_NEAR
            want = b.hip_x(leg, x) + offset
            fx = choose_foothold(intervals, float(b.stance.feet[leg, 0]), want, 0.45)
            if fx is None:
                raise GaitError(where, f"{LEGS[leg]} has no safe foothold ahead")
            targets[leg] = _aim(b, leg, fx)
        b.add(feet_in_the_air(b, targets, where, gait="crawling", clearance=FEET_CLEARANCE), where)
        z_lift = max(_lift_height(b, x, x_new), float(b.stance.base[2]) + 0.02)
        rest_z, rest_pitch = resting_pose(b, x_new)
        b.move_body(np.array([x, 0.0, z_lift]), 0.0, gait="crawling", body_contact=False)
        b.move_body(np.array([x_new, 0.0, z_lift]), 0.0, gait="crawling", body_contact=False)
        b.move_body(np.array([x_new, 0.0, rest_z]), rest_pitch, gait="crawling", body_contact=True)
    raise GaitError(f"x = {b.stance.base[0]:.3f} m", "the crawl makes no progress")


__all__ = ["BODY_CLEARANCE", "CRAWL_NEAR", "CRAWL_STRIDE", "FEET_CLEARANCE", "crawl_to"]
