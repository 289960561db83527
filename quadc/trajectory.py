"""Trajectory: the one data type that compile, check, export, simulate and report share.

A :class:`Trajectory` is a time-stamped table of N samples (DESIGN §4): the base pose in the
world frame, the 12 joint angles in the canonical order of :data:`~quadc.robot.JOINT_NAMES`,
which feet bear load, whether the body rests on its wheels, and the configuration and gait
labels, plus a :class:`TableMeta` naming the mission, the robot and the sample rate. It is
checked completely when it is made, so any Trajectory that exists is well-formed; whether it is
*feasible* is the checker's business (:mod:`quadc.check`), never this module's.

The arrays are copies made read-only, so a Trajectory can be shared without defensive copies.
Equality (``==``) is bit-exact: the same metadata and the same bits in every array (so ``0.0``
and ``-0.0`` differ), which is what the CSV and MCAP round trips promise.

Rows in errors: a Trajectory built in memory names samples by their 0-based index; the readers
pass ``source`` and ``first_row`` so that the same checks name the file and its 1-based line
(CSV) or the sample index (MCAP).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Sequence
from dataclasses import InitVar, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadc import __version__
from quadc.configurations import CONFIGURATION_NAMES
from quadc.exceptions import TableError
from quadc.robot import JOINT_NAMES, LEGS

#: The table format version this quadc reads and writes (``# quadc_table: 1``).
TABLE_VERSION = 1
#: Gait labels (DESIGN §4).
GAITS: tuple[str, ...] = ("stand", "walking", "climbing", "crawling", "transition")
#: Configuration labels: the five configurations, or ``switching`` while changing between them.
CONFIG_LABELS: tuple[str, ...] = (*CONFIGURATION_NAMES, "switching")
#: The units line of every table; quadc tables are SI with radians (DESIGN §2).
UNITS = "time=s length=m angle=rad"

#: Largest allowed |time[k] - k / rate_hz| [s].
TIME_TOLERANCE = 1e-9
#: Largest allowed | |q| - 1 | of a base orientation quaternion [-].
QUAT_TOLERANCE = 1e-9

TIME_COLUMN = "time"
BASE_POSITION_COLUMNS: tuple[str, ...] = ("base_x", "base_y", "base_z")
BASE_QUAT_COLUMNS: tuple[str, ...] = ("base_qx", "base_qy", "base_qz", "base_qw")
JOINT_COLUMNS: tuple[str, ...] = JOINT_NAMES
CONTACT_COLUMNS: tuple[str, ...] = tuple(f"{leg}_contact" for leg in LEGS)
#: Every column of a table, in the order quadc writes them (DESIGN §4).
TABLE_COLUMNS: tuple[str, ...] = (
    TIME_COLUMN,
    *BASE_POSITION_COLUMNS,
    *BASE_QUAT_COLUMNS,
    *JOINT_COLUMNS,
    *CONTACT_COLUMNS,
    "body_contact",
    "configuration",
    "gait",
)
#: Header fields of a table, in the order quadc writes them.
HEADER_FIELDS: tuple[str, ...] = (
    "quadc_table",
    "quadc_version",
    "mission",
    "robot",
    "rate_hz",
    "units",
)

_MEMORY = "<memory>"
_SHA256 = re.compile(r"[0-9a-f]{64}")
_ROBOT_FIELD = re.compile(r"(\S+)\s+urdf_sha256=(\S*)")
_UNSIGNED = re.compile(r"[0-9]+")


def table_error_at(error: TableError, file: str | Path, row: int | None = None) -> TableError:
    """The same problem as ``error``, reported against ``file`` (and ``row`` when given)."""
    extra: dict[str, Any] = {}
    if error.value is not TableError._MISSING:
        extra["value"] = error.value
    return TableError(
        file,
        error.problem,
        row=error.row if row is None else row,
        column=error.column,
        **extra,
    )


def _check_text(file: str | Path, name: str, value: Any, *, spaces: bool) -> None:
    """A header text must survive a ``# key: value`` line unchanged."""
    if not isinstance(value, str) or not value:
        raise TableError(file, f"header field {name} must be a non-empty string", value=value)
    if value != value.strip() or not value.isprintable():
        raise TableError(
            file,
            f"header field {name} must be printable without leading or trailing spaces",
            value=value,
        )
    if not spaces and any(c.isspace() for c in value):
        raise TableError(file, f"header field {name} must not contain spaces", value=value)


