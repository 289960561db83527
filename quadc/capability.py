"""What terrain the robot can take on, as data (DESIGN §3: "beyond the robot's reach").

:func:`capability` derives each limit from the robot's geometry — the leg span (thigh +
shank), the standard stance height, the foot radius, the body's clearance when it rests on its
wheels — and from the friction coefficient of the check thresholds. :func:`check_capability`
holds a well-formed mission's segments against them and raises
:class:`~quadc.exceptions.CapabilityError` (exit 1) for the first segment beyond reach,
naming the segment, its line, the quantity and the limit.

The fractions below are provisional derivations from the paper's experiments (§V: a 0.15 m
doorsill and 0.15 m steep stairs climbed by a robot with a 0.6 m leg span; 7 cm cases of sand
and stones); the author of the climbing and crawling gaits will tune them against what the
gaits and the checker achieve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from quadc.configurations import resting_height, stance_height
from quadc.exceptions import CapabilityError
from quadc.gaits.climbing import EDGE_MARGIN
from quadc.limits import DEFAULT_THRESHOLDS, Thresholds
from quadc.mission import Doorsill, Gap, Mission, Sand, Segment, Slope, Stairs, Stones
from quadc.robot import Robot
from quadc.terrain import Terrain

#: Highest riser (up or down) and doorsill, as a fraction of the leg span [-]. The climbing
#: gait lifts a swing foot over the edge while the body, by Rule 2 (paper §IV-B), rises by
#: half of it; 0.40 × 0.6 m = 0.24 m keeps the stance legs inside their reach.
STEP_RISE_FRACTION = 0.40
#: Highest sand or stones case, as a fraction of the leg span [-]: the walking gait steps
#: onto it with a raised swing (paper §V-B), and the crawling gait must lift the body onto it.
CASE_HEIGHT_FRACTION = 0.20
#: Widest gap, as a fraction of the leg span [-]: a static walking gait (paper §IV-A)
#: reaches across with one foot while three stand.
GAP_FRACTION = 0.5
#: Margin below the friction angle for the steepest slope [deg]: static stance on an incline
#: needs tan(angle) below the friction coefficient; the margin covers the swing-phase shift
#: of the load between feet.
SLOPE_FRICTION_MARGIN_DEG = 4.0
#: Largest stone, as a fraction of the body's clearance when it rests on its wheels [-]. The
#: crawling gait drags the body over the stones between wheel contacts (paper §IV-C). The
#: first derivation (0.5) gave 35 mm, less than the paper's own 40 mm stones (§V-B), which
#: the robot crossed; 0.75 keeps 17.5 mm between a stone and the body's underside.
STONE_CLEARANCE_FRACTION = 0.75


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
        max_doorsill_height: highest doorsill [m].
        min_tread: shallowest stairs tread (a doorsill may be narrower: it is stepped over) [m].
        max_slope_angle: steepest slope, up or down [rad].
        max_gap_width: widest gap [m].
        max_case_height: highest sand or stones case [m].
        max_stone_size: largest stone [m].
    """

    leg_span: float
    stance_height: float
    max_step_rise: Limit
    max_doorsill_height: Limit
    min_tread: Limit
    max_slope_angle: Limit
    max_gap_width: Limit
    max_case_height: Limit
    max_stone_size: Limit


def capability(robot: Robot, thresholds: Thresholds = DEFAULT_THRESHOLDS) -> Capability:
    """The limits of ``robot`` under ``thresholds`` (the friction coefficient).

    Args:
        robot: the robot model.
        thresholds: check thresholds; a mission's own tightened ones.
    """
    span = min(leg.thigh + leg.shank for leg in robot.legs.values())
    clearance = resting_height(robot) - float(robot.body_size[2]) / 2
    friction_angle = math.atan(thresholds.friction)
    slope = max(0.0, friction_angle - math.radians(SLOPE_FRICTION_MARGIN_DEG))
    rise = STEP_RISE_FRACTION * span
    return Capability(
        leg_span=span,
        stance_height=stance_height(robot),
        max_step_rise=Limit(rise, f"{STEP_RISE_FRACTION:g} × the leg span {span:g} m"),
        max_doorsill_height=Limit(rise, f"{STEP_RISE_FRACTION:g} × the leg span {span:g} m"),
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
        max_stone_size=Limit(
            STONE_CLEARANCE_FRACTION * clearance,
            f"{STONE_CLEARANCE_FRACTION:g} × the body's clearance {clearance:g} m when it "
            "rests on its wheels",
        ),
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
        beyond = value < limit.value if minimum else value > limit.value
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
        elif isinstance(seg, Stairs):
            over(seg, "rise", abs(seg.rise), cap.max_step_rise)
            over(seg, "run", seg.run, cap.min_tread, minimum=True)
        elif isinstance(seg, Slope):
            over(seg, "angle", abs(seg.angle), cap.max_slope_angle)
        elif isinstance(seg, Gap) and seg.index in hole_width:
            width = hole_width[seg.index]
            note = "" if math.isclose(width, seg.width) else "; with the gaps after it"
            over(seg, "width", width, cap.max_gap_width, note=note)
        elif isinstance(seg, Sand | Stones):
            over(seg, "height", seg.height, cap.max_case_height)
            if isinstance(seg, Stones):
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
    "SLOPE_FRICTION_MARGIN_DEG",
    "STEP_RISE_FRACTION",
    "STONE_CLEARANCE_FRACTION",
    "Capability",
    "Limit",
    "capability",
    "capability_violations",
    "check_capability",
]
