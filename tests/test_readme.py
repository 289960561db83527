"""README stays in step with the code: CI's test command and the command list."""

from __future__ import annotations

import re
from pathlib import Path

from quadc.cli import main

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _quick_start() -> list[str]:
    section = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```\n(.*?)\n```", section, flags=re.S)


def test_quick_start_is_exactly_two_commands():
    commands = _quick_start()
    assert len(commands) == 2
    assert all("\n" not in c for c in commands)
    assert commands[0].startswith("pip install -e . && quadc ")
    assert commands[1] == 'pip install -e ".[test]" && pytest'


def test_ci_runs_the_readme_test_command_in_a_fresh_venv():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "set -euo pipefail" in ci
    assert "python3 -m venv" in ci
    lines = [line.strip() for line in ci.splitlines()]
    assert _quick_start()[1] in lines


def test_every_command_is_in_the_readme_and_nothing_else():
    table = README.split("## Command line", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"^\| `quadc (\w+)", table, flags=re.M))
    assert listed == set(main.commands)
