"""What ``nip-twin`` prints: JSON in SI, and the human-readable form in the user's units.

JSON (``--json``): the SI keys of the core (``speed_mps``, ``thickness_m``, ...); a number
that is not finite (no crossing found, no stable speed) is ``null``, never ``NaN`` (not JSON):
:func:`nip_twin.jsonout.dumps`, re-exported here.

Human form: one quantity per line, ``name: value unit``, 4 significant digits, in the units
of the command line and the paper: speeds in m/min, thicknesses and penetrations in mm,
vibration amplitudes in µm, forces in kN, frequencies in Hz (an angular frequency is shown
as its frequency), fractions in %. Every amplitude is the half peak-to-peak value over the
period (or over the tail of a run), as the core computes it (docs/analysis.md).
"""

from __future__ import annotations

import math

from ..jsonout import dumps

__all__ = ["AMPLITUDE", "dumps", "number", "human", "print_human"]

#: The one amplitude measure of the human output (stated where amplitudes are printed).
AMPLITUDE = "amplitudes are half peak-to-peak"


def number(x, digits: int = 4) -> str:
    """``x`` to ``digits`` significant digits; 'n/a' where it is not a finite number."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    return f"{float(x):.{digits}g}"


# (key ending, unit shown, factor from SI): the first match wins
_UNITS = (
    ("_fraction", "%", 100.0),
    ("_rad_per_s", "Hz", 1.0 / (2 * math.pi)),
    ("_per_s", "1/s", 1.0),
    ("_mps", "m/min", 60.0),
    ("_N_per_m", "N/µm", 1e-6),
    ("_N", "kN", 1e-3),
    ("_Hz", "Hz", 1.0),
    ("_s", "s", 1.0),
    ("_distance", "%", 100.0),
)


def human(key: str, value) -> tuple[str, str] | None:
    """(name, 'value unit') of an SI-keyed quantity in the user's units; None for an empty
    text. ``..._m`` is µm for an amplitude, mm otherwise (thickness, crossing, penetration)."""
    if isinstance(value, str):
        return (key.replace("_", " "), value) if value else None
    if key.endswith("_m") and not key.endswith("_per_m"):
        name = key[:-2]
        if "amplitude" in key:
            return name.replace("_", " "), f"{number(_scaled(value, 1e6))} µm"
        return name.replace("_", " "), f"{number(_scaled(value, 1e3))} mm"
    for end, unit, factor in _UNITS:
        if key.endswith(end):
            name = key[: -len(end)] if end not in ("_distance",) else key
            if end == "_rad_per_s":
                name = name.replace("angular_frequency", "frequency")
            return name.replace("_", " "), f"{number(_scaled(value, factor))} {unit}"
    return key.replace("_", " "), number(value)


def _scaled(value, factor):
    if isinstance(value, bool) or value is None:
        return value
    try:
        return float(value) * factor
    except (TypeError, ValueError):
        return value


def print_human(values: dict, indent: str = "", skip=(), labels=None) -> None:
    """One line per quantity of ``values`` (SI keys) in the user's units; ``labels``: a
    name to show instead of the key's own, by key."""
    labels = labels or {}
    rows = [(k, human(k, v)) for k, v in values.items() if k not in skip and not isinstance(v, (dict, list, tuple))]
    rows = [(labels.get(k, r[0]), r[1]) for k, r in rows if r is not None]
    width = max((len(n) for n, _ in rows), default=0)
    for name, text in rows:
        print(f"{indent}{name + ':':{width + 1}s} {text}")
