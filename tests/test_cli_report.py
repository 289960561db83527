"""``quadc report``: the files exist and are substantial, reproducible, and never clobbered."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from quadc.cli import main
from quadc.io.csv import csv_bytes
from quadc.plots import FIGURE_FILES, INDEX_FILE
from tests.report_tables import (
    DAMAGED_JOINT,
    GAP_MISSION,
    damaged_table,
    gap_compiled,
)

FILES = [*FIGURE_FILES.values(), INDEX_FILE]


def report(*args: str | Path) -> Result:
    return CliRunner().invoke(main, ["report", *map(str, args)])


@pytest.fixture(scope="module")
def tables(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("tables")
    (folder / "gap.csv").write_bytes(csv_bytes(gap_compiled().trajectory))
    # A short damaged table (the first 30 s) keeps the failing-report run quick.
    (folder / "damaged.csv").write_bytes(csv_bytes(damaged_table().slice(0, 3000)))
    (folder / "bad.csv").write_text("time,base_x\n0.0,0.0\n", encoding="utf-8")
    other = gap_compiled().trajectory.slice(0, 300).with_meta(urdf_sha256="0" * 64)
    (folder / "other_robot.csv").write_bytes(csv_bytes(other))
    return folder


@pytest.fixture(scope="module")
def two_runs(tables: Path) -> tuple[Result, Path, Path]:
    """The full gap table reported twice, into two folders."""
    first = report(tables / "gap.csv", "--mission", GAP_MISSION, "-o", tables / "run1")
    report(tables / "gap.csv", "--mission", GAP_MISSION, "-o", tables / "run2")
    return first, tables / "run1", tables / "run2"


def test_the_report_is_written_with_exit_0(two_runs: tuple[Result, Path, Path]) -> None:
    result, folder, _ = two_runs
    assert result.exit_code == 0, result.output
    for name in FILES:
        assert (folder / name).is_file()
    for name in FIGURE_FILES.values():
        data = (folder / name).read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 10_000, name
    line = result.stdout.strip()
    assert "\n" not in line and str(folder / INDEX_FILE) in line
    assert ": ok, " in line or ": check failed: " in line


def test_index_html_shows_every_figure_and_the_plan(two_runs: tuple[Result, Path, Path]) -> None:
    _, folder, _ = two_runs
    text = (folder / INDEX_FILE).read_text(encoding="utf-8")
    for name in FIGURE_FILES.values():
        assert f'src="{name}"' in text  # relative links: the folder can be moved
    assert "gap.csv" in text and "backward_standing" in text and "walking" in text
    assert "<script" not in text and "http" not in text


def test_two_runs_are_byte_identical(two_runs: tuple[Result, Path, Path]) -> None:
    _, first, second = two_runs
    for name in FILES:
        assert (first / name).read_bytes() == (second / name).read_bytes(), name


def test_a_failing_table_is_reported_with_exit_0_and_its_violations(tables: Path) -> None:
    out = tables / "damaged_report"
    out.mkdir()
    (out / INDEX_FILE).write_text("old", encoding="utf-8")
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    refused = report(tables / "damaged.csv", "--mission", GAP_MISSION, "-o", out)
    assert refused.exit_code == 2 and not (out / "joints.png").exists()
    result = report(tables / "damaged.csv", "--mission", GAP_MISSION, "-o", out, "--overwrite")
    assert result.exit_code == 0, result.output
    assert "check failed" in result.stdout and "joint_limit" in result.stdout
    text = (out / INDEX_FILE).read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>") and 'class="verdict failed"' in text
    assert "<td>joint_limit</td>" in text and f"<td>{DAMAGED_JOINT}</td>" in text
    assert "is outside its range" in text  # the checker's own message
    for name in FIGURE_FILES.values():
        assert (out / name).stat().st_size > 10_000
    assert (out / "notes.txt").read_text(encoding="utf-8") == "mine"  # others' files stay


def test_an_existing_report_is_not_overwritten(
    tables: Path, two_runs: tuple[Result, Path, Path]
) -> None:
    _, folder, _ = two_runs
    before = {name: (folder / name).read_bytes() for name in FILES}
    result = report(tables / "gap.csv", "--mission", GAP_MISSION, "-o", folder)
    assert result.exit_code == 2
    assert "exists" in result.stderr and "--overwrite" in result.stderr
    assert {name: (folder / name).read_bytes() for name in FILES} == before


@pytest.mark.parametrize(
    ("table", "says"),
    [
        ("bad.csv", "bad.csv"),
        ("missing.csv", "missing.csv"),
        ("other_robot.csv", "urdf_sha256"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(tables: Path, table: str, says: str) -> None:
    out = tables / f"never_{table}"
    result = report(tables / table, "--mission", GAP_MISSION, "-o", out)
    assert result.exit_code == 2, result.output
    assert says in result.stderr and "Traceback" not in result.output
    assert not out.exists()


def test_a_report_folder_that_is_a_file_or_has_no_parent_exits_2(tables: Path) -> None:
    afile = tables / "a_file"
    afile.write_text("x", encoding="utf-8")
    result = report(tables / "gap.csv", "--mission", GAP_MISSION, "-o", afile)
    assert result.exit_code == 2 and "is a file" in result.stderr
    result = report(tables / "gap.csv", "--mission", GAP_MISSION, "-o", tables / "no" / "dir")
    assert result.exit_code == 2 and "does not exist" in result.stderr
    assert not (tables / "no").exists()
