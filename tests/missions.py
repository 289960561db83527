"""The reference missions, compiled once per test session and shared by the tests."""

from __future__ import annotations

import functools
from pathlib import Path

from quadc.compiler import Compiled, compile_mission

ROOT = Path(__file__).resolve().parent.parent
MISSIONS_DIR = ROOT / "missions"
REFERENCE = tuple(sorted(p.stem for p in MISSIONS_DIR.glob("*.yaml")))
#: The paper's three tasks (§V): their tables are golden files.
PAPER_TASKS = ("doorsill_stairs", "stairs_slope", "sand_stones")


@functools.cache
def compiled(name: str) -> Compiled:
    """The compiled reference mission ``missions/<name>.yaml`` (cached for the session)."""
    return compile_mission(MISSIONS_DIR / f"{name}.yaml")
