"""The fitted plant's stability with uncertainty, by sampling the fit's distribution.

The fit's parameters are normal in fit coordinates (ln, logit) with the fit's covariance
(:meth:`FitResult.sample_u`). Each draw goes through the exact paths of
:mod:`nip_twin.analysis.stability`: the rightmost root (spectral), every thickness crossing
in a range and the speed crossings (D-subdivision, :func:`thickness_crossings`,
:func:`speed_crossings`), the stability of each speed interval between crossings by the exact
root count of :func:`stability_chart` (one call per draw). A draw's crossing is matched to
the nominal crossing (the fitted parameters') of the same direction nearest in value; an
interval is the central ``level`` quantile range of the matched values (with the fraction of
draws that have the crossing at all). The nearest stable speed follows the rule of
:func:`nip_twin.analysis.stability.assess` (the current speed if stable, else the nearest
point 10 % of a window's width inside a stable window).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..analysis.stability import (rightmost, speed_crossings, speed_window_mps, stability_chart,
                                  thickness_crossings, thickness_search_range_m)
from ..params import NipParameters

__all__ = ["UncertainPrediction", "predict_with_uncertainty", "unstable_probability", "unstable_fraction"]


@dataclass(frozen=True)
class UncertainPrediction:
    """Each quantity as {"value": at the fitted parameters, "low", "high": the interval}
    (SI: 1/s, Hz, m, m/s). critical_thicknesses: every crossing in the thickness range,
    with "direction" (+1: a thicker cover destabilises) and "found_fraction" (draws that
    have it); critical_thickness_m / chatter_frequency_Hz: the crossing nearest the current
    thickness; stable_speed_windows_mps: [{"low": {...}, "high": {...}}], an end at the
    search bound has value = low = high = the bound; probability_stable: fraction of draws
    stable at the operating point."""

    speed_mps: float
    thickness_m: float
    level: float
    n_samples: int
    probability_stable: float
    rightmost_root_real_per_s: dict
    rightmost_root_frequency_Hz: dict
    critical_thicknesses: list
    critical_thickness_m: dict
    chatter_frequency_Hz: dict
    stable_speed_windows_mps: list
    speed_search_range_mps: list
    thickness_search_range_m: list
    nearest_stable_speed_mps: dict

    def as_dict(self) -> dict:
        return asdict(self)


def _interval(value, draws, level):
    d = np.asarray([x for x in draws if np.isfinite(x)], dtype=float)
    if d.size == 0:
        return {"value": float(value), "low": float("nan"), "high": float("nan")}
    a = 0.5 * (1 - level)
    lo, hi = np.quantile(d, [a, 1 - a])
    return {"value": float(value), "low": float(lo), "high": float(hi)}


def _match(nominal, found):
    """For each nominal crossing, the value and frequency of the same-direction draw crossing
    nearest in value within half the gap to the nominal neighbours (else NaN)."""
    vals = [c.value for c in nominal]
    out = []
    for i, c in enumerate(nominal):
        gap = min([abs(c.value - v) for j, v in enumerate(vals) if j != i] or [math.inf])
        cands = [f for f in found if f.direction == c.direction and abs(f.value - c.value) < 0.5 * gap]
        if cands:
            f = min(cands, key=lambda f: abs(f.value - c.value))
            out.append((f.value, f.frequency_Hz))
        else:
            out.append((math.nan, math.nan))
    return out


def _windows(p: NipParameters, vlo, vhi, n_grid):
    cross = speed_crossings(p, vlo, vhi, n_grid)
    edges = [vlo] + [c.value for c in cross] + [vhi]
    mids = np.array([0.5 * (a + b) for a, b in zip(edges[:-1], edges[1:])])
    counts = stability_chart(p, mids, [p.thickness_m])[0]
    windows = []
    for (a, b), n in zip(zip(edges[:-1], edges[1:]), counts):
        if n == 0:
            if windows and windows[-1][1] == a:
                windows[-1][1] = b
            else:
                windows.append([a, b])
    return cross, windows


def _nearest_speed(v, stable, windows):
    if stable:
        return v
    if not windows:
        return math.nan
    cands = [min(max(v, a + 0.1 * (b - a)), b - 0.1 * (b - a)) for a, b in windows]
    return min(cands, key=lambda x: abs(x - v))


def _evaluate(p, s_lo, s_hi, v_lo, v_hi, n_grid):
    lam = rightmost(p, 1)[0]
    tc = thickness_crossings(p, s_lo, s_hi, n_grid)
    sc, windows = _windows(p, v_lo, v_hi, n_grid)
    stable = lam.real < 0
    return {"re": lam.real, "f": abs(lam.imag) / (2 * math.pi), "tc": tc, "sc": sc, "windows": windows,
            "stable": stable, "nearest": _nearest_speed(p.speed_mps, stable, windows)}


def predict_with_uncertainty(result, speed_range_mps=None, thickness_range_m=None, n_samples: int = 100,
                             seed: int = 0, level: float = 0.95, at: NipParameters | None = None,
                             n_grid: int = 200) -> UncertainPrediction:
    """Stability of the fitted plant at an operating point with intervals (module docstring).

    result: a :class:`FitResult`; at: the operating point (default: the fit's base, e.g. the
    plant's nominal speed and thickness), with the fitted values put in; speed_range_mps,
    thickness_range_m: search ranges (defaults of :func:`assess`: ±15 % of the speed,
    0.5–1.5 × the thickness); n_samples draws."""
    if not (isinstance(n_samples, int) and n_samples >= 2):
        raise ValueError(f"n_samples = {n_samples!r} must be an integer >= 2")
    if not 0 < level < 1:
        raise ValueError(f"level = {level!r} must be in (0, 1)")
    p = result.params if at is None else at.replace(**result.values)
    s = p.thickness_m
    s_lo, s_hi = thickness_range_m or thickness_search_range_m(s)
    v_lo, v_hi = speed_range_mps or speed_window_mps(p.speed_mps)
    nom = _evaluate(p, s_lo, s_hi, v_lo, v_hi, n_grid)
    draws = [_evaluate(q, s_lo, s_hi, v_lo, v_hi, n_grid) for q in result.sample_params(n_samples, seed, at=p)]

    t_match = [_match(nom["tc"], d["tc"]) for d in draws]
    crossings = []
    for i, c in enumerate(nom["tc"]):
        vals = [m[i][0] for m in t_match]
        freqs = [m[i][1] for m in t_match]
        iv, fv = _interval(c.value, vals, level), _interval(c.frequency_Hz, freqs, level)
        crossings.append({"value_m": iv["value"], "low_m": iv["low"], "high_m": iv["high"],
                          "frequency_Hz": fv["value"], "frequency_low_Hz": fv["low"],
                          "frequency_high_Hz": fv["high"], "direction": c.direction,
                          "found_fraction": float(np.mean(np.isfinite(vals)))})
    if nom["tc"]:
        k = min(range(len(nom["tc"])), key=lambda i: abs(nom["tc"][i].value - s))
        sc_iv = {"value": crossings[k]["value_m"], "low": crossings[k]["low_m"], "high": crossings[k]["high_m"]}
        f_iv = {"value": crossings[k]["frequency_Hz"], "low": crossings[k]["frequency_low_Hz"],
                "high": crossings[k]["frequency_high_Hz"]}
    else:
        sc_iv = f_iv = {"value": math.nan, "low": math.nan, "high": math.nan}

    s_match = [_match(nom["sc"], d["sc"]) for d in draws]
    by_value = {c.value: i for i, c in enumerate(nom["sc"])}

    def edge(v):
        if v not in by_value:
            return {"value": float(v), "low": float(v), "high": float(v)}
        i = by_value[v]
        return _interval(v, [m[i][0] for m in s_match], level)

    windows = [{"low": edge(a), "high": edge(b)} for a, b in nom["windows"]]
    return UncertainPrediction(
        speed_mps=p.speed_mps, thickness_m=s, level=level, n_samples=len(draws),
        probability_stable=float(np.mean([d["stable"] for d in draws])),
        rightmost_root_real_per_s=_interval(nom["re"], [d["re"] for d in draws], level),
        rightmost_root_frequency_Hz=_interval(nom["f"], [d["f"] for d in draws], level),
        critical_thicknesses=crossings, critical_thickness_m=sc_iv, chatter_frequency_Hz=f_iv,
        stable_speed_windows_mps=windows, speed_search_range_mps=[v_lo, v_hi],
        thickness_search_range_m=[s_lo, s_hi],
        nearest_stable_speed_mps=_interval(nom["nearest"], [d["nearest"] for d in draws], level))


def unstable_probability(result, speeds_mps, thicknesses_m, n_samples: int = 50, seed: int = 0,
                         at: NipParameters | None = None) -> np.ndarray:
    """Fraction of the fit's draws unstable on a speed × thickness grid, shape
    (len(thicknesses), len(speeds)): the uncertain stability boundary (e.g. its 0.05 and
    0.95 contours beside the fitted chart's 0/1 edge). Exact root counts of
    :func:`stability_chart` per draw."""
    p = result.params if at is None else at.replace(**result.values)
    return unstable_fraction(result.sample_params(n_samples, seed, at=p), speeds_mps, thicknesses_m)


def unstable_fraction(draws, speeds_mps, thicknesses_m) -> np.ndarray:
    """Fraction of the parameter sets ``draws`` unstable on the grid (exact root counts)."""
    total = np.zeros((len(thicknesses_m), len(speeds_mps)))
    for q in draws:
        total += np.asarray(stability_chart(q, speeds_mps, thicknesses_m)) > 0
    return total / len(draws)
