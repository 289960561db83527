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

The rests between cycles are planned over the whole crawl at once (:func:`rest_positions`),
so that no wheel is laid on or beside an edge of the case: a wheel must jump an edge whole.
"""

from __future__ import annotations

import math

import numpy as np

from quadc.gaits.builder import GaitBuilder, GaitError
from quadc.gaits.climbing import EDGE_MARGIN, choose_foothold
from quadc.gaits.transitions import feet_in_the_air, resting_pose, resting_poses, wheel_x
from quadc.mission import Stones
from quadc.robot import LEGS

#: Walking distance d of one crawling cycle [m].
CRAWL_STRIDE = 0.15
#: Clearance of the lifted body and wheels over the worst-case terrain top [m].
BODY_CLEARANCE = 0.025
#: How far behind its plan a crawling robot may be, for the wheels' lift [m].
CRAWL_LAG = 0.15
#: Least horizontal gap between a resting wheel's rim and an edge it has not reached [m].
WHEEL_EDGE_MARGIN_BEFORE = 0.01
#: ... and an edge it has passed [m] (see :func:`_wheel_intrusion`): as much as one step can
#: jump. A wheel crosses 2 radii + both margins in one step, plus ~2 cm where the body pitches
#: on or off a case 8 cm high (its wheels sit 0.12 m below the base): 0.197 m of the 0.2.
WHEEL_EDGE_MARGIN_PAST = 0.065
#: Closest a crawling foot comes to its hip, along x [m] (see :func:`crawl_to`).
CRAWL_NEAR = 0.2
#: Longest step of a crawling foot [m].
MAX_FOOT_STEP = 0.45
#: A crawling foot aims this fraction of stone_size above a stones case floor [-].
STONE_LOW = 0.5
#: Clearance of the feet in phase 4 over the worst-case top [m].
FEET_CLEARANCE = 0.05
#: ... and the least accepted where that is beyond the legs' range [m]: a front foot that
#: crosses onto a case from close behind its edge (its foothold held back by the edge) rises
#: near its hip, where the sprawled thigh meets its HFE stop.
FEET_CLEARANCE_LEAST = 0.03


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


#: Steepest resting pitch :func:`_wheel_intrusion` allows for when it looks for rests whose
#: wheels might come near an edge [rad] (over an 8 cm case's end the body rests at 10.5°).
_REST_PITCH_BOUND = math.radians(30.0)


def _wheel_intrusion(b: GaitBuilder, x: np.ndarray) -> np.ndarray:
    """How far the resting wheels reach into the zones they must keep clear of edges (N,) [m].

    With the body's centre at x (N,), each wheel's rim keeps :data:`WHEEL_EDGE_MARGIN_BEFORE`
    from an edge it has not reached yet and :data:`WHEEL_EDGE_MARGIN_PAST` from one it has
    passed; 0 where every wheel is clear. The margin past an edge is the larger: a crawl lags
    its plan (its feet slip back on stones), so a wheel lands behind where it was planned —
    further from an edge ahead, but back towards, or onto, one just passed.
    """
    x = np.asarray(x, dtype=float)
    r = b.robot.wheel_radius
    zones = [
        (e.x - r - WHEEL_EDGE_MARGIN_BEFORE, e.x + r + WHEEL_EDGE_MARGIN_PAST)
        for e in b.terrain.edges
    ]
    wheels = b.robot.wheel_in_base
    # Where the body pitches, its wheels move along x by up to this much: a rest whose level
    # wheels are further from every zone needs no resting pose.
    reach = float(
        np.max(
            np.abs(wheels[:, 2]) * math.sin(_REST_PITCH_BOUND)
            + np.abs(wheels[:, 0]) * (1.0 - math.cos(_REST_PITCH_BOUND))
        )
    )
    level = x[:, None] + wheels[:, 0]
    near = np.zeros(x.shape, dtype=bool)
    for lo, hi in zones:
        near |= ((level > lo - reach) & (level < hi + reach)).any(axis=1)
    worst = np.zeros(x.shape)
    if not near.any():
        return worst
    _z, pitch = resting_poses(b, x[near])
    deepest = np.zeros(pitch.shape)
    for k in range(wheels.shape[0]):
        centre = wheel_x(b, k, x[near], pitch)
        for lo, hi in zones:
            inside = (lo < centre) & (centre < hi)
            deepest = np.where(
                inside, np.maximum(deepest, np.minimum(centre - lo, hi - centre)), deepest
            )
    worst[near] = np.where(np.isfinite(pitch), deepest, np.inf)  # no rest over a gap
    return worst


#: A crawling foot keeps this much further from an edge than a walking one [m].
CRAWL_EDGE_EXTRA = 0.05

#: Shortest and longest crawling steps the wheel placement may choose [m].
MIN_CRAWL_STRIDE = 0.04
MAX_CRAWL_STRIDE = 0.2
#: Grid on which :func:`rest_positions` lays the body's rests [m]: fine enough that a step of
#: MAX_CRAWL_STRIDE still jumps a zone (0.197 m wide where the body pitches 10.5°).
REST_GRID = 0.002


def rest_positions(b: GaitBuilder, x0: float, goal_x: float, stride: float) -> list[float]:
    """Where the body rests between crawling cycles, from x0 (excluded) to goal_x (included).

    The steps are chosen over the whole crawl at once, by dynamic programming over rests on a
    :data:`REST_GRID` grid from x0: each step between :data:`MIN_CRAWL_STRIDE` and
    :data:`MAX_CRAWL_STRIDE` (the last one may be shorter). First no wheel rests against an
    edge (:func:`_wheel_intrusion`; where edges are packed tighter than a step, the rests
    reaching least into their zones, summed in squares), then the steps are as near
    ``stride`` as they can be (the sum of squared differences, a short last step free). A
    wheel must jump an edge's zone, 2 radii plus both margins, in one step; chosen one step
    at a time, the steps cannot see a zone coming and push a wheel onto its edge.
    """
    if goal_x <= x0 + 1e-9:
        return []
    n = math.floor((goal_x - x0) / REST_GRID + 1e-9)
    xs = x0 + REST_GRID * np.arange(n + 1)
    if goal_x - xs[-1] > 1e-9:
        xs = np.append(xs, goal_x)
    else:
        xs[-1] = goal_x
    last = xs.size - 1
    intrusion = np.concatenate([[0.0], _wheel_intrusion(b, xs[1:]) ** 2])
    # Cost of the best way to each rest: (intrusion, deviation), compared in that order.
    bad = np.full(xs.size, np.inf)
    dev = np.full(xs.size, np.inf)
    prev = np.full(xs.size, -1)
    bad[0] = dev[0] = 0.0
    for j in range(1, xs.size):
        d = xs[j] - xs[:j]
        low = 1e-9 if j == last else MIN_CRAWL_STRIDE - 1e-9
        ok = (d >= low) & (d <= MAX_CRAWL_STRIDE + 1e-9) & np.isfinite(bad[:j])
        if not ok.any():
            continue
        step = np.maximum(d - stride, 0.0) if j == last else d - stride
        least = np.where(ok, bad[:j], np.inf)
        ok &= least <= least.min() + 1e-12
        total = np.where(ok, dev[:j] + step**2, np.inf)
        i = int(np.argmin(total))
        bad[j], dev[j], prev[j] = bad[i] + intrusion[j], total[i], i
    if not np.isfinite(bad[last]):
        raise GaitError(f"x = {x0:.3f} m (crawling)", "no sequence of steps reaches the goal")
    rests = []
    j = last
    while j > 0:
        rests.append(float(xs[j]))
        j = int(prev[j])
    return rests[::-1]


def _aim(b: GaitBuilder, leg: int, x: float) -> np.ndarray:
    """Where a crawling foot aims at x: the support surface, or among stones the lowest top.

    Stones stand half to all of ``stone_size`` high: a foot aimed at the lowest top meets a
    stone at most half a size early (a foot pushed into a stone drives its servos to the
    effort limit), and over a hole hangs at most that much above the case floor.
    """
    p = b.foot_on_ground(leg, x)
    seg = int(b.terrain.segment_at(x))
    segment = b.terrain.segments[seg] if seg >= 0 else None
    if isinstance(segment, Stones):
        p[2] += STONE_LOW * segment.stone_size
    return p


def crawl_to(b: GaitBuilder, goal_x: float, stride: float = CRAWL_STRIDE) -> None:
    """Crawl until the body centre rests at ``goal_x`` (it starts resting, feet planted).

    Each cycle starts with phase 4 — the feet forward while the body rests — so that a foot
    always travels where it is far from its hip: the front feet between NEAR and NEAR + d
    ahead of their hips, the hind feet between NEAR and NEAR + d behind theirs. A foot rising
    close to its hip would need the thigh past the HFE range, straight up. A front foot that
    would step off a stones case where its shank, slanting back, cannot clear the stones
    goes further ahead, or stays on the case for one more cycle (:data:`EXIT_PUSHES`).
    """
    # Feet keep further from edges than walking feet: a sprawled shank slants low over the
    # edge its foot stepped past, and a crawl on stones lags its plan by centimetres.
    margin = b.robot.foot_radius + EDGE_MARGIN + CRAWL_EDGE_EXTRA
    intervals = [(f.x0, f.x1) for f in b.terrain.safe_footholds(margin) if f.x1 > f.x0]
    for x_new in rest_positions(b, float(b.stance.base[0]), goal_x, stride):
        where = f"x = {float(b.stance.base[0]):.3f} m (crawling)"
        mark = b.mark()
        first: GaitError | None = None
        for push in EXIT_PUSHES:
            try:
                _cycle(b, intervals, x_new, push, where)
                break
            except GaitError as err:
                b.undo(mark)
                if first is None:
                    first = err
                    if not _targets(b, intervals, x_new, 0.0, where)[1]:
                        raise  # no front foot steps off a stones case: nothing to push
        else:
            assert first is not None
            raise first
        b.settle()


#: How much further ahead the front feet that step off a stones case are put, in turn, when
#: a cycle cannot be planned with them where they want to be [m]; at last (None) they stay on
#: the case. A sprawled front foot just past the case slants its shank back over the stones,
#: which it must clear (the planner's leg clearance holds a loaded foot off a case so, as the
#: checker and the physics do); a foot among the stones may touch them.
EXIT_PUSHES: tuple[float | None, ...] = (0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12, None)
#: How far behind a stones case's end a foothold counts as stepping off it [m]: about the
#: horizontal reach of a sprawled shank.
EXIT_REACH = 0.3


def _targets(
    b: GaitBuilder,
    intervals: list[tuple[float, float]],
    x_new: float,
    push: float | None,
    where: str,
) -> tuple[dict[int, np.ndarray], bool]:
    """The feet's targets of the cycle to ``x_new``, and whether some front foot steps off a
    stones case: such a foot goes ``push`` further ahead, or with None stays on the case, as
    near its end as its margin allows."""
    x = float(b.stance.base[0])
    stones_ends = [p.x1 for p in b.terrain.placed if isinstance(p.segment, Stones)]
    targets = {}
    exits = False
    for leg in range(4):
        front = b.robot.legs[LEGS[leg]].end > 0
        offset = CRAWL_NEAR + (x_new - x) if front else -CRAWL_NEAR
        current = float(b.stance.feet[leg, 0])
        fx = choose_foothold(intervals, current, b.hip_x(leg, x) + offset, MAX_FOOT_STEP)
        end = None
        if front and fx is not None:
            end = next((e for e in stones_ends if 0.0 <= fx - e <= EXIT_REACH), None)
        if fx is not None and end is not None:
            exits = True
            if push is None:
                on_case = [iv for iv in intervals if iv[1] <= end]
                fx = choose_foothold(on_case, current, end, MAX_FOOT_STEP)
            elif push > 0.0:
                fx = choose_foothold(intervals, current, fx + push, MAX_FOOT_STEP + push)
        if fx is None:
            raise GaitError(where, f"{LEGS[leg]} has no safe foothold ahead")
        targets[leg] = _aim(b, leg, fx)
    return targets, exits


def _cycle(
    b: GaitBuilder,
    intervals: list[tuple[float, float]],
    x_new: float,
    push: float | None,
    where: str,
) -> None:
    """One crawling cycle to the rest at ``x_new``: phase 4, then phases 1-3 (see
    :func:`_targets` for ``push``)."""
    x = float(b.stance.base[0])
    targets, _ = _targets(b, intervals, x_new, push, where)
    b.add(
        feet_in_the_air(
            b,
            targets,
            where,
            gait="crawling",
            clearance=FEET_CLEARANCE,
            least=FEET_CLEARANCE_LEAST,
        ),
        where,
    )
    z_lift = max(_lift_height(b, x, x_new), float(b.stance.base[2]) + 0.02)
    rest_z, rest_pitch = resting_pose(b, x_new, where)
    b.move_body(np.array([x, 0.0, z_lift]), 0.0, gait="crawling", body_contact=False)
    b.move_body(np.array([x_new, 0.0, z_lift]), 0.0, gait="crawling", body_contact=False)
    b.move_body(np.array([x_new, 0.0, rest_z]), rest_pitch, gait="crawling", body_contact=True)


__all__ = [
    "BODY_CLEARANCE",
    "CRAWL_NEAR",
    "CRAWL_STRIDE",
    "FEET_CLEARANCE",
    "FEET_CLEARANCE_LEAST",
    "crawl_to",
    "rest_positions",
]
