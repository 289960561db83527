#!/usr/bin/env python3
"""How fast quadc compiles each reference mission, against the motion it plans. Prints; asserts
nothing (speed is reported, never asserted in a test).

python bench/bench_compile.py [missions/NAME.yaml ...] [--repeat N] [--profile]

For each mission: the wall time of ``compile_mission`` (plan, IK, time law, checks;
``--profile`` breaks it down), the planned motion's duration, and their ratio — how many
seconds of motion one second of compiling produces; the same for the whole process, ``quadc
compile MISSION -o DIR`` run in a fresh interpreter (imports, the check and writing the CSV
and the MCAP included: the issue's figure), ``--repeat`` times: its median (``shell``, the
ratio's), its least (``least``) and the median CPU time of the process and its children
(``cpu``: both cores' work, which says what a change saved when the machine's speed drifts);
and the motion's duration against three
lower bounds of it: the pure joint-speed bound (Σ over samples of max_j |Δq_j| / v_max, which
ignores acceleration); the rest-to-rest bound (each piece of a static gait starts and ends at
rest; per piece, the slowest coordinate's bang-bang time over its travel at the speed and
acceleration limits, the body's included, at the piece's own body acceleration limit); and the
path's own floor, the least duration of any time law along the same path under the joint
limits alone (``timing.optimal_duration``: no rests between pieces, no body limits, no safety
factors), printed against the pure bound (``optimal/bound``: what no time law can beat) and as
the duration over it (``/optimal``: what this time law adds). Last, ``blended/bound``: the
same with each piece timed on its own, starting and ending at full speed, as if the corners
between a static gait's pieces (a body shift, then a swing) cost nothing — what a gait whose
phases overlap could reach.
"""

from __future__ import annotations

import cProfile
import pstats
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from quadc import timing
from quadc.compiler import Compiled, compile_mission

ROOT = Path(__file__).resolve().parent.parent


def _bang_bang(travel: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Least rest-to-rest time over ``travel`` at speed ``v`` and acceleration ``a``."""
    cruise = travel >= v * v / a
    return np.where(cruise, travel / v + v / a, 2.0 * np.sqrt(travel / a))


def rest_to_rest_bound(result: Compiled) -> float:
    """Σ over pieces of the slowest coordinate's bang-bang time over its travel [s]."""
    s = result.samples
    coords = np.column_stack([s.joints, s.base, s.pitch])
    v = np.concatenate(
        [
            result.robot.velocity_limit,
            np.full(3, timing.BASE_SPEED),
            [timing.PITCH_SPEED],
        ]
    )
    total = 0.0
    for k in np.unique(s.piece_index[s.piece_index >= 0]):
        rows = np.flatnonzero(s.piece_index == k)
        rows = np.concatenate([[max(rows[0] - 1, 0)], rows])  # from the sample before it
        travel = np.abs(np.diff(coords[rows], axis=0)).sum(axis=0)
        # The body's acceleration limit is the piece's own (less on a slope).
        a = np.concatenate(
            [
                np.full(12, result.mission.limits.joint_accel),
                np.full(3, s.pieces[k].base_accel),
                [timing.PITCH_ACCEL],
            ]
        )
        total += float(_bang_bang(travel, v, a).max())
    return total


def shell_seconds(path: Path, repeat: int = 1) -> tuple[float, float, float]:
    """``quadc compile`` in a fresh interpreter, ``repeat`` times: the median and the least
    wall time from start to exit, and the median CPU time of it and its children (user and
    system, on both cores) [s]. The machine's speed drifts by tens of percent from minute to
    minute; the CPU time drifts with it, but says how much work there was."""
    walls, cpus = [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as out:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "quadc", "compile", str(path), "-o", out],
                check=True,
                capture_output=True,
            )
            walls.append(time.perf_counter() - start)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return float(np.median(walls)), min(walls), float(np.median(cpus))


def main(argv: list[str]) -> None:
    profile = "--profile" in argv
    repeat, rest = 3, []
    words = iter(argv)
    for word in words:
        if word.startswith("--repeat"):
            repeat = max(1, int(word.split("=", 1)[1] if "=" in word else next(words)))
        else:
            rest.append(word)
    paths = [Path(a) for a in rest if not a.startswith("--")] or sorted(
        (ROOT / "missions").glob("*.yaml")
    )
    compile_mission(paths[0])  # warm imports and caches outside the timing
    total_motion = total_wall = total_shell = 0.0
    print(
        f"{'mission':<16} {'compile [s]':>11} {'shell [s]':>9} {'least':>6} {'cpu [s]':>7} "
        f"{'motion [s]':>10} "
        f"{'motion/compile':>14} {'motion/shell':>12} {'/speed bound':>12} {'/rest-to-rest':>13} "
        f"{'optimal/bound':>13} {'/optimal':>8} {'blended/bound':>13}"
    )
    for path in paths:
        profiler = cProfile.Profile() if profile else None
        start = time.perf_counter()
        if profiler:
            profiler.enable()
        result = compile_mission(path)
        if profiler:
            profiler.disable()
        wall = time.perf_counter() - start
        shell, least, cpu = shell_seconds(path, repeat)
        motion = result.trajectory.duration
        total_motion += motion
        total_wall += wall
        total_shell += shell
        speed = motion / result.samples.bound
        rest = motion / rest_to_rest_bound(result)
        pieces, accel = list(result.samples.pieces), result.mission.limits.joint_accel
        optimal = timing.optimal_duration(result.robot, pieces, accel)
        blended = timing.optimal_duration(result.robot, pieces, accel, blended=True)
        bound = result.samples.bound
        print(
            f"{path.stem:<16} {wall:>11.1f} {shell:>9.1f} {least:>6.1f} {cpu:>7.1f} "
            f"{motion:>10.1f} "
            f"{motion / wall:>13.1f}x {motion / shell:>11.1f}x {speed:>11.2f}x {rest:>12.2f}x "
            f"{optimal / bound:>12.2f}x {motion / optimal:>7.2f}x {blended / bound:>12.2f}x"
        )
        if profiler:
            pstats.Stats(profiler).sort_stats("cumulative").print_stats(25)
    print(
        f"{'all':<16} {total_wall:>11.1f} {total_shell:>9.1f} {'':>6} {'':>7} "
        f"{total_motion:>10.1f} "
        f"{total_motion / total_wall:>13.1f}x {total_motion / total_shell:>11.1f}x"
    )


if __name__ == "__main__":
    main(sys.argv[1:])
