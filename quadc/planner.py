"""Terrain → Plan: the paper's rules choose configurations, gaits and gait parameters.

The rules (paper §III, Fig. 6 and §IV, Fig. 10), as applied here:

* Principle 1 — structured terrain (flat, stairs, slope, doorsill, gap, sand) is taken in a
  mammal configuration; the knee bends "to the downstairs or downhill direction". Before the
  front feet step onto stairs or a slope going up the robot switches to backward_standing;
  going down, to forward_standing (Fig. 17: backward up the stairs, forward on the platform
  for the slope down, no U-turn). Over a doorsill each leg bends its knee backward to step up
  and forward to step down, which gives the paper's backward → outward → forward (Fig. 15).
* Principle 2 — irregular terrain (stones) is crawled in the sprawling configuration, reached
  through outward_standing (Fig. 7) on the level ground before it and left after it.
* Gaits (Fig. 10): the walking gait on flat ground, sand (with a higher leg swing, §V-B) and
  gaps (footholds on both sides); the climbing gait — walking with body height and pitch by
  Rules 1 and 2 — on stairs, slopes and doorsills; crawling on stones.

The plan is a list of actions the gait builders carry out, plus per-segment gait parameters
for the summary.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from quadc.configurations import SPRAWL_REACH_FRACTION, Configuration
from quadc.gaits.builder import REPLAY_CREEP, SWING_CLEARANCE
from quadc.gaits.crawling import CRAWL_STRIDE
from quadc.gaits.transitions import SPREAD
from quadc.gaits.walking import WalkParams
from quadc.mission import Doorsill, Gap, Mission, Sand, Segment, Slope, Stairs, Stones
from quadc.robot import Robot
from quadc.terrain import Terrain

#: Walking distance d on level ground [m].
FLAT_STRIDE = 0.25
#: Walking distance on slopes [m].
SLOPE_STRIDE = 0.2
#: Walking distance on sand (shorter steps, higher swing: §V-B) [m].
SAND_STRIDE = 0.2
#: Swing clearance on sand [m]: "increased leg-swing height" (§V-B).
SAND_CLEARANCE = 0.10
#: Longest single step of a foot; across a gap [m].
MAX_STEP = 0.32
GAP_MAX_STEP = 0.42
#: How far around the body the terrain decides the gait parameters [m].
LOOK_BEHIND = 0.55
LOOK_AHEAD = 0.75
#: Clearance between the sprawled feet and the stones case when switching [m].
SPRAWL_MARGIN = 0.07
#: Least distance from a foot to an edge for the shank, sloping down to it from a knee that
#: overhangs the edge, to clear a stones case or a sand rim [m].
SHANK_EDGE_CLEARANCE = 0.12


@dataclass(frozen=True)
class Action:
    """One step of the plan.

    Attributes:
        kind: ``walk``, ``switch``, ``to_sprawling``, ``crawl`` or ``from_sprawling``.
        x: where the action ends (walk, crawl) or happens (switches) — the body centre [m].
        configuration: the target of a ``switch``.
        creep: how far ahead of its plan a ``to_sprawling`` allows the robot to arrive [m]
            (:func:`creep_ahead`).
    """

    kind: str
    x: float
    configuration: Configuration | None = None
    creep: float = 0.0


@dataclass(frozen=True)
class SegmentParams:
    """Gait parameters chosen for one mission segment (for the summary)."""

    segment: Segment
    gait: str
    configuration: str
    stride: float
    clearance: float


@dataclass
class Plan:
    """The actions, and the parameters chosen per segment."""

    actions: list[Action] = field(default_factory=list)
    segments: list[SegmentParams] = field(default_factory=list)


def _sprawl_zones(terrain: Terrain) -> list[tuple[float, float]]:
    """x spans of stones cases, merged when they touch."""
    zones: list[tuple[float, float]] = []
    for placed in terrain.placed:
        if isinstance(placed.segment, Stones):
            if zones and abs(zones[-1][1] - placed.x0) < 1e-9:
                zones[-1] = (zones[-1][0], placed.x1)
            else:
                zones.append((placed.x0, placed.x1))
    return zones


def walk_params(
    terrain: Terrain, x: float, behind: float = LOOK_BEHIND, ahead: float = LOOK_AHEAD
) -> WalkParams:
    """Gait parameters for a walking cycle with the body centre at x.

    The segments within ``behind`` and ``ahead`` of x decide them (both 0: the segment at x).
    """
    near = [p for p in terrain.placed if p.x1 > x - behind and p.x0 < x + ahead]
    stride, clearance, max_step, gait = FLAT_STRIDE, SWING_CLEARANCE, MAX_STEP, "walking"
    for placed in near:
        seg = placed.segment
        if isinstance(seg, Stairs):
            stride = min(stride, max(seg.run, 0.12))
            gait = "climbing"
        elif isinstance(seg, Slope):
            stride = min(stride, SLOPE_STRIDE)
            gait = "climbing"
        elif isinstance(seg, Doorsill):
            stride = min(stride, 0.2)
            gait = "climbing"
        elif isinstance(seg, Sand):
            stride = min(stride, SAND_STRIDE)
            clearance = max(clearance, SAND_CLEARANCE)
        elif isinstance(seg, Gap):
            max_step = max(max_step, GAP_MAX_STEP)
    return WalkParams(stride=stride, max_step=max_step, clearance=clearance, gait=gait)


def creep_ahead(terrain: Terrain, x: float) -> float:
    """How far ahead of its plan the robot may come to ``x`` [m]: REPLAY_CREEP if it walks
    there with its knees forward, else 0.

    It walks with them forward after a descent (stairs or a slope down, or a doorsill, stepped
    off knee by knee) until a climb or a sand case turns them backward (:func:`switch_for`);
    knees forward, the replay creeps ahead of its plan by about 1.5 cm per metre, more going
    down. After four stairs down and 1.5 m of flat the body came to a stones case 5.3 cm
    ahead, and the front shanks met the case's stones and its wall. Knees backward it lags a
    little, and a crawl lags (CRAWL_CREEP); from a crawl the robot stands up outward.
    """
    forward = False
    for placed in terrain.placed:
        if placed.x0 >= x:
            break
        seg = placed.segment
        if isinstance(seg, Doorsill):
            forward = True
        elif isinstance(seg, Stairs | Slope):
            forward = seg.level_change < 0
        elif isinstance(seg, Sand | Stones):
            forward = False
    return REPLAY_CREEP if forward else 0.0


def segment_configuration(segment: Segment) -> Configuration | None:
    """The whole-robot configuration a segment asks for as the robot comes to it: see
    :func:`switch_for`; None for flat ground, gaps and stones."""
    if isinstance(segment, Doorsill | Sand):
        return Configuration.BACKWARD
    if isinstance(segment, Stairs | Slope):
        return Configuration.BACKWARD if segment.level_change > 0 else Configuration.FORWARD
    return None


def switch_for(terrain: Terrain, target_x: float, lookahead: float = 0.0) -> Configuration | None:
    """The whole-robot configuration a front foot landing at ``target_x`` calls for, if any.

    Stairs or slopes going up: backward_standing; going down: forward_standing. Before a
    doorsill, backward_standing (its front face is a riser; on it the per-leg knee rule
    switches each leg as it steps down, Fig. 15). A sand case
    is stepped into over its rim, a step up: backward_standing (a knee bent forward leans its
    shank over the case wall ahead, where a few centimetres of drift put it on the rim).
    ``lookahead`` also counts segments that start that far ahead of the foot: a knee bent the
    wrong way overhangs the first riser by up to a thigh's length before the foot reaches it.
    """
    for placed in terrain.placed:
        wanted = segment_configuration(placed.segment)
        if wanted is None:
            continue
        # On a doorsill the per-leg rule takes over: it asks only before it.
        end = placed.x0 if isinstance(placed.segment, Doorsill) else placed.x1
        if placed.x0 - lookahead <= target_x < end:
            return wanted
    return None


def make_plan(mission: Mission, terrain: Terrain, robot: Robot) -> Plan:
    """The actions that carry the robot from its start to the goal."""
    plan = Plan()
    leg = robot.legs["LF"]
    hip_x = float(leg.hip_in_base[0])
    reach = SPRAWL_REACH_FRACTION * (leg.thigh + leg.shank)
    sprawl_offset = hip_x + reach + robot.foot_radius + SPRAWL_MARGIN
    configuration = mission.start.configuration
    x = mission.start.x
    goal = terrain.goal_x
    for z0, z1 in _sprawl_zones(terrain):
        if z1 <= x or z0 >= goal:
            continue
        enter, leave = z0 - sprawl_offset, z1 + sprawl_offset
        # Where the robot goes down onto its wheels: its feet then stand SPREAD beyond the
        # hips, and each shank slopes from a knee out beyond its foot down to it, so a foot
        # must keep SHANK_EDGE_CLEARANCE from the case ahead (with the robot as far ahead of
        # its plan as it may have crept) and from the last edge behind. The sprawled feet,
        # moved through the air, may land on the case or the sand.
        creep = creep_ahead(terrain, z0)
        offset = hip_x + SPREAD + SHANK_EDGE_CLEARANCE
        latest = z0 - offset - creep
        behind = [e.x for e in terrain.edges if e.x < z0 - 1e-9]
        earliest = behind[-1] + offset if behind else -np.inf
        enter = latest if latest >= earliest else 0.5 * (latest + earliest)
        if configuration is not Configuration.SPRAWLING:
            if enter > x:
                plan.actions.append(Action("walk", enter))
            plan.actions.append(Action("switch", enter, Configuration.OUTWARD))
            plan.actions.append(Action("to_sprawling", enter, creep=creep))
            configuration = Configuration.SPRAWLING
        end = min(leave, goal)
        plan.actions.append(Action("crawl", end))
        x = end
        if end < goal:
            plan.actions.append(Action("from_sprawling", end))
            configuration = Configuration.OUTWARD
    if x < goal:
        if configuration is Configuration.SPRAWLING:
            plan.actions.append(Action("from_sprawling", x))
        plan.actions.append(Action("walk", goal))
    # Parameters per segment, for the summary.
    for placed in terrain.placed:
        seg = placed.segment
        mid = 0.5 * (placed.x0 + placed.x1)
        if isinstance(seg, Stones):
            plan.segments.append(SegmentParams(seg, "crawling", "sprawling", CRAWL_STRIDE, 0.0))
            continue
        params = walk_params(terrain, mid, behind=0.0, ahead=0.0)
        config = switch_for(terrain, mid)
        label = config.value if config else ("per-leg rule" if isinstance(seg, Doorsill) else "-")
        plan.segments.append(
            SegmentParams(seg, params.gait, label, params.stride, params.clearance)
        )
    return plan


__all__ = [
    "Action",
    "Plan",
    "SegmentParams",
    "creep_ahead",
    "make_plan",
    "segment_configuration",
    "switch_for",
    "walk_params",
]
