"""Every flag of every ``nip-twin`` sub-command, with the bad values its meaning implies.

Generated from the argparse tree (nip_twin.cli.build_parser): each numeric flag declares its
range with nip_twin.cli.args.Number, each file flag is an InputPath or OutputPath, and the
test feeds each the values its type refuses (non-numbers, NaN, ±inf, each side of each
bound, missing or unreadable input, unwritable output). A new flag is covered by itself; a
flag with an undeclared type fails test_every_flag_declares_what_it_allows.

Expected for each case: exit status 2, exactly one line on stderr naming the flag, no
traceback, nothing on stdout and nothing written.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from nip_twin import cli
from nip_twin.cli.args import InputPath, Number, OutputPath, SetItem, TopicName

#: The smallest valid command line of each sub-command (files made in tmp_path by the test:
#: {tmp} is replaced). A new sub-command needs its entry here.
MINIMAL = {
    "params": [],
    "simulate": ["--duration-s", "1", "--out", "{tmp}/run.npz"],
    "calibration": [],
    "normal-form": [],
    "check-normal-form": ["--near-mm", "1.03"],
    "stability": [],
    "chart": ["--out", "{tmp}/chart.png"],
    "bifurcation": ["--out", "{tmp}/fig.png"],
    "report": ["--out", "{tmp}/report"],
    "replay": ["{bag}"],
    "predict": [],
    "orbits": [],
    "fit": ["{bag}", "--out", "{tmp}/fitted.yaml"],
    "trend": ["{bag}"],
    "bag info": ["{bag}"],
    "inspect": ["{bag}"],
    "bag recover": ["{bag}", "{tmp}/recovered"],
}

_PLAIN = (argparse._HelpAction, argparse._StoreTrueAction, argparse._SubParsersAction,
          argparse._VersionAction)


def _subcommands(parser, prefix=()):
    """(name tuple, parser) of every leaf sub-command."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield prefix, parser
        return
    for name, sp in subs[0].choices.items():
        yield from _subcommands(sp, prefix + (name,))


LEAVES = list(_subcommands(cli.build_parser()))
FLAGS = [(" ".join(n), a) for n, sp in LEAVES for a in sp._actions if not isinstance(a, _PLAIN)]


def _flag(action) -> str:
    # a positional is named by its metavar where it has one (argparse's own messages do so)
    return action.option_strings[0] if action.option_strings else (action.metavar or action.dest)


def test_minimal_command_lines_cover_every_subcommand():
    names = {" ".join(n) for n, _ in LEAVES}
    assert names == set(MINIMAL), "add the new sub-command's minimal arguments to MINIMAL"


@pytest.mark.parametrize("cmd,action", FLAGS, ids=[f"{c}:{_flag(a)}" for c, a in FLAGS])
def test_every_flag_declares_what_it_allows(cmd, action):
    declared = isinstance(action.type, (Number, InputPath, OutputPath, SetItem, TopicName)) \
        or action.choices is not None
    assert declared, f"nip-twin {cmd} {_flag(action)}: no declared range, choices or path type"


def _argv(cmd, args, tmp, bag):
    return cmd.split() + [a.replace("{tmp}", str(tmp)).replace("{bag}", str(bag)) for a in args]


def _positionals(cmd):
    return [a for a in _leaf(cmd)._actions if not a.option_strings and not isinstance(a, _PLAIN)]


def _with(cmd, action, bad, tmp, bag):
    """The minimal command line with ``action`` given the value ``bad`` (every element of a
    multi-value flag set to it, the others valid)."""
    words = len(cmd.split())
    base = _argv(cmd, MINIMAL[cmd], tmp, bag)
    if not action.option_strings:      # positional k is the k-th word after the sub-command
        k = _positionals(cmd).index(action)
        base[words + k] = bad
        return base
    flag = _flag(action)
    n = action.nargs if isinstance(action.nargs, int) else 1
    if flag in base:                  # drop its minimal value
        i = base.index(flag)
        del base[i:i + 1 + n]
    return base + [flag] + [bad] * n


def _leaf(cmd):
    return dict((" ".join(n), sp) for n, sp in LEAVES)[cmd]


def _cases():
    for cmd, action in FLAGS:
        t = action.type
        if isinstance(t, (Number, SetItem, TopicName)):
            for bad in t.bad_values():
                yield cmd, action, bad
        elif isinstance(t, (InputPath, OutputPath)):
            for bad in t.bad_values(Path("{tmp}")):
                yield cmd, action, bad
        elif action.choices is not None:
            yield cmd, action, "no-such-choice"
    for cmd, sp in ((" ".join(n), sp) for n, sp in LEAVES):   # --set of a parameter it sets itself
        for name in sp.get_default("ignored_parameters") or ():
            action = next(a for a in sp._actions if a.dest == "set")
            yield cmd, action, f"{name}=1.0" if name != "hold" else "hold=load"


CASES = list(_cases())


@pytest.fixture(scope="module")
def bag():
    """A small valid recording (the package's own sample)."""
    root = Path(__file__).resolve().parents[1] / "bags" / "stable_490mpm_1mm"
    assert (root / "metadata.yaml").is_file()
    return root


@pytest.mark.parametrize("cmd,action,bad", CASES, ids=[f"{c}:{_flag(a)}={b}" for c, a, b in CASES])
def test_bad_value_is_one_line_exit_2(cmd, action, bad, tmp_path, bag, capsys):
    (tmp_path / "a-file").write_text("x")
    before = sorted(tmp_path.rglob("*"))
    argv = _with(cmd, action, bad.replace("{tmp}", str(tmp_path)), tmp_path, bag)
    try:
        rc = cli.main(argv)          # refused after parsing (e.g. a --set the command ignores)
    except SystemExit as exc:        # refused by argparse
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == 2, (argv, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"{argv}: {err!r}"
    assert _flag(action) in lines[0], f"{argv}: flag not named in {lines[0]!r}"
    assert "Traceback" not in err
    assert out == ""
    assert sorted(tmp_path.rglob("*")) == before, "something was written"


def _good_cases():
    for cmd, action in FLAGS:
        if isinstance(action.type, Number):
            for good in action.type.good_values():
                yield cmd, action, good


GOOD = list(_good_cases())


@pytest.mark.parametrize("cmd,action,good", GOOD, ids=[f"{c}:{_flag(a)}={g}" for c, a, g in GOOD])
def test_value_just_inside_the_range_is_accepted(cmd, action, good, tmp_path, bag):
    """Beside each refusal: the value just inside the same bound (or the bound itself where
    it is allowed) parses to that number, so the declared range is the one enforced, not a
    narrower one. Parsing only: running e.g. simulate for 3600 s is not a unit test (the
    commands at extreme but allowed inputs run in tests/test_cli_extremes.py)."""
    argv = _with(cmd, action, good, tmp_path, bag)
    args = cli.build_parser(cmd.split()[0]).parse_args(argv)
    value = getattr(args, action.dest)
    value = value[-1] if isinstance(value, list) else value
    assert value == action.type(good), argv


def test_closed_stdout_is_a_normal_end():
    """``nip-twin params | head -0``: the reader went away; exit 0 (not 141, not 2: a
    `set -o pipefail` script goes on, as after `head` closing any pipe early), nothing on
    stderr, no BrokenPipeError traceback."""
    proc = subprocess.Popen([sys.executable, "-m", "nip_twin.cli", "params"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()                # the reader goes away before anything is written
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0, err
    assert err == "", err