@dataclass(frozen=True)
class TableMeta:
    """What a table is: its mission, robot and sample rate.

    Attributes:
        mission: the mission's name.
        robot: the robot's name (the URDF's ``<robot name>``).
        urdf_sha256: SHA-256 of the URDF text (UTF-8), 64 lowercase hex digits, so that a
            table is never played on, checked against or exported with another robot.
        rate_hz: sample rate [Hz]; sample k is at time k / rate_hz.
        quadc_version: the quadc that wrote the table.
        table_version: the table format version; only :data:`TABLE_VERSION` exists.

    Raises:
        TableError: a field is malformed (file ``<memory>``).
    """

    mission: str
    robot: str
    urdf_sha256: str
    rate_hz: int
    quadc_version: str = __version__
    table_version: int = TABLE_VERSION

    def __post_init__(self) -> None:
        _check_text(_MEMORY, "mission", self.mission, spaces=True)
        _check_text(_MEMORY, "robot", self.robot, spaces=False)
        _check_text(_MEMORY, "quadc_version", self.quadc_version, spaces=False)
        if not isinstance(self.urdf_sha256, str) or not _SHA256.fullmatch(self.urdf_sha256):
            raise TableError(
                _MEMORY,
                "urdf_sha256 must be 64 lowercase hexadecimal digits",
                value=self.urdf_sha256,
            )
        if isinstance(self.rate_hz, bool) or not isinstance(self.rate_hz, int | np.integer):
            raise TableError(_MEMORY, "rate_hz must be an integer [Hz]", value=self.rate_hz)
        if self.rate_hz < 1:
            raise TableError(_MEMORY, "rate_hz must be a positive integer [Hz]", value=self.rate_hz)
        object.__setattr__(self, "rate_hz", int(self.rate_hz))
        if self.table_version != TABLE_VERSION or isinstance(self.table_version, bool):
            raise TableError(
                _MEMORY,
                f"unknown table version; this quadc ({__version__}) reads version {TABLE_VERSION}",
                value=self.table_version,
            )

    def fields(self) -> dict[str, str]:
        """The header fields as the CSV comment lines and the MCAP ``quadc`` metadata hold them."""
        return {
            "quadc_table": str(self.table_version),
            "quadc_version": self.quadc_version,
            "mission": self.mission,
            "robot": f"{self.robot}  urdf_sha256={self.urdf_sha256}",
            "rate_hz": str(self.rate_hz),
            "units": UNITS,
        }

    @classmethod
    def from_fields(
        cls,
        fields: dict[str, str],
        file: str | Path,
        rows: dict[str, int] | None = None,
    ) -> TableMeta:
        """Parse header fields (see :meth:`fields`).

        Args:
            fields: field name → text.
            file: where they came from, for errors.
            rows: field name → line of the file it came from, for errors.

        Raises:
            TableError: a field is missing, unknown or malformed; naming the file and line.
        """
        rows = rows or {}
        for name in fields:
            if name not in HEADER_FIELDS:
                raise TableError(
                    file,
                    f"unknown header field {name!r}; the fields are {', '.join(HEADER_FIELDS)}",
                    row=rows.get(name),
                )
        for name in HEADER_FIELDS:
            if name not in fields:
                raise TableError(
                    file,
                    f"missing header field '# {name}: ...'; a quadc table starts with the "
                    f"comment lines {', '.join(HEADER_FIELDS)}",
                )
        version = fields["quadc_table"]
        if version != str(TABLE_VERSION):
            raise TableError(
                file,
                f"unknown table version in '# quadc_table'; this quadc ({__version__}) reads "
                f"version {TABLE_VERSION}",
                row=rows.get("quadc_table"),
                value=version,
            )
        robot = _ROBOT_FIELD.fullmatch(fields["robot"])
        if robot is None or not _SHA256.fullmatch(robot.group(2)):
            raise TableError(
                file,
                "'# robot' must be 'NAME  urdf_sha256=HEX' with 64 lowercase hex digits",
                row=rows.get("robot"),
                value=fields["robot"],
            )
        rate = fields["rate_hz"]
        if not _UNSIGNED.fullmatch(rate) or int(rate) < 1:
            raise TableError(
                file,
                "'# rate_hz' must be a positive integer [Hz]",
                row=rows.get("rate_hz"),
                value=rate,
            )
        if fields["units"] != UNITS:
            raise TableError(
                file,
                f"'# units' must be {UNITS!r} (quadc tables are SI with radians)",
                row=rows.get("units"),
                value=fields["units"],
            )
        for name, value in (
            ("mission", fields["mission"]),
            ("quadc_version", fields["quadc_version"]),
        ):
            try:
                _check_text(file, name, value, spaces=name == "mission")
            except TableError as err:
                raise table_error_at(err, file, rows.get(name)) from None
        return cls(
            mission=fields["mission"],
            robot=robot.group(1),
            urdf_sha256=robot.group(2),
            rate_hz=int(rate),
            quadc_version=fields["quadc_version"],
            table_version=TABLE_VERSION,
        )


