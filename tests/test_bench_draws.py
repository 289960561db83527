"""bench/random_courses.py draws the same courses for a seed, whatever quadc's code: the
figures of its physics runs are compared across versions of the code."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / "bench" / "random_courses.py"


def _bench():
    spec = importlib.util.spec_from_file_location("random_courses", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("random_courses", module)
    spec.loader.exec_module(module)
    return module


def test_a_seed_draws_the_same_courses_whatever_local_code_is_loaded():
    bench = _bench()
    before = bench.draw(30, 26, False)
    # Modules full of literals Hypothesis would otherwise mix into its draws.
    for name in ("quadc.sim", "quadc.plots", "tests.test_compile", "tests.test_sim_missions"):
        importlib.import_module(name)
    assert bench.draw(30, 26, False) == before
    assert len(before) == 30 and len(set(before)) == 30
