"""Trajectory tables as CSV (DESIGN §4): the writer and a strict reader, round-trip exact.

The file is UTF-8 with ``\\n`` line ends: six comment lines (``# key: value``, the fields of
:meth:`~quadc.trajectory.TableMeta.fields`), one header row naming the columns of
:data:`~quadc.trajectory.TABLE_COLUMNS`, then one row per sample. Floats are printed with
Python's ``repr``, the shortest text that reads back to the same bits, so CSV → Trajectory →
CSV is byte-identical; flags are ``0``/``1``.

The reader accepts the columns in any order (they are matched by name) and a missing final
newline or a UTF-8 byte-order mark, and nothing else that is not the format: every refusal is a
:class:`~quadc.exceptions.TableError` naming the file, the 1-based line and the column.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from quadc.exceptions import TableError
from quadc.io.files import write_atomic
from quadc.trajectory import (
    BASE_POSITION_COLUMNS,
    BASE_QUAT_COLUMNS,
    CONTACT_COLUMNS,
    JOINT_COLUMNS,
    TABLE_COLUMNS,
    TIME_COLUMN,
    TableMeta,
    Trajectory,
)

_FLOAT_COLUMNS: tuple[str, ...] = (
    TIME_COLUMN,
    *BASE_POSITION_COLUMNS,
    *BASE_QUAT_COLUMNS,
    *JOINT_COLUMNS,
)
_FLAG_COLUMNS: tuple[str, ...] = (*CONTACT_COLUMNS, "body_contact")
_LABEL_COLUMNS: tuple[str, ...] = ("configuration", "gait")
#: Rows joined and encoded together (:func:`csv_bytes`).
BLOCK_ROWS = 2048
# A decimal number as repr and %.17g print it; float() alone would also take "1_0", " 1",
# "nan" and "infinity".
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
#: A column of them, one per line; atomic, so that a bad cell is found in linear time.
_NUMBERS = re.compile(rf"(?>(?>{_NUMBER.pattern})\n)*+(?>{_NUMBER.pattern})")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_COMMENT = re.compile(r"#\s*([A-Za-z_][A-Za-z0-9_]*)\s*:(.*)")


def csv_bytes(traj: Trajectory) -> bytes:
    """The CSV text of a table, encoded UTF-8.

    Each float is written as ``repr`` writes it (the shortest text that reads back to the same
    float). Most cells repeat the one above them (the feet that stand while one swings, the
    base while it holds), so each column's text is made once per change of its value, bit for
    bit (``-0.0`` is not ``0.0``), and carried down.
    """
    lines = [f"# {key}: {value}" for key, value in traj.meta.fields().items()]
    lines.append(",".join(TABLE_COLUMNS))
    floats = np.ascontiguousarray(
        np.hstack([traj.time[:, None], traj.base_position, traj.base_quat, traj.joints]),
        dtype=np.float64,
    )
    bits = floats.view(np.int64)
    columns = []
    for j in range(floats.shape[1]):
        change = np.ones(traj.n, dtype=bool)
        change[1:] = bits[1:, j] != bits[:-1, j]
        texts = np.array([repr(v) for v in floats[change, j].tolist()], dtype=object)
        columns.append(texts[np.cumsum(change) - 1])
    flags = np.hstack([traj.contacts, traj.body_contact[:, None]])
    columns.extend(np.where(flags[:, j], "1", "0").astype(object) for j in range(flags.shape[1]))
    columns.append(np.asarray(traj.configuration, dtype=object))
    columns.append(np.asarray(traj.gait, dtype=object))
    # The rows BLOCK_ROWS at a time, each block encoded before the next is joined: a whole
    # table's rows as Python lists and strings at once took 100 MB on course, every new page
    # of it a page fault.
    parts = ["\n".join(lines).encode("utf-8")]
    for begin in range(0, traj.n, BLOCK_ROWS):
        cells = [c[begin : begin + BLOCK_ROWS].tolist() for c in columns]
        text = "\n".join(",".join(row) for row in zip(*cells, strict=True))
        parts.append(("\n" + text).encode("utf-8"))
    parts.append(b"\n")
    return b"".join(parts)


def write_csv(traj: Trajectory, path: str | Path, overwrite: bool = False) -> None:
    """Write a table as CSV, atomically.

    Raises:
        OutputExistsError: ``path`` exists and ``overwrite`` is False.
        InputError: the folder does not exist or cannot be written.
    """
    write_atomic(path, csv_bytes(traj), overwrite=overwrite)


def read_csv(path: str | Path) -> Trajectory:
    """Read a CSV table.

    Raises:
        TableError: the file is missing, unreadable or not a valid table; the message names
            the file, the line and the column.
    """
    file = Path(path)
    if not file.is_file():
        raise TableError(file, "no such table file" if not file.exists() else "not a file")
    try:
        data = file.read_bytes()
    except OSError as err:
        raise TableError(file, f"cannot read the file: {err.strerror}") from err
    return parse_csv(data, file)


def _line_of(data: bytes, offset: int) -> int:
    return data.count(b"\n", 0, offset) + 1


def parse_csv(data: bytes, file: str | Path = "<memory>") -> Trajectory:
    """Parse the bytes of a CSV table (see :func:`read_csv`); ``file`` names it in errors."""
    if not data:
        raise TableError(file, "the file is empty; expected a quadc CSV table")
    if b"\x00" in data:
        raise TableError(
            file,
            "binary content (NUL byte); expected a UTF-8 CSV table",
            row=_line_of(data, data.index(b"\x00")),
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise TableError(
            file,
            f"not UTF-8 text (byte 0x{data[err.start]:02x} at offset {err.start})",
            row=_line_of(data, err.start),
        ) from None
    if text.startswith("\ufeff"):
        text = text[1:]
    if "\r" in text:
        raise TableError(
            file,
            "line ends must be \\n, not \\r\\n or \\r",
            row=text.count("\n", 0, text.index("\r")) + 1,
        )
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    if not any(line.strip() for line in lines):
        raise TableError(file, "the file holds only blank lines; expected a quadc CSV table")

    # -- comment lines --------------------------------------------------------------------
    fields: dict[str, str] = {}
    rows: dict[str, int] = {}
    index = 0
    while index < len(lines) and lines[index].startswith("#"):
        line_no = index + 1
        match = _COMMENT.fullmatch(lines[index])
        if match is None:
            raise TableError(
                file, "a comment line must read '# key: value'", row=line_no, value=lines[index]
            )
        key, value = match.group(1), match.group(2).strip()
        if key in fields:
            raise TableError(
                file, f"duplicate header field '# {key}' (first on line {rows[key]})", row=line_no
            )
        fields[key] = value
        rows[key] = line_no
        index += 1
    if index == len(lines):
        raise TableError(file, "no header row after the comment lines", row=index)
    meta = TableMeta.from_fields(fields, file, rows)

    # -- header row -----------------------------------------------------------------------
    header_no = index + 1
    header = lines[index].split(",")
    seen: dict[str, int] = {}
    for name in header:
        if name in seen:
            raise TableError(file, "duplicate column", row=header_no, column=name)
        seen[name] = len(seen)
    for name in header:
        if name not in TABLE_COLUMNS:
            raise TableError(
                file,
                f"unknown column; the columns are {','.join(TABLE_COLUMNS)}",
                row=header_no,
                column=name,
            )
    for name in TABLE_COLUMNS:
        if name not in seen:
            raise TableError(file, "missing column", row=header_no, column=name)
    first_row = header_no + 1
    body = lines[index + 1 :]
    if not body:
        raise TableError(file, "no data rows after the header row", row=header_no)

    # -- cells ----------------------------------------------------------------------------
    width = len(header)
    table: list[list[str]] = []
    for k, line in enumerate(body):
        line_no = first_row + k
        if line.startswith("#"):
            raise TableError(file, "comment lines must come before the header row", row=line_no)
        if not line:
            raise TableError(file, "empty line", row=line_no)
        cells = line.split(",")
        if len(cells) != width:
            raise TableError(
                file, f"the row has {len(cells)} cells; the header has {width}", row=line_no
            )
        if "" in cells:
            raise TableError(file, "empty cell", row=line_no, column=header[cells.index("")])
        table.append(cells)

    n = len(table)
    floats = np.empty((n, len(_FLOAT_COLUMNS)))
    for j, name in enumerate(_FLOAT_COLUMNS):
        col = seen[name]
        column = [cells[col] for cells in table]
        # A whole column of numbers at once; where that fails, cell by cell for the message.
        if _NUMBERS.fullmatch("\n".join(column)):
            values = np.fromiter(map(float, column), dtype=np.float64, count=n)
            if np.isfinite(values).all():
                floats[:, j] = values
                continue
        for k, cells in enumerate(table):
            cell = cells[col]
            if not _NUMBER.fullmatch(cell):
                problem = (
                    "NaN and Inf are not allowed" if _NON_FINITE.fullmatch(cell) else "not a number"
                )
                raise TableError(file, problem, row=first_row + k, column=name, value=cell)
            value = float(cell)
            if not math.isfinite(value):
                raise TableError(
                    file, "the number overflows to Inf", row=first_row + k, column=name, value=cell
                )
            floats[k, j] = value
    flags = np.empty((n, len(_FLAG_COLUMNS)), dtype=np.bool_)
    for j, name in enumerate(_FLAG_COLUMNS):
        col = seen[name]
        column = [cells[col] for cells in table]
        if set(column) <= {"0", "1"}:
            flags[:, j] = np.asarray(column) == "1"
            continue
        for k, cells in enumerate(table):
            cell = cells[col]
            if cell not in ("0", "1"):
                raise TableError(
                    file, "a flag must be 0 or 1", row=first_row + k, column=name, value=cell
                )
            flags[k, j] = cell == "1"
    labels = {name: [cells[seen[name]] for cells in table] for name in _LABEL_COLUMNS}

    return Trajectory(
        time=floats[:, 0],
        base_position=floats[:, 1:4],
        base_quat=floats[:, 4:8],
        joints=floats[:, 8:20],
        contacts=flags[:, :4],
        body_contact=flags[:, 4],
        configuration=np.asarray(labels["configuration"]),
        gait=np.asarray(labels["gait"]),
        meta=meta,
        source=file,
        first_row=first_row,
    )


__all__ = ["csv_bytes", "parse_csv", "read_csv", "write_csv"]
