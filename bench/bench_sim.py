#!/usr/bin/env python3
"""Real-time factor of the MuJoCo replay (issue 7), and how the physics step changes the answer.

Run from the checkout: ``python bench/bench_sim.py``. Prints, for each table, course and
physics step, the simulated and wall-clock seconds, the real-time factor and the figures of
the verdict, so that the step can be chosen as the largest that gives the same answer.
Never used as a timed assertion in the tests.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadc.mission import load_mission, parse_mission  # noqa: E402
from quadc.sim import DEFAULT_TIMESTEP, build_model, simulate  # noqa: E402
from quadc.terrain import Terrain  # noqa: E402
from tests.sim_tables import crawl_table  # noqa: E402
from tests.tables import body_shift_table, packaged_robot  # noqa: E402

FLAT = "schema_version: 1\nname: flat\nterrain:\n  - {type: flat, length: 3.0}\n"


def main() -> None:
    robot = packaged_robot()
    courses = {
        "flat": Terrain.from_mission(parse_mission(FLAT, "flat.yaml")),
        "sand_stones": Terrain.from_mission(load_mission(ROOT / "missions" / "sand_stones.yaml")),
    }
    tables = {"body_shift": body_shift_table(robot), "crawl x2": crawl_table(robot, cycles=2)}
    for name, terrain in courses.items():
        start = time.perf_counter()
        sim = build_model(robot, terrain)
        print(
            f"model {name}: {sim.model.ngeom} geoms, built in "
            f"{1e3 * (time.perf_counter() - start):.0f} ms"
        )
    header = (
        f"{'table':<11} {'course':<12} {'step':>6} {'sim s':>6} {'wall s':>7} {'RTF':>6} "
        f"{'travel':>7} {'pos err':>8} {'att err':>8} {'sat %':>6} ok"
    )
    print(header)
    print("-" * len(header))
    for table_name, table in tables.items():
        goal = float(table.base_position[-1, 0])
        for course_name, terrain in courses.items():
            steps = (
                (0.001, DEFAULT_TIMESTEP, 0.004) if course_name == "flat" else (DEFAULT_TIMESTEP,)
            )
            for step in steps:
                r = simulate(table, terrain, robot, goal_x=goal, timestep=step)
                print(
                    f"{table_name:<11} {course_name:<12} {1e3 * step:>4.0f}ms "
                    f"{r.simulated_s:>6.2f} {r.wall_s:>7.3f} {r.real_time_factor:>6.1f} "
                    f"{r.travelled:>7.3f} {r.max_position_error:>8.4f} "
                    f"{r.max_attitude_error_deg:>8.2f} {100 * r.saturation_fraction:>6.1f} "
                    f"{'yes' if r.ok else 'NO'}"
                )


if __name__ == "__main__":
    main()
