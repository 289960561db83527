"""The C allocator's thresholds for a ``quadc`` command (glibc's ``mallopt``).

A compile allocates and frees arrays of a few megabytes thousands of times (a table's column
is 0.4 MB per joint on the long course, a batch of check quantities tens of MB). glibc serves
each block over its mmap threshold (128 KiB, raised as far as 32 MiB by the blocks it sees
freed) with fresh pages from the kernel and gives them back when the block is freed; every
new page then costs a page fault and the kernel's zeroing. On course that was 350,000 faults
and 1.3 s of system time over the four processes of ``quadc compile``.

:func:`keep_freed_memory` has the allocator serve such blocks from its heap and keep what is
freed for the next ones: 250,000 faults, ~0.3 s less system time, the same files. The price
is that the heap does not shrink before the process ends, which a command that ends when
its work is done does not mind; the library itself never calls it.

:func:`without_cycle_collection` keeps Python's cyclic garbage collector off while
``quadc compile`` and ``quadc check`` run (and in the processes they fork): a compile makes
its objects to keep them to its end, and the cycles it leaves are few (2,915 objects on
course, of ~100,000 alive; a check of course's table 1,794 of 85,000). Each full
collection walks all that live (0.07-0.09 s on course), and such collections came while the
time-law process was behind the planner and while its result came back, where the user
waits for them. ``quadc check`` of course's table spent 0.23-0.29 s in 272 collections;
with the collector off, 0.01 s. What has no cycle is still freed at once. When the collector
is switched back on, what was made meanwhile joins its oldest generation: left in the
youngest, it was all walked at the first allocation after (0.09-0.12 s as a course
compile's command returned, 14,000 page faults).
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
from collections.abc import Iterator

#: mallopt's parameters (glibc's malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: Blocks up to this size come from the heap [bytes]: all a compile makes. glibc before 2.35
#: refuses more than HEAP_MAX_SIZE / 2 (32 MiB on 64-bit; the mallopt manual's limit), which
#: is then asked for instead.
MMAP_THRESHOLD = 256 << 20
MMAP_THRESHOLD_OLD_GLIBC = 32 << 20
#: The free memory at the heap's top that stays with the process [bytes].
TRIM_THRESHOLD = 1 << 30


def keep_freed_memory() -> bool:
    """Set the allocator's thresholds (see the module's docstring) for this process and the
    processes it forks. Returns whether it could: False where the C library has no
    ``mallopt`` (macOS) or refuses the values."""
    try:
        # The symbols the process has loaded, the C library's among them: no search for
        # the library by name (ctypes.util.find_library runs ldconfig in a subprocess).
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    # mallopt returns 1 on success, 0 on error; each threshold is set on its own.
    mmap = any(mallopt(M_MMAP_THRESHOLD, v) for v in (MMAP_THRESHOLD, MMAP_THRESHOLD_OLD_GLIBC))
    trim = bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return mmap and trim


@contextlib.contextmanager
def without_cycle_collection() -> Iterator[None]:
    """Python's cyclic garbage collector off inside (see the module's docstring), back on
    after if it was on; as a decorator, around each call."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            if not gc.get_freeze_count():  # nobody else's frozen objects to thaw
                # What was made inside joins the oldest generation (the module's docstring).
                gc.freeze()
                gc.unfreeze()
            gc.enable()


__all__ = ["keep_freed_memory", "without_cycle_collection"]
