"""Argument types of the ``nip-twin`` command line: every value checked where it is parsed.

Each numeric flag carries a :class:`Number` that states its allowed range, each file flag an
:class:`InputPath` or :class:`OutputPath`. A value outside them is refused by argparse before
any work starts, in one line that names the flag, the value and what is allowed::

    nip-twin chart: error: argument --n: 0 is out of range: allowed whole numbers in [2, 2000]

The types also list the values they refuse (:meth:`Number.bad_values`), so the test of the
whole command line (tests/test_cli_arguments.py) is generated from the parser: a new flag is
covered by itself, and a numeric flag without a declared range fails that test.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from ..params import SPECS, NipParameters, ParameterError

__all__ = ["ArgumentParser", "Number", "InputPath", "OutputPath", "SetItem", "TopicName", "spec_number",
           "add_parameter_flags", "load_parameters", "require_damping", "check_range_pair", "add_range_flag", "add_json_flag"]


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser with errors in one line (no usage block) and exit status 2."""

    def error(self, message: str):  # noqa: D102 (argparse API)
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


class Number:
    """A float (or whole number) in a stated range; NaN and ±inf are never allowed.

    ``low``/``high`` are the bounds (None: unbounded), ``low_open``/``high_open`` whether the
    bound itself is excluded. ``unit`` is only for the message.
    """

    def __init__(self, low: float | None = None, high: float | None = None, *, low_open: bool = False,
                 high_open: bool = False, integer: bool = False, unit: str = "") -> None:
        self.low, self.high = low, high
        self.low_open, self.high_open = low_open, high_open
        self.integer = integer
        self.unit = unit
        self.__name__ = "whole number" if integer else "number"   # argparse names the type by this

    def range_text(self) -> str:
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        br = ("(" if self.low_open or self.low is None else "[") + f"{lo}, {hi}" + \
             (")" if self.high_open or self.high is None else "]")
        kind = "whole numbers" if self.integer else "numbers"
        return f"{kind} in {br}" + (f" {self.unit}" if self.unit else "")

    def __call__(self, text: str):
        try:
            value = int(text, 10) if self.integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not a {self.__name__}: allowed {self.range_text()}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text} is not allowed: allowed {self.range_text()}")
        below = self.low is not None and (value <= self.low if self.low_open else value < self.low)
        above = self.high is not None and (value >= self.high if self.high_open else value > self.high)
        if below or above:
            raise argparse.ArgumentTypeError(f"{text} is out of range: allowed {self.range_text()}")
        return value

    def bad_values(self) -> list[str]:
        """Texts this type must refuse: non-numbers, NaN, ±inf, each side of each bound."""
        out = ["abc", "", "nan", "inf", "-inf"]
        if self.integer:
            out.append("1.5")
        step = 1 if self.integer else None
        if self.low is not None:
            out.append(_fmt(self.low) if self.low_open else _fmt(_below(self.low, step)))
        else:
            out.append("-1e308")
        if self.high is not None:
            out.append(_fmt(self.high) if self.high_open else _fmt(_above(self.high, step)))
        else:
            out.append("1e308")
        return out

    def good_values(self) -> list[str]:
        """Texts just inside each bound (the bound itself where it is allowed): this type
        must accept them (tests/test_cli_arguments.py, beside :meth:`bad_values`)."""
        step = 1 if self.integer else None
        out = []
        if self.low is not None:
            out.append(_fmt(_above(self.low, step)) if self.low_open else _fmt(self.low))
        if self.high is not None:
            out.append(_fmt(_below(self.high, step)) if self.high_open else _fmt(self.high))
        return out or ["0"]


def _below(x: float, step):
    return x - step if step else (x - max(abs(x) * 1e-6, 1e-12))


def _above(x: float, step):
    return x + step if step else (x + max(abs(x) * 1e-6, 1e-12))


def _fmt(x) -> str:
    return str(x) if isinstance(x, int) else repr(float(x))


class InputPath:
    """An existing, readable file (``kind='file'``), folder (``'dir'``) or either (``'any'``)."""

    def __init__(self, kind: str = "file") -> None:
        self.kind = kind
        self.__name__ = "input path"

    def __call__(self, text: str) -> Path:
        p = Path(text)
        if not p.exists():
            raise argparse.ArgumentTypeError(f"{text!r} does not exist")
        if self.kind == "file" and not p.is_file():
            raise argparse.ArgumentTypeError(f"{text!r} is not a file")
        if self.kind == "dir" and not p.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is not a folder")
        if not os.access(p, os.R_OK):
            raise argparse.ArgumentTypeError(f"{text!r} is not readable")
        return p

    def bad_values(self, tmp: Path) -> list[str]:
        return [str(tmp / "does-not-exist"), str(tmp / "no-dir" / "x")]


