"""Documented values against the code: the default-parameter table of docs/parameters.md
against config/nip.yaml (what NipParameters.default() reads; a value written with a unit,
5 MPa, converted to the parameter's SI unit and compared), and its recorder/replay table
against the nodes' own parameter tables (nip_twin/nodes/_parameters.py, no ROS needed)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from nip_twin.nodes import _parameters as tables
from nip_twin.params import SPECS, NipParameters

REPO = Path(__file__).resolve().parents[1]
DOC = (REPO / "docs" / "parameters.md").read_text()
NAMES = [s.name for s in SPECS]


def _rows(header: str):
    """Cells of the markdown table whose header line starts with ``header``."""
    lines = DOC.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(header))
    for ln in lines[start + 2:]:
        if not ln.startswith("|"):
            return
        yield [c.strip() for c in ln.strip().strip("|").split("|")]


def _number(text: str):
    t = text.replace(" ", "").replace("−", "-")
    try:
        return float(t)
    except ValueError:
        return None


def _expand(cell: str) -> list[str]:
    out = []
    for name in re.findall(r"`([A-Za-z0-9_*]+)`", cell):
        pattern = re.compile("^" + name.replace("*", "[0-9]") + "$")
        out += [n for n in NAMES if pattern.match(n)]
    return out


DEFAULT_ROWS = [r for r in _rows("| parameter | value |")]


@pytest.mark.parametrize("row", DEFAULT_ROWS, ids=lambda r: r[0][:40])
def test_default_parameter_table_matches_the_packaged_file(row):
    names = _expand(row[0])
    assert names, f"{row[0]}: names no parameter of SPECS"
    values = [v.strip() for v in row[1].split(",")]
    defaults = NipParameters.default().to_mapping()
    if len(values) == 1:
        values = values * len(names)
    for name, text in zip(names, values):
        want = _number(text)
        if want is None and text.startswith("`"):      # a word (`load`): the value itself
            assert str(defaults[name]) == text.strip("`"), f"{name}: docs {text}, config {defaults[name]}"
            continue
        if want is None:                               # a value with its unit (5 MPa, 1 ms)
            want = _with_unit(name, text)
        assert defaults[name] == pytest.approx(want, rel=1e-12), f"{name}: docs {text}, config {defaults[name]}"


#: A unit written in the docs -> (the SI unit a parameter name ends with, factor to it).
UNITS = {"Pa": ("Pa", 1.0), "kPa": ("Pa", 1e3), "MPa": ("Pa", 1e6), "GPa": ("Pa", 1e9),
         "s": ("s", 1.0), "ms": ("s", 1e-3), "µs": ("s", 1e-6), "us": ("s", 1e-6),
         "m": ("m", 1.0), "mm": ("m", 1e-3), "µm": ("m", 1e-6), "um": ("m", 1e-6),
         "N": ("N", 1.0), "kN": ("N", 1e3), "kg": ("kg", 1.0), "Hz": ("Hz", 1.0)}


def _with_unit(name: str, text: str) -> float:
    """``text`` = "<number> <unit>" in SI units of the parameter ``name`` (its suffix says which,
    REP-103): a unit that is not the name's is an error, not a pass."""
    number, _, unit = text.partition(" ")
    value = _number(number)
    assert value is not None and unit in UNITS, f"{name}: docs {text!r} is not '<number> <unit>' of {sorted(UNITS)}"
    si, factor = UNITS[unit]
    assert name.endswith("_" + si), f"{name}: docs {text!r} is in {unit}, the parameter in {name.rsplit('_', 1)[-1]}"
    return value * factor


@pytest.mark.parametrize("name,text,want", [("elastic_modulus_Pa", "5 MPa", 5e6), ("relaxation_time_s", "1 ms", 1e-3),
                                            ("thickness_m", "0.95 mm", 0.95e-3)])
def test_a_value_with_a_unit_is_converted(name, text, want):
    assert _with_unit(name, text) == pytest.approx(want, rel=1e-15)


@pytest.mark.parametrize("name,text", [("relaxation_time_s", "1 MPa"), ("elastic_modulus_Pa", "5 furlongs"),
                                       ("elastic_modulus_Pa", "five MPa")])
def test_a_value_in_the_wrong_unit_fails(name, text):
    with pytest.raises(AssertionError):
        _with_unit(name, text)


NODE_TABLES = {"recorder": tables.recorder_parameters(), "replay": tables.replay_parameters()}
NODE_ROWS = [r for r in _rows("| node | parameter | default | allowed |")]


@pytest.mark.parametrize("row", NODE_ROWS, ids=lambda r: f"{r[0]}:{r[1]}")
def test_node_parameter_table_matches_the_nodes(row):
    node, cell, default, allowed = row
    table = NODE_TABLES[node]
    for name in re.findall(r"`([a-z0-9_]+)`", cell):
        assert name in table, f"{node} has no parameter {name!r}"
        value = table[name][0]
        want = _number(default.split()[0])
        if want is not None:
            assert float(value) == pytest.approx(want), f"{node}.{name}: docs {default}, node {value!r}"
        elif default in ("true", "false"):
            assert value is (default == "true"), f"{node}.{name}: docs {default}, node {value!r}"
        rng = table[name][2]
        m = re.match(r"\[([-0-9.e]+), ([-0-9.e^ −]+)\]", allowed)
        if m and rng is not None and "^" not in m.group(2):
            assert (float(m.group(1)), float(m.group(2))) == pytest.approx(tuple(map(float, rng))), \
                f"{node}.{name}: docs {allowed}, node {rng}"


def test_the_tables_are_found():
    assert len(DEFAULT_ROWS) >= 8 and len(NODE_ROWS) >= 10


def test_ci_runs_the_readmes_test_command_and_the_tiers_are_documented():
    """CI (.ci/run) runs exactly the README's test command, `./dev test` (the default tier),
    and every tier flag `./dev` takes is in the README's Tests section and docs/RELIABILITY.md."""
    ci = [ln.strip() for ln in (REPO / ".ci" / "run").read_text().splitlines()
          if ln.strip() and not ln.startswith("#") and not ln.startswith(("set ", "cd "))]
    readme = (REPO / "README.md").read_text()
    assert ci == ["./dev test"]
    assert re.search(r"^\./dev test\s+#", readme, re.M), "the README's quick start runs ./dev test"
    dev = (REPO / "dev").read_text()
    flags = set(re.findall(r"^\s+(--\w+)\) tier=", dev, re.M))
    assert flags == {"--quick", "--slow", "--all"}, flags
    tests_section = readme.split("\n## Tests\n", 1)[1].split("\n## ", 1)[0]
    reliability = (REPO / "docs" / "RELIABILITY.md").read_text()
    for flag in flags:
        assert f"./dev test {flag}" in tests_section and f"./dev test {flag}" in reliability, flag
