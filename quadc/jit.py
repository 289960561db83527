"""Numba for quadc's compiled kernels: :func:`njit`, and their cache loaded without numba's
compiler.

Every kernel is ``njit(cache=True)``: a process loads it from the cache at its first call.
Before each load numba refreshes its target context — it imports and registers the
implementations of everything it can compile (numba.cpython.*, numba.np.*, ~80 modules),
0.18 s of ``quadc compile``'s start on this machine, in every process that loads a kernel
first (the time law's too) — "to ensure it is initialized". A cached kernel without object
mode needs none of it to be rebuilt from its machine code: only numba's runtime (NRT, which
allocates its arrays), which the refresh starts. numba's developers weighed the same
(numba/numba#9806, "Only refresh target_context if objmode is used").

So quadc's own kernels (no object mode in quadc) load with the runtime started and the
refresh skipped; anything numba compiles still refreshes first (its compiler does), and
other packages' cached functions load as numba loads them. Where numba's cache does not have
the shape this relies on, nothing is changed.
"""

from __future__ import annotations

from typing import Any

from numba import njit
from numba.core import caching

_PACKAGE = __name__.split(".")[0] + "."


def _install() -> None:
    load = getattr(caching.Cache, "load_overload", None)
    if load is None or getattr(load, "_quadc", False):
        return
    try:
        from numba.core.runtime import rtsys
    except ImportError:  # not the numba this was written for
        return

    def load_overload(self: Any, sig: Any, target_context: Any) -> Any:
        module = getattr(getattr(self, "_py_func", None), "__module__", "") or ""
        if not module.startswith(_PACKAGE):
            return load(self, sig, target_context)
        rtsys.initialize(target_context)
        target_context.refresh = _no_refresh  # for this load only (under numba's lock)
        try:
            return load(self, sig, target_context)
        finally:
            del target_context.refresh

    load_overload._quadc = True  # type: ignore[attr-defined]
    caching.Cache.load_overload = load_overload  # type: ignore[method-assign]


def _no_refresh() -> None:
    pass


_install()

__all__ = ["njit"]
