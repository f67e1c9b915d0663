"""Cheap start values of a fit: the measured modes matched to the twin's roots.

**Modes.** The first ``window_s`` of each record (where a growing record is still small,
a decaying one still above the noise) gives its damped modes by the matrix pencil of the
batch estimator (:func:`measured_modes`).
Each measured mode λ_m = σ_m + iω_m should be a characteristic root of the twin at the
record's operating point (docs/model.md eq. (20)); the distance to the nearest root is the
Newton step δ(λ_m; u) = 1 / tr(D⁻¹D') (:func:`root_distance`). The free parameters u (fit
coordinates) then minimise, by ``scipy.optimize.least_squares`` (Cauchy loss),

    Σ_modes [ρ(|Re δ / w_σ|²) + ρ(|Im δ / w_ω|²)]  +  Σ_i ρ(|(u_i − u_0,i) / w_u|²)

(ρ the Cauchy loss at scale 3, applied to every residual, the prior's included; w_σ, w_ω
weights of 0.05 1/s and 2π·0.01 rad/s for the strongest mode, w_u = ``prior_width`` in fit
coordinates): a few 2×2 solves per mode, no simulation, no root
tracking or matching. The prior keeps
the combinations the modes do not fix at their start values. This moves the modes to the
measured ones, so the output-error fit starts with the phases right over its first horizon.
(The equation-error start, equation_error.py, comes first where both displacements are
measured; the runs' states are solved inside the fit, solver.py.)
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg, optimize
from scipy import signal as sps

from ..estimators.batch import matrix_pencil
from ..model import linear_system
from . import coordinates

__all__ = ["MODE_SIGNAL_ORDER", "measured_modes", "root_distance", "modal_start"]

#: Signal a record's modes are measured in, first present wins (y carries the nip mode
#: undiluted; x1 both modes).
MODE_SIGNAL_ORDER = ("y", "x1", "x2", "force", "a1", "a2", "v1", "v2")
_SE_FLOOR_RE = 0.05            # 1/s
_SE_FLOOR_IM = 2 * math.pi * 0.01   # rad/s


def measured_modes(ds, window_s: float = 1.0, freq_min_Hz: float = 20.0, freq_max_Hz: float = 200.0,
                   rank: int = 8):
    """Modes of a record's first ``window_s``: list of (λ [1/s], w_re, w_im, signal), at most 4.

    The window is low-passed and decimated to about 5 freq_max (``scipy.signal.decimate``,
    zero-phase FIR), the matrix pencil of :mod:`nip_twin.estimators.batch` proposes ``rank``
    poles, linear least squares gives each in-band pole's amplitude, and a pole is kept if
    that amplitude stands 5σ above the noise. The weights w are 0.05 1/s and 2π·0.01 rad/s
    times √(A_max/A) (a weaker mode counts less). (The full batch estimator, with its
    detection test and standard errors, costs about a second per record here; the start
    does not need its precision.)"""
    q = next(q for q in MODE_SIGNAL_ORDER if q in ds.signals)
    ts = ds.sample_period_s
    n = min(ds.t_s.size, max(64, int(round(window_s / ts)) + 1))
    x = ds.signals[q][:n] - np.mean(ds.signals[q][:n])
    dec = max(1, int((1.0 / ts) // (5 * freq_max_Hz)))
    if dec > 1:
        x = sps.decimate(x, dec, ftype="fir", zero_phase=True)
    fs = 1.0 / (ts * dec)
    if x.size < 48:
        return []
    z = matrix_pencil(x, rank=rank, lags=x.size // 3).astype(complex)
    lam = np.log(z[np.abs(z) > 0]) * fs
    lam = lam[(lam.imag >= 2 * math.pi * freq_min_Hz) & (lam.imag <= 2 * math.pi * freq_max_Hz)
              & (np.abs(lam.real) < 100.0)]
    if lam.size == 0:
        return []
    u = np.arange(x.size) / fs
    basis = np.exp(np.outer(u, lam))
    a = np.hstack([basis.real, basis.imag, np.ones((x.size, 1))])
    coef, *_ = linalg.lstsq(a, x)
    amp = np.hypot(coef[:lam.size], coef[lam.size:2 * lam.size])
    sigma = ds.noise_estimate(q) * math.sqrt(dec)      # the decimated noise is no larger per sample
    keep = [i for i in np.argsort(-amp) if amp[i] * math.sqrt(x.size / 2) > 5 * sigma][:4]
    if not keep:
        return []
    amax = amp[keep[0]]
    return [(complex(lam[i]), _SE_FLOOR_RE * math.sqrt(amax / amp[i]), _SE_FLOOR_IM * math.sqrt(amax / amp[i]), q)
            for i in keep]


def root_distance(lam: complex, params) -> complex:
    """The Newton step from λ to the nearest characteristic root of the twin at ``params``:
    1 / tr(D(λ)⁻¹ D'(λ)) with D(λ) = λ²M + λC + K − K_τ e^{−λτ} (docs/model.md eq. (20)),
    D' = 2λM + C + τ K_τ e^{−λτ} [1/s]. Zero when λ is a root; near one, λ − root."""
    m, c, k, kt = linear_system(params)
    tau = params.delay_s
    e = np.exp(-lam * tau)
    d = lam * lam * m + lam * c + k - kt * e
    dp = 2 * lam * m + c + tau * kt * e
    return complex(1.0 / np.trace(np.linalg.solve(d, dp)))


def modal_start(datasets, base, free, prior_width: float = 0.5, window_s: float = 1.0):
    """Start values of the free parameters (fit coordinates) from the measured modes.

    Each measured mode λ_m should be a characteristic root of the twin: the residual is the
    Newton step from λ_m to the twin's nearest root (:func:`root_distance`), in units of the
    mode's weights, under a Cauchy loss (a spurious or poorly fitted mode cannot pull the
    start far), plus the prior (u − u_0)/``prior_width``. No root is tracked or matched.
    Returns (u, info) with info = {"modes": [(record, λ_m, distance at the start, distance
    after)], "cost"}. Without modes in any record u is the base."""
    free = tuple(free)
    u0 = np.array([coordinates.to_fit(n, getattr(base, n)) for n in free])
    ops = [ds.operating_point(base) for ds in datasets]
    modes = [(r, mode) for r, ds in enumerate(datasets) for mode in measured_modes(ds, window_s)]
    info = {"modes": [], "cost": float("nan")}
    if not modes or not free:
        return u0, info

    def distances(u):
        ps = [coordinates.apply(p, free, u) for p in ops]
        return [root_distance(lam, ps[r]) for r, (lam, *_ ) in modes]

    def res(u):
        try:
            dist = distances(u)
        except (ValueError, np.linalg.LinAlgError):
            return np.full(2 * len(modes) + len(free), 1e3)
        out = []
        for dd, (_, (_, w_re, w_im, _)) in zip(dist, modes):
            out += [dd.real / w_re, dd.imag / w_im]
        return np.concatenate([out, (u - u0) / prior_width])

    lo, hi = zip(*(coordinates.bounds(n, u) for n, u in zip(free, u0)))
    sol = optimize.least_squares(res, u0, bounds=(lo, hi), method="trf", loss="cauchy", f_scale=3.0,
                                 max_nfev=100)
    d0, d1 = distances(u0), distances(sol.x)
    info = {"modes": [(r, mode[0], a, b) for (r, mode), a, b in zip(modes, d0, d1)], "cost": float(sol.cost)}
    return sol.x, info
