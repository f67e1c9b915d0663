"""Batch estimator of damped sinusoids in a window of samples (offline replay, recordings).

Model (docs/monitor.md, "Estimation at the noise limit"), u = t − t_ref::

    x(t) = c [+ d u] + Σ_k A_k e^{σ_k u} cos(2π f_k u + φ_k) + white noise of std s

Steps:

1. **Band limit.** Above ~3 f_max the record is low-passed and decimated by an integer q
   (Kaiser-window FIR designed for 100 dB, i.e. a ripple of 1e-5; as built by kaiserord the
   passband 1.2 f_max is flat to a few 1e-5 and the stopband about 96 dB down
   (tests/estimators/test_mutants_batch.py measures 3.0e-5 and −96 dB), applied by
   ``scipy.signal.resample_poly``, zero phase). White noise stays white inside the passband
   with the same density, so no information about an in-band mode is lost (the CRB of the
   decimated record equals that of the original, less the trimmed filter edges).
2. **Modes one at a time.** The matrix pencil (Hua & Sarkar: SVD of the Hankel matrix of the
   current residual, eigenvalues of V₁⁺V₂) proposes poles; the one carrying the most energy
   in the band (f_lo, 1.2 f_max) joins the model, and all modes are refined together by
   variable projection: ``scipy.optimize.least_squares`` on (σ_k, 2πf_k) with Kaufman's
   Jacobian, the linear coefficients (offset, cosine and sine amplitudes) by least squares
   for every trial.
3. **Model order: a detection test against the noise.** A new mode is kept only if it lowers
   the residual sum of squares by more than γ s², γ = 2 ln(4N / p_fa) (N samples fitted;
   p_fa = ``false_alarm``, default 1e-3): the largest drop pure noise gives when the best of
   ~4N (frequency, damping) cells is fitted — a χ²₂ tail, p_fa ≈ 4N e^{−γ/2}. Pure noise
   therefore yields no mode ("no mode above the noise"), with probability ≈ 1 − p_fa.
   The search also stops at ``max_modes``, or where a new mode's refinement leaves the band or
   lands on a mode already in the model (closer than a tenth of the resolution 2π/T in the
   complex plane, σ + iω: two modes at one frequency but decaying at rates further apart
   are two, e.g. a kick's strongly damped transient beside the nip mode). Stopped by the
   cap, modes above the noise stay in the residual and bias the ones fitted beyond their
   white-noise standard errors: on the 1 s kicked records of tests/test_trend.py, +1.3 to
   +1.8 se in frequency at the default 6 modes, 0.2–0.4 se at 10 (where the test stops at
   8), for about 3× the CPU.
4. **Uncertainty.** s² from the residuals (in-band periodogram level where decimated), the
   Gauss–Newton covariance s² (JᵀJ)⁻¹ with J the analytic Jacobian in (A, σ, f, φ, c)
   (:func:`nip_twin.estimators.crb.jacobian`): standard errors of every mode parameter. At the true
   parameters this matrix is the Cramér–Rao bound.

The dominant mode is the in-band (freq_min ≤ f ≤ freq_max) mode with the largest amplitude
at the end of the window: what the signal is made of now. In a decaying record that is the
slowest-decaying mode of those that were excited (the twin's rightmost root, as the test on
the simulator's own decay shows), in a growing one the mode that grows. The rightmost pole
alone would let a weak, poorly determined mode win.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, optimize, signal, special

from .crb import _inverse_normal, covariance, jacobian

__all__ = ["Mode", "BatchEstimate", "estimate_modes", "matrix_pencil", "detection_threshold"]

_PASS_FACTOR = 1.2        # FIR passband edge / freq_max
_DECIMATE_ABOVE = 2.5     # decimation q ≤ fs / (this × passband edge)
_RIPPLE_DB = 100.0        # Kaiser design target (kaiserord's filter: ≈ 3e-5 ripple, ≈ 96 dB)
_PENCIL_LAGS = 100        # pencil parameter L (columns of the Hankel matrix), at most N/3
_PENCIL_RANK = 8          # singular vectors kept for the candidate poles
_MAX_EXP = 600.0          # |σ u| bound inside the fit (e^600 is finite)


@dataclass(frozen=True)
class Mode:
    """One damped sinusoid A e^{σ(t − t_ref)} cos(2πf(t − t_ref) + φ), with standard errors
    (``*_se``, Gauss–Newton, from the residual noise).

    amplitude [signal units] and phase_rad refer to the estimate's ``reference_time_s``;
    snr_dB = 10 log10(A²/(2s²)) there (s: noise std per input sample); above_noise_s: the part
    of the window where the mode's local SNR A(t)²/(2s²) exceeds 1 (0 dB), (start, end) [s]."""

    frequency_Hz: float
    growth_rate_per_s: float
    amplitude: float
    phase_rad: float
    frequency_se_Hz: float
    growth_rate_se_per_s: float
    amplitude_se: float
    phase_se_rad: float
    snr_dB: float
    above_noise_s: tuple
    reference_time_s: float

    def amplitude_at(self, t_s: float) -> float:
        """A e^{σ(t − t_ref)} [signal units]."""
        return self.amplitude * math.exp(self.growth_rate_per_s * (t_s - self.reference_time_s))

    def interval(self, name: str, level: float = 0.95) -> tuple[float, float]:
        """Two-sided normal interval of ``frequency_Hz``, ``growth_rate_per_s``, ``amplitude``
        or ``phase_rad`` at confidence ``level``."""
        if not 0 < level < 1:
            raise ValueError(f"level = {level!r} must be in (0, 1)")
        z = float(special.ndtri(0.5 + 0.5 * level))
        se = {"frequency_Hz": self.frequency_se_Hz, "growth_rate_per_s": self.growth_rate_se_per_s,
              "amplitude": self.amplitude_se, "phase_rad": self.phase_se_rad}[name]
        v = getattr(self, name)
        return v - z * se, v + z * se


