"""Cramér–Rao bound of damped sinusoids in white Gaussian noise (docs/monitor.md, "Estimation at
the noise limit").

Model, at sample times t_n [s] with u_n = t_n − t_ref::

    x_n = c + Σ_k A_k e^{σ_k u_n} cos(2π f_k u_n + φ_k) + w_n,     w_n ~ N(0, s²) i.i.d.

Parameters per mode (in this order): amplitude A [signal units] at the reference time, growth
rate σ [1/s], frequency f [Hz], phase φ [rad] at the reference time; then the offset c (if
``dc``). The Fisher information is exact for this model: F = JᵀJ / s², J the analytic Jacobian
(∂x_n/∂θ) — no large-N approximation — and the bound is diag(F⁻¹). The same Jacobian gives the
batch estimator's Gauss–Newton covariance (:mod:`nip_twin.estimators.batch`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["MODE_PARAMETERS", "ModeBound", "model", "jacobian", "fisher_information", "covariance",
           "crb", "undamped_crb", "synthetic_record", "rms_over_crb"]

#: Order of a mode's parameters in the Jacobian columns.
MODE_PARAMETERS = ("amplitude", "growth_rate_per_s", "frequency_Hz", "phase_rad")


@dataclass(frozen=True)
class ModeBound:
    """Standard deviations (square roots of the bound) for one mode: amplitude [signal units],
    growth rate [1/s], frequency [Hz], phase [rad]."""

    amplitude: float
    growth_rate_per_s: float
    frequency_Hz: float
    phase_rad: float


def _modes_array(modes) -> np.ndarray:
    m = np.asarray(modes, dtype=float)
    if m.ndim == 1:
        m = m[None, :]
    if m.ndim != 2 or m.shape[1] != 4:
        raise ValueError(f"modes must be rows (amplitude, growth_rate_per_s, frequency_Hz, phase_rad); "
                         f"got shape {np.shape(modes)}")
    return m


def model(u_s, modes, dc: float = 0.0) -> np.ndarray:
    """c + Σ A e^{σu} cos(2πfu + φ) at u_s = t − t_ref [s]; modes: rows (A, σ, f, φ)."""
    u = np.asarray(u_s, dtype=float)
    x = np.full_like(u, float(dc))
    for a, sig, f, ph in _modes_array(modes):
        x += a * np.exp(sig * u) * np.cos(2.0 * np.pi * f * u + ph)
    return x


def jacobian(u_s, modes, dc: bool = True, growth: bool = True) -> np.ndarray:
    """∂x/∂θ at times u_s = t − t_ref [s], shape (N, 4K + dc) (3K + dc without ``growth``).

    modes: rows (A, σ [1/s], f [Hz], φ [rad]). Columns per mode: ∂/∂A = e^{σu} cos ψ,
    ∂/∂σ = u A e^{σu} cos ψ, ∂/∂f = −2π u A e^{σu} sin ψ, ∂/∂φ = −A e^{σu} sin ψ with
    ψ = 2πfu + φ; last column ∂/∂c = 1."""
    u = np.asarray(u_s, dtype=float)
    cols = []
    for a, sig, f, ph in _modes_array(modes):
        e = np.exp(sig * u)
        psi = 2.0 * np.pi * f * u + ph
        ec, es = e * np.cos(psi), e * np.sin(psi)
        cols.append(ec)
        if growth:
            cols.append(u * a * ec)
        cols += [-2.0 * np.pi * u * a * es, -a * es]
    if dc:
        cols.append(np.ones_like(u))
    return np.column_stack(cols)


def _inverse_normal(j: np.ndarray) -> np.ndarray:
    """(JᵀJ)⁻¹ with column equilibration (the columns differ by many orders of magnitude)."""
    scale = np.linalg.norm(j, axis=0)
    if np.any(scale == 0) or not np.all(np.isfinite(scale)):
        raise ValueError("the Fisher information is singular (a parameter does not affect the samples)")
    js = j / scale
    # Through the SVD: inv(JᵀJ) = V S⁻² Vᵀ, accurate where forming JᵀJ would square the condition.
    _, sv, vt = np.linalg.svd(js, full_matrices=False)
    if sv[-1] <= sv[0] * 1e-13:
        raise ValueError("the Fisher information is singular (modes not separable on these samples)")
    inv = (vt.T / sv**2) @ vt
    return inv / np.outer(scale, scale)


def fisher_information(u_s, modes, noise_std: float, dc: bool = True, growth: bool = True) -> np.ndarray:
    """F = JᵀJ / s² (s = ``noise_std``, the white noise's standard deviation per sample)."""
    j = jacobian(u_s, modes, dc, growth)
    return j.T @ j / noise_std**2


def covariance(u_s, modes, noise_std: float, dc: bool = True, growth: bool = True) -> np.ndarray:
    """F⁻¹ = s² (JᵀJ)⁻¹: the CRB matrix (at the true parameters) or the Gauss–Newton covariance
    (at the estimate, s from the residuals)."""
    if not noise_std > 0:
        raise ValueError(f"noise_std = {noise_std!r} must be > 0")
    return noise_std**2 * _inverse_normal(jacobian(u_s, modes, dc, growth))


def crb(t_s, modes, noise_std: float, t_ref_s: float | None = None, dc: bool = True) -> list[ModeBound]:
    """Cramér–Rao bound (standard deviations) of every mode's parameters, growth rate and offset
    estimated too. t_s: sample times [s]; t_ref_s: the time the amplitude and phase refer to
    (default t_s[0])."""
    t = np.asarray(t_s, dtype=float)
    u = t - (t[0] if t_ref_s is None else t_ref_s)
    sd = np.sqrt(np.diag(covariance(u, modes, noise_std, dc)))
    return [ModeBound(*sd[4 * k:4 * k + 4]) for k in range(len(_modes_array(modes)))]


def undamped_crb(n: int, fs_Hz: float, amplitude: float, noise_std: float) -> ModeBound:
    """Large-N closed form for one undamped sinusoid, growth rate known (= 0), no offset, phase
    at the first sample (Rife & Boorstyn; the real-signal form, SNR η = A²/(2s²)):
    var(f) = 12 fs² / ((2π)² η N(N²−1)), var(A) = 2s²/N, var(φ) = 2(2N−1) / (η N(N+1)).
    The growth-rate entry is NaN (not estimated)."""
    eta = amplitude**2 / (2.0 * noise_std**2)
    var_f = 12.0 * fs_Hz**2 / ((2.0 * np.pi) ** 2 * eta * n * (n * n - 1.0))
    var_a = 2.0 * noise_std**2 / n
    var_p = 2.0 * (2.0 * n - 1.0) / (eta * n * (n + 1.0))
    return ModeBound(float(np.sqrt(var_a)), float("nan"), float(np.sqrt(var_f)), float(np.sqrt(var_p)))


def synthetic_record(fs_Hz: float, duration_s: float, modes, snr_dB: float, seed: int,
                     dc: float = 0.0):
    """(t, x, noise_std): the modes (rows A, σ, f, φ; amplitude and phase at t = 0) plus white
    Gaussian noise whose SNR A₀²/(2s²) for the first mode at t = 0 is ``snr_dB``."""
    t = np.arange(int(round(duration_s * fs_Hz))) / fs_Hz
    m = _modes_array(modes)
    s = m[0, 0] / np.sqrt(2.0 * 10.0 ** (snr_dB / 10.0))
    x = model(t, m, dc) + s * np.random.default_rng(seed).standard_normal(t.size)
    return t, x, float(s)


def _bound_at(t, modes, noise_std: float, at_s: float) -> ModeBound:
    """CRB of the first mode over the samples ``t``, its amplitude (and phase) at ``at_s``
    (growth rate and frequency do not depend on the reference time)."""
    at = modes.copy()      # the same modes with amplitude and phase at at_s
    at[:, 0] *= np.exp(modes[:, 1] * at_s)
    at[:, 3] += 2.0 * np.pi * modes[:, 2] * at_s
    return crb(t, at, noise_std, t_ref_s=at_s)[0]


def rms_over_crb(fit, fs_Hz: float, duration_s: float, modes, snr_dB: float, seeds,
                 dc: float = 0.0, amplitude_at_s: float = 0.0, window_s=None) -> dict:
    """RMS error / CRB of the first mode's amplitude, growth rate and frequency over ``seeds``.

    fit(t, x) returns that mode's (A at t = ``amplitude_at_s``, σ, f) or None (no estimate:
    counted in ``missed``, left out of the RMS); ``amplitude_at_s`` = 0 (the batch fit's
    reference, the default) or e.g. the last sample's time (an online estimator's amplitude
    "now"; the bound is then the CRB of the amplitude at that time). The bound is for all
    modes' parameters and the offset estimated jointly (:func:`crb`), over the whole record.
    ``window_s = (t0, t1)``: also the ratios to the CRB of the samples with t0 <= t <= t1
    only (an estimator's own window), keys prefixed ``window_``. Returns the three ratios
    (keys as :class:`ModeBound`), ``missed`` and ``n``."""
    m = _modes_array(modes)
    truth = m[0, :3].copy()
    truth[0] *= np.exp(m[0, 1] * amplitude_at_s)
    err = []
    missed = 0
    for seed in seeds:
        t, x, s = synthetic_record(fs_Hz, duration_s, m, snr_dB, seed, dc)
        got = fit(t, x)
        if got is None:
            missed += 1
            continue
        err.append(np.subtract(got, truth))
    t = np.arange(int(round(duration_s * fs_Hz))) / fs_Hz
    b = crb(t, m, s)[0]
    if amplitude_at_s:
        b = replace(b, amplitude=_bound_at(t, m, s, amplitude_at_s).amplitude)
    bounds = [("", b)]
    if window_s is not None:
        sel = t[(t >= window_s[0] - 1e-9) & (t <= window_s[1] + 1e-9)]
        bounds.append(("window_", _bound_at(sel, m, s, amplitude_at_s)))
    out = {"missed": missed, "n": len(err)}
    rms = np.sqrt(np.mean(np.square(err), axis=0)) if err else np.full(3, np.nan)
    for prefix, bound in bounds:
        for key, r, sd in zip(("amplitude", "growth_rate_per_s", "frequency_Hz"), rms,
                              (bound.amplitude, bound.growth_rate_per_s, bound.frequency_Hz)):
            out[prefix + key] = float(r / sd)
    return out
