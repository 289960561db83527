"""What terrain the robot can take on, as data (DESIGN §3: "beyond the robot's reach").

:func:`capability` derives each limit from the robot's geometry — the leg span (thigh +
shank), the standard stance height, the foot radius, the body's clearance when it rests on its
wheels — and from the friction coefficient of the check thresholds. :func:`check_capability`
holds a well-formed mission's segments against them and raises
:class:`~quadc.exceptions.CapabilityError` (exit 1) for the first segment beyond reach,
naming the segment, its line, the quantity and the limit.

The limits were calibrated against the gaits: ``python bench/capability_sweep.py`` compiles
one obstacle at a time, 1.2 m of flat before it and 1.5 m after, at and past each limit (its
output is quoted at each constant). The paper's obstacles (§V: a 0.15 m doorsill, 0.15 m stairs
on 0.20 m treads, 7 cm cases of sand and 4 cm stones) are all within them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from quadc.configurations import stance_height
from quadc.exceptions import CapabilityError
from quadc.gaits.climbing import EDGE_MARGIN
from quadc.limits import DEFAULT_THRESHOLDS, Thresholds
from quadc.mission import Doorsill, Gap, Mission, Sand, Segment, Slope, Stairs, Stones
from quadc.robot import Robot
from quadc.terrain import Terrain

#: Highest riser (up or down) and doorsill, as a fraction of the leg span [-]. The climbing
#: gait lifts a swing foot over the edge while the body, by Rule 2 (paper §IV-B), rises by
#: half of it. Calibrated: 0.24 m stairs down leave a hind leg needing 0.075 m of span, less
#: than its 0.078 m shortest; 0.22 m compiles; 0.35 × 0.6 m = 0.21 m.
STEP_RISE_FRACTION = 0.35
#: Steepest stairs, riser over tread [-]: a swing foot must rise over the next edge before it
#: reaches it. Calibrated: 0.21/0.28, 0.18/0.24, 0.15/0.20 (the paper's steep stairs) and
#: 0.12/0.16 compile; 0.21/0.22 and 0.15/0.15 do not (the swing cannot clear the riser).
MAX_STAIR_STEEPNESS = 0.75
#: Shallowest doorsill (along x) [m]: the front feet stand on it (paper Fig. 15). Calibrated:
#: 0.21 m high, 0.20 m deep compiles; 0.15 m deep does not, nor 0.10 m at 0.15 m high.
MIN_DOORSILL_DEPTH = 0.20
#: Highest sand case, as a fraction of the leg span [-]: the walking gait steps onto it with a
#: raised swing (paper §V-B). Calibrated: 0.12 m compiles.
CASE_HEIGHT_FRACTION = 0.20
#: Widest gap, as a fraction of the leg span [-]: a static walking gait (paper §IV-A)
#: reaches across with one foot while three stand. Calibrated: 0.27 m compiles, 0.30 m finds
#: no foothold within the longest step.
GAP_FRACTION = 0.45
#: Margin below the friction angle for the steepest slope [deg]: static stance on an incline
#: needs tan(angle) below the friction coefficient; the margin covers the swing-phase shift
#: of the load between feet, and the load the stiff position servos put on each foot, which
#: is not the statics QP's best distribution. Calibrated in physics at friction 0.6 (1.4-1.6
#: m slopes, `quadc simulate`): 21° up and down passes (0.061 / 0.091 m tracking error), 23°
#: is at the simulator's 0.15 m limit (0.147 m up), and at 25° the feet slip downhill (0.79 m
#: up, 0.14 m down with stumbles); 26.9°, the limit of a 4° margin, compiles but slides 0.6 m.
SLOPE_FRICTION_MARGIN_DEG = 10.0
#: Highest stones case [m] and largest stone [m]. The crawling gait lifts the body over the
#: case top plus the largest stone, with the feet sprawled: the thighs rise towards their
#: 165° HFE stop. Calibrated: a 0.08 m case of 0.04 m stones compiles; 0.10 m of 0.04 m,
#: 0.07 m of 0.05 m and 0.07 m of 0.06 m need an HFE past 165°.
MAX_STONES_CASE_HEIGHT = 0.08
MAX_STONE_SIZE = 0.04
#: A segment quantity this close to its limit is within reach [m, -; deg]: the limits are
#: sums and products of floats, and a user who writes the documented limit means it.
LIMIT_SLACK = 1e-9
LIMIT_SLACK_DEG = 1e-7


@dataclass(frozen=True)
class Limit:
    """One capability limit.

    Attributes:
        value: the limit [m] or [rad].
        reason: where it comes from, for messages.
        unit: ``m`` or ``rad``.
    """

    value: float
    reason: str
    unit: str = "m"


@dataclass(frozen=True)
class Capability:
    """The terrain the robot can take on.

    Attributes:
        leg_span: thigh + shank of the shortest leg [m].
        stance_height: standard hip height above the foot centre [m].
        max_step_rise: highest riser of stairs, up or down [m].
        max_stair_steepness: steepest stairs, riser over tread [-].
        max_doorsill_height: highest doorsill [m].
        min_doorsill_depth: shallowest doorsill, along the course [m].
        min_tread: shallowest stairs tread [m].
        max_slope_angle: steepest slope, up or down [rad].
        max_gap_width: widest gap [m].
        max_case_height: highest sand case [m].
        max_stones_case_height: highest stones case [m].
        max_stone_size: largest stone [m].
    """

    leg_span: float
    stance_height: float
    max_step_rise: Limit
    max_stair_steepness: Limit
    max_doorsill_height: Limit
    min_doorsill_depth: Limit
    min_tread: Limit
    max_slope_angle: Limit
    max_gap_width: Limit
    max_case_height: Limit
    max_stones_case_height: Limit
    max_stone_size: Limit


def capability(robot: Robot, thresholds: Thresholds = DEFAULT_THRESHOLDS) -> Capability:
    """The limits of ``robot`` under ``thresholds`` (the friction coefficient).

    Args:
        robot: the robot model.
        thresholds: check thresholds; a mission's own tightened ones.
    """
    span = min(leg.thigh + leg.shank for leg in robot.legs.values())
    friction_angle = math.atan(thresholds.friction)
    slope = max(0.0, friction_angle - math.radians(SLOPE_FRICTION_MARGIN_DEG))
    rise = STEP_RISE_FRACTION * span
    crawl = "the crawling gait's lift keeps the sprawled thighs inside their HFE range"
    return Capability(
        leg_span=span,
        stance_height=stance_height(robot),
        max_step_rise=Limit(rise, f"{STEP_RISE_FRACTION:g} × the leg span {span:g} m"),
        max_stair_steepness=Limit(
            MAX_STAIR_STEEPNESS,
            "a swing foot must rise over the next edge before it reaches it",
            "(rise/run)",
        ),
        max_doorsill_height=Limit(rise, f"{STEP_RISE_FRACTION:g} × the leg span {span:g} m"),
        min_doorsill_depth=Limit(MIN_DOORSILL_DEPTH, "the front feet stand on the sill"),
        min_tread=Limit(
            2 * (robot.foot_radius + EDGE_MARGIN),
            f"a tread must hold the foot: at least 2 × (foot radius {robot.foot_radius:g} m "
            f"+ edge margin {EDGE_MARGIN:g} m)",
        ),
        max_slope_angle=Limit(
            slope,
            f"the friction angle atan({thresholds.friction:g}) = "
            f"{math.degrees(friction_angle):.1f} deg less {SLOPE_FRICTION_MARGIN_DEG:g} deg",
            "rad",
        ),
        max_gap_width=Limit(GAP_FRACTION * span, f"{GAP_FRACTION:g} × the leg span {span:g} m"),
        max_case_height=Limit(
            CASE_HEIGHT_FRACTION * span, f"{CASE_HEIGHT_FRACTION:g} × the leg span {span:g} m"
        ),
        max_stones_case_height=Limit(MAX_STONES_CASE_HEIGHT, crawl),
        max_stone_size=Limit(MAX_STONE_SIZE, crawl),
    )


def capability_violations(
    mission: Mission, terrain: Terrain, robot: Robot
) -> list[CapabilityError]:
    """Every segment quantity beyond the robot's reach, in course order.

    Args:
        mission: the validated mission (its file, its thresholds).
        terrain: the mission's terrain (for gaps that add up to one hole).
        robot: the robot model.
    """
    cap = capability(robot, mission.limits)
    found: list[CapabilityError] = []

    def over(
        seg: Segment,
        quantity: str,
        value: float,
        limit: Limit,
        *,
        minimum: bool = False,
        note: str = "",
    ) -> None:
        # A value written at the limit is within it: 2 × (0.025 + 0.05) is 0.15000000000000002.
        slack = math.radians(LIMIT_SLACK_DEG) if limit.unit == "rad" else LIMIT_SLACK
        beyond = value < limit.value - slack if minimum else value > limit.value + slack
        if not beyond:
            return
        shown, bound, unit = value, limit.value, limit.unit
        if unit == "rad":
            shown, bound, unit = math.degrees(value), math.degrees(limit.value), "deg"
        reason = f"{limit.reason}{note}"
        if minimum:
            reason = f"a minimum: {reason}"
        found.append(
            CapabilityError(
                mission.file,
                seg.line,
                seg.col,
                seg.where,
                quantity,
                shown,
                bound,
                reason,
                unit=unit,
            )
        )

    hole_width: dict[int, float] = {}
    for x0, x1 in terrain.holes:
        first = int(terrain.segment_at(x0))
        hole_width[first] = x1 - x0
    for seg in mission.terrain:
        if isinstance(seg, Doorsill):
            over(seg, "height", seg.height, cap.max_doorsill_height)
            over(seg, "depth", seg.depth, cap.min_doorsill_depth, minimum=True)
        elif isinstance(seg, Stairs):
            over(seg, "rise", abs(seg.rise), cap.max_step_rise)
            over(seg, "run", seg.run, cap.min_tread, minimum=True)
            over(seg, "steepness", abs(seg.rise) / seg.run, cap.max_stair_steepness)
        elif isinstance(seg, Slope):
            over(seg, "angle", abs(seg.angle), cap.max_slope_angle)
        elif isinstance(seg, Gap) and seg.index in hole_width:
            width = hole_width[seg.index]
            note = "" if math.isclose(width, seg.width) else "; with the gaps after it"
            over(seg, "width", width, cap.max_gap_width, note=note)
        elif isinstance(seg, Sand):
            over(seg, "height", seg.height, cap.max_case_height)
        elif isinstance(seg, Stones):
            over(seg, "height", seg.height, cap.max_stones_case_height)
            over(seg, "stone_size", seg.stone_size, cap.max_stone_size)
    return found


def check_capability(mission: Mission, terrain: Terrain, robot: Robot) -> None:
    """Raise for the first segment beyond the robot's reach.

    Raises:
        CapabilityError: naming the segment, its line, the quantity and the limit (exit 1).
    """
    found = capability_violations(mission, terrain, robot)
    if found:
        raise found[0]


__all__ = [
    "CASE_HEIGHT_FRACTION",
    "EDGE_MARGIN",
    "GAP_FRACTION",
    "MAX_STAIR_STEEPNESS",
    "MAX_STONES_CASE_HEIGHT",
    "MAX_STONE_SIZE",
    "MIN_DOORSILL_DEPTH",
    "SLOPE_FRICTION_MARGIN_DEG",
    "STEP_RISE_FRACTION",
    "Capability",
    "Limit",
    "capability",
    "capability_violations",
    "check_capability",
]
