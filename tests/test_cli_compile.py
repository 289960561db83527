"""quadc compile through the command line."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from click.testing import CliRunner

from quadc.cli import main
from quadc.io.csv import read_csv
from quadc.io.mcap import read_mcap

ROOT = Path(__file__).resolve().parent.parent
GAP = str(ROOT / "missions" / "gap.yaml")


def _run(*args: str):
    return CliRunner().invoke(main, list(args))


def test_compile_writes_checked_csv_and_mcap(tmp_path):
    result = _run("compile", GAP, "-o", str(tmp_path))
    assert result.exit_code == 0, result.output
    csv, mcap = tmp_path / "gap.csv", tmp_path / "gap.mcap"
    assert csv.is_file() and mcap.is_file()
    assert read_csv(csv) == read_mcap(mcap)
    for words in (
        "configuration timeline",
        "backward_standing",
        "gait parameters per segment",
        "terrain.1 (gap)",
        "duration",
        "min stability margin",
        "worst torque",
    ):
        assert words in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gap.csv", "gap.mcap"]  # no temp files


def test_compile_refuses_to_overwrite_and_writes_nothing(tmp_path):
    target = tmp_path / "gap.csv"
    target.write_text("keep me")
    result = _run("compile", GAP, "-o", str(tmp_path), "--format", "csv")
    assert result.exit_code == 2
    assert "exists" in result.output and "--overwrite" in result.output
    assert target.read_text() == "keep me"


def test_compile_format_and_rate(tmp_path):
    result = _run("compile", GAP, "-o", str(tmp_path), "--format", "csv", "--rate", "50")
    assert result.exit_code == 0, result.output
    assert [p.name for p in tmp_path.iterdir()] == ["gap.csv"]
    assert read_csv(tmp_path / "gap.csv").rate_hz == 50


def test_bad_format_and_bad_mission_exit_2(tmp_path):
    assert _run("compile", GAP, "-o", str(tmp_path), "--format", "png").exit_code == 2
    bad = tmp_path / "bad.yaml"
    bad.write_text("schema_version: 1\nterrain:\n  - {type: flat, lenght: 1.0}\n")
    result = _run("compile", str(bad), "-o", str(tmp_path))
    assert result.exit_code == 2
    assert "bad.yaml:3:" in result.output and "lenght" in result.output
    assert _run("compile", str(tmp_path / "missing.yaml")).exit_code == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_a_mission_beyond_reach_exits_1_naming_the_segment_and_writes_nothing(tmp_path):
    high = tmp_path / "high.yaml"
    high.write_text(
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.0}\n"
        "  - {type: doorsill, height: 0.5, depth: 0.2}\n  - {type: flat, length: 1.0}\n"
    )
    out = tmp_path / "out"
    result = _run("compile", str(high), "-o", str(out))
    assert result.exit_code == 1
    assert "high.yaml:4" in result.output and "terrain.1 (doorsill)" in result.output
    assert "height" in result.output
    assert not out.exists()
    # The time law's process, started before the capability is checked, is stopped.
    import multiprocessing

    assert multiprocessing.active_children() == []


def test_no_room_to_lie_down_before_stones_is_refused_naming_the_case(tmp_path):
    """Half a metre of ground between a gap and a stones case is less than the lying body:
    its front wheels would come down on stones the planner cannot see, and the table would
    fail its check (a wheel in a stone while the body is lowered). The compiler says so,
    naming the case, and writes nothing."""
    packed = tmp_path / "packed.yaml"
    packed.write_text(
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.2}\n"
        "  - {type: slope, length: 1.5, angle_deg: 4.47}\n  - {type: flat, length: 0.3}\n"
        "  - {type: gap, width: 0.188}\n  - {type: flat, length: 0.5}\n"
        "  - {type: stones, length: 0.984, height: 0.08, stone_size: 0.022, seed: 620}\n"
        "  - {type: flat, length: 1.5}\n"
    )
    out = tmp_path / "out"
    result = _run("compile", str(packed), "-o", str(out))
    assert result.exit_code == 1, result.output
    assert "no room to lie down on the wheels before terrain.5 (stones)" in result.output
    assert "fails its check" not in result.output
    assert not out.exists()


def test_a_table_failing_its_check_is_not_written_and_its_encoding_stops(tmp_path, monkeypatch):
    import dataclasses
    import multiprocessing

    import quadc.compiler

    real = quadc.compiler.CheckContext

    def strict(trajectory, terrain, robot, limits, *given):  # a margin no static gait keeps
        limits = dataclasses.replace(limits, stability_margin=0.3)
        return real(trajectory, terrain, robot, limits, *given)

    monkeypatch.setattr(quadc.compiler, "CheckContext", strict)
    result = _run("compile", GAP, "-o", str(tmp_path / "out"))
    assert result.exit_code == 1, result.output
    assert "nothing was written" in result.output and "stability" in result.output
    assert not (tmp_path / "out").exists()
    assert multiprocessing.active_children() == []


def _user_env() -> dict[str, str]:
    """This environment, with output buffered as a user's pipe buffers it (this machine sets
    PYTHONUNBUFFERED)."""
    return {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}


def _script(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``python -m quadc ...`` in a fresh interpreter: the script's own exit (:func:`run`)."""
    return subprocess.run(
        [sys.executable, "-m", "quadc", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=_user_env(),
        check=False,
        timeout=300,
    )


def test_the_script_ends_with_its_output_and_files_complete(tmp_path):
    done = _script("compile", GAP, "-o", "out", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    # The output is all there although the process ends without Python's teardown: the
    # summary's last line on stdout, the files named on stderr.
    last = done.stdout.strip().splitlines()[-1]
    assert last.startswith("duration ") and "worst torque" in last
    assert "wrote out/gap.csv" in done.stderr and "wrote out/gap.mcap" in done.stderr
    csv, mcap = tmp_path / "out" / "gap.csv", tmp_path / "out" / "gap.mcap"
    assert read_csv(csv) == read_mcap(mcap)
    assert csv.read_bytes().endswith(b"\n")
    again = _script("compile", GAP, "-o", "out", cwd=tmp_path)  # refused: exit 2, nothing lost
    assert again.returncode == 2 and "--overwrite" in again.stderr
    assert read_csv(csv) == read_mcap(mcap)
    missing = _script("compile", "nowhere.yaml", cwd=tmp_path)
    assert missing.returncode == 2 and "nowhere.yaml" in missing.stderr
    version = _script("--version", cwd=tmp_path)
    assert version.returncode == 0 and version.stdout.startswith("quadc")


def test_the_script_keeps_its_exit_code_with_its_output_closed(tmp_path):
    """Started with stdout closed (``quadc ... >&-``, a detached job), Python has no
    sys.stdout, which the exit's flush must pass over, not fail on."""
    for args, code in (("--version", 0), ("compile nowhere.yaml", 2)):
        done = subprocess.run(
            ["/bin/sh", "-c", f'exec "{sys.executable}" -m quadc {args} >&-'],
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
            env=_user_env(),
            check=False,
            timeout=300,
        )
        assert done.returncode == code, done.stderr
        assert "Traceback" not in done.stderr


def test_the_script_still_runs_the_atexit_handlers(tmp_path):
    """What libraries leave to Python's exit (matplotlib removes its temporary folder,
    coverage saves its data) still happens, though the teardown of objects does not."""
    mark = tmp_path / "ran"
    code = (
        "import atexit, pathlib; "
        f"atexit.register(pathlib.Path({str(mark)!r}).write_text, 'yes'); "
        "from quadc.cli import run; run()"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, "--version"], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    assert mark.read_text() == "yes"


def test_ctrl_c_inside_a_compiled_kernel_is_ctrl_c_not_an_internal_error(tmp_path, monkeypatch):
    # A SIGINT while a numba kernel runs comes out of the kernel as a SystemError whose cause
    # is the KeyboardInterrupt: the user pressed Ctrl-C, and is told so (exit 1), with nothing
    # written. Any other unexpected error stays an internal error (exit 3).
    import quadc.compiler

    def interrupted(*args, **kwargs):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as err:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from err

    def interrupted_twice(*args, **kwargs):  # through a kernel's unpickling of its argument
        try:
            interrupted()
        except SystemError as err:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from err

    for fails in (interrupted, interrupted_twice):
        monkeypatch.setattr(quadc.compiler, "compile_mission", fails)
        result = _run("compile", GAP, "-o", str(tmp_path / "out"))
        assert result.exit_code == 1 and "Aborted!" in result.output
        assert "internal error" not in result.output and not (tmp_path / "out").exists()

    def broken(*args, **kwargs):
        raise SystemError("something else")

    monkeypatch.setattr(quadc.compiler, "compile_mission", broken)
    result = _run("compile", GAP, "-o", str(tmp_path / "out"))
    assert result.exit_code == 3 and "internal error: SystemError: something else" in result.output
