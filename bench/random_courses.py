#!/usr/bin/env python3
"""Random courses within the capability, compiled (and optionally simulated): how many come out
clean. Prints; asserts nothing (tests/test_capability_property.py is the test).

python bench/random_courses.py [--n 40] [--seed 1] [--packed] [--simulate]

The courses are drawn from the property test's own strategies (one or two obstacles, each
followed by 1.5 m of flat), reproducibly for a seed, whatever quadc's code (see
:func:`_no_source_constants`). ``--packed`` draws two or three obstacles
with 0.3-1.0 m of flat between them instead, outside the property test's domain. For each
course: ``ok``, ``refused`` (quadc's own error, naming where), ``check fails`` (the compiler
refused its table) or ``crash`` (anything else: a defect), and with ``--simulate`` the verdict of
``quadc simulate`` on every stone layout it replays.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, seed, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadc.compiler import compile_mission  # noqa: E402
from quadc.exceptions import QuadcError  # noqa: E402
from quadc.io.csv import csv_bytes  # noqa: E402
from quadc.mission import parse_mission  # noqa: E402
from tests.test_capability_property import OBSTACLE, course_text  # noqa: E402

#: Flat lengths between packed obstacles [m].
PACKED_FLATS = (0.3, 0.5, 0.8, 1.0)


def packed_text(obstacles: list[str], flats: list[float]) -> str:
    """1.2 m of flat, then the obstacles with the given flats between them, 1.5 m at the end."""
    lines = ["schema_version: 1", "name: packed", "terrain:", "  - {type: flat, length: 1.2}"]
    for k, obstacle in enumerate(obstacles):
        flat = 1.5 if k == len(obstacles) - 1 else flats[k]
        lines += [f"  - {obstacle}", f"  - {{type: flat, length: {flat}}}"]
    return "\n".join(lines) + "\n"


def draw(n: int, seed_value: int, packed: bool) -> list[str]:
    """Up to n different course texts, the same ones for the same seed."""
    if packed:
        strategy = st.builds(
            packed_text,
            st.lists(OBSTACLE, min_size=2, max_size=3),
            st.lists(st.sampled_from(PACKED_FLATS), min_size=2, max_size=2),
        )
    else:
        strategy = st.builds(course_text, st.lists(OBSTACLE, min_size=1, max_size=2))
    texts: list[str] = []

    @seed(seed_value)
    @settings(
        max_examples=n,
        database=None,
        phases=[Phase.generate],
        deadline=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(strategy)
    def collect(text: str) -> None:
        if text not in texts:
            texts.append(text)

    with _no_source_constants():
        collect()
    return texts[:n]


@contextmanager
def _no_source_constants() -> Iterator[None]:
    """Draws without the literals of the code under test. Hypothesis (6.131 on) mixes the
    constants it finds in local modules (quadc's own source) into 5 % of its draws, so a
    change to a literal in quadc, or one more module imported, changed many of the courses
    drawn for a seed (30 of 40 for seed 26, four modules more); with them out,
    the same seed gives the same courses whatever the code (private API; where it is not
    there, nothing is changed)."""
    try:
        from hypothesis.internal.conjecture import providers
        from hypothesis.internal.constants_ast import Constants
    except ImportError:  # pragma: no cover - another Hypothesis
        yield
        return
    original = getattr(providers, "_get_local_constants", None)
    cache = getattr(providers, "CONSTANTS_CACHE", None)
    if original is None or cache is None:  # pragma: no cover - another Hypothesis
        yield
        return
    providers._get_local_constants = Constants
    cache.cache.clear()  # constants allowed per draw, computed with the local ones
    try:
        yield
    finally:
        providers._get_local_constants = original
        cache.cache.clear()


def simulate(text: str, table: bytes, work: Path, k: int) -> tuple[bool, str]:
    """``quadc simulate`` on the table: passed, and its failure lines."""
    mission, csv = work / f"course{k}.yaml", work / f"course{k}.csv"
    mission.write_text(text)
    csv.write_bytes(table)
    run = subprocess.run(
        [sys.executable, "-m", "quadc", "simulate", str(csv), "--mission", str(mission)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    # The verdict's reasons: "fall: at t = ...", "position tracking: ...", not the table.
    lines = [
        line
        for line in (run.stdout + run.stderr).splitlines()
        if line[:1].isalpha() and ": " in line and not line.startswith(("error:", "simulate "))
    ]
    return run.returncode == 0, "; ".join(lines[:2])


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=40, help="courses to draw")
    parser.add_argument("--seed", type=int, default=1, help="seed of the draw")
    parser.add_argument("--packed", action="store_true", help="obstacles closer together")
    parser.add_argument("--simulate", action="store_true", help="replay clean tables in MuJoCo")
    args = parser.parse_args(argv)
    outcomes: Counter[str] = Counter()
    courses = draw(args.n, args.seed, args.packed)
    with tempfile.TemporaryDirectory() as tmp:
        for k, text in enumerate(courses):
            obstacles = [line.strip()[2:] for line in text.splitlines()[4::2]]
            start = time.perf_counter()
            try:
                result = compile_mission(parse_mission(text, f"course{k}.yaml"))
            except QuadcError as err:
                outcome, detail = "refused", str(err)
            except Exception as err:  # a defect: say what it was and go on
                outcome, detail = "crash", f"{type(err).__name__}: {err}"
            else:
                if not result.report.ok:
                    outcome = "check fails"
                    detail = result.report.violations[0].message
                elif args.simulate:
                    passed, detail = simulate(text, csv_bytes(result.trajectory), Path(tmp), k)
                    outcome = "ok" if passed else "physics fails"
                else:
                    outcome, detail = "ok", ""
            outcomes[outcome] += 1
            seconds = time.perf_counter() - start
            print(f"{k:3d} {seconds:5.1f} s  {outcome:<13} {' | '.join(obstacles)}")
            if detail:
                print(f"      {detail[:300]}")
    # Hypothesis may draw a course twice; each is compiled once.
    print(
        ", ".join(f"{count} {what}" for what, count in outcomes.most_common()),
        f"of {len(courses)} different courses",
    )


if __name__ == "__main__":
    main(sys.argv[1:])
