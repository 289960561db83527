"""``quadc simulate``: exit 0 on success, 1 naming the reasons, 2 for bad input (issue 7)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

# MuJoCo picks its GL backend when first imported: offscreen EGL unless a display exists.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
pytest.importorskip("mujoco")

from quadc.cli import main
from quadc.io.csv import csv_bytes
from quadc.trajectory import Trajectory
from tests.sim_tables import broken_collapse
from tests.tables import body_shift_table

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


@pytest.fixture(scope="module")
def table() -> Trajectory:
    return body_shift_table(move_s=0.5, hold_s=0.1)


@pytest.fixture
def good(table: Trajectory, tmp_path: Path) -> Path:
    path = tmp_path / "shift.csv"
    path.write_bytes(csv_bytes(table))
    return path


@pytest.fixture
def broken(table: Trajectory, tmp_path: Path) -> Path:
    path = tmp_path / "collapse.csv"
    path.write_bytes(csv_bytes(broken_collapse(table, start_s=0.2)))
    return path


def simulate(*args: str | Path) -> Result:
    return CliRunner().invoke(main, ["simulate", *map(str, args)])


def test_success_exits_0_with_a_table(good: Path, table: Trajectory) -> None:
    goal = f"{table.base_position[-1, 0]:.6f}"
    result = simulate(good, "--mission", MISSIONS / "gap.yaml", "--goal-x", goal)
    assert result.exit_code == 0, result.output
    assert "real-time factor" in result.stdout
    assert "verdict" in result.stdout and "FAILED" not in result.stdout
    assert "table is for mission 'body_shift'" in result.stderr


def test_json_runs_the_mission_layout_and_another_one(good: Path, table: Trajectory) -> None:
    goal = f"{table.base_position[-1, 0]:.6f}"
    result = simulate(good, "--mission", MISSIONS / "sand_stones.yaml", "--goal-x", goal, "--json")
    assert result.exit_code == 0, result.output
    document = json.loads(result.stdout)
    assert document["ok"] is True
    assert [run["stone_seeds"] for run in document["runs"]] == [[7], [8]]
    for run in document["runs"]:
        assert run["ok"] and run["reasons"] == []
        assert run["goal_x"] == pytest.approx(float(goal))
        assert run["real_time_factor"] > 0


def test_seed_option_picks_the_layouts(good: Path, table: Trajectory) -> None:
    goal = f"{table.base_position[-1, 0]:.6f}"
    result = simulate(
        good, "--mission", MISSIONS / "sand_stones.yaml", "--goal-x", goal, "--seed", "11", "--json"
    )
    assert result.exit_code == 0, result.output
    assert [run["stone_seeds"] for run in json.loads(result.stdout)["runs"]] == [[11]]


def test_failure_exits_1_naming_the_reasons(broken: Path) -> None:
    result = simulate(broken, "--mission", MISSIONS / "gap.yaml")
    assert result.exit_code == 1, result.output
    assert "FAILED" in result.stdout
    assert "fall: at t = " in result.stdout
    assert "goal: the body ends at x = " in result.stdout  # the mission's goal, 2.4 m away
    assert "unexpected contact: " in result.stdout
    assert "error: simulation failed in 1 of 1 runs" in result.stderr


def test_failure_json_is_one_document(broken: Path) -> None:
    result = simulate(broken, "--mission", MISSIONS / "gap.yaml", "--json")
    assert result.exit_code == 1
    document = json.loads(result.stdout)
    assert document["ok"] is False
    (run,) = document["runs"]
    assert run["fell"] is True
    assert any(reason.startswith("fall: ") for reason in run["reasons"])
    assert run["unexpected_contacts"][0]["link"].endswith("_WHEEL")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["missing.csv", "--mission", MISSIONS / "gap.yaml"], "missing.csv"),
        (["{good}", "--mission", "missing.yaml"], "missing.yaml"),
        (["{good}"], "Missing option '--mission'"),
        (["{good}", "--mission", MISSIONS / "gap.yaml", "--seed", "-3"], "--seed"),
    ],
)
def test_bad_input_exits_2(good: Path, args: list[str | Path], message: str) -> None:
    result = simulate(*(str(a).replace("{good}", str(good)) for a in args))
    assert result.exit_code == 2, result.output
    assert message in result.output


def test_table_for_another_robot_exits_2(good: Path, tmp_path: Path) -> None:
    text = good.read_text(encoding="utf-8")
    start = text.index("urdf_sha256=") + len("urdf_sha256=")
    other = tmp_path / "other.csv"
    other.write_text(text[:start] + "0" * 64 + text[start + 64 :], encoding="utf-8")
    result = simulate(other, "--mission", MISSIONS / "gap.yaml")
    assert result.exit_code == 2, result.output
    assert "urdf_sha256=" + "0" * 64 in result.stderr


def test_existing_video_is_not_overwritten(good: Path, tmp_path: Path) -> None:
    video = tmp_path / "replay.mp4"
    video.write_bytes(b"keep")
    result = simulate(good, "--mission", MISSIONS / "gap.yaml", "--video", video)
    assert result.exit_code == 2
    assert "--overwrite" in result.stderr
    assert video.read_bytes() == b"keep"


def test_video_in_a_missing_folder_exits_2(good: Path, tmp_path: Path) -> None:
    video = tmp_path / "nowhere" / "replay.mp4"
    result = simulate(good, "--mission", MISSIONS / "gap.yaml", "--video", video)
    assert result.exit_code == 2
    assert "does not exist" in result.stderr


def test_missing_mujoco_exits_2_naming_the_extra(
    good: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)
    result = simulate(good, "--mission", MISSIONS / "gap.yaml")
    assert result.exit_code == 2
    assert "pip install quadc[sim]" in result.stderr


def test_video_is_written_or_skipped_with_a_note(
    good: Path, table: Trajectory, tmp_path: Path
) -> None:
    video = tmp_path / "replay.mp4"
    goal = f"{table.base_position[-1, 0]:.6f}"
    result = simulate(
        good, "--mission", MISSIONS / "gap.yaml", "--goal-x", goal, "--video", video, "--json"
    )
    assert result.exit_code == 0, result.output
    (run,) = json.loads(result.stdout)["runs"]
    if run["video"] is None:
        assert any(note.startswith("no video: ") for note in run["notes"])
        assert not video.exists()
    else:
        assert run["video"] == str(video)
        assert video.stat().st_size > 1000
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
