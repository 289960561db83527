"""Golden tables of the paper's three tasks (§V): the compiler's output does not drift.

Each golden file holds every 5th row of the 100 Hz table (tests/golden/README.md). Floats are
compared within an explicit tolerance, checked finite separately, labels and flags exactly.
"""

from __future__ import annotations

import gzip
import math

import pytest

from tests.missions import PAPER_TASKS, compiled
from tests.regen_golden import MISSION_TOLERANCE, mission_golden_path, thinned


def _rows(data: bytes) -> tuple[list[str], list[list[str]]]:
    lines = data.decode("utf-8").splitlines()
    comments = [line for line in lines if line.startswith("#")]
    rows = [line.split(",") for line in lines[len(comments) :]]
    return comments, rows


@pytest.mark.parametrize("name", PAPER_TASKS)
def test_compiled_table_matches_its_golden(name):
    expected_comments, expected = _rows(gzip.decompress(mission_golden_path(name).read_bytes()))
    actual_comments, actual = _rows(thinned(compiled(name).trajectory))
    hint = "regenerate with `python -m tests.regen_golden` if the change is intended"
    assert [c for c in actual_comments if "quadc_version" not in c] == [
        c for c in expected_comments if "quadc_version" not in c
    ], hint
    header = expected[0]
    assert actual[0] == header and len(actual) == len(expected), hint
    text_columns = {"configuration", "gait"}
    worst = 0.0
    for k, (a_row, e_row) in enumerate(zip(actual[1:], expected[1:], strict=True)):
        for column, a, e in zip(header, a_row, e_row, strict=True):
            if column in text_columns or column.endswith("_contact"):
                assert a == e, f"row {k}, {column}: {a!r} != {e!r}; {hint}"
                continue
            fa, fe = float(a), float(e)
            assert math.isfinite(fa), f"row {k}, {column} is not finite"
            worst = max(worst, abs(fa - fe))
    assert worst <= MISSION_TOLERANCE, f"a value moved by {worst:.3g}; {hint}"
