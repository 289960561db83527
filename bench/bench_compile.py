#!/usr/bin/env python3
"""How fast quadc compiles each reference mission, against the motion it plans. Prints; asserts
nothing (speed is reported, never asserted in a test).

python bench/bench_compile.py [missions/NAME.yaml ...]

For each mission: the wall time of ``compile_mission`` (plan, IK, time law, checks;
``--profile`` breaks it down), the planned motion's duration, and their ratio — how many
seconds of motion one second of compiling produces.
"""

from __future__ import annotations

import cProfile
import pstats
import sys
import time
from pathlib import Path

from quadc.compiler import compile_mission

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str]) -> None:
    profile = "--profile" in argv
    paths = [Path(a) for a in argv if not a.startswith("--")] or sorted(
        (ROOT / "missions").glob("*.yaml")
    )
    compile_mission(paths[0])  # warm imports and caches outside the timing
    total_motion = total_wall = 0.0
    print(f"{'mission':<18} {'compile [s]':>11} {'motion [s]':>10} {'motion/compile':>14}")
    for path in paths:
        profiler = cProfile.Profile() if profile else None
        start = time.perf_counter()
        if profiler:
            profiler.enable()
        result = compile_mission(path)
        if profiler:
            profiler.disable()
        wall = time.perf_counter() - start
        motion = result.trajectory.duration
        total_motion += motion
        total_wall += wall
        print(f"{path.stem:<18} {wall:>11.1f} {motion:>10.1f} {motion / wall:>13.1f}x")
        if profiler:
            pstats.Stats(profiler).sort_stats("cumulative").print_stats(25)
    ratio = total_motion / total_wall
    print(f"{'all':<18} {total_wall:>11.1f} {total_motion:>10.1f} {ratio:>13.1f}x")


if __name__ == "__main__":
    main(sys.argv[1:])
