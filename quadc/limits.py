"""Check thresholds and tolerances: the one documented place (DESIGN §6).

Position, velocity and effort limits come from the URDF. Everything else a check compares
against is here, with its default and the reason for it. A mission may tighten (never loosen)
the fields of :class:`Thresholds` listed in :data:`MISSION_OVERRIDABLE` through its ``limits:``
mapping.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass


@dataclass(frozen=True)
class Thresholds:
    """Thresholds of the feasibility checks.

    Attributes:
        stability_margin: least distance from the centre of mass, projected along gravity, to
            the nearest edge of the support polygon [m]. 0.03 m: about the error of the
            open-loop body position the paper's robot showed after a gait cycle.
        friction: Coulomb friction coefficient of foot and wheel contacts [-]. 0.6: rubber on
            wood, concrete or painted steel, the paper's surfaces, with a margin.
        joint_accel: joint acceleration limit [rad/s²]. The RGM modules reach 15 rpm in
            well under 0.1 s unloaded; 10 rad/s² keeps a stance leg's body acceleration below
            ~3 m/s² and so within the quasi-static assumption of the stability check.
        speed_tolerance: relative slack on the URDF velocity limit for the sampled table [-]:
            finite differences of exactly representable motion at the limit.
        accel_tolerance: relative slack on ``joint_accel`` for the second differences of the
            sampled table [-], for the same reason.
        torque_tolerance: relative slack on the URDF effort limit [-]: the statics QP's
            answers are verified to about 1e-6, so a torque exactly at the limit may come out
            a hair above it.
        slip_tolerance: largest displacement of a loaded foot (or resting wheel) in the world
            from where its stance began [m].
        contact_tolerance: largest distance of a loaded foot's sphere (or a resting wheel's
            rim) from the surface, either way [m]; a free foot (or a lifted body) closer to the
            surface than this counts as touching it, except while it is moving away from or
            towards its stance (lift-off and touch-down).
        clearance: a link at this distance or closer to the terrain or to another link collides
            [m]; 0: touching or overlapping.
    """

    stability_margin: float = 0.03
    friction: float = 0.6
    joint_accel: float = 10.0
    speed_tolerance: float = 1e-6
    accel_tolerance: float = 1e-6
    torque_tolerance: float = 1e-6
    slip_tolerance: float = 1e-3
    contact_tolerance: float = 2e-3
    clearance: float = 0.0

    def tightened(self, **overrides: float) -> Thresholds:
        """A copy with the given fields replaced (the caller has checked the direction)."""
        return dataclasses.replace(self, **overrides)


#: Fields a mission may set under ``limits:``, and the direction that tightens each:
#: +1 means a larger value is stricter, -1 a smaller one.
MISSION_OVERRIDABLE: dict[str, int] = {
    "stability_margin": +1,
    "friction": -1,
    "joint_accel": -1,
}

DEFAULT_THRESHOLDS = Thresholds()

__all__ = ["DEFAULT_THRESHOLDS", "MISSION_OVERRIDABLE", "Thresholds"]
