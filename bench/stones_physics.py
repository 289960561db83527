#!/usr/bin/env python3
"""How often the crawl over stones fails in physics: random stones cases within the capability,
each compiled once and replayed in MuJoCo on several stone layouts. Prints; asserts nothing.

python bench/stones_physics.py [--n 40] [--seed 6] [--layouts 3] [--urdf ROBOT.urdf]

Each course is 1.2 m of flat, one stones case (its height, stone size and length drawn
uniformly over the capability's range, its layout seed at random) and 1.5 m of flat. The
table does not depend on the layout (the planner does not know the stones, DESIGN §3), so it
is replayed on the case's own layout and the next ``--layouts`` - 1 seeds. For each course it
prints the largest attitude error of each run and its verdict (``ok``, ``F`` for a fall, ``x``
for any other failure), and at the end the count of failed runs and falls and the median and
90th percentile of the attitude errors. Uniform draws, not the property test's Hypothesis
draws, which begin at the smallest stones. ``--urdf`` compiles and replays for another robot
file (e.g. an earlier version of ``robot/thu_quad2.urdf``, to compare).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadc.capability import MAX_STONE_SIZE, MAX_STONES_CASE_HEIGHT  # noqa: E402
from quadc.compiler import compile_mission  # noqa: E402
from quadc.exceptions import QuadcError  # noqa: E402
from quadc.mission import MIN_STONE_SIZE, parse_mission  # noqa: E402
from quadc.robot import Robot  # noqa: E402
from quadc.sim import simulate, stone_seeds  # noqa: E402

#: Range of the case heights and lengths drawn [m] (the property test's).
HEIGHTS = (0.03, MAX_STONES_CASE_HEIGHT)
LENGTHS = (0.8, 1.6)


def course(rng: np.random.Generator) -> str:
    height = rng.uniform(*HEIGHTS)
    size = rng.uniform(max(MIN_STONE_SIZE, 0.02), MAX_STONE_SIZE)
    length = rng.uniform(*LENGTHS)
    seed = int(rng.integers(0, 1000))
    return (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.2}\n"
        f"  - {{type: stones, length: {length:.3f}, height: {height:.3f}, "
        f"stone_size: {size:.3f}, seed: {seed}}}\n"
        "  - {type: flat, length: 1.5}\n"
    )


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=40, help="courses to draw")
    parser.add_argument("--seed", type=int, default=6, help="seed of the draw")
    parser.add_argument("--layouts", type=int, default=3, help="stone layouts per table")
    parser.add_argument("--urdf", type=Path, default=None, help="robot file (default: quadc's)")
    args = parser.parse_args(argv)
    robot = Robot(args.urdf) if args.urdf is not None else None
    rng = np.random.default_rng(args.seed)
    attitudes: list[float] = []
    failed = fell = 0
    for k in range(args.n):
        text = course(rng)
        segment = text.splitlines()[3].strip()[2:]
        start = time.perf_counter()
        try:
            result = compile_mission(parse_mission(text, f"stones{k}.yaml"), robot=robot)
        except QuadcError as err:
            print(f"{k:3d} refused {segment}: {err}")
            continue
        if not result.report.ok:
            print(f"{k:3d} check fails {segment}: {result.report.violations[0].message}")
            continue
        own = stone_seeds(result.terrain)[0]
        runs = []
        for layout in range(own, own + args.layouts):
            report = simulate(
                result.trajectory,
                result.terrain,
                result.robot,
                friction=result.mission.limits.friction,
                seed=layout,
            )
            attitudes.append(report.max_attitude_error_deg)
            failed += not report.ok
            fell += report.fell
            verdict = "F" if report.fell else ("ok" if report.ok else "x")
            runs.append(f"{verdict}:{report.max_attitude_error_deg:4.1f}°")
        seconds = time.perf_counter() - start
        print(f"{k:3d} {seconds:5.1f} s  {'  '.join(runs)}  {segment}", flush=True)
    if attitudes:
        print(
            f"{len(attitudes)} runs: {failed} failed, {fell} fell; attitude error median "
            f"{np.median(attitudes):.1f}°, 90th percentile {np.percentile(attitudes, 90):.1f}°"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
