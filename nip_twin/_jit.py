"""Optional numba compilation of the hot kernels.

Every kernel is plain Python/numpy written so numba can compile it. ``jit`` compiles with
``numba.njit(cache=True)`` when numba is installed; without numba, or with the environment
variable ``NUMBA_DISABLE_JIT=1`` (numba's own switch), the same source runs as pure
Python/numpy. Tests run both paths and compare them (tests/test_integrator.py).
"""

from __future__ import annotations

try:  # pragma: no cover - exercised by the environment, not by a branch
    import numba

    HAVE_NUMBA = not numba.config.DISABLE_JIT

    def jit(func):
        return numba.njit(cache=True)(func)

except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def jit(func):
        return func
