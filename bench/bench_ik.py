#!/usr/bin/env python3
"""Leg IK solves per second, batched (issue 2's figure). Prints; asserts nothing.

python bench/bench_ik.py
"""

from __future__ import annotations

import time

import numpy as np

from quadc.ik import Knee, leg_fk, leg_ik, solve_legs
from quadc.robot import LEGS, Robot


def best_of(func, repeats: int = 5) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    robot = Robot()
    rng = np.random.default_rng(0)
    for n in (1, 100, 10_000, 1_000_000):
        leg = robot.legs["LF"]
        q = rng.uniform([-0.5, -0.8, 0.3], [0.5, 0.8, 1.5], size=(n, 3))
        target = leg_fk(leg, q)
        seconds = best_of(lambda leg=leg, target=target: leg_ik(leg, target, Knee.FORWARD))
        print(f"leg_ik   batch {n:>9,}: {n / seconds:>14,.0f} leg solves/s")
    n = 100_000
    feet = np.stack(
        [robot.legs[leg].hip_in_base + [0.0, robot.legs[leg].lateral, -0.45] for leg in LEGS]
    )[None] + rng.uniform(-0.05, 0.05, size=(n, 4, 3))
    seconds = best_of(lambda: solve_legs(robot, feet, np.array([1, 1, -1, -1])))
    print(f"solve_legs batch {n:,} (4 legs): {4 * n / seconds:,.0f} leg solves/s")


if __name__ == "__main__":
    main()
