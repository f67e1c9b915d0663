"""A quick ``nip-twin`` command does not import what it does not use (issue 23 item 17).

`nip-twin params` and `nip-twin --help` must start in well under a second: the sub-commands'
modules, scipy, numba, matplotlib, the fit and the bag readers are imported only by the
sub-command that uses them (nip_twin/cli/__init__.py: COMMANDS). Checked by what is in
``sys.modules`` after the command in a fresh interpreter, not by a timing (the time itself:
bench/bench_startup.py, as a ratio against `python -c pass` in the same run).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Modules a quick command must not import (each costs 0.1-1 s to import).
HEAVY = ("scipy", "numba", "matplotlib", "mcap", "rosbags", "tqdm", "nip_twin.fit", "nip_twin.analysis",
         "nip_twin.bags", "nip_twin.integrator", "nip_twin.monitor", "nip_twin.estimators")

_PROBE = """
import contextlib, io, json, sys
sys.path.insert(0, {root!r})
from nip_twin.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    try:
        rc = main({argv!r})
    except SystemExit as exc:        # --help exits through argparse
        rc = exc.code
print(json.dumps({{"rc": rc, "out": buf.getvalue(), "modules": sorted(sys.modules)}}))
"""


def _run(argv):
    proc = subprocess.run([sys.executable, "-c", _PROBE.format(root=str(ROOT), argv=argv)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


@pytest.mark.parametrize("argv", [["params"], ["params", "--json"], ["--help"]],
                         ids=lambda a: " ".join(a))
def test_quick_command_imports_no_heavy_module(argv):
    res = _run(argv)
    assert res["rc"] == 0
    assert res["out"].strip(), "the command printed nothing"
    heavy = [m for m in res["modules"] if any(m == h or m.startswith(h + ".") for h in HEAVY)]
    assert heavy == [], f"nip-twin {' '.join(argv)} imported {heavy[:10]}"


def test_top_level_help_lists_every_subcommand():
    """The help of `nip-twin --help` (one line per sub-command) comes from the table, without
    the sub-commands' modules; every sub-command of the full parser is listed."""
    from nip_twin import cli

    res = _run(["--help"])
    full = cli.build_parser()
    names = next(a for a in full._actions if a.choices and "params" in a.choices).choices
    for name in names:
        assert f"    {name}" in res["out"], name