class OutputPath:
    """A file (or, ``folder=True``, a folder) that can be written: its parent folder exists
    and is writable, and (for files) its name ends in one of ``suffixes``. Checked before any
    work, so a long run never ends in 'cannot write'."""

    def __init__(self, suffixes: tuple[str, ...] = (), folder: bool = False) -> None:
        self.suffixes = tuple(suffixes)
        self.folder = folder
        self.__name__ = "output path"

    def __call__(self, text: str) -> Path:
        p = Path(text)
        if self.suffixes and p.suffix.lower() not in self.suffixes:
            raise argparse.ArgumentTypeError(
                f"{text!r}: the file name must end in {' or '.join(self.suffixes)}")
        if self.folder and p.exists() and not p.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
        if not self.folder and p.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
        parent = p.parent if not (self.folder and p.is_dir()) else p
        while not parent.exists() and self.folder and parent != parent.parent:
            parent = parent.parent   # a new folder may be several levels deep
        if not parent.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r}: folder {str(parent)!r} does not exist")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"{text!r}: folder {str(parent)!r} is not writable")
        return p

    def bad_values(self, tmp: Path) -> list[str]:
        name = "x" + (self.suffixes[0] if self.suffixes else "")
        out = [str(tmp / "no-such-dir" / name) if not self.folder else str(tmp / "a-file" / "sub")]
        if self.suffixes:
            out.append(str(tmp / "x.unknown-suffix"))
        return out


_BY_NAME = {s.name: s for s in SPECS}


class TopicName:
    """A ROS topic name (absolute or relative; letters, digits, '_' and '/')."""

    __name__ = "topic name"

    def __call__(self, text: str) -> str:
        import re

        if not re.fullmatch(r"~?/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*", text):
            raise argparse.ArgumentTypeError(
                f"{text!r} is not a ROS topic name (e.g. /plant/nip/force: letters, digits, '_', '/')")
        return text

    def bad_values(self) -> list[str]:
        return ["", "/plant//force", "/9lives", "a b"]


def spec_number(name: str) -> Number:
    """The :class:`Number` of a parameter of :data:`nip_twin.params.SPECS` (its file units)."""
    spec = _BY_NAME[name]
    return Number(spec.low, spec.high, low_open=spec.low_open and spec.low is not None, unit=spec.unit)


class SetItem:
    """``NAME=VALUE`` for any parameter of the parameter file, checked against its range;
    an unknown name gets a "did you mean"."""

    __name__ = "NAME=VALUE"

    def __call__(self, text: str):
        import difflib

        name, sep, raw = text.partition("=")
        if not sep or not name:
            raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=VALUE, e.g. speed_mpm=480")
        if name not in _BY_NAME:
            close = difflib.get_close_matches(name, list(_BY_NAME), n=1)
            hint = f"did you mean '{close[0]}'?" if close else f"known: {', '.join(s.name for s in SPECS)}"
            raise argparse.ArgumentTypeError(f"unknown parameter {name!r}: {hint}")
        spec = _BY_NAME[name]
        value = raw
        if not spec.choices:
            try:
                value = float(raw)
            except ValueError:
                raise argparse.ArgumentTypeError(
                    f"parameter '{name}' = {raw!r} is not a number: allowed {spec.range_text()}") from None
        try:
            spec.validate(value)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return name, value

    def bad_values(self) -> list[str]:
        return ["speed_mpm", "=1", "sped_mpm=480", "speed_mpm=abc", "speed_mpm=nan", "speed_mpm=-5",
                "hold=sideways"]


_OPERATING_POINT = ("speed_mpm", "thickness_mm", "hold")


