"""The parameters a fit can free, and the coordinates it fits them in.

Positive parameters (masses, stiffnesses, damping, contact coefficient, modulus, load) are
fitted as their logarithm, so a step is a relative change, the Jacobian columns are
sensitivities to a relative change (comparable across parameters: the "scaled Jacobian"),
and an interval exp(u ± z·se) stays positive. The relaxation fraction c_e ∈ [0, 0.999] is
fitted as logit(c_e) = ln(c_e / (1 − c_e)) (for small c_e about ln c_e, also relative).
The names are those of the parameter file (``SPECS``); all of these have SI file units. A
tied name ``"mass1_kg=mass2_kg"`` (:func:`tie`) is one fitted value for both (the
identical-rolls hypothesis, hypotheses.py).
"""

from __future__ import annotations

import math

import numpy as np

from ..params import SPECS, NipParameters
from .dataset import FitError

__all__ = ["FITTABLE", "COORDINATE", "tie", "members", "to_fit", "from_fit", "bounds", "apply", "derivative_of_value"]

#: Parameters a fit can free (parameter-file names), in the order results list them.
FITTABLE = ("mass1_kg", "mass2_kg", "stiffness1_N_per_m", "stiffness2_N_per_m", "damping1_Ns_per_m",
            "damping2_Ns_per_m", "relaxation_fraction", "contact_coefficient_N_per_m3",
            "nip_damping_Ns_per_m", "elastic_modulus_Pa", "viscoelastic_beta", "relaxation_time_s",
            "nominal_force_N")


class _Coordinates(dict):
    """name -> coordinate; a tied name "a=b" (one value for both) has a's coordinate."""

    def __missing__(self, key):
        if isinstance(key, str) and "=" in key:
            return self[key.split("=")[0]]
        raise KeyError(key)


#: Fit coordinate of each: "log" or "logit".
COORDINATE = _Coordinates({name: ("logit" if name == "relaxation_fraction" else "log") for name in FITTABLE})


def tie(*names: str) -> str:
    """The free name of one value shared by several parameters ("mass1_kg=mass2_kg")."""
    return "=".join(names)


def members(name: str) -> tuple[str, ...]:
    """The parameters a free name sets (one, or the tied ones)."""
    return tuple(name.split("="))
_SPEC = {s.name: s for s in SPECS}


def to_fit(name: str, value: float) -> float:
    """Fit coordinate of a parameter value (SI)."""
    if COORDINATE[name] == "logit":
        if not 0.0 < value < 1.0:
            raise FitError(f"cannot free '{name}' = {value!r}: the fit needs a start in (0, 0.999) "
                           "(it fits logit(c_e)); give a positive start value")
        return math.log(value / (1.0 - value))
    if not value > 0:
        raise FitError(f"cannot free '{name}' = {value!r}: the fit needs a positive start value "
                       "(it fits the logarithm)")
    return math.log(value)


def from_fit(name: str, u):
    """Parameter value (SI) of a fit coordinate (scalar or array)."""
    u = np.asarray(u, dtype=float)
    if COORDINATE[name] == "logit":
        out = 1.0 / (1.0 + np.exp(-u))
    else:
        out = np.exp(u)
    return float(out) if out.ndim == 0 else out


def derivative_of_value(name: str, u: float) -> float:
    """d value / d u at the fit coordinate u (for standard errors by the delta method)."""
    v = from_fit(name, u)
    return v * (1.0 - v) if COORDINATE[name] == "logit" else v


def bounds(name: str, start_u: float) -> tuple[float, float]:
    """Bounds of the fit coordinate: the parameter's allowed range (SPECS), and at most a
    factor e^12 from the start (a numerically safe box for an open range)."""
    spec = _SPEC[members(name)[0]]
    lo, hi = start_u - 12.0, start_u + 12.0
    if spec.high is not None:
        hi = min(hi, to_fit(name, min(spec.high, 0.999)) if COORDINATE[name] == "logit" else math.log(spec.high))
    if spec.low is not None and spec.low > 0:
        lo = max(lo, math.log(spec.low))
    return lo, hi


def apply(params: NipParameters, names, u) -> NipParameters:
    """``params`` with the named parameters set from fit coordinates ``u`` (validated)."""
    return params.replace(**{m: from_fit(name, ui) for name, ui in zip(names, u) for m in members(name)})
