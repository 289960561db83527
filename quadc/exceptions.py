"""The errors quadc raises.

Every error is a :class:`QuadcError`. Each subclass takes structured fields and builds its own
message, so that the command line can print one clear line and tests can assert the fields.
``exit_code`` is what the command line exits with (DESIGN §5): 2 for bad input, 1 for work that
is well-formed but infeasible, 3 for an internal failure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def _show(value: Any) -> str:
    """Render an offending value for a message, short and unambiguous."""
    if isinstance(value, float):
        if math.isnan(value) or math.isinf(value):
            return str(value)
        return repr(value)
    if isinstance(value, str):
        text = value if len(value) <= 60 else value[:57] + "..."
        return repr(text)
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class QuadcError(Exception):
    """Root of every error quadc raises on purpose."""

    exit_code = 3

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:
        return self.message

    def __reduce__(self) -> tuple[Any, ...]:
        # Subclasses take structured fields, not the message: pickle (a forked encoder hands
        # its error back) rebuilds the error from its state instead of calling __init__.
        return _rebuilt, (type(self), self.args, self.__dict__)


def _rebuilt(cls: type[QuadcError], args: tuple[Any, ...], state: dict[str, Any]) -> QuadcError:
    err = cls.__new__(cls)
    Exception.__init__(err, *args)
    err.__dict__.update(state)
    return err


class InputError(QuadcError):
    """The user's input is malformed: exit 2."""

    exit_code = 2


class InfeasibleError(QuadcError):
    """The input is well-formed but the robot cannot do it: exit 1."""

    exit_code = 1


class MissionError(InputError):
    """A mission file is malformed.

    Args:
        file: the mission file.
        line: 1-based line of the offending key or item, or None when the file as a whole is
            wrong (missing, empty, not UTF-8).
        col: 1-based column.
        path: dotted path of the field, e.g. ``terrain.3.rise`` (segments count from 0).
        problem: what is wrong and what is allowed.
        value: the offending value, shown as ``(got VALUE)``; omitted when ``_MISSING``.
    """

    _MISSING: Any = object()

    def __init__(
        self,
        file: str | Path,
        problem: str,
        *,
        line: int | None = None,
        col: int | None = None,
        path: str = "",
        value: Any = _MISSING,
    ) -> None:
        self.file = str(file)
        self.line = line
        self.col = col
        self.path = path
        self.problem = problem
        self.value = value
        where = self.file if line is None else f"{self.file}:{line}:{col or 1}"
        text = f"{where}: {path}: {problem}" if path else f"{where}: {problem}"
        if value is not MissionError._MISSING:
            text += f" (got {_show(value)})"
        super().__init__(text)


class TableError(InputError):
    """A trajectory table (CSV or MCAP) is malformed or inconsistent.

    Args:
        file: the table file (or ``<memory>`` for an in-memory trajectory).
        problem: what is wrong and what is allowed.
        row: 1-based line of the file (CSV) or sample index (MCAP), when known.
        column: the column or field name, when known.
        value: the offending value.
    """

    _MISSING: Any = object()

    def __init__(
        self,
        file: str | Path,
        problem: str,
        *,
        row: int | None = None,
        column: str | None = None,
        value: Any = _MISSING,
    ) -> None:
        self.file = str(file)
        self.row = row
        self.column = column
        self.problem = problem
        self.value = value
        where = self.file
        if row is not None:
            where += f":{row}"
        text = f"{where}: column {column}: {problem}" if column else f"{where}: {problem}"
        if value is not TableError._MISSING:
            text += f" (got {_show(value)})"
        super().__init__(text)


class RobotModelError(InputError):
    """The robot description cannot be used (missing file, bad URDF, unexpected structure)."""

    def __init__(self, file: str | Path, problem: str) -> None:
        self.file = str(file)
        self.problem = problem
        super().__init__(f"{self.file}: {problem}")


class OutputExistsError(InputError):
    """An output file exists and ``--overwrite`` was not given."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        super().__init__(f"{self.path}: exists; pass --overwrite to replace it")


class UnreachableError(InfeasibleError):
    """A foot target lies outside the leg's reach.

    Args:
        leg: ``LF``, ``RF``, ``LH`` or ``RH``.
        target_in_hip: the requested foot position relative to the HAA joint [m].
        distance: the distance the leg would have to span in its plane [m].
        reach: the allowed span ``(min, max)`` [m].
    """

    def __init__(
        self,
        leg: str,
        target_in_hip: Sequence[float],
        distance: float,
        reach: tuple[float, float],
        *,
        context: str = "",
    ) -> None:
        self.leg = leg
        self.target_in_hip = tuple(float(v) for v in target_in_hip)
        self.distance = float(distance)
        self.reach = reach
        self.context = context
        target = ", ".join(f"{v:+.4f}" for v in self.target_in_hip)
        if math.isnan(self.distance):  # nearer the HAA axis than the hip's lateral offset
            need = "lies nearer the hip's abduction axis than the leg's sideways offset"
        else:
            need = f"needs a leg span of {self.distance:.4f} m"
        text = (
            f"{leg}: foot target ({target}) m from the hip {need}; the leg reaches "
            f"{reach[0]:.4f}..{reach[1]:.4f} m"
        )
        if context:
            text = f"{context}: {text}"
        super().__init__(text)


class JointLimitError(InfeasibleError):
    """The inverse kinematics answer lies outside a joint's position limits."""

    def __init__(
        self, joint: str, value: float, limits: tuple[float, float], *, context: str = ""
    ) -> None:
        self.joint = joint
        self.value = float(value)
        self.limits = limits
        self.context = context
        text = (
            f"{joint}: needs {math.degrees(value):+.1f} deg; its range is "
            f"{math.degrees(limits[0]):+.1f}..{math.degrees(limits[1]):+.1f} deg"
        )
        if context:
            text = f"{context}: {text}"
        super().__init__(text)


class CapabilityError(InfeasibleError):
    """A mission segment is beyond what the robot can do.

    Args:
        file: the mission file.
        line: line of the segment.
        col: column of the segment.
        segment: index of the segment (from 0) and its type, e.g. ``terrain.2 (doorsill)``.
        quantity: the quantity that is too large, e.g. ``height``.
        value: its value.
        limit: the largest value the robot can handle.
        reason: why the limit is what it is.
    """

    def __init__(
        self,
        file: str | Path,
        line: int | None,
        col: int | None,
        segment: str,
        quantity: str,
        value: float,
        limit: float,
        reason: str,
        *,
        unit: str = "m",
    ) -> None:
        self.file = str(file)
        self.line = line
        self.col = col
        self.segment = segment
        self.quantity = quantity
        self.value = value
        self.limit = limit
        self.reason = reason
        where = self.file if line is None else f"{self.file}:{line}:{col or 1}"
        super().__init__(
            f"{where}: {segment}: {quantity} {value:g} {unit} is beyond the robot's reach; "
            f"the limit is {limit:g} {unit} ({reason})"
        )


class SolverError(QuadcError):
    """A numerical solver failed where it must not (an internal error, exit 3)."""

    def __init__(self, what: str, detail: str) -> None:
        self.what = what
        self.detail = detail
        super().__init__(f"{what}: {detail}")


__all__ = [
    "CapabilityError",
    "InfeasibleError",
    "InputError",
    "JointLimitError",
    "MissionError",
    "OutputExistsError",
    "QuadcError",
    "RobotModelError",
    "SolverError",
    "TableError",
    "UnreachableError",
]