def add_parameter_flags(sp: argparse.ArgumentParser, flags: tuple[str, ...] = _OPERATING_POINT,
                        ignores: tuple[str, ...] = ()) -> None:
    """--config, --set and the operating-point ``flags`` (of --speed-mpm, --thickness-mm, --hold).

    ``ignores``: parameters this sub-command sets itself (e.g. the chart's speed axis): giving
    one with --set is refused rather than silently overridden; they get no flag."""
    sp.add_argument("--config", type=InputPath("file"),
                    help="ROS 2 parameter file (default: the packaged config/nip.yaml)")
    if "speed_mpm" in flags:
        sp.add_argument("--speed-mpm", dest="speed_mpm", type=spec_number("speed_mpm"),
                        help="surface speed [m/min]")
    if "thickness_mm" in flags:
        sp.add_argument("--thickness-mm", dest="thickness_mm", type=spec_number("thickness_mm"),
                        help="cover thickness [mm]")
    if "hold" in flags:
        sp.add_argument("--hold", choices=_BY_NAME["hold"].choices, help="what a thickness change holds")
    sp.add_argument("--set", action="append", type=SetItem(), metavar="NAME=VALUE",
                    help="override any parameter by its file name (repeatable)")
    sp.set_defaults(ignored_parameters=tuple(ignores))


def add_range_flag(sp: argparse.ArgumentParser, flag: str, number: "Number", help: str, default=None) -> None:
    """A two-value ``flag LOW HIGH`` of ``number``s (LOW < HIGH is checked by the command:
    :func:`check_range_pair`)."""
    sp.add_argument(flag, dest=flag.lstrip("-").replace("-", "_"), type=number, nargs=2,
                    metavar=("LOW", "HIGH"), default=default, help=help)


def add_json_flag(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("--json", action="store_true", help="JSON output (SI)")


def load_parameters(args) -> NipParameters:
    """The parameters a sub-command runs with: --config (or the defaults), then --set, then
    the operating-point flags; a --set of a parameter the sub-command ignores is refused."""
    p = NipParameters.from_yaml(args.config) if getattr(args, "config", None) else NipParameters.default()
    if getattr(args, "config", None):
        for name in whole_number_values(args.config):
            print(f"nip-twin: warning: {args.config}: {name} is written as a whole number; read here as "
                  f"that number, but the nodes (rclpy) refuse an integer for a double parameter: "
                  f"write it with a decimal point (e.g. 480.0)", file=sys.stderr)
    changes = dict(getattr(args, "set", None) or [])
    ignored = sorted(set(changes) & set(getattr(args, "ignored_parameters", ())))
    if ignored:
        raise ParameterError(f"--set {', '.join(ignored)}: this sub-command does not use "
                             f"{'it' if len(ignored) == 1 else 'them'} (it sets "
                             f"{', '.join(args.ignored_parameters)} itself)")
    for name in _OPERATING_POINT:
        value = getattr(args, name, None)
        if value is not None:
            if name in changes:
                flag = "--" + name.replace("_", "-")
                raise ParameterError(f"--set {name}={changes[name]} and {flag} {value}: give one of them")
            changes[name] = value
    return p.with_values(**changes) if changes else p


_DAMPINGS = ("damping1_Ns_per_m", "damping2_Ns_per_m", "nip_damping_Ns_per_m")


def require_damping(p: NipParameters) -> NipParameters:
    """The linear analysis (the lobes' D-subdivision, nip_twin/analysis/lobes.py) needs a
    damped nip mode: each damping may be 0, not all three."""
    if all(getattr(p, n) == 0 for n in _DAMPINGS):
        raise ParameterError(f"{', '.join(n + ' = 0' for n in _DAMPINGS)}: with no damping at all the nip mode is "
                             "undamped and the stability analysis (lobes) is not defined; give at least one "
                             "of them > 0 (simulate runs without)")
    return p


def whole_number_values(path) -> list[str]:
    """Numeric parameters a ROS 2 parameter file writes as integers (``speed_mpm: 480``):
    the same value to nip-twin, refused by rclpy for a double parameter."""
    import yaml

    from ..params import ros_parameters_from_document

    try:
        values = ros_parameters_from_document(yaml.safe_load(Path(path).read_text()), None, source=str(path))
    except (OSError, yaml.YAMLError, ParameterError):   # from_yaml read it first and raised these
        return []
    return sorted(n for n, v in values.items() if n in _BY_NAME and not _BY_NAME[n].choices
                  and isinstance(v, int) and not isinstance(v, bool))


def check_range_pair(flag: str, pair) -> tuple[float, float]:
    """LOW HIGH of a two-value range flag: LOW < HIGH."""
    lo, hi = pair
    if not lo < hi:
        raise ParameterError(f"{flag} {lo:g} {hi:g}: need LOW < HIGH")
    return lo, hi
