"""The walking gait (paper §IV-A, Fig. 11): body shift and leg swing, alternately.

One gait cycle moves each leg once, in the lateral sequence LH, LF, RH, RF. Before each swing
the body shifts so that the centre of mass keeps the planning margin over the triangle of the
three standing feet for the whole swing (:meth:`GaitBuilder.shift_for`); the shift also carries
the body forward, by a quarter of the walking distance ``d``, its only parameter. The body's
height and pitch follow the feet by the climbing gait's Rules 1 and 2
(:func:`quadc.gaits.climbing.body_pose`), which on level ground is the standard posture — so
walking on the flat and climbing stairs, slopes and doorsills are one loop.

Per leg the knee follows the paper's rule, "bend legs to the downstairs or downhill
direction" (§III): a leg whose next foothold is higher bends its knee backward, one whose next
foothold is lower bends it forward; the flip happens in place before the swing
(:func:`quadc.gaits.transitions.flip_leg`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from quadc.gaits.builder import (
    LANDED_LEG_CLEARANCE,
    LEG_TERRAIN_CLEARANCE,
    SWING_CLEARANCE,
    GaitBuilder,
    GaitError,
    LegTerrainError,
)
from quadc.gaits.climbing import body_pose, choose_foothold, foothold_intervals
from quadc.gaits.transitions import LEG_ORDER, configuration_of, flip_leg
from quadc.robot import LEGS

#: Height difference between footholds that counts as "higher" or "lower" for the knee rule
#: [m]: a riser lower than a quarter of the shank cannot catch it, so sand and stones cases
#: (7 cm) are stepped onto without switching, as in the paper (§V-B).
KNEE_RULE_STEP = 0.08
#: ... and the drop off a doorsill or a stair that does [m]: stepping 6.6 cm down off a
#: doorsill after a slope up (the body 3 cm behind its plan, backward_standing creeping back),
#: a knee bent backward laid its shank on the sill's corner for 1.9 s in MuJoCo; planned, it
#: stood 24 mm off.
KNEE_RULE_DROP = 0.04


@dataclass(frozen=True)
class WalkParams:
    """Gait parameters of one stretch.

    Attributes:
        stride: walking distance d per cycle [m].
        max_step: the longest a single foot may step (gaps) [m].
        clearance: swing clearance over the terrain's top [m].
        gait: the label, ``walking`` or ``climbing``.
    """

    stride: float
    max_step: float
    clearance: float = SWING_CLEARANCE
    gait: str = "walking"


#: Called before each swing with (leg, target x [m], where): the planner's whole-robot
#: configuration switches hook in here.
BeforeSwing = Callable[[int, float, str], None]


def walk_to(
    b: GaitBuilder,
    goal_x: float,
    params_at: Callable[[float], WalkParams],
    *,
    knee_rule: bool = True,
    before_swing: BeforeSwing | None = None,
) -> None:
    """Walk until the body centre stands at ``goal_x`` with the feet under the hips.

    Args:
        b: the builder (its stance is where the walk starts).
        goal_x: where the body ends [m].
        params_at: body x → :class:`WalkParams` for the cycle starting there.
        knee_rule: apply the per-leg knee rule.
        before_swing: (leg, target x, where) → None, called before each swing; the planner's
            whole-robot configuration switches hook in here.
    """
    intervals = foothold_intervals(b.terrain, b.robot)
    for _cycle in range(1000):
        x = float(b.stance.base[0])
        feet_home = np.array([b.hip_x(leg, goal_x) for leg in range(4)])
        done = np.abs(b.stance.feet[:, 0] - feet_home).max() < 1e-6 and abs(x - goal_x) < 1e-6
        if done:
            return
        params = params_at(x)
        next_x = min(x + params.stride, goal_x)
        _cycle_with_backtracking(
            b, intervals, next_x, params, knee_rule, before_swing, mirrored=_cycle % 2 == 1
        )
        b.settle()
        if next_x >= goal_x - 1e-9:
            # Square the body over the feet by Rules 1 and 2: the walk ends at rest.
            base_z, pitch = body_pose(b.robot, b.stance.feet)
            base = np.array([goal_x, 0.0, base_z])
            base[2] = b.fit_height(base, pitch, b.stance.feet)
            b.move_body(base, pitch, gait=params.gait)
            return
        if float(b.stance.base[0]) <= x + 1e-6:
            raise GaitError(f"x = {x:.3f} m", "the walk makes no progress")
    raise GaitError(f"x = {b.stance.base[0]:.3f} m", "the walk makes no progress")


#: Leg orders tried for a cycle, in turn, when the lateral sequence cannot finish it (a tread
#: that forces one foot far ahead can leave no balanced body position for the last leg).
CYCLE_ORDERS = (
    LEG_ORDER,
    (2, 0, 1, 3),  # LH LF RF RH
    (3, 1, 2, 0),  # RH RF LH LF
    (3, 1, 0, 2),  # RH RF LF LH
    (0, 2, 1, 3),  # LF LH RF RH
    (1, 3, 0, 2),  # RF RH LF LH
    (0, 1, 2, 3),  # LF RF LH RH
    (2, 3, 0, 1),  # LH RH LF RF
)


_MIRROR = {0: 1, 1: 0, 2: 3, 3: 2}  # LF<->RF, LH<->RH


def _cycle_with_backtracking(
    b: GaitBuilder,
    intervals: list[tuple[float, float]],
    next_x: float,
    params: WalkParams,
    knee_rule: bool,
    before_swing: BeforeSwing | None,
    *,
    mirrored: bool = False,
) -> None:
    """Move every leg once; on failure, start the cycle again in another leg order.

    Every other cycle uses the mirror image of the orders (left and right legs swapped): a
    cycle's first pair of swings twists the body about the vertical a little more than its
    second (servo-held legs flex), and alternating the sides cancels that instead of letting
    the heading drift by ~0.6° a cycle.
    """
    saved = b.mark()
    first: GaitError | None = None
    orders = [tuple(_MIRROR[leg] for leg in o) for o in CYCLE_ORDERS] if mirrored else CYCLE_ORDERS
    for order in orders:
        try:
            for leg in order:
                _step(b, leg, intervals, next_x, params, knee_rule, before_swing)
            return
        except GaitError as err:
            first = first or err
            b.undo(saved)
    assert first is not None  # at least one order was tried
    raise first


#: Shifts tried, in order, when a foothold would bring a thigh or shank against the terrain
#: (a knee overhanging an edge just behind or ahead of the foot) [m].
FOOTHOLD_NUDGES = (0.0, 0.04, -0.04, 0.08, -0.08, 0.12)


def _step(
    b: GaitBuilder,
    leg: int,
    intervals: list[tuple[float, float]],
    next_x: float,
    params: WalkParams,
    knee_rule: bool,
    before_swing: BeforeSwing | None,
) -> None:
    """One leg's step of a cycle: foothold, knee, body shift, swing."""
    current = float(b.stance.feet[leg, 0])
    desired = b.hip_x(leg, next_x)
    where = f"x = {current:.3f} m ({LEGS[leg]})"
    chosen = choose_foothold(intervals, current, desired, params.max_step)
    if chosen is None:
        raise GaitError(where, f"no safe foothold within {params.max_step:.2f} m")

    def near() -> None:
        """The step to the chosen foothold, or else to the first nudged one that works (a
        nudge past the step's reach tries the farthest foothold within it instead)."""
        first: GaitError | None = None
        tried: list[float] = []
        for nudge in FOOTHOLD_NUDGES:
            target_x = chosen + nudge
            if nudge > 0 and target_x > current + params.max_step:
                # Past the step's reach: the farthest foothold within it, once.
                target_x = current + params.max_step
            if nudge and not any(x0 <= target_x <= x1 for x0, x1 in intervals):
                continue
            if nudge and not current - 0.01 <= target_x <= current + params.max_step:
                continue
            if any(abs(target_x - x) < 1e-6 for x in tried):
                continue
            tried.append(target_x)
            mark = b.mark()
            try:
                _step_to(b, leg, target_x, params, knee_rule, before_swing, where)
                return
            except GaitError as err:
                b.undo(mark)  # a foothold that does not work: try the next
                if not nudge and not isinstance(err, LegTerrainError):
                    _step_short(b, leg, intervals, chosen, params, knee_rule, before_swing, err)
                    return
                first = first or err
        assert first is not None  # the un-nudged foothold was tried
        raise first

    try:
        near()
    except GaitError:
        if b.landed_clearance <= LEG_TERRAIN_CLEARANCE:
            raise
        # No foothold near the chosen one keeps the landed leg LANDED_LEG_CLEARANCE off the
        # terrain (steep stairs): the swing's own LEG_TERRAIN_CLEARANCE, as planned and with the
        # robot off its plan; where none keeps that either, as planned only.
        b.landed_clearance = LEG_TERRAIN_CLEARANCE
        try:
            near()
        except GaitError:
            b.creep_checks = False
            try:
                near()
            finally:
                b.creep_checks = True
        finally:
            b.landed_clearance = LANDED_LEG_CLEARANCE


