"""``nip-twin``: command line of the numerical core (no ROS needed).

Sub-commands (``nip-twin CMD --help`` for each; optional flags in brackets)::

    nip-twin params [--config F] [--set NAME=VALUE ...] [--json]
    nip-twin simulate --duration-s T --out run.npz|run.csv [--speed-mpm V] [--thickness-mm S]
                      [--kick-m X] [--dt-s H] [--sample-rate-hz F]
    nip-twin calibration [--json]                    # rightmost roots at the paper's speeds
    nip-twin normal-form [--speed-mpm V] [--near-mm S | --range-mm LOW HIGH] [--json]
    nip-twin stability [--speed-mpm V] [--thickness-mm S] [--range-mm LOW HIGH] [--json]
    nip-twin check-normal-form --near-mm S [--speed-mpm V] [--distances 0.01 0.02 0.05]
    nip-twin predict [--speed-mpm V] [--thickness-mm S] [--json]   # the monitor's prediction
    nip-twin orbits [--speed-mpm V] [--near-mm S] [--range-mm LOW HIGH] [--json] [--plot F.png]
    nip-twin orbits --near-mpm V [--thickness-mm S] [--range-mpm LOW HIGH]   # a branch in speed
    nip-twin chart --out chart.png [--n N]
    nip-twin bifurcation --out fig.png [--speed-mpm V]
    nip-twin report --out DIR
    nip-twin replay BAG [--json] [--plot out.png]    # recording vs twin (docs/bags.md)
    nip-twin replay --table BAG [BAG ...]            # markdown table of the residuals
    nip-twin replay BAG --x1 T:F [--x2 T:F] [--unit U] [--force T:F --force-unit kN]
                    [--speed T:F --speed-unit m/min] [--thickness-mm S]   # a plant recording
    nip-twin inspect BAG [--json]                    # topics, rates, numeric fields, a suggestion
    nip-twin bag info BAG [--json]                   # topics, types, counts, QoS, problems
    nip-twin bag recover SRC [DST]                   # unfinished/truncated bag -> complete bag
    nip-twin fit BAG[@NAME=VALUE,...] [BAG ...] [selection as replay] [--free NAME ...] --out F.yaml
    nip-twin trend BAG [BAG ...] | FOLDER [--fit X.fit.json ...] [--json] [--plot F.png]   # over days

Every value is checked where it is parsed (nip_twin/cli/args.py): a bad one, an unreadable
input or an unwritable output prints one line naming the flag, the value and what is
allowed, and exits with status 2 before any work starts; so does a failed write, which
leaves nothing behind (nip_twin/atomic.py). JSON outputs are SI (no NaN: null); the human
form is in m/min, mm, µm, kN (nip_twin/cli/output.py). A reader that closes the pipe early
(`nip-twin params | head -1`) is a normal end: exit 0, as `set -o pipefail` scripts expect.
"""

from __future__ import annotations

import os
import sys

# The core's eigenproblems and fits are small: threaded OpenBLAS only adds contention
# (measured: a fit 5x slower with two threads on a loaded 2-core machine). A user's setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from ..atomic import OutputError
from ..params import ParameterError
from .args import ArgumentParser

__all__ = ["build_parser", "main", "COMMANDS"]

