"""The one error of the bag package: a recording that cannot be read (or written) as asked."""

from __future__ import annotations

__all__ = ["BagError"]


class BagError(Exception):
    """A recording that cannot be read as asked: names the file and the problem."""

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