#: Least length of the shorter step :func:`_step_short` tries [m].
SHORT_STEP = 0.03


def _step_short(
    b: GaitBuilder,
    leg: int,
    intervals: list[tuple[float, float]],
    chosen: float,
    params: WalkParams,
    knee_rule: bool,
    before_swing: BeforeSwing | None,
    err: GaitError,
) -> None:
    """Where the foothold chosen is out of the body's reach, a shorter step: to the far end of
    the safe stretch the foot stands on, or else to the near end of the next one. Down steep
    stairs a front foot would otherwise step two treads below the hind feet, still on the
    landing; the shorter step stays on its tread until they follow. And a front foot at the
    far end of its tread, the hind feet two treads above, reaches the tread below only just
    past its edge. Raises ``err`` if there is no such step or they fail too."""
    current = float(b.stance.feet[leg, 0])
    here = [x1 for x0, x1 in intervals if x0 - 1e-9 <= current <= x1 + 1e-9]
    ahead = [x0 for x0, _ in intervals if x0 > current + 1e-9]
    for target_x in here[:1] + ahead[:1]:
        if not current + SHORT_STEP <= target_x <= chosen - SHORT_STEP:
            continue
        mark = b.mark()
        try:
            _step_to(b, leg, target_x, params, knee_rule, before_swing, err.where)
            return
        except GaitError:
            b.undo(mark)
    raise err from None


