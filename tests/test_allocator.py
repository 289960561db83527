"""The allocator's thresholds (quadc.allocator): freed blocks are served again without new
page faults. Each case runs in a fresh interpreter, whose allocator nothing else has tuned.
And the cycle collector, off while quadc compile runs."""

from __future__ import annotations

import gc
import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import quadc.check
import quadc.compiler
from quadc.allocator import without_cycle_collection
from quadc.cli import main

PROBE = """
import json, resource, sys
import numpy as np
from quadc.allocator import keep_freed_memory
tuned = keep_freed_memory() if sys.argv[1] == "tuned" else None
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
out = {"tuned": tuned}
# Blocks of 3 MB, and blocks growing from 1 to 5.5 MB: over glibc's default mmap threshold,
# each allocated, written and freed.
for name, sizes in (("same", [3 << 17] * 6), ("growing", [k << 17 for k in range(1, 12)] * 2)):
    block = np.ones(sizes[0])
    del block
    before = faults()
    for size in sizes:
        block = np.ones(size)
        del block
    out[name] = faults() - before
print(json.dumps(out))
"""


def _probe(mode: str) -> dict[str, int]:
    done = subprocess.run(
        [sys.executable, "-c", PROBE, mode], capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout)


def test_freed_blocks_come_back_without_page_faults() -> None:
    plain, tuned = _probe("plain"), _probe("tuned")
    assert tuned["tuned"] is True
    # Untuned, glibc maps fresh pages for (some of) these blocks and unmaps them when they
    # are freed: a 4 KiB page fault each time a page is first written.
    assert plain["same"] > 200
    assert plain["growing"] > 1000
    # Tuned, the heap keeps them: blocks of a size seen before cost nothing, growing
    # ones (here) well under half: the pages the heap grows by.
    assert tuned["same"] < 50
    assert 2 * tuned["growing"] < plain["growing"]


def test_the_cycle_collector_is_off_inside_and_as_it_was_after() -> None:
    assert gc.isenabled()
    with pytest.raises(ValueError), without_cycle_collection():
        assert not gc.isenabled()
        raise ValueError("an error inside")
    assert gc.isenabled()
    gc.disable()
    try:
        with without_cycle_collection():
            assert not gc.isenabled()
        assert not gc.isenabled()  # it was off: it stays off
    finally:
        gc.enable()


def test_what_is_made_inside_joins_the_oldest_generation() -> None:
    # Not the youngest, which the first allocation after gc.enable() would walk whole.
    gc.collect()
    with without_cycle_collection():
        made = [[k] for k in range(5000)]
    assert gc.isenabled() and gc.get_freeze_count() == 0
    assert gc.get_count()[0] < gc.get_threshold()[0]
    assert not any(o is made for o in gc.get_objects(generation=0))
    assert any(o is made for o in gc.get_objects(generation=2))
    # The cycles made inside are still collected, with the oldest generation.
    with without_cycle_collection():
        cycle: list[object] = []
        cycle.append(cycle)
    del cycle
    assert gc.collect() >= 1


def test_quadc_compile_and_check_run_without_the_cycle_collector_and_give_it_back(
    tmp_path, monkeypatch
) -> None:
    seen = []
    real = quadc.compiler.compile_mission

    def compile_mission(*args, **kwargs):
        seen.append(gc.isenabled())
        return real(*args, **kwargs)

    monkeypatch.setattr(quadc.compiler, "compile_mission", compile_mission)
    gap = str(Path(__file__).resolve().parent.parent / "missions" / "gap.yaml")
    result = CliRunner().invoke(main, ["compile", gap, "-o", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert seen == [False]
    assert gc.isenabled()
    # And quadc check, on the table it wrote.
    seen.clear()
    real_checks = quadc.check.run_checks

    def run_checks(*args, **kwargs):
        seen.append(gc.isenabled())
        return real_checks(*args, **kwargs)

    monkeypatch.setattr(quadc.check, "run_checks", run_checks)
    table = str(tmp_path / "gap.csv")
    result = CliRunner().invoke(main, ["check", table, "--mission", gap])
    assert result.exit_code == 0, result.output
    assert seen == [False]
    assert gc.isenabled()