@dataclass(frozen=True)
class RestEnds:
    """How still the first and last samples are (see :meth:`Trajectory.at_rest_ends`).

    Attributes:
        start: the first two samples are at rest within the tolerance.
        end: the last two samples are at rest within the tolerance.
        start_joint_speed: largest joint speed between the first two samples [rad/s].
        end_joint_speed: largest joint speed between the last two samples [rad/s].
        start_base_speed: base speed between the first two samples [m/s].
        end_base_speed: base speed between the last two samples [m/s].
        start_base_turn_rate: base turn rate between the first two samples [rad/s].
        end_base_turn_rate: base turn rate between the last two samples [rad/s].
    """

    start: bool
    end: bool
    start_joint_speed: float
    end_joint_speed: float
    start_base_speed: float
    end_base_speed: float
    start_base_turn_rate: float
    end_base_turn_rate: float

    def __bool__(self) -> bool:
        return self.start and self.end


def _float_array(file: str | Path, name: str, value: Any, trailing: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64, order="C", copy=True)
    except (TypeError, ValueError) as err:
        raise TableError(file, f"{name} must hold numbers: {err}") from None
    if arr.ndim != 1 + len(trailing) or arr.shape[1:] != trailing:
        want = ", ".join(["N", *map(str, trailing)])
        raise TableError(file, f"{name} must have shape ({want}) (got {arr.shape})")
    return arr


def _flag_array(file: str | Path, name: str, value: Any, trailing: tuple[int, ...]) -> np.ndarray:
    arr = np.array(value, copy=True)
    if arr.ndim != 1 + len(trailing) or arr.shape[1:] != trailing:
        want = ", ".join(["N", *map(str, trailing)])
        raise TableError(file, f"{name} must have shape ({want}) (got {arr.shape})")
    if arr.dtype == np.bool_:
        return np.ascontiguousarray(arr)
    if arr.dtype.kind not in "iu" and arr.size:
        raise TableError(file, f"{name} must hold booleans or 0/1 (got dtype {arr.dtype})")
    return np.ascontiguousarray(arr.astype(np.int64))  # 0/1 checked by the caller, per row


