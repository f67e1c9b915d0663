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
allowed, and exits with status 2 before any work starts. JSON outputs are SI.
"""

from __future__ import annotations

import os
import sys

# The core's eigenproblems and fits are small: threaded OpenBLAS only adds contention
# (measured: a fit 5x slower with two threads on a loaded 2-core machine). A user's setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from ..params import ParameterError
from . import analysis, figures, fit, orbits, recordings, trend
from .args import ArgumentParser

__all__ = ["build_parser", "main"]


def build_parser() -> ArgumentParser:
    ap = ArgumentParser(prog="nip-twin", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in (analysis, orbits, figures, recordings, fit, trend):
        module.register(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    from ..analysis.normal_form import HopfPointNotFound
    from ..bags import BagError

    args = build_parser().parse_args(argv)
    name = " ".join(x for x in (args.command, getattr(args, "bag_command", None)) if x)
    try:
        rc = args.func(args)
        sys.stdout.flush()           # a closed pipe shows here, not at interpreter exit
        return rc
    except (ParameterError, ValueError, BagError, HopfPointNotFound) as exc:
        print(f"nip-twin {name}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader (e.g. `| head`) went away: no traceback, and none at exit either
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        print(f"nip-twin {name}: error: standard output was closed before all output was written",
              file=sys.stderr)
        return 2
