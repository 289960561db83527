"""What a compiled table does, in a few lines: timelines and figures for people to read.

Derived from the table itself (its labels, times and base positions), so that ``quadc
compile`` and ``quadc report`` tell the same story, and a table from elsewhere can be
summarised too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadc.trajectory import Trajectory


@dataclass(frozen=True)
class Run:
    """A stretch of samples with one label.

    Attributes:
        label: the configuration or gait.
        start, end: times of its first and last sample [s].
        x_start, x_end: the body's x there [m].
    """

    label: str
    start: float
    end: float
    x_start: float
    x_end: float

    def to_json(self) -> dict[str, object]:
        return {
            "label": self.label,
            "start_s": round(self.start, 6),
            "end_s": round(self.end, 6),
            "x_start_m": round(self.x_start, 6),
            "x_end_m": round(self.x_end, 6),
        }


def runs(trajectory: Trajectory, labels: np.ndarray) -> list[Run]:
    """Consecutive runs of equal labels, in time order."""
    values = np.asarray(labels)
    change = np.flatnonzero(values[1:] != values[:-1]) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [values.shape[0]]]) - 1
    x = trajectory.base_position[:, 0]
    t = trajectory.time
    return [
        Run(str(values[a]), float(t[a]), float(t[b]), float(x[a]), float(x[b]))
        for a, b in zip(starts.tolist(), stops.tolist(), strict=True)
    ]


def configuration_timeline(trajectory: Trajectory) -> list[Run]:
    """The configurations the robot stands in, in order (``switching`` runs between them)."""
    return runs(trajectory, trajectory.configuration)


def gait_timeline(trajectory: Trajectory) -> list[Run]:
    """The gaits, in order."""
    return runs(trajectory, trajectory.gait)


def configuration_sequence(trajectory: Trajectory) -> list[str]:
    """The configurations visited, in order, without ``switching`` and repeats."""
    out: list[str] = []
    for run in configuration_timeline(trajectory):
        if run.label != "switching" and (not out or out[-1] != run.label):
            out.append(run.label)
    return out


def speed_bound(trajectory: Trajectory, velocity_limit: np.ndarray) -> float:
    """The pure joint-speed bound of the sampled path, Σ_k max_j |Δq_j| / v_max_j [s]."""
    step = np.abs(np.diff(trajectory.joints, axis=0)) / velocity_limit
    return float(step.max(axis=1).sum())


__all__ = [
    "Run",
    "configuration_sequence",
    "configuration_timeline",
    "gait_timeline",
    "runs",
    "speed_bound",
]