@dataclass(frozen=True)
class BatchEstimate:
    """Result of :func:`estimate_modes`.

    modes: detected modes, strongest (amplitude at the end of the window) first; dominant:
    index into ``modes`` of the dominant in-band mode, or None ("no mode above the noise");
    offset (+ trend [units/s] if fitted) at the reference time; noise_std: white-equivalent
    noise std per input sample (in-band density × fs/2) [signal units]; snr_dB: mean power of
    the fitted oscillation over the window / noise_std² (−inf without a mode); decimation: q
    (fit at sample_rate_Hz / q); n_fitted: samples in the fit; threshold: γ of the detection
    test; statistics: its statistic (RSS drop / s²) for every mode tried, the last one failed
    (or max_modes was reached)."""

    modes: tuple
    dominant: int | None
    offset: float
    trend_per_s: float
    noise_std: float
    snr_dB: float
    reference_time_s: float
    t_start_s: float
    t_end_s: float
    sample_rate_Hz: float
    decimation: int
    n_fitted: int
    threshold: float
    statistics: tuple = field(default=())

    @property
    def valid(self) -> bool:
        """A mode stands above the noise in the band of interest."""
        return self.dominant is not None

    @property
    def dominant_mode(self) -> Mode | None:
        return None if self.dominant is None else self.modes[self.dominant]


def detection_threshold(n: int, false_alarm: float) -> float:
    """γ = 2 ln(4N / p_fa): RSS drop (in units of s²) a mode must exceed."""
    return 2.0 * math.log(4.0 * n / false_alarm)


