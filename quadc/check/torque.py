"""Statics: joint torques within the effort limit, contact forces within friction (DESIGN §6).

For every sample, :func:`quadc.check.statics.solve_statics` finds static contact forces on the
loaded contacts that balance gravity inside the friction cones (μ =
:attr:`~quadc.limits.Thresholds.friction`) and minimise the largest |τ_j| / τmax_j, with
τ = g(q) − Σ Jᵀ f. Its answer gives two kinds:

- ``friction``: no such forces exist — part of the weight (``value``, as a fraction of it) is
  left unbalanced — or the solver's answer failed verification. A failure is reported with the
  constraint it broke, never replaced by zero forces; its torques are not judged.
- ``torque``: forces exist but even the best of them needs some |τ_j| above the effort limit
  (61 Nm), with :attr:`~quadc.limits.Thresholds.torque_tolerance`. One violation per joint.
"""

from __future__ import annotations

import numpy as np

from quadc.check.context import CONTACT_NAMES, CheckContext
from quadc.check.violation import CheckResult, Violation, grouped, runs

KINDS = ("torque", "friction")


def check(ctx: CheckContext) -> CheckResult:
    """Check joint torques and friction of the static balance of every sample."""
    statics = ctx.statics
    robot, th, time = ctx.robot, ctx.thresholds, ctx.time
    loaded = ctx.loaded
    tau_max = robot.effort_limit
    solved = np.asarray(statics.solved, dtype=bool)
    balanced = np.asarray(statics.balanced, dtype=bool)
    residual = np.asarray(statics.residual, dtype=float)
    failure = np.asarray(statics.failure)

    def contacts(k: int) -> str:
        return ",".join(n for n, on in zip(CONTACT_NAMES, loaded[k], strict=True) if on) or "none"

    violations: list[Violation] = []
    mu = th.friction

    def unbalanced_message(k: int) -> str:
        return (
            f"no contact forces inside the friction cones (μ = {mu:g}) on {contacts(k)} "
            f"balance gravity: {residual[k] * 100:.1f}% of the weight is left unbalanced"
        )

    violations += grouped(
        "friction", time, solved & ~balanced, residual, 0.0, unbalanced_message, leg=contacts
    )
    # A failed answer: one violation per stretch, naming the first sample's broken constraint.
    starts, stops = runs(~solved)
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        violations.append(
            Violation(
                kind="friction",
                time=float(time[a]),
                time_end=float(time[b - 1]),
                leg=contacts(a),
                joint=None,
                value=float(residual[a]),
                limit=0.0,
                message=(
                    f"the statics QP failed at sample {a} (t = {time[a]:.3f} s) with contacts "
                    f"{contacts(a)}: its answer breaks the {failure[a] or 'verification'} "
                    "constraint; the static balance is unknown"
                ),
                samples=b - a,
            )
        )

    torque = np.abs(np.asarray(statics.torques, dtype=float))
    fraction = np.where(balanced, np.asarray(statics.torque_fraction, dtype=float), np.nan)
    for j, name in enumerate(robot.joint_names):
        limit = float(tau_max[j])
        over = balanced & (torque[:, j] > limit * (1.0 + th.torque_tolerance))

        def message(k: int, j: int = j, name: str = name, limit: float = limit) -> str:
            return (
                f"{name} needs {torque[k, j]:.1f} Nm to hold the robot still with the best "
                f"contact forces on {contacts(k)}; the limit is {limit:g} Nm"
            )

        violations += grouped("torque", time, over, torque[:, j], limit, message, joint=name)

    valid = fraction[~np.isnan(fraction)]
    violations.sort(key=lambda v: v.time)
    return CheckResult(
        violations=violations,
        summary={
            "max_torque_fraction": float(valid.max()) if valid.size else None,
            "max_unbalanced_fraction": float(residual[solved].max()) if solved.any() else None,
            "statics_failures": int((~solved).sum()),
        },
        series={"torque_fraction": fraction, "unbalanced_fraction": residual},
    )


__all__ = ["KINDS", "check"]
