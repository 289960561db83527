"""Slip: a loaded contact must not move in the world (DESIGN §6).

A foot flagged loaded stays where its stance began: its centre may move at most
:attr:`~quadc.limits.Thresholds.slip_tolerance` from where it was at the first sample of the
stance (measured from there rather than sample to sample, so that a slow drag adds up). The
same holds for the wheels while the body rests on them (``body_contact``): the crawling gait
(paper §IV-C) moves the body only while the feet carry it, so a resting body that moves is
sliding on its wheels; the wheels are reported as the leg ``body``.
"""

from __future__ import annotations

import numpy as np

from quadc.check.context import CheckContext
from quadc.check.violation import CheckResult, Violation, grouped
from quadc.robot import LEGS

KINDS = ("slip",)


def stance_drift(points: np.ndarray, loaded: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Displacement of loaded points from where their stance began.

    Args:
        points: positions (N, ..., 3) [m]; the displacement is the largest over the middle axes.
        loaded: the point bears load (N,).

    Returns:
        The displacement (N,) [m], 0 where not loaded; and the first sample of each sample's
        stance (N,).
    """
    n = loaded.shape[0]
    begins = loaded & ~np.concatenate([[False], loaded[:-1]])
    anchor = np.maximum.accumulate(np.where(begins, np.arange(n), 0))
    moved = np.linalg.norm(points - points[anchor], axis=-1)
    if moved.ndim > 1:
        moved = moved.reshape(n, -1).max(axis=1)
    return np.where(loaded, moved, 0.0), anchor


def check(ctx: CheckContext) -> CheckResult:
    """Check that loaded feet and a resting body do not move."""
    tol = ctx.thresholds.slip_tolerance
    time = ctx.time
    violations: list[Violation] = []
    drift = np.zeros((ctx.n, 5))
    for i, leg in enumerate(LEGS):
        moved, anchor = stance_drift(ctx.feet[:, i], ctx.trajectory.contacts[:, i])
        drift[:, i] = moved

        def message(
            k: int, leg: str = leg, moved: np.ndarray = moved, anchor: np.ndarray = anchor
        ) -> str:
            return (
                f"{leg} is flagged loaded but its foot has moved {moved[k] * 1000:.1f} mm in the "
                f"world since its stance began at t = {time[anchor[k]]:.3f} s; the tolerance is "
                f"{tol * 1000:.1f} mm"
            )

        violations += grouped("slip", time, moved > tol, moved, tol, message, leg=leg)

    moved, anchor = stance_drift(ctx.wheels, ctx.trajectory.body_contact)
    drift[:, 4] = moved

    def body_message(k: int) -> str:
        return (
            f"the body is flagged resting on its wheels but has moved {moved[k] * 1000:.1f} mm "
            f"since it was laid down at t = {time[anchor[k]]:.3f} s; the tolerance is "
            f"{tol * 1000:.1f} mm"
        )

    violations += grouped("slip", time, moved > tol, moved, tol, body_message, leg="body")
    violations.sort(key=lambda v: v.time)
    worst = drift.max(axis=1)
    return CheckResult(
        violations=violations,
        summary={"max_slip": float(worst.max())},
        series={"slip": worst},
    )


__all__ = ["KINDS", "check", "stance_drift"]
