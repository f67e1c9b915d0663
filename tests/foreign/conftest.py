"""Fixtures of the foreign-record tests (see fixtures.py)."""

from .fixtures import foreign_record  # noqa: F401
