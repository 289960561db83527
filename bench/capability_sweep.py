#!/usr/bin/env python3
"""Calibrate quadc.capability: compile one obstacle at a time at and past each limit.

python bench/capability_sweep.py [CASE ...]

Each case is 1.2 m of flat, the obstacle, 1.5 m of flat, compiled with the capability check
turned off, so that a case past a limit shows why the gaits cannot take it. Prints one line
per case (``ok`` with the compile time, or the error); asserts nothing. The constants of
:mod:`quadc.capability` quote its results.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import quadc.compiler
from quadc.exceptions import QuadcError

#: name: (obstacle, what the capability says of it)
CASES = {
    "stairs_up_0.21": ("{type: stairs, steps: 3, rise: 0.21, run: 0.30}", "within"),
    "stairs_up_0.24": ("{type: stairs, steps: 3, rise: 0.24, run: 0.30}", "beyond"),
    "stairs_down_0.21": ("{type: stairs, steps: 3, rise: -0.21, run: 0.30}", "within"),
    "stairs_down_0.24": ("{type: stairs, steps: 3, rise: -0.24, run: 0.30}", "beyond"),
    "stairs_0.21_on_0.28": ("{type: stairs, steps: 4, rise: 0.21, run: 0.28}", "within"),
    "stairs_0.21_on_0.22": ("{type: stairs, steps: 4, rise: 0.21, run: 0.22}", "beyond"),
    "stairs_0.15_on_0.20": ("{type: stairs, steps: 4, rise: 0.15, run: 0.20}", "within"),
    "stairs_0.15_on_0.15": ("{type: stairs, steps: 4, rise: 0.15, run: 0.15}", "beyond"),
    "stairs_0.12_on_0.16": ("{type: stairs, steps: 4, rise: 0.12, run: 0.16}", "within"),
    "doorsill_0.21_by_0.20": ("{type: doorsill, height: 0.21, depth: 0.20}", "within"),
    "doorsill_0.21_by_0.15": ("{type: doorsill, height: 0.21, depth: 0.15}", "beyond"),
    "doorsill_0.15_by_0.10": ("{type: doorsill, height: 0.15, depth: 0.10}", "beyond"),
    "slope_up_20.9": ("{type: slope, length: 1.5, angle_deg: 20.9}", "within"),
    "slope_down_20.9": ("{type: slope, length: 1.5, angle_deg: -20.9}", "within"),
    "gap_0.27": ("{type: gap, width: 0.27}", "within"),
    "gap_0.30": ("{type: gap, width: 0.30}", "beyond"),
    "sand_0.12": ("{type: sand, length: 1.5, height: 0.12, sink: 0.02}", "within"),
    "stones_0.08_of_0.04": (
        "{type: stones, length: 1.5, height: 0.08, stone_size: 0.04, seed: 1}",
        "within",
    ),
    "stones_0.10_of_0.04": (
        "{type: stones, length: 1.5, height: 0.10, stone_size: 0.04, seed: 1}",
        "beyond",
    ),
    "stones_0.07_of_0.05": (
        "{type: stones, length: 1.5, height: 0.07, stone_size: 0.05, seed: 1}",
        "beyond",
    ),
}


def main(argv: list[str]) -> int:
    quadc.compiler.check_capability = lambda *args: None  # see what the gaits do
    names = argv or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        print(f"unknown case(s): {', '.join(unknown)}; known: {', '.join(CASES)}")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            obstacle, verdict = CASES[name]
            path = Path(tmp) / f"{name}.yaml"
            path.write_text(
                f"schema_version: 1\nname: {name}\nterrain:\n  - {{type: flat, length: 1.2}}\n"
                f"  - {obstacle}\n  - {{type: flat, length: 1.5}}\n"
            )
            start = time.perf_counter()
            try:
                quadc.compiler.compile_mission(path)
                outcome = f"ok ({time.perf_counter() - start:.0f} s)"
            except QuadcError as err:
                outcome = f"fails: {str(err).splitlines()[0][:160]}"
            print(f"{name:<24} {verdict:<7} {outcome}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
