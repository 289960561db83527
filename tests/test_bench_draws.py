"""bench/random_courses.py draws the same courses for a seed, whatever quadc's code: the
figures of its physics runs are compared across versions of the code."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: Draws 30 courses for seed 26 in a fresh interpreter, after importing the modules given;
#: prints a digest of them.
_DRAW = """
import hashlib, importlib, sys
sys.path.insert(0, "bench")
for name in sys.argv[1:]:
    importlib.import_module(name)
import random_courses
texts = random_courses.draw(30, 26, False)
assert len(set(texts)) == 30
print(hashlib.sha256("".join(texts).encode()).hexdigest())
"""


def _digest(*modules: str) -> str:
    run = subprocess.run(
        [sys.executable, "-c", _DRAW, *modules],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    return run.stdout.strip()


def test_a_seed_draws_the_same_courses_whatever_local_code_is_loaded():
    # Modules full of literals, which Hypothesis would otherwise mix into its draws; each
    # draw in a fresh interpreter, so what the test session imported does not matter.
    loaded = _digest("quadc.sim", "quadc.plots", "tests.test_compile", "tests.test_sim_missions")
    assert loaded == _digest()
    assert len(loaded) == len(hashlib.sha256().hexdigest())
