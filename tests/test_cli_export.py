"""``quadc export``: exact conversion, refusals with exit 2, atomic non-clobbering writes."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from quadc.cli import main
from quadc.io.csv import csv_bytes, read_csv
from quadc.io.mcap import read_mcap
from quadc.robot import Robot, default_urdf
from quadc.trajectory import Trajectory
from tests.tables import body_shift_table


@pytest.fixture(scope="module")
def table() -> Trajectory:
    return body_shift_table(move_s=0.3, hold_s=0.1)


@pytest.fixture
def csv_file(table: Trajectory, tmp_path: Path) -> Path:
    path = tmp_path / "table.csv"
    path.write_bytes(csv_bytes(table))
    return path


def export(*args: str | Path) -> Result:
    return CliRunner().invoke(main, ["export", *map(str, args)])


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_csv_to_mcap_to_csv_is_byte_identical(csv_file: Path, table: Trajectory) -> None:
    folder = csv_file.parent
    result = export(csv_file, "--to", "mcap", "-o", folder / "table.mcap")
    assert result.exit_code == 0, result.output
    assert "51 samples" in result.stderr
    assert read_mcap(folder / "table.mcap") == table
    result = export(folder / "table.mcap", "--to", "csv", "-o", folder / "back.csv")
    assert result.exit_code == 0, result.output
    assert (folder / "back.csv").read_bytes() == csv_file.read_bytes()
    assert listing(folder) == ["back.csv", "table.csv", "table.mcap"]  # no temporary files


def test_same_input_gives_identical_mcap(csv_file: Path) -> None:
    folder = csv_file.parent
    for name in ("one.mcap", "two.mcap"):
        assert export(csv_file, "--to", "mcap", "-o", folder / name).exit_code == 0
    digest = {
        name: hashlib.sha256((folder / name).read_bytes()).hexdigest()
        for name in ("one.mcap", "two.mcap")
    }
    assert digest["one.mcap"] == digest["two.mcap"]


def test_refuses_to_overwrite(csv_file: Path) -> None:
    folder = csv_file.parent
    target = folder / "out.mcap"
    target.write_bytes(b"precious")
    before = target.stat().st_mtime_ns
    result = export(csv_file, "--to", "mcap", "-o", target)
    assert result.exit_code == 2
    assert "exists; pass --overwrite" in result.stderr
    assert target.read_bytes() == b"precious" and target.stat().st_mtime_ns == before
    assert listing(folder) == ["out.mcap", "table.csv"]
    result = export(csv_file, "--to", "mcap", "-o", target, "--overwrite")
    assert result.exit_code == 0, result.output
    assert read_mcap(target) == read_csv(csv_file)
    assert listing(folder) == ["out.mcap", "table.csv"]


def test_csv_to_csv_rewrites_canonically(csv_file: Path) -> None:
    out = csv_file.parent / "copy.csv"
    assert export(csv_file, "--to", "csv", "-o", out).exit_code == 0
    assert out.read_bytes() == csv_file.read_bytes()


def test_bad_table_exits_2_and_writes_nothing(csv_file: Path) -> None:
    folder = csv_file.parent
    lines = csv_file.read_text().split("\n")
    lines[11] = lines[11].replace("backward_standing", "flying")
    csv_file.write_text("\n".join(lines))
    result = export(csv_file, "--to", "mcap", "-o", folder / "out.mcap")
    assert result.exit_code == 2
    assert f"{csv_file}:12: column configuration: unknown configuration" in result.stderr
    assert listing(folder) == ["table.csv"]


@pytest.mark.parametrize(
    ("name", "fragment"),
    [("table.txt", "unknown table format '.txt'"), ("absent.csv", "no such table file")],
)
def test_unreadable_input_exits_2(tmp_path: Path, name: str, fragment: str) -> None:
    if name.endswith(".txt"):
        (tmp_path / name).write_text("hello")
    result = export(tmp_path / name, "--to", "csv", "-o", tmp_path / "out.csv")
    assert result.exit_code == 2
    assert fragment in result.stderr
    assert not (tmp_path / "out.csv").exists()


def test_output_name_contradicting_format_exits_2(csv_file: Path) -> None:
    result = export(csv_file, "--to", "mcap", "-o", csv_file.parent / "out.csv")
    assert result.exit_code == 2
    assert "--to is mcap" in result.stderr


def test_other_robot_needs_robot_option(tmp_path: Path) -> None:
    urdf = tmp_path / "copy.urdf"
    urdf.write_text(default_urdf().read_text() + "<!-- a modified copy -->\n")
    other = Robot(urdf)
    table = body_shift_table(other, move_s=0.2, hold_s=0.05)
    csv = tmp_path / "other.csv"
    csv.write_bytes(csv_bytes(table))
    result = export(csv, "--to", "mcap", "-o", tmp_path / "other.mcap")
    assert result.exit_code == 2
    assert "pass --robot URDF" in result.stderr and other.urdf_sha256 in result.stderr
    assert not (tmp_path / "other.mcap").exists()
    result = export(csv, "--to", "mcap", "-o", tmp_path / "other.mcap", "--robot", urdf)
    assert result.exit_code == 0, result.output
    assert read_mcap(tmp_path / "other.mcap") == table


def test_missing_options_exit_2(csv_file: Path) -> None:
    assert export(csv_file, "-o", csv_file.parent / "x.mcap").exit_code == 2
    assert export(csv_file, "--to", "mcap").exit_code == 2
    assert export(csv_file, "--to", "json", "-o", "x").exit_code == 2
