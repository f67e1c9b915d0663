"""Every sub-command at an extreme but allowed input gives a result or a one-line reason
(issue 23 items 5, 6): speeds 10 and 3000 m/min, thicknesses 0.05 and 50 mm (the ends of
the declared ranges, nip_twin/params.py SPECS). No traceback, no NaN in the JSON, nothing
printed as 'nan'. Not timed: a command that took minutes here was made to refuse or to cut
its search first (nip_twin/cli/analysis.py: check_root_budget, the speed window inside the
allowed speeds).

In-process (nip_twin.cli.main), so the interpreter's start is paid once.
"""

from __future__ import annotations

import json

import pytest

from nip_twin import cli

EXTREMES = [("--speed-mpm", "10"), ("--speed-mpm", "3000"), ("--thickness-mm", "0.05"), ("--thickness-mm", "50")]
COMMANDS = {
    "params": [],
    "simulate": ["--duration-s", "0.05", "--out", "{tmp}/run.npz"],
    "normal-form": [],
    "stability": [],
    "predict": [],
    "orbits": ["--points", "3", "--harmonics", "8"],
}
CASES = [(c, f, v) for c in COMMANDS for f, v in EXTREMES]
# the commands that take the extreme as a range or at their own flags
SPEED_ONLY = {
    "check-normal-form": ["--near-mm", "1.0", "--distances", "0.05"],
    "bifurcation": ["--n", "2", "--duration-s", "0.5", "--out", "{tmp}/b.png"],
}
CASES += [(c, "--speed-mpm", v) for c in SPEED_ONLY for v in ("10", "3000")]
COMMANDS.update(SPEED_ONLY)
COMMANDS["chart"] = ["--n", "3", "--out", "{tmp}/c.png"]
CASES += [("chart", "--speed-range-mpm", "10 3000"), ("chart", "--thickness-range-mm", "0.05 50"),
          ("chart", "--thickness-mm", "0.05"), ("chart", "--thickness-mm", "50")]


def _no_nan(const):
    raise AssertionError(f"{const} in the JSON")


def _main(argv, capsys):
    try:
        rc = cli.main(argv)
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("cmd,flag,value", CASES, ids=[f"{c}{f}={v}" for c, f, v in CASES])
def test_result_or_one_line_reason(cmd, flag, value, tmp_path, capsys):
    argv = [cmd, *[a.replace("{tmp}", str(tmp_path)) for a in COMMANDS[cmd]], flag, *value.split()]
    rc, out, err = _main(argv, capsys)
    assert "Traceback" not in err
    if rc == 2:                       # a reason: one line, naming what to change
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"nip-twin {cmd}: error: "), err
        assert out == ""
        return
    assert rc == 0, (rc, err)
    assert out.strip() and "nan" not in out.lower().split(), out
    if cmd in ("simulate", "chart", "bifurcation", "check-normal-form"):
        return             # (check-normal-form's JSON: the same numbers; its run is the cost)
    rc, out, err = _main(argv + ["--json"], capsys)
    assert rc == 0, err
    json.loads(out, parse_constant=_no_nan)