#: Every sub-command: (name, the module of nip_twin.cli that registers it, one-line help).
#: The one home of the one-line helps: a sub-command's module is imported (and its flags
#: built) only when that sub-command runs, so `nip-twin params` or `nip-twin --help` never
#: pays for scipy, numba or the fit (tests/test_cli_startup.py; bench/bench_startup.py).
COMMANDS = (
    ("params", "analysis", "print all parameters and derived quantities"),
    ("simulate", "analysis", "integrate the nonlinear model from a small perturbation"),
    ("calibration", "analysis", "rightmost roots at the paper's speeds, s = 0.9/1.0/1.1 mm"),
    ("normal-form", "analysis", "Hopf point nearest a thickness and its normal form"),
    ("check-normal-form", "analysis", "normal-form cycle amplitude vs direct simulation"),
    ("stability", "analysis", "rightmost roots, all critical thicknesses, stable speeds"),
    ("predict", "analysis", "the monitor's prediction: stability, margins, limit cycle"),
    ("orbits", "orbits", "periodic orbits (limit cycles) from a Hopf point: stable, unstable, folds"),
    ("chart", "figures", "stability lobes over speed x thickness (PNG + JSON)"),
    ("bifurcation", "figures", "amplitude vs thickness: simulation and normal form (PNG + JSON)"),
    ("report", "figures", "the paper's Figs. 3-5 and the chart (PNG + JSON) into a folder"),
    ("replay", "recordings", "replay a recording (bag) against the twin: residuals, regime"),
    ("inspect", "recordings", "what is in a recording: topics, rates, numeric fields, a suggested selection"),
    ("bag", "recordings", "recordings: info, recovery"),
    ("fit", "fit", "calibrate the twin to recordings: fitted parameter file with intervals"),
    ("trend", "trend", "recordings over days or weeks: measured vibration, margin, forecast"),
)
_HELP = {name: text for name, _, text in COMMANDS}


class _Registry:
    """The sub-parsers action as a module's ``register(sub)`` sees it: the one-line help
    comes from :data:`COMMANDS`."""

    def __init__(self, sub) -> None:
        self._sub = sub

    def add_parser(self, name: str, **kwargs):
        if "help" in kwargs:     # it would be overridden: the one-line help lives in COMMANDS
            raise TypeError(f"sub-command {name!r}: its help belongs in nip_twin.cli.COMMANDS")
        kwargs["help"] = _HELP[name]
        return self._sub.add_parser(name, **kwargs)


def build_parser(command: str | None = None) -> ArgumentParser:
    """The argument parser. ``command=None``: every sub-command with all its flags (the
    whole tree, e.g. for tests/test_cli_arguments.py); a sub-command's name: that one (and
    the others of its module) in full, every other one by name and help only."""
    import importlib

    ap = ArgumentParser(prog="nip-twin", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    wanted = {m for n, m, _ in COMMANDS if command is None or n == command}
    done: set[str] = set()
    for name, module, _ in COMMANDS:
        if module in wanted and module not in done:
            importlib.import_module(f".{module}", __name__).register(_Registry(sub))
            done.add(module)
    for name, module, text in COMMANDS:
        if module not in wanted:
            sub.add_parser(name, help=text, add_help=False)
    # argparse lists sub-commands in the order they were added: keep the table's order
    order = {name: i for i, (name, _, _) in enumerate(COMMANDS)}
    sub._choices_actions.sort(key=lambda a: order[a.dest])
    return ap


def _command_of(argv: list[str]) -> str:
    """The sub-command named in ``argv`` ('' if none: e.g. --help alone)."""
    names = set(_HELP)
    return next((a for a in argv if a in names), "")


def _user_error_types() -> tuple[type, ...]:
    """Exceptions that are the user's input, printed in one line: the core's own kinds,
    looked up only where their module was imported (an exception of a module never
    imported cannot have been raised)."""
    kinds = [ParameterError, ValueError, OutputError]
    for module, name in (("nip_twin.bags.errors", "BagError"),
                         ("nip_twin.analysis.normal_form", "HopfPointNotFound"),
                         ("nip_twin.analysis.roots", "NotConvergedError")):
        cls = getattr(sys.modules.get(module), name, None)
        if cls is not None:
            kinds.append(cls)
    return tuple(kinds)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(_command_of(argv)).parse_args(argv)
    name = " ".join(x for x in (args.command, getattr(args, "bag_command", None)) if x)
    try:
        rc = args.func(args)
        sys.stdout.flush()           # a closed pipe shows here, not at interpreter exit
        return rc
    except BrokenPipeError:
        # the reader (e.g. `| head -1`) went away: a normal end, as for other Unix tools
        # (exit 0: `set -o pipefail` scripts go on), no traceback, and none at exit either
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:
        if not isinstance(exc, _user_error_types()):
            raise
        print(f"nip-twin {name}: error: {exc}", file=sys.stderr)
        return 2