def _step_to(
    b: GaitBuilder,
    leg: int,
    target_x: float,
    params: WalkParams,
    knee_rule: bool,
    before_swing: BeforeSwing | None,
    where: str,
) -> None:
    current = float(b.stance.feet[leg, 0])
    target = b.foot_on_ground(leg, target_x)
    if np.abs(target - b.stance.feet[leg]).max() < 1e-9:
        return
    if before_swing is not None:
        before_swing(leg, target_x, where)
    if knee_rule:
        _apply_knee_rule(b, leg, target, where)
    base_z, pitch = body_pose(b.robot, b.stance.feet)
    landing = b.stance.feet.copy()
    landing[leg] = target
    # Carry the body forward with the feet: their mean, plus a quarter of this step.
    desired_com = float(b.stance.feet[:, 0].mean()) + 0.25 * (target_x - current)
    b.shift_for(
        [leg],
        lambda s: [
            b.swing_piece(s, leg, target, gait=params.gait, clearance=params.clearance, where=where)
        ],
        base_z=base_z,
        pitch=pitch,
        desired_x=desired_com,
        gait=params.gait,
        where=where,
        landing=landing,
        preview=lambda s: [
            b.plain_swing(s, leg, target, gait=params.gait, clearance=params.clearance)
        ],
    )


def _apply_knee_rule(b: GaitBuilder, leg: int, target: np.ndarray, where: str) -> None:
    """Flip the knee before a swing whose foothold is higher (→ backward) or lower (→ forward).

    Lower also counts from the highest top the swing passes over: a foot stepping out of a
    sand case over its wall steps down from the rim, whatever the sand's sink.
    """
    start = b.stance.feet[leg]
    rise = float(target[2] - start[2])
    xs = np.linspace(float(start[0]), float(target[0]), 33)
    tops = b.terrain.top(xs)
    peak = int(np.argmax(tops))
    drop = float(tops[peak]) + b.robot.foot_radius - float(target[2])
    # Off a hard edge (a doorsill, a stair) a knee bent backward slants its shank forward over
    # the edge behind the foot: a drop of KNEE_RULE_DROP already brings it within what the
    # open-loop replay drifts (~3 cm). A case's rim is stepped off as onto it.
    case = bool(b.terrain.kind_in(xs[peak : peak + 1], ("sand", "stones"))[0])
    least_drop = KNEE_RULE_STEP if case else KNEE_RULE_DROP
    knee = int(b.stance.knees[leg])
    lower = rise < -least_drop or drop > least_drop
    if (rise > KNEE_RULE_STEP and knee > 0) or (lower and knee < 0):
        b.events.append((float(b.stance.base[0]), f"{LEGS[leg]} knee flip"))
        flip_leg(b, leg, where)
        b.stance = b.stance.with_(configuration=configuration_of(b.stance.knees))


__all__ = ["KNEE_RULE_DROP", "KNEE_RULE_STEP", "WalkParams", "walk_to"]
