"""Optional numba compilation of the hot kernels.

Every kernel is plain Python/numpy written so numba can compile it. ``jit`` compiles with
``numba.njit(cache=True)`` when numba is installed; without numba, or with the environment
variable ``NUMBA_DISABLE_JIT=1`` (numba's own switch), the same source runs as pure
Python/numpy. Tests run both paths and compare them (tests/test_integrator.py).

Cache. numba checks a cached kernel only against its own file's time stamp, not against the
files of the kernels it calls: a changed ``model.rk4_step`` would leave the integrator's
cached kernels running the old code (numba documents this limitation). So the kernels are
cached in ``nip_twin/__pycache__/numba-<digest>``, where the digest covers the source of
every module here that defines kernels: any change compiles afresh (a few seconds, once).
A ``NUMBA_CACHE_DIR`` set by the user is left alone (and then has this limitation).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_HERE = Path(__file__).resolve().parent


def _source_digest() -> str:
    h = hashlib.sha256()
    for f in sorted(_HERE.glob("*.py")):
        text = f.read_bytes()
        if b"@jit" in text or f.name == "_jit.py":
            h.update(f.name.encode() + b"\0" + text)
    return h.hexdigest()[:16]


CACHE_DIR = _HERE / "__pycache__" / f"numba-{_source_digest()}"

try:  # pragma: no cover - exercised by the environment, not by a branch
    import numba

    HAVE_NUMBA = not numba.config.DISABLE_JIT

    def jit(func):
        # numba picks the cache location when the dispatcher is made (here), so setting
        # config.CACHE_DIR around the call places only these kernels' caches there.
        own = not numba.config.CACHE_DIR
        if own:
            numba.config.CACHE_DIR = str(CACHE_DIR)
        try:
            return numba.njit(cache=True)(func)
        finally:
            if own:
                numba.config.CACHE_DIR = ""

except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def jit(func):
        return func
