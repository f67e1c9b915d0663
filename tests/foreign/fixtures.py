"""Session fixtures for foreign records (tests/foreign/rigs.py). Use in any test module::

    from tests.foreign.fixtures import foreign_jitcdde_module, foreign_record  # noqa: F401  (both fixtures)

    def test_something(foreign_record):
        rec = foreign_record(kind="growing", seed=3)   # a ForeignRecord; cached per session

(``tests`` is importable from the repository root, which tests/conftest.py puts on
sys.path.) ``foreign_jitcdde_module`` is the compiled module's path (for
``tests.foreign.jitc.integrate`` / ``states_at`` with a past of one's own).

The jitcdde module is compiled once per session (40-90 s wall on this machine, at the first
fixture's set-up) into the session's base temporary directory (or the directory
``NIP_TWIN_JITCDDE_CACHE`` names, kept between sessions); each record is integrated once
per session (written under the base temporary directory, read back when asked again).
Skips where jitcdde is not installed.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def foreign_jitcdde_module(tmp_path_factory):
    """Path of the compiled jitcdde module of tests/foreign/jitc.py (once per session)."""
    pytest.importorskip("jitcdde")
    from . import jitc

    # NIP_TWIN_JITCDDE_CACHE: a directory kept between sessions (a developer's re-runs)
    env = os.environ.get("NIP_TWIN_JITCDDE_CACHE")
    # one directory per session, whichever import of this module defines the fixture
    return jitc.compiled_module(Path(env) if env else tmp_path_factory.getbasetemp() / "foreign_jitcdde")


@pytest.fixture(scope="session")
def foreign_record(tmp_path_factory, foreign_jitcdde_module):
    pytest.importorskip("jitcdde")
    from . import rigs

    base = tmp_path_factory.getbasetemp() / "foreign"
    state = {}

    def make(kind: str = "growing", seed: int = 0, duration_s=None) -> "rigs.ForeignRecord":
        key = (kind, int(seed), duration_s)
        if key not in state:
            state[key] = rigs.make_record(foreign_jitcdde_module, base / "records", kind, seed, duration_s)
        return state[key]

    return make
