"""No import circle anywhere in the nip_twin package (issue 20 item 5): every ``import`` and
``from ... import`` of every module, at module level and inside functions alike (a function-level
import hides a circle from the interpreter, not from the reader), read with :mod:`ast`; the
graph of nip_twin modules must be acyclic."""

from __future__ import annotations

import ast
import functools
import os

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = os.path.join(REPO, "nip_twin")


def _modules() -> dict:
    """module name -> file, for every .py under nip_twin/ (a package is its __init__)."""
    out = {}
    for folder, _, files in os.walk(PACKAGE):
        for f in files:
            if f.endswith(".py"):
                rel = os.path.relpath(os.path.join(folder, f), REPO)[:-3].split(os.sep)
                if rel[-1] == "__init__":
                    rel = rel[:-1]
                out[".".join(rel)] = os.path.join(folder, f)
    return out


def _imports(path: str, module: str, is_package: bool, known: set) -> set:
    """The nip_twin modules ``module`` imports (``from pkg import name`` counts as pkg.name
    where that is a module, else as pkg)."""
    package = module if is_package else module.rsplit(".", 1)[0]
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), path)
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            subs = {f"{base}.{a.name}" for a in node.names} & known
            names |= subs if subs and len(subs) == len(node.names) else subs | {base}
    return (names & known) - {module}


@functools.lru_cache(maxsize=None)
def _graph() -> dict:
    mods = _modules()
    known = set(mods)
    return {m: _imports(p, m, p.endswith("__init__.py"), known) for m, p in mods.items()}


def _cycles(graph: dict) -> list:
    """One cycle through each module that is on one (depth-first search)."""
    found = []
    for start in sorted(graph):
        stack = [(start, [start])]
        seen = set()
        while stack:
            node, path = stack.pop()
            for nxt in graph[node]:
                if nxt == start:
                    found.append(path + [start])
                    stack = []
                    break
                if nxt not in seen and nxt in graph:
                    seen.add(nxt)
                    stack.append((nxt, path + [nxt]))
    return found


def test_the_scan_sees_imports_at_module_and_function_level():
    g = _graph()
    assert "nip_twin.analysis.harmonic_balance" in g["nip_twin.analysis.floquet"]     # module level
    assert "nip_twin.analysis.floquet" in g["nip_twin.analysis.orbits"]
    assert "nip_twin.bags.selection" in g["nip_twin.cli.recordings"]                   # function level
    # and the search finds a circle where there is one
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c", "a"],
                                                                         ["b", "c", "a", "b"],
                                                                         ["c", "a", "b", "c"]]


def test_no_import_cycle_in_the_package():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)
