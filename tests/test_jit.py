"""quadc.jit: quadc's kernels load from numba's cache without numba's compiler registries;
other code's cached functions load as numba loads them."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

#: A module numba's refresh imports (its math implementations); a load without it skips it.
_REGISTRY = "numba.cpython.mathimpl"


def _python(code: str, cwd: Path) -> str:
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        cwd=cwd,
        check=False,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_a_quadc_kernel_loads_from_the_cache_without_the_registries_and_computes(tmp_path):
    code = f"""
        import sys
        import numpy as np
        from quadc.robot import quat_to_matrix
        half = np.pi / 8
        r = quat_to_matrix(np.array([[0.0, np.sin(half), 0.0, np.cos(half)]]))[0]
        turned = np.array([[np.cos(2 * half), 0, np.sin(2 * half)], [0, 1, 0],
                           [-np.sin(2 * half), 0, np.cos(2 * half)]])
        print(np.allclose(r, turned, atol=1e-15), {_REGISTRY!r} in sys.modules)
    """
    _python(code, tmp_path)  # compiles it into the cache if it is not there yet
    assert _python(code, tmp_path) == "True False"


def test_another_packages_cached_function_still_loads_as_numba_loads_it(tmp_path):
    (tmp_path / "elsewhere.py").write_text(
        "import math\nfrom numba import njit\n\n\n"
        "@njit(cache=True)\ndef root(x):\n    return math.sqrt(x)\n"
    )
    code = f"""
        import sys
        import quadc.jit  # installed, as quadc's kernel modules install it
        from elsewhere import root
        print(root(16.0), {_REGISTRY!r} in sys.modules)
    """
    _python(code, tmp_path)
    assert _python(code, tmp_path) == "4.0 True"
