"""Contact flags against the geometry: loaded means on the surface, free means off it.

A foot is a sphere on the ``<leg>_FOOT`` frame (DESIGN §2); its gap is the signed distance of
the sphere to the terrain (:class:`~quadc.check.context.Gaps`), 0 when it rests on it.

- A foot flagged loaded must rest on the support surface: a gap within
  ±:attr:`~quadc.limits.Thresholds.contact_tolerance`, or up to the surface's band above it —
  on sand anywhere between the loaded surface z0 + height − sink and the unloaded rim, on a
  stones case anywhere between its floor (where the planner, which cannot know the stones,
  sends it) and the top of the laid stones, stone_size above.
- A foot flagged free must be clear of the solid terrain (unloaded sand, laid stones): a gap
  above the tolerance. Within it the foot is on the surface, below it inside the terrain;
  both are violations unless the foot is lifting off (its gap to the support surface grows
  at every sample until the foot is clear) or touching down (the mirror image): a time law
  that leaves the ground smoothly spends a few samples within a millimetre of it, and a foot
  leaving the sand rises through it. A foot flagged free that stays put is on the surface.
- Over a stones case, between its floor and stone_size above it, a contact may be flagged
  either way: where the stones lie is unknown to whoever wrote the table (DESIGN §3), so a
  foot reaching for the floor, or a wheel lifting off it, cannot know when it meets a stone.
  Below the floor, or flagged loaded above the band, is still a violation.
- The wheels, reported as the leg ``body``, follow the same rules with ``body_contact``: while
  the body rests, every wheel's rim must be on the surface; while it is lifted, the wheels
  must be clear of it.
"""

from __future__ import annotations

import numpy as np

from quadc.check.context import CheckContext
from quadc.check.violation import CheckResult, Violation, grouped, runs
from quadc.robot import LEGS

KINDS = ("contact",)

#: A gap must grow by more than this from one sample to the next to count as lifting off
#: (or shrink, touching down) [m]: above the rounding of IK, below any real motion.
_MOVING = 1e-9


def transit(free: np.ndarray, gap: np.ndarray, near: np.ndarray, sound: np.ndarray) -> np.ndarray:
    """Free samples excused from being near the surface: lift-off and touch-down.

    Args:
        free: the contact is flagged free (N,).
        gap: its gap to the support surface (N,) [m].
        near: it is near the surface, not clear of it (N,).
        sound: it may be there while moving: not inside the support surface (N,).

    Returns:
        Samples (N,) of a free stretch that lead, rising at every sample, to its first clear
        sample (lift-off), or follow its last clear sample, falling at every sample
        (touch-down). A free stretch that never clears the surface has none.
    """
    n = free.shape[0]
    rising = np.zeros(n, dtype=bool)
    rising[:-1] = gap[1:] > gap[:-1] + _MOVING
    falling = np.zeros(n, dtype=bool)
    falling[1:] = gap[:-1] > gap[1:] + _MOVING
    lifting = near & sound & rising
    landing = near & sound & falling
    out = np.zeros(n, dtype=bool)
    starts, stops = runs(free)
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        clear = np.flatnonzero(~near[a:b])
        if clear.size == 0:
            continue
        first, last = a + int(clear[0]), a + int(clear[-1])
        ramp = lifting[a:first][::-1]
        length = ramp.size if ramp.all() else int(np.argmin(ramp))
        out[first - length : first] = True
        ramp = landing[last + 1 : b]
        length = ramp.size if ramp.all() else int(np.argmin(ramp))
        out[last + 1 : last + 1 + length] = True
    return out


def _in_stones_band(
    support: np.ndarray, band: np.ndarray, loose: np.ndarray, tol: float
) -> np.ndarray:
    """Over a stones case, between its floor and the largest stone above it."""
    return loose & (support >= -tol) & (support <= band + tol)


