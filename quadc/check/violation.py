"""Violations and check results: what every check returns (DESIGN §5).

A :class:`Violation` is one stretch of consecutive samples where one thing is wrong: one kind,
on one joint, leg or contact pair. :func:`grouped` builds them from per-sample masks, so that a
bad table gives a readable list rather than thousands of lines: ``time`` is the first sample,
``time_end`` the last, ``value`` the worst value over the stretch and ``message`` describes the
worst sample.

Who a violation is about: ``joint`` names a joint (``joint_limit``, ``joint_speed``,
``joint_accel``, ``torque``); ``leg`` names a leg ``LF``, ``RF``, ``LH``, ``RH``, or ``body``
for the body and its wheels (``slip``, ``contact``, ``collision``). A ``stability`` violation
names the nearest edge of the support polygon as ``LF-RH`` (wheels as ``LF_WHEEL``), or the
supports as ``LF,RF`` when there are too few to make a polygon; a ``friction`` violation names
the loaded contacts, ``LF,RF,LH,RH``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: The kinds of violation, in the order the checks run (DESIGN §5).
KINDS: tuple[str, ...] = (
    "joint_limit",
    "joint_speed",
    "joint_accel",
    "stability",
    "torque",
    "friction",
    "collision",
    "slip",
    "contact",
)


#: Unit of a violation's ``value`` and ``limit``, by kind.
UNITS: dict[str, str] = {
    "joint_limit": "rad",
    "joint_speed": "rad/s",
    "joint_accel": "rad/s²",
    "stability": "m",
    "torque": "Nm",
    "friction": "of the weight",
    "collision": "m",
    "slip": "m",
    "contact": "m",
}


def _json_number(value: float) -> float | None:
    """A float for JSON: non-finite values (a stance without supports) become null."""
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class Violation:
    """One stretch of consecutive samples that break one rule.

    Attributes:
        kind: one of :data:`KINDS`.
        time: time of the first violating sample [s].
        time_end: time of the last violating sample [s].
        leg: the leg, ``body``, a support-polygon edge or a list of contacts (see the module
            docstring); None when the violation is about a joint.
        joint: the joint (canonical name); None when it is about a leg.
        value: the worst value over the stretch, in the unit of the kind (rad, rad/s, rad/s²,
            m, Nm, or a fraction of the weight for ``friction``).
        limit: the limit the value breaks, same unit.
        message: what is wrong at the worst sample, for people.
        samples: number of violating samples in the stretch.
    """

    kind: str
    time: float
    time_end: float
    leg: str | None
    joint: str | None
    value: float
    limit: float
    message: str
    samples: int

    def to_json(self) -> dict[str, Any]:
        """The violation as DESIGN §5 prints it (plus ``time_end`` and ``samples``)."""
        doc: dict[str, Any] = {"kind": self.kind, "time": self.time, "time_end": self.time_end}
        if self.joint is not None:
            doc["joint"] = self.joint
        else:
            doc["leg"] = self.leg
        doc["value"] = _json_number(self.value)
        doc["limit"] = _json_number(self.limit)
        doc["message"] = self.message
        doc["samples"] = self.samples
        return doc


@dataclass(frozen=True)
class CheckResult:
    """What one check found.

    Attributes:
        violations: the violations, in time order.
        summary: figures for the report's summary (floats, None when there is none; units
            in the check's docs).
        series: per-sample curves (N,) for the report's figures, e.g. ``stability_margin``.
    """

    violations: list[Violation] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    series: dict[str, np.ndarray] = field(default_factory=dict)


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop (exclusive) indices of the stretches of True in a 1-D mask."""
    padded = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    change = np.flatnonzero(padded[1:] != padded[:-1])
    return change[0::2], change[1::2]


def grouped(
    kind: str,
    time: np.ndarray,
    mask: np.ndarray,
    value: np.ndarray,
    limit: float | np.ndarray,
    message: Callable[[int], str],
    *,
    leg: str | Callable[[int], str] | None = None,
    joint: str | None = None,
    worst: str = "max",
    severity: np.ndarray | None = None,
) -> list[Violation]:
    """One :class:`Violation` per stretch of consecutive True samples of ``mask``.

    Args:
        kind: the violation kind.
        time: sample times (N,) [s].
        mask: violating samples (N,).
        value: the checked quantity per sample (N,).
        limit: the limit, one for all samples or per sample (N,); reported at the worst one.
        message: sample index → the message for the worst sample of a stretch.
        leg: the leg, or sample index → leg label (taken at the worst sample).
        joint: the joint.
        worst: ``max`` when a larger value is worse, ``min`` when a smaller one is,
            ``abs`` when the larger magnitude is.
        severity: per-sample badness (N,), larger is worse, when it is not the value itself
            (a joint value is worst where it lies farthest outside its range).
    """
    starts, stops = runs(mask)
    if starts.size == 0:
        return []
    value = np.asarray(value, dtype=float)
    limits = np.broadcast_to(np.asarray(limit, dtype=float), value.shape)
    if severity is not None:
        key = np.asarray(severity, dtype=float)
    else:
        key = {"max": value, "min": -value, "abs": np.abs(value)}[worst]
    key = np.where(np.isnan(key), np.inf, key)  # NaN (no answer) is the worst of all
    out = []
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        k = a + int(np.argmax(key[a:b]))
        out.append(
            Violation(
                kind=kind,
                time=float(time[a]),
                time_end=float(time[b - 1]),
                leg=leg(k) if callable(leg) else leg,
                joint=joint,
                value=float(value[k]),
                limit=float(limits[k]),
                message=message(k),
                samples=b - a,
            )
        )
    return out


__all__ = ["KINDS", "UNITS", "CheckResult", "Violation", "grouped", "runs"]
