"""Session fixtures for foreign records (tests/foreign/rigs.py). Use in any test module::

    from tests.foreign.fixtures import foreign_record  # noqa: F401  (the fixture)

    def test_something(foreign_record):
        rec = foreign_record(kind="growing", seed=3)   # a ForeignRecord; cached per session

The jitcdde module is compiled once per session (≈ 40 s wall on this machine, lazily, on the
first record asked for) into the session's temporary directory (or the directory
``NIP_TWIN_JITCDDE_CACHE`` names, kept between sessions); each record is integrated
once per session. Skips where jitcdde is not installed.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def foreign_record(tmp_path_factory):
    pytest.importorskip("jitcdde")
    from . import jitc, rigs

    base = tmp_path_factory.mktemp("foreign")
    # NIP_TWIN_JITCDDE_CACHE: a directory kept between sessions (a developer's re-runs)
    module_dir = Path(os.environ.get("NIP_TWIN_JITCDDE_CACHE") or base / "jitcdde")
    state = {}

    def make(kind: str = "growing", seed: int = 0, duration_s=None) -> "rigs.ForeignRecord":
        key = (kind, int(seed), duration_s)
        if key not in state:
            if "module" not in state:
                state["module"] = jitc.compiled_module(module_dir)
            state[key] = rigs.make_record(state["module"], base / "records", kind, seed, duration_s)
        return state[key]

    return make
