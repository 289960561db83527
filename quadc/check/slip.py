"""Slip: a loaded contact must not slide on the ground (DESIGN §6).

A foot is a sphere fixed to its shank. Planted, it may *roll* — as the shank turns by a small
rotation Δθ its centre moves by r (Δθ × n) along the surface of normal n, and the sole does
not move — but it must not *slide*: the sole's contact point, the centre's motion less the
rolling, may drift at most :attr:`~quadc.limits.Thresholds.slip_tolerance` from where the
stance began (summed from there rather than judged sample to sample, so that a slow drag adds
up). A foot whose centre stays put while its shank turns is sliding its sole. The wheels while
the body rests on them (``body_contact``) must not move at all: the crawling gait (paper
§IV-C) moves the body only while the feet carry it; they are reported as the leg ``body``.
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


def sole_drift(
    centres: np.ndarray,
    rotations: np.ndarray,
    normals: np.ndarray,
    radius: float,
    loaded: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """How far a rolling sphere's contact point has slid since its stance began.

    Args:
        centres: sphere centres (N, 3) [m].
        rotations: orientation of the body the sphere is fixed to (N, 3, 3).
        normals: surface normals at the contact (N, 3).
        radius: the sphere's radius [m].
        loaded: the sphere bears load (N,).

    Returns:
        The slid distance (N,) [m], 0 where not loaded; and the first sample of each stance.
    """
    n = loaded.shape[0]
    step = np.zeros((n, 3))
    turn = rotations[1:] @ np.swapaxes(rotations[:-1], -1, -2)
    small = 0.5 * np.stack(
        [
            turn[:, 2, 1] - turn[:, 1, 2],
            turn[:, 0, 2] - turn[:, 2, 0],
            turn[:, 1, 0] - turn[:, 0, 1],
        ],
        axis=-1,
    )  # rotation vector of one sample step (a fraction of a degree: first order is exact here)
    rolled = radius * np.cross(small, 0.5 * (normals[1:] + normals[:-1]))
    step[1:] = (centres[1:] - centres[:-1]) - rolled
    begins = loaded & ~np.concatenate([[False], loaded[:-1]])
    anchor = np.maximum.accumulate(np.where(begins, np.arange(n), 0))
    total = np.cumsum(step, axis=0)
    slid = np.linalg.norm(total - total[anchor], axis=1)
    return np.where(loaded, slid, 0.0), anchor


def check(ctx: CheckContext) -> CheckResult:
    """Check that loaded feet and a resting body do not move."""
    tol = ctx.thresholds.slip_tolerance
    time = ctx.time
    violations: list[Violation] = []
    drift = np.zeros((ctx.n, 5))
    for i, leg in enumerate(LEGS):
        moved, anchor = sole_drift(
            ctx.feet[:, i],
            ctx.kin.rotations[f"{leg}_SHANK"],
            ctx.normals[:, i],
            ctx.robot.foot_radius,
            ctx.trajectory.contacts[:, i],
        )
        drift[:, i] = moved

        def message(
            k: int, leg: str = leg, moved: np.ndarray = moved, anchor: np.ndarray = anchor
        ) -> str:
            return (
                f"{leg} is flagged loaded but its sole has slid {moved[k] * 1000:.1f} mm on the "
                f"ground (beyond what rolling explains) since its stance began at "
                f"t = {time[anchor[k]]:.3f} s; the tolerance is {tol * 1000:.1f} mm"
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


__all__ = ["KINDS", "check", "sole_drift", "stance_drift"]
