"""Throughput of the feasibility checker: samples per second, whole check and per module.

Run from the checkout (one core: BLAS threads are pinned to 1 before numpy loads)::

    python bench/bench_check.py                      # the long synthetic table
    python bench/bench_check.py --compile missions/sand_stones.yaml
    python bench/bench_check.py --table T.csv --mission M.yaml

The issue 5 target is 20,000 samples/s for the complete check, statics QP included, on one
core. Each figure is the best of ``--repeat`` runs; "context" is the shared work every check
uses (link poses of all samples), timed apart, and "statics QP" is the part of ``torque``
spent in :func:`quadc.check.statics.solve_statics`.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadc.check import CHECKS, CheckContext, report  # noqa: E402
from quadc.check.statics import solve_statics  # noqa: E402
from quadc.limits import Thresholds  # noqa: E402
from quadc.mission import load_mission, parse_mission  # noqa: E402
from quadc.robot import Robot  # noqa: E402
from quadc.terrain import Terrain  # noqa: E402
from quadc.trajectory import TableMeta, Trajectory, read_table  # noqa: E402


def synthetic_table(robot: Robot, repeats: int = 100) -> tuple[Trajectory, Terrain, Thresholds]:
    """The body-shift table of the tests, played forward and back ``repeats`` times.

    Every repeat starts and ends at rest, so the long table is one continuous, feasible
    motion (about 20,000 samples at 100 Hz for 100 repeats) on flat ground.
    """
    from tests.tables import body_shift_table

    one = body_shift_table(robot)
    forward_back = [slice(None) if k % 2 == 0 else slice(None, None, -1) for k in range(repeats)]

    def arrays(name: str) -> np.ndarray:
        return np.concatenate([getattr(one, name)[part] for part in forward_back])

    table = Trajectory.from_samples(
        TableMeta(
            mission="bench_flat", robot=robot.name, urdf_sha256=robot.urdf_sha256, rate_hz=100
        ),
        base_position=arrays("base_position"),
        base_quat=arrays("base_quat"),
        joints=arrays("joints"),
        contacts=arrays("contacts"),
        body_contact=arrays("body_contact"),
        configuration=arrays("configuration").tolist(),
        gait=arrays("gait").tolist(),
    )
    mission = parse_mission(
        "schema_version: 1\nname: bench_flat\nterrain:\n  - {type: flat, length: 3.0}\n",
        ROOT / "bench" / "bench_flat.yaml",
    )
    return table, Terrain.from_mission(mission), mission.limits


def compiled_table(path: str) -> tuple[Trajectory, Terrain, Thresholds]:
    """A reference mission compiled by quadc (its table, terrain and limits)."""
    from quadc.compiler import compile_mission

    compiled = compile_mission(path)
    return compiled.trajectory, compiled.terrain, compiled.mission.limits


def table_source(args: argparse.Namespace, robot: Robot) -> tuple[Trajectory, Terrain, Thresholds]:
    """The table to time: one given or compiled on the command line, else the synthetic one.

    To make the longest reference mission the default once it compiles, return
    ``compiled_table("missions/course.yaml")`` here.
    """
    if args.table:
        mission = load_mission(args.mission)
        return read_table(args.table), Terrain.from_mission(mission), mission.limits
    if args.compile:
        return compiled_table(args.compile)
    return synthetic_table(robot, args.repeats)


def best_of(
    repeat: int, work: Callable[..., object], setup: Callable[[], object] | None = None
) -> float:
    """Shortest wall time [s] of ``repeat`` calls of ``work(setup())`` (setup not timed)."""
    times = []
    for _ in range(repeat):
        state = setup() if setup is not None else None
        start = time.perf_counter()
        work() if setup is None else work(state)
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", help="a table (.csv or .mcap) to time instead")
    parser.add_argument("--mission", help="its mission (with --table)")
    parser.add_argument("--compile", metavar="MISSION", help="compile MISSION and time its table")
    parser.add_argument("--repeats", type=int, default=100, help="synthetic table repeats")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per figure")
    args = parser.parse_args()
    if args.table and not args.mission:
        parser.error("--table needs --mission")
    robot = Robot()
    table, terrain, limits = table_source(args, robot)
    n = table.n

    def context() -> CheckContext:
        return CheckContext(table, terrain, robot, limits)

    first = report(context())  # warms the caches: the QP solver is built once per process
    print(
        f"table: {table.meta.mission}, {n} samples, {table.duration:g} s; "
        f"verdict: {'ok' if first.ok else f'{len(first.violations)} violations'}"
    )
    rows = [("context", best_of(args.repeat, context))]
    # Each check on a fresh context, so that it pays for the shared quantities it uses.
    rows += [(name, best_of(args.repeat, f, context)) for name, f in CHECKS.items()]
    ctx = context()
    rows.append(
        (
            "statics QP",
            best_of(
                args.repeat,
                lambda: solve_statics(robot, ctx.kin, ctx.loaded, ctx.normals, limits.friction),
            ),
        )
    )
    rows.append(("whole check", best_of(args.repeat, lambda: report(context()))))
    width = max(len(name) for name, _ in rows) + 2
    for name, seconds in rows:
        print(f"  {name:<{width}} {n / seconds:>10,.0f} samples/s  ({seconds * 1e3:8.1f} ms)")
    print("  (statics QP: every sample; the torque check solves a run of identical samples once)")


if __name__ == "__main__":
    main()