def matrix_pencil(x: np.ndarray, rank: int, lags: int = _PENCIL_LAGS) -> np.ndarray:
    """Poles z (per sample) of the matrix pencil of x: Hankel matrix (N − L) × (L + 1),
    L = min(lags, N // 3), its leading ``rank`` right singular vectors V, z = eig(V₁⁺ V₂)."""
    n = len(x)
    ell = max(2, min(lags, n // 3))
    rank = min(rank, ell)
    w, v = linalg.eigh(_hankel_gram(x, ell))
    v = v[:, np.argsort(w)[::-1][:rank]]
    return linalg.eigvals(linalg.lstsq(v[:-1], v[1:])[0])


def _hankel_gram(x: np.ndarray, ell: int) -> np.ndarray:
    """HᵀH of the Hankel matrix H[n, i] = x[n + i], n < M = N − L, i ≤ L, in O(N L + L²):
    G[0, d] = Σ_n x[n] x[n+d]; down each diagonal G[i+1, i+1+d] = G[i, i+d] + x[M+i] x[M+i+d]
    − x[i] x[i+d] (the right singular vectors of H without forming it)."""
    m = len(x) - ell
    g = np.empty((ell + 1, ell + 1))
    for d in range(ell + 1):
        g0 = x[:m] @ x[d:m + d]
        k = ell + 1 - d
        step = x[m:m + k - 1] * x[m + d:m + d + k - 1] - x[:k - 1] * x[d:d + k - 1]
        diag = g0 + np.concatenate(([0.0], np.cumsum(step)))
        idx = np.arange(k)
        g[idx, idx + d] = diag
        g[idx + d, idx] = diag
    return g


def _basis(u, theta, trend):
    """Columns [1, (u), e^{σu}cos ωu, e^{σu}sin ωu, ...] (Fortran order, for LAPACK)."""
    n_lin = 2 if trend else 1
    k = len(theta) // 2
    phi = np.empty((len(u), n_lin + 2 * k), order="F")
    phi[:, 0] = 1.0
    if trend:
        phi[:, 1] = u
    for i, (sig, om) in enumerate(theta.reshape(-1, 2)):
        z = np.exp(np.clip(sig * u, -_MAX_EXP, _MAX_EXP) + 1j * (om * u))
        phi[:, n_lin + 2 * i] = z.real
        phi[:, n_lin + 2 * i + 1] = z.imag
    return phi


def _varpro(u, x, theta0, trend):
    """Refine θ = (σ_k, ω_k) by variable projection; returns (θ, coefficients, residual)."""
    n_lin0 = 2 if trend else 1

    cache = {}

    def solve(theta):
        key = theta.tobytes()
        if key in cache:
            return cache[key]
        cache.clear()
        phi = _basis(u, theta, trend)
        q, r = linalg.qr(phi, mode="economic")
        coef = linalg.solve_triangular(r, q.T @ x) if np.all(np.abs(np.diag(r)) > 0) else \
            linalg.lstsq(phi, x)[0]
        cache[key] = phi, q, coef
        return phi, q, coef

    def fun(theta):
        phi, q, coef = solve(theta)
        return x - phi @ coef

    def jac(theta):
        phi, q, coef = solve(theta)
        cols = []
        for k, (sig, om) in enumerate(theta.reshape(-1, 2)):
            c_cos, c_sin = coef[n_lin0 + 2 * k], coef[n_lin0 + 2 * k + 1]
            ec, es = phi[:, n_lin0 + 2 * k], phi[:, n_lin0 + 2 * k + 1]
            d_sig = u * (c_cos * ec + c_sin * es)
            d_om = u * (-c_cos * es + c_sin * ec)
            cols += [d_sig, d_om]
        d = np.column_stack(cols)
        return -(d - q @ (q.T @ d))          # Kaufman: −P⊥ (∂Φ/∂θ) c

    res = optimize.least_squares(fun, theta0, jac=jac, method="lm", x_scale="jac", xtol=1e-12,
                                 ftol=1e-12, max_nfev=200 * (len(theta0) + 1))
    phi, _, coef = solve(res.x)
    return res.x, coef, x - phi @ coef


def _decimation(fs: float, f_pass: float, span_s: float) -> int:
    """Largest q ≤ fs / (2.5 f_pass) whose FIR edges (half its length, trimmed at each end)
    take at most 0.5 % of the record: a short record keeps a wide transition band."""
    q_max = int(fs // (_DECIMATE_ABOVE * f_pass))
    for q in range(q_max, 1, -1):
        numtaps, _ = signal.kaiserord(_RIPPLE_DB, (fs / q - 2 * f_pass) / (0.5 * fs))
        if numtaps / (2 * fs) <= 0.005 * span_s:
            return q
    return 1


def _kaiser_lowpass(fs: float, f_pass: float, f_stop: float) -> np.ndarray:
    numtaps, beta = signal.kaiserord(_RIPPLE_DB, (f_stop - f_pass) / (0.5 * fs))
    numtaps |= 1                                     # odd: symmetric, integer delay
    return signal.firwin(numtaps, 0.5 * (f_pass + f_stop), window=("kaiser", beta), fs=fs)


def _noise_var(res: np.ndarray, n_params: int, fs_fit: float, f_pass: float, decimated: bool) -> float:
    """White-equivalent noise variance per fitted sample: RSS/(N − P), or, decimated, the mean
    periodogram level of the residual inside the passband (the FIR roll-off and aliases
    above it would bias the plain variance low)."""
    n = len(res)
    if not decimated:
        return float(res @ res) / max(n - n_params, 1)
    spec = np.abs(np.fft.rfft(res)) ** 2 / n
    f = np.fft.rfftfreq(n, 1.0 / fs_fit)
    band = (f > 0) & (f < f_pass)
    return float(np.mean(spec[band])) * n / max(n - n_params, 1)


def _candidate(res, fs_fit, f_lo, f_hi):
    """(σ, ω) of the pencil pole carrying the most energy in f_lo < f < f_hi, or None."""
    z = matrix_pencil(res, _PENCIL_RANK)
    z = z[(np.abs(z) > 0) & np.isfinite(z)]
    if z.size == 0:
        return None
    n = np.arange(len(res))
    logz = np.log(z)
    # Complex exponentials of all poles, amplitudes by least squares on the residual.
    basis = np.exp(np.clip(np.outer(n, logz.real), -_MAX_EXP, _MAX_EXP)) * np.exp(1j * np.outer(n, logz.imag))
    coef = linalg.lstsq(basis, res.astype(complex))[0]
    energy = np.abs(coef) ** 2 * np.sum(np.abs(basis) ** 2, axis=0)
    f = logz.imag * fs_fit / (2 * np.pi)
    ok = (f > f_lo) & (f < f_hi)
    if not np.any(ok):
        return None
    i = np.flatnonzero(ok)[np.argmax(energy[ok])]
    return np.array([logz[i].real * fs_fit, logz[i].imag * fs_fit])


def _check(t, x, fs, freq_min_Hz, freq_max_Hz, false_alarm, max_modes):
    if t.ndim != 1 or t.shape != x.shape:
        raise ValueError(f"t and x must be 1-D of equal length; got shapes {t.shape} and {x.shape}")
    if t.size < 32:
        raise ValueError(f"{t.size} samples is too few: need at least 32")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ValueError("t and x must be finite (remove NaN/inf samples first)")
    dt = np.diff(t)
    h = float(np.median(dt))
    if not h > 0 or np.any(np.abs(dt - h) > 0.5 * h):
        raise ValueError(f"samples must be nearly uniform: steps {dt.min():.3g} … {dt.max():.3g} s "
                         f"around {h:.3g} s (allowed ±50 %); use a window without gaps")
    fs = 1.0 / h if fs is None else float(fs)
    if not 0 < freq_min_Hz < freq_max_Hz:
        raise ValueError(f"freq_min_Hz = {freq_min_Hz!r}, freq_max_Hz = {freq_max_Hz!r}: need 0 < min < max")
    if not _PASS_FACTOR * freq_max_Hz < 0.5 * fs:
        raise ValueError(f"freq_max_Hz = {freq_max_Hz!r} must be < {0.5 * fs / _PASS_FACTOR:.4g} Hz "
                         f"(fs/2.4 at fs = {fs:.6g} Hz)")
    if not 0 < false_alarm < 1:
        raise ValueError(f"false_alarm = {false_alarm!r} must be in (0, 1)")
    if not 1 <= max_modes <= 20:
        raise ValueError(f"max_modes = {max_modes!r} must be in [1, 20]")
    return fs


def estimate_modes(t_s, x, *, sample_rate_Hz: float | None = None, freq_min_Hz: float = 20.0,
                   freq_max_Hz: float = 300.0, max_modes: int = 6, false_alarm: float = 1e-3,
                   trend: bool = False, reference_time_s: float | None = None) -> BatchEstimate:
    """Damped-sinusoid modes of the window (t_s [s], x [any unit]); see the module docstring.

    Modes are sought in 0.5 freq_min … 1.2 freq_max; the dominant one in freq_min … freq_max.
    sample_rate_Hz: nominal rate (default 1/median step; the fit uses the real stamps).
    trend: also fit a straight line (a slow drift) besides the offset. reference_time_s: where
    amplitude and phase refer to (default: the first sample)."""
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(x, dtype=float)
    fs = _check(t, x, sample_rate_Hz, freq_min_Hz, freq_max_Hz, false_alarm, max_modes)
    t_ref = float(t[0]) if reference_time_s is None else float(reference_time_s)
    f_pass = _PASS_FACTOR * freq_max_Hz
    q = _decimation(fs, f_pass, t[-1] - t[0])
    center = float(np.median(x))
    if q > 1:
        fs_fit = fs / q
        taps = _kaiser_lowpass(fs, f_pass, fs_fit - f_pass)
        xd = signal.resample_poly(x - center, 1, q, window=taps)
        trim = (len(taps) // 2) // q + 1
        td = t[: len(xd) * q: q]
        xd, td = xd[trim:len(td) - trim], td[trim:len(td) - trim]
        if len(xd) < 32:
            raise ValueError(f"record too short for decimation by {q}: {len(xd)} samples left")
    else:
        fs_fit, xd, td = fs, x - center, t
    u = td - t_ref
    n = len(xd)
    n_lin = 2 if trend else 1
    gamma = detection_threshold(n, false_alarm)
    f_lo = 0.5 * freq_min_Hz

    theta = np.zeros(0)
    coef, res = _linear_only(u, xd, trend)
    rss = float(res @ res)
    stats = []
    for _ in range(max_modes):
        cand = _candidate(res, fs_fit, f_lo, f_pass)
        if cand is None:
            break
        th_new, coef_new, res_new = _varpro(u, xd, np.concatenate([theta, cand]), trend)
        om = th_new[1::2]
        if np.any(om / (2 * np.pi) <= f_lo) or np.any(om / (2 * np.pi) >= 0.5 * fs_fit) \
                or _duplicate(th_new, u):
            break
        rss_new = float(res_new @ res_new)
        s2 = _noise_var(res_new, n_lin + 2 * len(om), fs_fit, f_pass, q > 1)
        stat = (rss - rss_new) / s2
        stats.append(stat)
        if not stat > gamma:
            break
        theta, coef, res, rss = th_new, coef_new, res_new, rss_new
    s2 = _noise_var(res, n_lin + len(theta), fs_fit, f_pass, q > 1)
    return _result(u, theta, coef, s2, q, fs, fs_fit, t_ref, td, trend, center, freq_min_Hz,
                   freq_max_Hz, gamma, stats, n)


def _linear_only(u, x, trend):
    phi = _basis(u, np.zeros(0), trend)
    coef = linalg.lstsq(phi, x)[0]
    return coef, x - phi @ coef


def _duplicate(theta, u):
    """Two modes closer in the complex plane, |λ_i − λ_j| with λ = σ + iω, than a tenth of
    the window's resolution 2π/T: the same mode twice. Two modes as close in frequency but
    decaying at rates further apart are two (a kick's strongly damped transient beside the
    dominant mode: merging them biased the dominant one by 14 of its standard errors)."""
    lam = theta[0::2] + 1j * theta[1::2]
    if lam.size < 2:
        return False
    span = u[-1] - u[0]
    d = np.abs(lam[:, None] - lam[None, :])[np.triu_indices(lam.size, 1)]
    return bool(np.any(d < 0.1 * 2 * np.pi / span))


def _result(u, theta, coef, s2, q, fs, fs_fit, t_ref, td, trend, center, fmin, fmax, gamma, stats, n):
    n_lin = 2 if trend else 1
    offset = float(coef[0]) + center
    slope = float(coef[1]) if trend else 0.0
    noise_std = math.sqrt(s2 * q)            # per input sample: in-band density × fs/2
    k = len(theta) // 2
    rows = []
    for i in range(k):
        sig, om = theta[2 * i], theta[2 * i + 1]
        a, b = coef[n_lin + 2 * i], coef[n_lin + 2 * i + 1]
        rows.append((math.hypot(a, b), sig, om / (2 * np.pi), math.atan2(-b, a)))
    modes = []
    if k:
        # Gauss–Newton covariance in (A, σ, f, φ) per mode, then offset (and trend).
        jac_modes = np.array(rows)
        cov = covariance(u, jac_modes, math.sqrt(s2), dc=True) if not trend else \
            _cov_with_trend(u, jac_modes, s2)
        se = np.sqrt(np.diag(cov))
        t0, t1 = float(td[0]), float(td[-1])
        for i, (amp, sig, f, ph) in enumerate(rows):
            snr = amp**2 / (2 * noise_std**2)
            modes.append(Mode(float(f), float(sig), float(amp), float(ph), float(se[4 * i + 2]),
                              float(se[4 * i + 1]), float(se[4 * i]), float(se[4 * i + 3]),
                              10 * math.log10(snr), _above_noise(snr, sig, t_ref, t0, t1), t_ref))
        end = float(td[-1])
        modes.sort(key=lambda m: -m.amplitude_at(end))
    in_band = [i for i, m in enumerate(modes) if fmin <= m.frequency_Hz <= fmax]
    dominant = in_band[0] if in_band else None
    if modes:
        osc = _basis(u, theta, trend)[:, n_lin:] @ coef[n_lin:]
        snr_db = 10 * math.log10(float(np.mean(osc**2)) / noise_std**2)
    else:
        snr_db = -math.inf
    return BatchEstimate(tuple(modes), dominant, offset, slope, noise_std, snr_db, t_ref,
                         float(td[0]), float(td[-1]), fs, q, n, gamma, tuple(float(s) for s in stats))


def _cov_with_trend(u, rows, s2):
    j = np.column_stack([jacobian(u, rows, dc=True), u])
    return s2 * _inverse_normal(j)


def _above_noise(snr_ref, sig, t_ref, t0, t1):
    """(start, end) within [t0, t1] where snr_ref e^{2σ(t − t_ref)} > 1; (nan, nan) if nowhere."""
    if snr_ref <= 0:
        return (math.nan, math.nan)
    if sig == 0:
        return (t0, t1) if snr_ref > 1 else (math.nan, math.nan)
    t_cross = t_ref - math.log(snr_ref) / (2 * sig)    # local SNR = 1 there
    lo, hi = (t0, min(t1, t_cross)) if sig < 0 else (max(t0, t_cross), t1)
    return (float(lo), float(hi)) if lo < hi else (math.nan, math.nan)
