"""Stability of the nip's operating point: rightmost roots, critical thicknesses, stable speeds.

For identical rolls the antisymmetric coordinate y = x1 − x2 decouples (docs/model.md
eq. (21))::

    m y'' + (c + 2 L h c_nip) y' + (k + 2 k_c) y − 2 c_e k_c y(t − τ) = 0

and the boundary crossings in thickness or speed follow exactly from D-subdivision
(:mod:`.lobes`). For any rolls the two-roll equation is subdivided exactly in the same way
(:mod:`.lobes_general`: at λ = iω the nip terms enter linearly, so the boundary is explicit
per thickness). The reference method (``method="spectral"``) scans the 4-dimensional system
with the spectral rightmost roots (:mod:`.roots`) and polishes every sign change of the
spectral abscissa on det Δ(iω; h) = 0 (:func:`.normal_form.hopf_point`). All report every
crossing (the unstable set is a family of thin slanted stripes: several crossings per speed).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..model import first_order_system
from ..params import SPECS, NipParameters
from . import lobes, lobes_general
from .roots import rightmost_roots

SPEC_BY_NAME = {spec.name: spec for spec in SPECS}

__all__ = ["antisymmetric_coefficients", "two_roll_coefficients", "Crossing", "thickness_crossings",
           "speed_crossings", "stable_intervals", "rightmost", "OperatingPointStability", "assess",
           "stability_chart"]


def antisymmetric_coefficients(params: NipParameters) -> tuple[float, float, float, float, float]:
    """(m, c', k', K, τ) of the decoupled y-equation (identical rolls only) [SI]."""
    if not params.identical_rolls:
        raise ValueError("the antisymmetric equation decouples only for identical rolls")
    kc = params.nip_stiffness_N_per_m
    return (params.mass1_kg, params.damping1_Ns_per_m + 2 * params.nip_damping_total_Ns_per_m,
            params.stiffness1_N_per_m + 2 * kc, 2 * params.relaxation_fraction * kc, params.delay_s)


def two_roll_coefficients(params: NipParameters) -> tuple[float, ...]:
    """(m1, c1, k1, m2, c2, k2, k_c, L h c_nip, c_e k_c, τ) of :mod:`.lobes_general` [SI]."""
    p = params
    kc = p.nip_stiffness_N_per_m
    return (p.mass1_kg, p.damping1_Ns_per_m, p.stiffness1_N_per_m, p.mass2_kg,
            p.damping2_Ns_per_m, p.stiffness2_N_per_m, kc, p.nip_damping_total_Ns_per_m,
            p.relaxation_fraction * kc, p.delay_s)


@dataclass(frozen=True)
class Crossing:
    """A stability-boundary crossing as a parameter (thickness or speed) increases.

    value: parameter at the crossing (thickness [m] or speed [m/s]); frequency_Hz: chatter
    frequency; direction: +1 if increasing the parameter destabilises (roots enter Re > 0),
    −1 if it stabilises; unstable_after: roots in Re > 0 just above the crossing."""

    parameter: str
    value: float
    frequency_Hz: float
    direction: int
    unstable_after: int

    def as_dict(self) -> dict:
        return asdict(self)


def _coeff_fn(params: NipParameters, attr: str, of=antisymmetric_coefficients):
    def coeffs(p):
        rows = np.array([of(params.replace(**{attr: float(v)})) for v in np.atleast_1d(p)])
        return tuple(rows[:, i].reshape(np.shape(p)) for i in range(rows.shape[1]))
    return coeffs


def _crossings(params: NipParameters, attr: str, lo: float, hi: float, n_grid: int,
               method: str = "auto") -> list[Crossing]:
    if method not in ("auto", "lobes", "general", "spectral"):
        raise ValueError(f"method = {method!r} must be 'auto', 'lobes', 'general' or 'spectral'")
    if method == "lobes" or (method == "auto" and params.identical_rolls):
        found, _ = lobes.crossings(_coeff_fn(params, attr), lo, hi, n_grid=n_grid)
        return [Crossing(attr, c.p, c.omega / (2 * math.pi), c.direction, c.count_after)
                for c in found if c.lobe > 0 or c.omega > 0]
    if method in ("auto", "general"):
        found, _ = lobes_general.crossings(_coeff_fn(params, attr, two_roll_coefficients), lo, hi,
                                           n_grid=n_grid)
        return [Crossing(attr, c.p, c.omega / (2 * math.pi), c.direction, c.count_after)
                for c in found]
    # General case: scan the spectral abscissa and polish each sign change.
    from .normal_form import hopf_point

    grid = np.linspace(lo, hi, n_grid)
    re = np.array([rightmost(params.replace(**{attr: float(v)}), 1)[0].real for v in grid])
    out = []
    for i in np.flatnonzero(np.sign(re[:-1]) * np.sign(re[1:]) < 0):
        mid = 0.5 * (grid[i] + grid[i + 1])
        q = params.replace(**{attr: float(mid)})
        if attr == "thickness_m":
            h, omega, _ = hopf_point(q, mid)
            value = 1.0 / h
        else:
            from scipy.optimize import brentq

            value = brentq(lambda v: rightmost(params.replace(**{attr: v}), 1)[0].real,
                           grid[i], grid[i + 1], xtol=1e-13 * hi)
            omega = abs(rightmost(params.replace(**{attr: value}), 1)[0].imag)
        direction = 1 if re[i + 1] > re[i] else -1
        out.append(Crossing(attr, float(value), omega / (2 * math.pi), direction, -1))
    return out


def thickness_crossings(params: NipParameters, s_lo_m: float, s_hi_m: float, n_grid: int = 400,
                        method: str = "auto"):
    """Every crossing for thickness in [s_lo, s_hi] [m] at the current speed (``hold`` as set).

    method: "lobes" (exact D-subdivision, identical rolls), "general" (exact D-subdivision,
    any rolls), "spectral" (scan of the spectral abscissa, any rolls; the reference), or
    "auto" (lobes when the rolls are identical, else general)."""
    return _crossings(params, "thickness_m", s_lo_m, s_hi_m, n_grid, method)


def speed_crossings(params: NipParameters, v_lo_mps: float, v_hi_mps: float, n_grid: int = 400,
                    method: str = "auto"):
    """Every crossing for speed in [v_lo, v_hi] [m/s] at the current thickness."""
    return _crossings(params, "speed_mps", v_lo_mps, v_hi_mps, n_grid, method)


def stable_intervals(params: NipParameters, attr: str, lo: float, hi: float, n_grid: int = 400):
    """Stable sub-intervals of [lo, hi] for ``attr`` in ("thickness_m", "speed_mps")."""
    cross = _crossings(params, attr, lo, hi, n_grid)
    edges = [lo] + [c.value for c in cross] + [hi]
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        mid = 0.5 * (a + b)
        if rightmost(params.replace(**{attr: mid}), 1)[0].real < 0:
            out.append((a, b))
    merged: list[list[float]] = []
    for a, b in out:
        if merged and abs(merged[-1][1] - a) <= 1e-15 * max(1.0, abs(a)):
            merged[-1][1] = b
        else:
            merged.append([a, b])
    return [tuple(m) for m in merged]


def rightmost(params: NipParameters, count: int = 4):
    """Rightmost characteristic roots of the linearised 4-dimensional model (Im ≥ 0)."""
    a0, a1 = first_order_system(params)
    return rightmost_roots(a0, a1, params.delay_s, count=count)


@dataclass(frozen=True)
class OperatingPointStability:
    """What the twin predicts for one operating point (SI)."""

    speed_mps: float
    thickness_m: float
    hold: str
    stable: bool
    rightmost_root_real_per_s: float
    rightmost_root_imag_rad_per_s: float
    rightmost_residual: float
    roots: list                    # [(re, im)] of the rightmost few
    rightmost_root_frequency_Hz: float  # Im of the rightmost root / 2π (the vibration now)
    critical_thickness_m: float    # nearest crossing in thickness (NaN if none in range)
    chatter_frequency_Hz: float    # at that crossing (the vibration where it sets in), not the rightmost root's
    thickness_crossings: list      # all crossings in the searched range
    thickness_search_range_m: list  # [low, high] searched for crossings
    stable_speed_windows_mps: list  # [[a, b]]: an end equal to the search range's is the search bound, not a boundary
    speed_search_range_mps: list    # [low, high] searched for stable windows
    nearest_stable_speed_mps: float

    def as_dict(self) -> dict:
        return asdict(self)


#: The stable-speed search window of :func:`assess`: the speed ± this fraction (docs/analysis.md).
SPEED_WINDOW_FRACTION = 0.15
#: The thickness search range of :func:`assess`: these multiples of the thickness.
THICKNESS_RANGE_FACTORS = (0.5, 1.5)


def speed_window_mps(speed_mps: float) -> tuple[float, float]:
    """The stable-speed search window around ``speed_mps`` [m/s]: ± SPEED_WINDOW_FRACTION,
    cut at the allowed speeds (``speed_mpm`` of nip_twin/params.py SPECS). The one home of
    the window (assess, the fitted twin's predictions, ``nip-twin stability/predict/orbits``)."""
    spec = SPEC_BY_NAME["speed_mpm"]
    return (max((1.0 - SPEED_WINDOW_FRACTION) * speed_mps, spec.low / 60.0),
            min((1.0 + SPEED_WINDOW_FRACTION) * speed_mps, spec.high / 60.0))


def thickness_search_range_m(thickness_m: float) -> tuple[float, float]:
    """The thickness search range around ``thickness_m`` [m]: THICKNESS_RANGE_FACTORS times it."""
    return THICKNESS_RANGE_FACTORS[0] * thickness_m, THICKNESS_RANGE_FACTORS[1] * thickness_m


def assess(params: NipParameters, thickness_range_m: tuple[float, float] | None = None,
           speed_range_mps: tuple[float, float] | None = None, n_grid: int = 400) -> OperatingPointStability:
    """Stability, all thickness crossings (default range 0.5 s … 1.5 s) and the stable speed
    windows (default ±15 % of the current speed) with the nearest stable speed (the current
    speed if stable, else the nearest point at least 10 % of a window's width inside it)."""
    roots = rightmost(params, 4)
    lam = roots[0]
    s = params.thickness_m
    lo, hi = thickness_range_m or thickness_search_range_m(s)
    cross = thickness_crossings(params, lo, hi, n_grid)
    if cross:
        nearest = min(cross, key=lambda c: abs(c.value - s))
        s_c, f_c = nearest.value, nearest.frequency_Hz
    else:
        s_c, f_c = float("nan"), float("nan")
    v = params.speed_mps
    vlo, vhi = speed_range_mps or speed_window_mps(params.speed_mps)
    windows = stable_intervals(params, "speed_mps", vlo, vhi, n_grid)
    if lam.real < 0:
        nearest_v = v
    elif windows:
        # Recommend a speed with margin: the nearest point of a stable window that is at
        # least 10 % of the window's width inside it (an edge itself is marginal).
        cands = [min(max(v, a + 0.1 * (b - a)), b - 0.1 * (b - a)) for a, b in windows]
        nearest_v = min(cands, key=lambda x: abs(x - v))
    else:
        nearest_v = float("nan")
    return OperatingPointStability(
        speed_mps=v, thickness_m=s, hold=params.hold, stable=bool(lam.real < 0),
        rightmost_root_real_per_s=lam.real, rightmost_root_imag_rad_per_s=abs(lam.imag),
        rightmost_residual=lam.residual, roots=[(r.real, r.imag) for r in roots],
        rightmost_root_frequency_Hz=abs(lam.imag) / (2 * math.pi),
        critical_thickness_m=s_c, chatter_frequency_Hz=f_c,
        thickness_crossings=[c.as_dict() for c in cross], thickness_search_range_m=[lo, hi],
        stable_speed_windows_mps=[list(w) for w in windows], speed_search_range_mps=[vlo, vhi],
        nearest_stable_speed_mps=nearest_v)


def stability_chart(params: NipParameters, speeds_mps, thicknesses_m, progress=None,
                    method: str = "auto"):
    """Number of unstable roots on a speed × thickness grid: array (len(thicknesses), len(speeds)).

    Identical rolls: exact closed-form counting of :func:`.lobes.unstable_root_count`
    (vectorised; the coefficients depend on the thickness, the delay on the speed).
    Otherwise the exact two-roll count of :func:`.lobes_general.unstable_root_count` (one
    endpoint solve per thickness, vectorised). ``method``: "auto" (the above), "general"
    (the two-roll count for any rolls) or "spectral" (the spectral rightmost roots per point,
    the reference: slow, ``progress`` is advanced per row).
    """
    if method not in ("auto", "general", "spectral"):
        raise ValueError(f"method = {method!r} must be 'auto', 'general' or 'spectral'")
    v = np.asarray(speeds_mps, dtype=float)
    s = np.asarray(thicknesses_m, dtype=float)
    if method == "auto" and params.identical_rolls:
        rows = np.array([antisymmetric_coefficients(params.replace(thickness_m=float(x)))[:4] for x in s])
        m, c, k, K = (rows[:, i][:, None] for i in range(4))
        tau = params.cover_circumference_m / v[None, :]
        counts = lobes.unstable_root_count(m, c, k, K, tau)
        if progress:
            progress(len(s))
        return np.asarray(counts)
    if method != "spectral":
        rows = np.array([two_roll_coefficients(params.replace(thickness_m=float(x)))[:9] for x in s])
        counts = lobes_general.unstable_root_count(*(rows[:, i][:, None] for i in range(9)),
                                                   params.cover_circumference_m / v[None, :])
        if progress:
            progress(len(s))
        return counts
    counts = np.zeros((len(s), len(v)), dtype=int)
    for i, x in enumerate(s):
        for j, vv in enumerate(v):
            r = rightmost(params.replace(thickness_m=float(x), speed_mps=float(vv)), 2)
            counts[i, j] = sum(2 if abs(q.imag) > 0 else 1 for q in r if q.real > 0)
        if progress:
            progress(1)
    return counts