def _label_array(file: str | Path, name: str, value: Any) -> np.ndarray:
    arr = np.array(value, copy=True)
    if arr.ndim != 1:
        raise TableError(file, f"{name} must have shape (N,) (got {arr.shape})")
    if arr.dtype.kind == "O" and all(isinstance(v, str) for v in arr.tolist()):
        arr = arr.astype(np.str_)
    if arr.dtype.kind != "U" and arr.size:
        raise TableError(file, f"{name} must hold strings (got dtype {arr.dtype})")
    return np.ascontiguousarray(arr.astype(np.str_))


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False, repr=False)
class Trajectory:
    """A time-stamped table of N >= 2 samples (DESIGN §4), validated on construction.

    Attributes:
        time: sample times (N,) [s]; time[0] = 0 and time[k] = k / rate_hz within
            :data:`TIME_TOLERANCE`.
        base_position: base frame origin in the world frame (N, 3) [m].
        base_quat: base orientation, base to world, as unit quaternions (N, 4) x, y, z, w.
        joints: joint angles (N, 12) in :data:`~quadc.robot.JOINT_NAMES` order [rad].
        contacts: foot bears load (N, 4) bool, legs in :data:`~quadc.robot.LEGS` order.
        body_contact: the body rests on its wheels (N,) bool.
        configuration: (N,) one of :data:`CONFIG_LABELS`.
        gait: (N,) one of :data:`GAITS`.
        meta: what the table is (mission, robot, rate).
        source: (init only) the file the arrays came from, for errors; ``<memory>`` if none.
        first_row: (init only) the row number errors give sample 0: the 1-based line of the
            first data row for a CSV, 0 for a sample index.

    Raises:
        TableError: a shape, a value or a label is not allowed; naming the row and column.
    """

    time: np.ndarray
    base_position: np.ndarray
    base_quat: np.ndarray
    joints: np.ndarray
    contacts: np.ndarray
    body_contact: np.ndarray
    configuration: np.ndarray
    gait: np.ndarray
    meta: TableMeta
    source: InitVar[str | Path] = _MEMORY
    first_row: InitVar[int] = 0

    def __post_init__(self, source: str | Path, first_row: int) -> None:
        file = str(source)
        if not isinstance(self.meta, TableMeta):
            raise TableError(file, f"meta must be a TableMeta (got {type(self.meta).__name__})")
        arrays = {
            "time": _float_array(file, "time", self.time, ()),
            "base_position": _float_array(file, "base_position", self.base_position, (3,)),
            "base_quat": _float_array(file, "base_quat", self.base_quat, (4,)),
            "joints": _float_array(file, "joints", self.joints, (12,)),
            "contacts": _flag_array(file, "contacts", self.contacts, (4,)),
            "body_contact": _flag_array(file, "body_contact", self.body_contact, ()),
            "configuration": _label_array(file, "configuration", self.configuration),
            "gait": _label_array(file, "gait", self.gait),
        }
        n = arrays["time"].shape[0]
        for name, arr in arrays.items():
            if arr.shape[0] != n:
                raise TableError(file, f"{name} has {arr.shape[0]} samples but time has {n}")
        if n < 2:
            raise TableError(file, f"a table needs at least 2 samples (got {n})")
        _validate(arrays, self.meta, file, first_row)
        for name in ("contacts", "body_contact"):
            arrays[name] = arrays[name].astype(np.bool_)
        for name, arr in arrays.items():
            object.__setattr__(self, name, _frozen(arr))

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def from_samples(
        cls,
        meta: TableMeta,
        *,
        base_position: Any,
        base_quat: Any,
        joints: Any,
        contacts: Any = True,
        body_contact: Any = False,
        configuration: str | Sequence[str] | np.ndarray,
        gait: str | Sequence[str] | np.ndarray,
    ) -> Trajectory:
        """A Trajectory whose time is exactly ``arange(N) / meta.rate_hz``.

        ``contacts``, ``body_contact``, ``configuration`` and ``gait`` may be single values,
        repeated for every sample; N is the length of ``joints``.
        """
        joints_arr = np.asarray(joints, dtype=np.float64)
        n = joints_arr.shape[0] if joints_arr.ndim == 2 else 0
        return cls(
            time=np.arange(n, dtype=np.float64) / meta.rate_hz,
            base_position=base_position,
            base_quat=base_quat,
            joints=joints_arr,
            contacts=np.broadcast_to(np.asarray(contacts), (n, 4)),
            body_contact=np.broadcast_to(np.asarray(body_contact), (n,)),
            configuration=np.broadcast_to(np.asarray(configuration, dtype=np.str_), (n,)),
            gait=np.broadcast_to(np.asarray(gait, dtype=np.str_), (n,)),
            meta=meta,
        )

    # -- views ----------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.time.shape[0])

    @property
    def rate_hz(self) -> int:
        """Sample rate [Hz]."""
        return self.meta.rate_hz

    @property
    def dt(self) -> float:
        """Sample period 1 / rate_hz [s]."""
        return 1.0 / self.meta.rate_hz

    @property
    def duration(self) -> float:
        """Time of the last sample [s]."""
        return float(self.time[-1])

    def joint(self, name: str) -> np.ndarray:
        """One joint's angles (N,) [rad], read-only.

        Raises:
            KeyError: ``name`` is not one of :data:`~quadc.robot.JOINT_NAMES`.
        """
        try:
            index = JOINT_NAMES.index(name)
        except ValueError:
            raise KeyError(f"no joint {name!r}; the joints are {', '.join(JOINT_NAMES)}") from None
        return self.joints[:, index]

    def slice(self, start: int = 0, stop: int | None = None) -> Trajectory:
        """Samples ``start:stop`` (Python slice rules) as a new Trajectory starting at time 0.

        The new time is exactly ``arange(n) / rate_hz``; every other array is copied as is.

        Raises:
            TableError: fewer than 2 samples remain.
        """
        rows = range(self.n)[start:stop]
        if rows.step != 1 or len(rows) < 2:
            raise TableError(
                _MEMORY,
                f"slice {start}:{stop} of a table of {self.n} samples leaves {len(rows)}; "
                "a table needs at least 2",
            )
        part = slice(rows.start, rows.stop)
        return Trajectory(
            time=np.arange(len(rows), dtype=np.float64) / self.meta.rate_hz,
            base_position=self.base_position[part],
            base_quat=self.base_quat[part],
            joints=self.joints[part],
            contacts=self.contacts[part],
            body_contact=self.body_contact[part],
            configuration=self.configuration[part],
            gait=self.gait[part],
            meta=self.meta,
        )

    def with_meta(self, **changes: Any) -> Trajectory:
        """The same samples with some :class:`TableMeta` fields changed (e.g. ``mission``)."""
        return dataclasses.replace(self, meta=dataclasses.replace(self.meta, **changes))

    def at_rest_ends(self, tolerance: float = 1e-6) -> RestEnds:
        """Whether the first and last rows are at rest (DESIGN §4), as a report.

        Rest is judged by finite differences over the first and the last sample period: the
        largest joint speed [rad/s], the base speed [m/s] and the base turn rate [rad/s] must
        all be at most ``tolerance``. It is not enforced here; the checker decides.
        """

        def speeds(a: int, b: int) -> tuple[float, float, float]:
            joint = float(np.max(np.abs(self.joints[b] - self.joints[a]))) / self.dt
            base = float(np.linalg.norm(self.base_position[b] - self.base_position[a])) / self.dt
            dot = min(1.0, abs(float(np.dot(self.base_quat[a], self.base_quat[b]))))
            turn = 2.0 * math.acos(dot) / self.dt
            return joint, base, turn

        first = speeds(0, 1)
        last = speeds(self.n - 2, self.n - 1)
        return RestEnds(
            start=max(first) <= tolerance,
            end=max(last) <= tolerance,
            start_joint_speed=first[0],
            end_joint_speed=last[0],
            start_base_speed=first[1],
            end_base_speed=last[1],
            start_base_turn_rate=first[2],
            end_base_turn_rate=last[2],
        )

    # -- comparison -----------------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        """Bit-exact equality of the metadata and every array."""
        if not isinstance(other, Trajectory):
            return NotImplemented
        if self.meta != other.meta or self.n != other.n:
            return False
        for name in ("time", "base_position", "base_quat", "joints"):
            a, b = getattr(self, name), getattr(other, name)
            if not np.array_equal(a.view(np.uint64), b.view(np.uint64)):
                return False
        return all(
            np.array_equal(getattr(self, name), getattr(other, name))
            for name in ("contacts", "body_contact", "configuration", "gait")
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"Trajectory(mission={self.meta.mission!r}, n={self.n}, "
            f"duration={self.duration:g} s, rate_hz={self.meta.rate_hz})"
        )


