"""CSV tables: the exact format, bit-exact round trips, and one refusal per damage."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given

from quadc.exceptions import OutputExistsError, TableError
from quadc.io.csv import csv_bytes, parse_csv, read_csv, write_csv
from quadc.trajectory import TABLE_COLUMNS, Trajectory
from tests.tables import AWKWARD_FLOATS, body_shift_table, trajectories

FIRST_DATA_LINE = 8  # six comment lines, the header row, then the data


@pytest.fixture(scope="module")
def table() -> Trajectory:
    return body_shift_table(move_s=0.3, hold_s=0.1)


@pytest.fixture(scope="module")
def lines(table: Trajectory) -> list[str]:
    return csv_bytes(table).decode().split("\n")[:-1]


def test_format_is_design_section_4(table: Trajectory) -> None:
    text = csv_bytes(table).decode("utf-8")
    head = text.split("\n")[:7]
    assert head[:6] == [
        "# quadc_table: 1",
        "# quadc_version: 0.1.0",
        "# mission: body_shift",
        f"# robot: thu_quad2  urdf_sha256={table.meta.urdf_sha256}",
        "# rate_hz: 100",
        "# units: time=s length=m angle=rad",
    ]
    assert head[6] == ",".join(TABLE_COLUMNS)
    assert text.endswith("\n") and "\r" not in text
    first = text.split("\n")[7].split(",")
    assert first[0] == "0.0" and first[3] == repr(float(table.base_position[0, 2]))
    assert first[20:] == ["1", "1", "1", "1", "0", "backward_standing", "stand"]
    assert len(text.split("\n")) == 7 + table.n + 1


def test_round_trip_is_bit_exact(table: Trajectory, tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    write_csv(table, path)
    back = read_csv(path)
    assert back == table
    assert csv_bytes(back) == path.read_bytes()


def test_awkward_floats_print_exactly() -> None:
    n = len(AWKWARD_FLOATS)
    table = body_shift_table().slice(0, n)
    joints = np.array(table.joints)
    joints[:, 0] = AWKWARD_FLOATS
    awkward = dataclasses.replace(table, joints=joints)
    back = parse_csv(csv_bytes(awkward))
    assert back == awkward
    assert np.signbit(back.joints[1, 0]) and back.joints[1, 0] == 0.0
    assert back.joints[6, 0] == 0.1 + 0.2 != 0.3


def _csv_row_by_row(traj: Trajectory) -> bytes:
    """The CSV text cell by cell, each float by its own repr: what csv_bytes must write."""
    lines = [f"# {key}: {value}" for key, value in traj.meta.fields().items()]
    lines.append(",".join(TABLE_COLUMNS))
    floats = np.hstack([traj.time[:, None], traj.base_position, traj.base_quat, traj.joints])
    flags = np.hstack([traj.contacts, traj.body_contact[:, None]])
    for k in range(traj.n):
        cells = [repr(v) for v in floats[k].tolist()]
        cells += ["1" if f else "0" for f in flags[k].tolist()]
        cells += [traj.configuration[k], traj.gait[k]]
        lines.append(",".join(cells))
    return ("\n".join(lines) + "\n").encode("utf-8")


@given(trajectories())
def test_the_text_is_each_cells_repr(traj: Trajectory) -> None:
    assert csv_bytes(traj) == _csv_row_by_row(traj)


def test_a_repeated_value_is_written_again_as_itself_signed_zeros_too() -> None:
    table = body_shift_table()
    joints = np.array(table.joints)
    joints[:, 0] = np.where(np.arange(table.n) % 3 == 0, -0.0, 0.0)  # runs of ±0.0
    joints[:, 1] = joints[0, 1]  # one value all along
    joints[1::2, 2] = joints[0:-1:2, 2][: joints[1::2, 2].size]  # pairs of equal rows
    table = dataclasses.replace(table, joints=joints)
    data = csv_bytes(table)
    assert data == _csv_row_by_row(table)
    assert np.array_equal(np.signbit(parse_csv(data).joints[:, 0]), np.arange(table.n) % 3 == 0)


@pytest.mark.parametrize("block", [1, 2, 7])
def test_rows_encoded_by_blocks_are_the_rows_of_the_table(
    block: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    table = body_shift_table()
    monkeypatch.setattr("quadc.io.csv.BLOCK_ROWS", block)
    assert table.n % block != 0 or block == 1  # a last block shorter than the others
    assert csv_bytes(table) == _csv_row_by_row(table)


@given(trajectories())
def test_round_trip_of_any_table(traj: Trajectory) -> None:
    data = csv_bytes(traj)
    back = parse_csv(data)
    assert back == traj
    assert csv_bytes(back) == data


def test_columns_are_matched_by_name(lines: list[str], table: Trajectory) -> None:
    order = list(reversed(range(len(TABLE_COLUMNS))))
    swapped = lines[:6]
    for line in lines[6:]:
        cells = line.split(",")
        swapped.append(",".join(cells[j] for j in order))
    assert parse_csv("\n".join(swapped).encode()) == table


def test_tolerates_missing_final_newline_and_bom(lines: list[str], table: Trajectory) -> None:
    assert parse_csv("\n".join(lines).encode()) == table
    assert parse_csv(b"\xef\xbb\xbf" + "\n".join(lines).encode()) == table


def test_write_refuses_to_overwrite(table: Trajectory, tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    path.write_bytes(b"precious")
    with pytest.raises(OutputExistsError):
        write_csv(table, path)
    assert path.read_bytes() == b"precious"
    write_csv(table, path, overwrite=True)
    assert read_csv(path) == table
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


# ---- one damage per case ------------------------------------------------------------------
Edit = Callable[[list[str]], list[str]]


def cell(line: int, column: str, value: str) -> Edit:
    """Set one cell: ``line`` is the 1-based line of the file."""

    def edit(lines: list[str]) -> list[str]:
        out = list(lines)
        cells = out[line - 1].split(",")
        cells[TABLE_COLUMNS.index(column)] = value
        out[line - 1] = ",".join(cells)
        return out

    return edit


def replace_line(line: int, text: str) -> Edit:
    def edit(lines: list[str]) -> list[str]:
        out = list(lines)
        out[line - 1] = text
        return out

    return edit


def drop_line(line: int) -> Edit:
    return lambda lines: lines[: line - 1] + lines[line:]


def drop_column(column: str) -> Edit:
    j = TABLE_COLUMNS.index(column)

    def edit(lines: list[str]) -> list[str]:
        out = lines[:6]
        for line in lines[6:]:
            cells = line.split(",")
            out.append(",".join(cells[:j] + cells[j + 1 :]))
        return out

    return edit


def rename_column(old: str, new: str) -> Edit:
    def edit(lines: list[str]) -> list[str]:
        out = list(lines)
        header = out[6].split(",")
        header[header.index(old)] = new
        out[6] = ",".join(header)
        return out

    return edit


def ragged(line: int) -> Edit:
    return lambda lines: [*lines[: line - 1], lines[line - 1].rsplit(",", 1)[0], *lines[line:]]


def time_like_previous(line: int) -> Edit:
    def edit(lines: list[str]) -> list[str]:
        previous = lines[line - 2].split(",")[0]
        return cell(line, "time", previous)(lines)

    return edit


def nudge_time(line: int, by: float) -> Edit:
    def edit(lines: list[str]) -> list[str]:
        value = float(lines[line - 1].split(",")[0]) + by
        return cell(line, "time", repr(value))(lines)

    return edit


def shift_all_times(by: float) -> Edit:
    def edit(lines: list[str]) -> list[str]:
        out = lines[:7]
        for line in lines[7:]:
            cells = line.split(",")
            cells[0] = repr(float(cells[0]) + by)
            out.append(",".join(cells))
        return out

    return edit


# (edit, expected row, expected column or None, fragment of the message)
CASES: dict[str, tuple[Edit, int | None, str | None, str]] = {
    "header only": (lambda lines: lines[:7], 7, None, "no data rows"),
    "comments only": (lambda lines: lines[:6], 6, None, "no header row"),
    "one data row": (lambda lines: lines[:8], None, None, "at least 2 samples"),
    "missing column": (drop_column("RF_KFE"), 7, "RF_KFE", "missing column"),
    "duplicate column": (rename_column("LF_HFE", "LF_HAA"), 7, "LF_HAA", "duplicate column"),
    "unknown column": (rename_column("gait", "gaits"), 7, "gaits", "unknown column"),
    "missing comment field": (drop_line(5), None, None, "missing header field '# rate_hz"),
    "unknown comment field": (replace_line(2, "# author: me"), 2, None, "unknown header field"),
    "duplicate comment field": (replace_line(2, "# mission: again"), 3, None, "duplicate"),
    "malformed comment": (replace_line(3, "# just a note"), 3, None, "'# key: value'"),
    "unknown table version": (replace_line(1, "# quadc_table: 2"), 1, None, "table version"),
    "bad robot field": (replace_line(4, "# robot: thu_quad2"), 4, None, "urdf_sha256=HEX"),
    "bad rate field": (replace_line(5, "# rate_hz: 100Hz"), 5, None, "positive integer"),
    "bad units": (replace_line(6, "# units: time=ms"), 6, None, "units"),
    "ragged row": (ragged(10), 10, None, "has 26 cells; the header has 27"),
    "empty cell": (cell(12, "base_z", ""), 12, "base_z", "empty cell"),
    "empty line": (replace_line(13, ""), 13, None, "empty line"),
    "comment after header": (replace_line(14, "# late"), 14, None, "before the header"),
    "non-numeric cell": (cell(15, "LF_KFE", "abc"), 15, "LF_KFE", "not a number"),
    "underscore number": (cell(15, "LF_KFE", "1_0"), 15, "LF_KFE", "not a number"),
    "NaN": (cell(9, "base_x", "nan"), 9, "base_x", "NaN and Inf"),
    "Inf": (cell(9, "RH_HAA", "-Infinity"), 9, "RH_HAA", "NaN and Inf"),
    "overflow to Inf": (cell(9, "RH_HAA", "1e999"), 9, "RH_HAA", "overflows"),
    "flag 2": (cell(20, "LH_contact", "2"), 20, "LH_contact", "0 or 1"),
    "flag true": (cell(20, "body_contact", "true"), 20, "body_contact", "0 or 1"),
    "unknown configuration": (
        cell(30, "configuration", "flying"),
        30,
        "configuration",
        "unknown configuration",
    ),
    "unknown gait": (cell(31, "gait", "running"), 31, "gait", "unknown gait"),
    "non-increasing time": (time_like_previous(11), 11, "time", "increase strictly"),
    "non-uniform time": (nudge_time(40, 1e-6), 40, "time", "not uniform"),
    "rate disagrees with header": (
        replace_line(5, "# rate_hz: 50"),
        9,
        "time",
        "disagrees with rate_hz 50",
    ),
    "time not starting at 0": (shift_all_times(0.5), 8, "time", "start at 0"),
    "non-unit quaternion": (cell(41, "base_qw", "0.9"), 41, "base_qx..base_qw", "unit norm"),
}


@pytest.mark.parametrize("case", CASES)
def test_refuses_damaged_table(case: str, lines: list[str], tmp_path: Path) -> None:
    edit, row, column, fragment = CASES[case]
    path = tmp_path / "damaged.csv"
    path.write_text("\n".join(edit(lines)) + "\n", encoding="utf-8")
    with pytest.raises(TableError) as info:
        read_csv(path)
    err = info.value
    assert err.file == str(path)
    assert (err.row, err.column) == (row, column), str(err)
    assert fragment in str(err)
    where = f"{path}:{row}" if row is not None else str(path)
    assert str(err).startswith(where)
    if column is not None:
        assert f"column {column}:" in str(err)


@pytest.mark.parametrize(
    ("damage", "row", "fragment"),
    [
        (lambda data: data.replace(b"stand\n", b"st\xffnd\n", 1), FIRST_DATA_LINE, "UTF-8"),
        (lambda data: data.replace(b"\n", b"\x00", 1), 1, "binary"),
        (lambda data: data.replace(b"\n", b"\r\n"), 1, "\\r\\n"),
        (lambda data: b"", None, "empty"),
        (lambda data: b"\n\n  \n", None, "blank"),
    ],
    ids=["not UTF-8", "binary", "CRLF", "empty", "blank"],
)
def test_refuses_damaged_bytes(
    damage: Callable[[bytes], bytes],
    row: int | None,
    fragment: str,
    table: Trajectory,
    tmp_path: Path,
) -> None:
    path = tmp_path / "damaged.csv"
    path.write_bytes(damage(csv_bytes(table)))
    with pytest.raises(TableError) as info:
        read_csv(path)
    assert info.value.row == row
    assert fragment in str(info.value)


def test_refuses_missing_file(tmp_path: Path) -> None:
    with pytest.raises(TableError, match="no such table file"):
        read_csv(tmp_path / "nope.csv")
    with pytest.raises(TableError, match="not a file"):
        read_csv(tmp_path)


def test_a_bad_cell_after_a_long_column_of_numbers_is_found(lines: list[str]) -> None:
    """Each column is read whole where it is all numbers: a column of integers (each of which
    the number pattern can split two ways) with a bad last cell is refused naming it, as cell
    by cell, without the pattern backtracking through every split of the column before it."""
    edit = lines[: FIRST_DATA_LINE - 1]
    body = lines[FIRST_DATA_LINE - 1 :]
    column = TABLE_COLUMNS.index("base_z")
    for k, line in enumerate(body):
        cells = line.split(",")
        cells[column] = "abc" if k == len(body) - 1 else "10"
        edit.append(",".join(cells))
    assert len(body) > 40  # 2^40 splits, were the column matched with backtracking
    with pytest.raises(TableError) as info:
        parse_csv(("\n".join(edit) + "\n").encode())
    assert (info.value.row, info.value.column) == (FIRST_DATA_LINE + len(body) - 1, "base_z")
    assert "not a number" in str(info.value)
