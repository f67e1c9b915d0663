"""Fixtures of the foreign-record tests (see fixtures.py)."""

from .fixtures import foreign_jitcdde_module, foreign_record  # noqa: F401