def _validate(arrays: dict[str, np.ndarray], meta: TableMeta, file: str, first_row: int) -> None:
    """Check the values of a table's arrays; errors name the row and column."""

    def fail(k: int, column: str, problem: str, value: Any) -> TableError:
        return TableError(file, problem, row=first_row + int(k), column=column, value=value)

    for name, columns in (
        ("time", (TIME_COLUMN,)),
        ("base_position", BASE_POSITION_COLUMNS),
        ("base_quat", BASE_QUAT_COLUMNS),
        ("joints", JOINT_COLUMNS),
    ):
        arr = arrays[name].reshape(arrays[name].shape[0], -1)
        bad = ~np.isfinite(arr)
        if bad.any():
            k, j = np.argwhere(bad)[0]
            raise fail(k, columns[j], "NaN and Inf are not allowed", float(arr[k, j]))

    time = arrays["time"]
    if time[0] != 0.0:
        raise fail(0, TIME_COLUMN, "time must start at 0 s", float(time[0]))
    steps = np.diff(time)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise fail(
            k,
            TIME_COLUMN,
            f"time must increase strictly (the previous sample is at {time[k - 1]!r} s)",
            float(time[k]),
        )
    expected = np.arange(time.shape[0], dtype=np.float64) / meta.rate_hz
    off = np.abs(time - expected) > TIME_TOLERANCE
    if off.any():
        k = int(np.argmax(off))
        step = float(time[k] - time[k - 1])
        if k == 1:
            raise fail(
                k,
                TIME_COLUMN,
                f"the time step {step!r} s disagrees with rate_hz {meta.rate_hz} "
                f"(step {1.0 / meta.rate_hz!r} s)",
                float(time[k]),
            )
        raise fail(
            k,
            TIME_COLUMN,
            f"time is not uniform at rate_hz {meta.rate_hz}: sample {k} must be at "
            f"{expected[k]!r} s within {TIME_TOLERANCE:g} s",
            float(time[k]),
        )

    norms = np.linalg.norm(arrays["base_quat"], axis=1)
    off = np.abs(norms - 1.0) > QUAT_TOLERANCE
    if off.any():
        k = int(np.argmax(off))
        raise fail(
            k,
            "base_qx..base_qw",
            f"the base quaternion must have unit norm within {QUAT_TOLERANCE:g}",
            float(norms[k]),
        )

    for name, columns in (("contacts", CONTACT_COLUMNS), ("body_contact", ("body_contact",))):
        arr = arrays[name]
        if arr.dtype == np.bool_:
            continue
        flat = arr.reshape(arr.shape[0], -1)
        bad = (flat != 0) & (flat != 1)
        if bad.any():
            k, j = np.argwhere(bad)[0]
            raise fail(k, columns[j], "a contact flag must be 0 or 1", int(flat[k, j]))

    for name, allowed in (("configuration", CONFIG_LABELS), ("gait", GAITS)):
        arr = arrays[name]
        bad = ~np.isin(arr, allowed)
        if bad.any():
            k = int(np.argmax(bad))
            raise fail(k, name, f"unknown {name}; allowed: {', '.join(allowed)}", str(arr[k]))


def read_table(path: str | Path) -> Trajectory:
    """Read a table, CSV or MCAP by its extension (``.csv``, ``.mcap``).

    Raises:
        TableError: the extension is neither, or the file is not a valid table.
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        from quadc.io.csv import read_csv

        return read_csv(path)
    if suffix == ".mcap":
        from quadc.io.mcap import read_mcap

        return read_mcap(path)
    raise TableError(
        path, f"unknown table format {suffix or '(no extension)'!r}; expected .csv or .mcap"
    )


__all__ = [
    "BASE_POSITION_COLUMNS",
    "BASE_QUAT_COLUMNS",
    "CONFIG_LABELS",
    "CONTACT_COLUMNS",
    "GAITS",
    "HEADER_FIELDS",
    "JOINT_COLUMNS",
    "QUAT_TOLERANCE",
    "TABLE_COLUMNS",
    "TABLE_VERSION",
    "TIME_COLUMN",
    "TIME_TOLERANCE",
    "UNITS",
    "RestEnds",
    "TableMeta",
    "Trajectory",
    "read_table",
    "table_error_at",
]