def check(ctx: CheckContext) -> CheckResult:
    """Check the contact flags against where the feet and the wheels are."""
    tol = ctx.thresholds.contact_tolerance
    time = ctx.time
    traj = ctx.trajectory
    violations: list[Violation] = []
    feet, wheels = ctx.foot_gaps, ctx.wheel_gaps
    error = np.zeros((ctx.n, 5))  # distance outside the accepted band [m], for the summary

    def mm(value: float) -> str:
        return f"{round(value * 1000, 1) + 0.0:.1f} mm"  # + 0.0: no "-0.0 mm"

    def loaded_rules(
        who: str, what: str, loaded: np.ndarray, gap: np.ndarray, band: np.ndarray, leg: str
    ) -> np.ndarray:
        high = band + tol
        low = loaded & (gap < -tol)
        above = loaded & (gap > high)

        def low_message(k: int) -> str:
            return f"{who} is flagged {what} but is {mm(-gap[k])} inside the terrain"

        def high_message(k: int) -> str:
            extra = f" (up to {mm(band[k])} on this surface)" if band[k] > 0 else ""
            return (
                f"{who} is flagged {what} but is {mm(gap[k])} above the surface; it must rest "
                f"within {mm(tol)} of it{extra}"
            )

        violations.extend(
            grouped("contact", time, low, gap, -tol, low_message, leg=leg, worst="min")
        )
        violations.extend(grouped("contact", time, above, gap, high, high_message, leg=leg))
        return np.where(loaded, np.maximum(np.maximum(-tol - gap, gap - high), 0.0), 0.0)

    def free_rules(
        who: str,
        what: str,
        free: np.ndarray,
        solid: np.ndarray,
        support: np.ndarray,
        leg: str,
        unknowable: np.ndarray,
    ) -> np.ndarray:
        near = solid <= tol
        excused = transit(free, support, near, support >= -tol) | unknowable
        below = free & (solid < -tol) & ~excused
        on = free & near & ~below & ~excused

        def below_message(k: int) -> str:
            return f"{who} is flagged {what} but is {mm(-solid[k])} inside the terrain"

        def on_message(k: int) -> str:
            return (
                f"{who} is flagged {what} but rests on the surface (gap {mm(solid[k])}, within "
                f"{mm(tol)}) without lifting off or touching down"
            )

        violations.extend(
            grouped("contact", time, below, solid, -tol, below_message, leg=leg, worst="min")
        )
        violations.extend(
            grouped("contact", time, on, solid, tol, on_message, leg=leg, worst="min")
        )
        return np.where(below | on, np.maximum(tol - solid, 0.0), 0.0)

    for i, leg in enumerate(LEGS):
        loaded = traj.contacts[:, i]
        err_loaded = loaded_rules(
            f"{leg} foot", "loaded", loaded, feet.support[:, i], feet.band[:, i], leg
        )
        err_free = free_rules(
            f"{leg} foot",
            "free",
            ~loaded,
            feet.solid[:, i],
            feet.support[:, i],
            leg,
            _in_stones_band(feet.support[:, i], feet.band[:, i], feet.loose[:, i], tol),
        )
        error[:, i] = np.maximum(err_loaded, err_free)

    resting = traj.body_contact
    body_error = np.zeros(ctx.n)
    for i, leg in enumerate(LEGS):
        body_error = np.maximum(
            body_error,
            loaded_rules(
                f"the body's {leg} wheel",
                "resting",
                resting,
                wheels.support[:, i],
                wheels.band[:, i],
                "body",
            ),
        )
    body_error = np.maximum(
        body_error,
        free_rules(
            "the body",
            "lifted",
            ~resting,
            wheels.solid.min(axis=1),
            wheels.support.min(axis=1),
            "body",
            np.where(
                wheels.loose.any(axis=1),
                _in_stones_band(wheels.support, wheels.band, wheels.loose, tol).any(axis=1)
                & (wheels.support >= -tol).all(axis=1),
                False,
            ),
        ),
    )
    error[:, 4] = body_error
    violations.sort(key=lambda v: v.time)
    return CheckResult(
        violations=violations,
        summary={"max_contact_error": float(error.max())},
        series={"contact_error": error.max(axis=1)},
    )


__all__ = ["KINDS", "check", "transit"]
