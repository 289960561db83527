"""``quadc check``: exit 0 clean, 1 with violations, 2 for bad input, never a traceback."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from quadc.cli import main
from quadc.io.csv import csv_bytes
from quadc.io.mcap import write_mcap
from quadc.robot import default_urdf
from tests.check_tables import FLAT_MISSION, damaged, shift_table
from tests.tables import packaged_robot


def check(*args: str | Path) -> Result:
    return CliRunner().invoke(main, ["check", *map(str, args)])


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    (tmp_path / "flat.yaml").write_text(FLAT_MISSION, encoding="utf-8")
    (tmp_path / "good.csv").write_bytes(csv_bytes(shift_table()))
    return tmp_path


def test_a_clean_table_passes_with_exit_0(folder: Path) -> None:
    result = check(folder / "good.csv", "--mission", folder / "flat.yaml")
    assert result.exit_code == 0, result.output
    assert "pass every check" in result.stderr
    assert "min_stability_margin" in result.stdout


def test_json_is_one_document_on_stdout(folder: Path) -> None:
    result = check(folder / "good.csv", "--mission", folder / "flat.yaml", "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["ok"] is True and doc["samples"] == shift_table().n and doc["violations"] == []
    assert {
        "min_stability_margin",
        "max_torque_fraction",
        "max_speed_fraction",
        "min_clearance",
    } <= set(doc["summary"])


def test_an_mcap_table_is_checked_the_same(folder: Path) -> None:
    write_mcap(shift_table(), packaged_robot(), folder / "good.mcap")
    result = check(folder / "good.mcap", "--mission", folder / "flat.yaml", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["ok"] is True


def test_violations_exit_1_with_the_list(folder: Path) -> None:
    table = shift_table()
    q = table.joints.copy()
    q[:, 0] += 2 * math.pi
    (folder / "bad.csv").write_bytes(csv_bytes(damaged(table, joints=q)))
    human = check(folder / "bad.csv", "--mission", folder / "flat.yaml")
    assert human.exit_code == 1
    assert "joint_limit" in human.stdout and "LF_HAA" in human.stdout
    assert "check failed: 1 violations (joint_limit 1)" in human.stderr
    machine = check(folder / "bad.csv", "--mission", folder / "flat.yaml", "--json")
    assert machine.exit_code == 1
    doc = json.loads(machine.stdout)
    assert doc["ok"] is False and doc["violations"][0]["joint"] == "LF_HAA"


def test_a_mission_with_a_larger_margin_fails_the_same_table(folder: Path) -> None:
    strict = FLAT_MISSION.replace("terrain:", "limits: {stability_margin: 0.2}\nterrain:")
    (folder / "strict.yaml").write_text(strict, encoding="utf-8")
    result = check(folder / "good.csv", "--mission", folder / "strict.yaml", "--json")
    assert result.exit_code == 1
    assert {v["kind"] for v in json.loads(result.stdout)["violations"]} == {"stability"}


def test_a_malformed_table_exits_2_with_the_readers_message(folder: Path) -> None:
    lines = (folder / "good.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    row = next(i for i, line in enumerate(lines) if line[0].isdigit())
    lines[row + 3] = lines[row + 3].replace(",", ",nan,", 1)  # one field too many, and a NaN
    (folder / "broken.csv").write_text("".join(lines), encoding="utf-8")
    result = check(folder / "broken.csv", "--mission", folder / "flat.yaml", "--json")
    assert result.exit_code == 2
    assert result.stdout == ""
    assert result.stderr.startswith(f"error: {folder / 'broken.csv'}:")
    assert "Traceback" not in result.output


def test_a_missing_table_or_mission_exits_2(folder: Path) -> None:
    missing = check(folder / "nope.csv", "--mission", folder / "flat.yaml")
    assert missing.exit_code == 2 and "Traceback" not in missing.output
    no_mission = check(folder / "good.csv", "--mission", folder / "nope.yaml")
    assert no_mission.exit_code == 2 and "no such mission file" in no_mission.stderr


def test_a_table_for_another_robot_exits_2(folder: Path) -> None:
    other = folder / "other.urdf"
    other.write_text(default_urdf().read_text(encoding="utf-8") + "\n", encoding="utf-8")
    text = FLAT_MISSION.replace("terrain:", f"robot: {other.name}\nterrain:")
    (folder / "other.yaml").write_text(text, encoding="utf-8")
    result = check(folder / "good.csv", "--mission", folder / "other.yaml")
    assert result.exit_code == 2
    assert "urdf_sha256" in result.stderr and "Traceback" not in result.output
