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

from dataclasses import dataclass

import numpy as np

from quadc.gaits.builder import SWING_CLEARANCE, GaitBuilder, GaitError
from quadc.gaits.climbing import body_pose, choose_foothold, foothold_intervals
from quadc.gaits.transitions import LEG_ORDER, configuration_of, flip_leg
from quadc.robot import LEGS

#: Height difference between footholds that counts as "higher" or "lower" for the knee rule [m].
KNEE_RULE_STEP = 0.02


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


def walk_to(
    b: GaitBuilder,
    goal_x: float,
    params_at: callable,  # type: ignore[valid-type]
    *,
    knee_rule: bool = True,
    before_swing: callable | None = None,  # type: ignore[valid-type]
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
        params: WalkParams = params_at(x)
        next_x = min(x + params.stride, goal_x)
        for leg in LEG_ORDER:
            current = float(b.stance.feet[leg, 0])
            desired = b.hip_x(leg, next_x)
            where = f"x = {current:.3f} m ({LEGS[leg]})"
            target_x = choose_foothold(intervals, current, desired, params.max_step)
            if target_x is None:
                raise GaitError(where, f"no safe foothold within {params.max_step:.2f} m")
            target = b.foot_on_ground(leg, target_x)
            if np.abs(target - b.stance.feet[leg]).max() < 1e-9:
                continue
            if before_swing is not None:
                before_swing(leg, target_x, where)
            if knee_rule:
                _apply_knee_rule(b, leg, target, where)
            feet_after = b.stance.feet.copy()
            feet_after[leg] = target
            base_z, pitch = body_pose(b.robot, b.stance.feet)
            desired_com = float(feet_after[:, 0].mean())
            b.shift_for(
                [leg],
                lambda s, leg=leg, target=target, where=where: [
                    b.swing_piece(
                        s, leg, target, gait=params.gait, clearance=params.clearance, where=where
                    )
                ],
                base_z=base_z,
                pitch=pitch,
                desired_x=desired_com,
                gait=params.gait,
                where=where,
            )
        if next_x >= goal_x - 1e-9:
            # Square the body over the feet by Rules 1 and 2: the walk ends at rest.
            base_z, pitch = body_pose(b.robot, b.stance.feet)
            b.move_body(np.array([goal_x, 0.0, base_z]), pitch, gait=params.gait)
            return
        if float(b.stance.base[0]) <= x + 1e-6:
            raise GaitError(f"x = {x:.3f} m", "the walk makes no progress")
    raise GaitError(f"x = {b.stance.base[0]:.3f} m", "the walk makes no progress")


def _apply_knee_rule(b: GaitBuilder, leg: int, target: np.ndarray, where: str) -> None:
    """Flip the knee before a swing whose foothold is higher (→ backward) or lower (→ forward)."""
    rise = float(target[2] - b.stance.feet[leg, 2])
    knee = int(b.stance.knees[leg])
    if rise > KNEE_RULE_STEP and knee > 0 or rise < -KNEE_RULE_STEP and knee < 0:
        b.events.append((float(b.stance.base[0]), f"{LEGS[leg]} knee flip"))
        flip_leg(b, leg, where)
        b.stance = b.stance.with_(configuration=configuration_of(b.stance.knees))


__all__ = ["KNEE_RULE_STEP", "WalkParams", "walk_to"]
