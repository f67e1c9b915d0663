"""What a record says on its own: noise floor, envelope, linear phase, growth, frequency,
regime (issue 20 item 3). Nothing here sees the twin or its prediction; the report compares.

Steps, for one signal ``x(t)`` sampled uniformly at ``fs`` (x1 − x2 [m] or a force [N]):

1. **Sensor noise** from out of band: the part of ``x`` above ``f_n`` (a zero-phase order-6
   Butterworth high-pass at ``f_n = max(2 f_max, f_max + 50 Hz)`` capped at 0.45 fs; the nip mode and its
   first harmonics lie below) is noise; for white noise of variance ``s²`` the filtered mean
   square is ``s² B_eff / (fs/2)`` with ``B_eff = ∫|H(f)|⁴ df`` (|H|² twice: filtfilt), so
   ``s = rms(HP{x}) sqrt((fs/2) / B_eff)`` (per sample, in signal units). An envelope point
   (step 2) counts as *above the noise* where it is more than :data:`ABOVE_NOISE` times its
   own standard error (``s`` sqrt(2 / n) for the fundamental's amplitude from ``n`` samples).
2. **Envelope at a time** ``t_c``: a least-squares fit over a window of :data:`ENVELOPE_PERIODS`
   periods of the dominant frequency centred on ``t_c`` (ending there at the record's edges) of
   ``c + d u + Σ_{k=1..3} (a_k + a'_k u) cos kωu + (b_k + b'_k u) sin kωu`` (``u = t − t_c``; the
   primed terms follow an amplitude that changes within the window, k = 2, 3 the harmonics of a
   limit cycle); the amplitude is half the peak-to-peak of ``Σ a_k cos kθ + b_k sin kθ`` over
   one period, the convention of the orbits (:meth:`nip_twin.analysis.harmonic_balance.Orbit.measure`),
   its standard error from the fit. This is the envelope *at that time*: no exponential is
   extrapolated through a saturation.
3. **Linear phase**: the longest window of the log-envelope (points every
   :data:`ENVELOPE_STEP_PERIODS` periods, above the noise) that is straight -- a line fits it
   within the points' errors (χ²/dof ≤ 1 + 3 sqrt(2/dof); each point's error its standard error
   and :data:`ENVELOPE_RESOLUTION` in quadrature) and a quadratic fit's change of slope across
   the window is within :data:`STRAIGHT_FRACTION` of the slope plus two of its standard errors
   -- and whose slope stands out of a settled vibration (|slope| >
   :data:`SETTLED_PER_S` and 3 standard errors). A settled record has none: it is said absent.
4. **Growth and frequency** in the linear phase: the batch damped-sinusoid fit
   (:func:`nip_twin.estimators.batch.estimate_modes`) over that window, with standard errors.
5. **Regime** at the end from the last :data:`END_SPAN_S` s of the envelope: at the noise
   floor -> STABLE; slope below −``SETTLED_PER_S`` (and 3 se) -> STABLE (decaying); above
   +``SETTLED_PER_S`` -> GROWING; else LIMIT_CYCLE (settled); contact lost within the monitor's
   hold -> CONTACT_LOST (decided by the caller, who has the force).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from scipy import signal as sps

from ..monitor import Regime

__all__ = ["Measurement", "measure_record", "noise_std", "envelope_at", "ENVELOPE_PERIODS", "SETTLED_PER_S"]

#: Window of one envelope point [periods of the dominant frequency].
ENVELOPE_PERIODS = 4.0
#: Spacing of the log-envelope's points [periods] (disjoint windows: independent errors).
ENVELOPE_STEP_PERIODS = 4.0
#: Harmonics in the envelope fit (a limit cycle's shape).
HARMONICS = 3
#: An envelope point is above the noise where amplitude > this × its standard error.
ABOVE_NOISE = 10.0
#: A window is straight where the quadratic's slope change across it is within this fraction
#: of the slope (plus 2 standard errors): a saturation that slows the growth by 1 % ends it
#: (the batch fit over the window weights its largest, latest samples most).
STRAIGHT_FRACTION = 0.01
#: |slope| of the log-envelope [1/s] below which a vibration counts as settled (no linear
#: phase, LIMIT_CYCLE at the end): the slope a ±2 % envelope change over 1 s shows.
SETTLED_PER_S = 0.02
#: The end's regime is read from this last span of the record [s] (or its last third).
END_SPAN_S = 1.0
#: The linear phase needs at least this many envelope points.
MIN_POINTS = 6
#: Relative resolution of an envelope point where the noise is smaller (the local fit's own
#: model error: modes other than the dominant one, a changing frequency), added in quadrature.
ENVELOPE_RESOLUTION = 1e-3


@dataclass
class Measurement:
    """The record's own numbers (signal units: m for displacements, N for a force; NaN or
    None where the record cannot give them -- ``absent`` says why)."""

    noise_std: float                 # white sensor noise per sample (out of band)
    frequency_Hz: float              # dominant frequency of the whole record (spectral peak)
    t_env: np.ndarray                # envelope points: times [s] ...
    env: np.ndarray                  # ... half peak-to-peak amplitudes
    env_se: np.ndarray               # ... and their standard errors
    amplitude_end: float             # envelope at the record's end (window ending there)
    amplitude_end_se: float
    amplitude_end_window_s: tuple    # the window it was fitted on
    amplitude_above_noise: bool
    linear_window_s: Optional[tuple]   # None: no linear phase
    growth_rate_per_s: float = math.nan        # batch fit over the linear phase
    growth_rate_se_per_s: float = math.nan
    linear_frequency_Hz: float = math.nan
    linear_frequency_se_Hz: float = math.nan
    envelope_slope_per_s: float = math.nan     # the log-envelope's slope over the linear phase
    end_slope_per_s: float = math.nan          # ... over the end span
    end_slope_se_per_s: float = math.nan
    end_window_s: tuple = (math.nan, math.nan)
    regime: int = Regime.UNKNOWN
    regime_reason: str = ""
    absent: dict = field(default_factory=dict)   # quantity -> why the record cannot give it


def _highpass_edge(fs: float, band_Hz) -> float:
    return min(max(2.0 * band_Hz[1], band_Hz[1] + 50.0), 0.45 * fs)


def noise_std(x, sample_rate_Hz: float, band_Hz=(20.0, 300.0)) -> float:
    """White sensor noise per sample [signal units] from the part of ``x`` above the band
    (module docstring, step 1)."""
    fs = float(sample_rate_Hz)
    x = np.asarray(x, dtype=float)
    edge = _highpass_edge(fs, band_Hz)
    sos = sps.butter(6, edge, btype="highpass", fs=fs, output="sos")
    if x.size < 64:
        return math.nan
    v = sps.sosfiltfilt(sos, x - np.mean(x))
    trim = min(x.size // 10, int(0.05 * fs))        # the filter's start-up at both ends
    v = v[trim: x.size - trim] if trim else v
    return float(np.sqrt(np.mean(v * v) * (fs / 2.0) / _highpass_bandwidth(fs, edge)))


@functools.lru_cache(maxsize=16)
def _highpass_bandwidth(fs: float, edge: float) -> float:
    """B_eff = ∫|H|⁴ df [Hz] of the zero-phase high-pass (module docstring, step 1)."""
    sos = sps.butter(6, edge, btype="highpass", fs=fs, output="sos")
    f, h = sps.sosfreqz(sos, worN=1 << 15, fs=fs)
    return float(np.trapezoid(np.abs(h) ** 4, f))


def dominant_frequency(x, fs: float, band_Hz=(20.0, 300.0)) -> float:
    """Spectral peak in the band [Hz] (Hann window, parabolic interpolation of the log peak)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = 1 << int(math.ceil(math.log2(max(x.size, 16) * 4)))
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size), n))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    ok = np.flatnonzero((f >= band_Hz[0]) & (f <= band_Hz[1]))
    if ok.size < 3:
        return math.nan
    i = int(ok[np.argmax(spec[ok])])
    if 0 < i < spec.size - 1 and np.all(spec[i - 1:i + 2] > 0):
        a, b, c = np.log(spec[i - 1:i + 2])
        den = a - 2 * b + c
        di = 0.5 * (a - c) / den if den != 0 else 0.0
    else:
        di = 0.0
    return float((i + di) * fs / n)


def _harmonic_basis(u, w, harmonics=HARMONICS):
    cols = [np.ones_like(u), u]
    for k in range(1, harmonics + 1):
        c, s = np.cos(k * w * u), np.sin(k * w * u)
        cols += [c, s, u * c, u * s]
    return np.column_stack(cols)


def local_fit(t, x, t_c: float, frequency_Hz: float, harmonics: int = HARMONICS):
    """Least-squares coefficients of the envelope basis (module docstring, step 2) on the
    samples ``t, x`` about ``t_c``, their covariance and the residual's standard deviation."""
    w = 2 * math.pi * frequency_Hz
    u = np.asarray(t, dtype=float) - t_c
    a = _harmonic_basis(u, w, harmonics)
    coef, *_ = np.linalg.lstsq(a, x, rcond=None)
    res = x - a @ coef
    dof = max(u.size - a.shape[1], 1)
    s2 = float(res @ res) / dof
    try:
        cov = s2 * np.linalg.inv(a.T @ a)
    except np.linalg.LinAlgError:
        cov = np.full((a.shape[1], a.shape[1]), math.nan)
    return coef, cov, math.sqrt(s2)


def _half_p2p(coef, harmonics=HARMONICS) -> float:
    th = np.linspace(0.0, 2 * math.pi, 256, endpoint=False)
    v = sum(coef[2 + 4 * (k - 1)] * np.cos(k * th) + coef[3 + 4 * (k - 1)] * np.sin(k * th)
            for k in range(1, harmonics + 1))
    return 0.5 * float(np.max(v) - np.min(v))


def envelope_at(t, x, t_c: float, frequency_Hz: float, periods: float = ENVELOPE_PERIODS,
                noise: float = math.nan):
    """(amplitude, standard error, window) of ``x`` at ``t_c`` (module docstring, step 2):
    the window of ``periods`` periods centred on ``t_c``, shifted inside the record at its
    edges. The standard error is the fundamental's (``s sqrt(2/n)``, ``s`` the fit's residual
    or ``noise`` where larger)."""
    t = np.asarray(t, dtype=float)
    half = 0.5 * periods / frequency_Hz
    lo, hi = t_c - half, t_c + half
    if lo < t[0]:
        lo, hi = t[0], t[0] + 2 * half
    if hi > t[-1]:
        lo, hi = max(t[-1] - 2 * half, t[0]), t[-1]
    i0, i1 = np.searchsorted(t, [lo, hi], side="left")
    i1 = max(i1 + 1, i0 + 1)
    tt, xx = t[i0:i1], np.asarray(x[i0:i1], dtype=float)
    if tt.size < 4 * HARMONICS + 4:
        return math.nan, math.nan, (lo, hi)
    coef, _, s = local_fit(tt, xx, t_c, frequency_Hz)
    s = max(s, noise) if math.isfinite(noise) else s
    return _half_p2p(coef), s * math.sqrt(2.0 / tt.size), (float(tt[0]), float(tt[-1]))


def envelope_track(t, x, frequency_Hz: float, noise: float):
    """Envelope points on disjoint windows of :data:`ENVELOPE_PERIODS` periods: (t, A, se)."""
    step = ENVELOPE_STEP_PERIODS / frequency_Hz
    centres = np.arange(t[0] + 0.5 * step, t[-1] - 0.5 * step + 1e-12, step)
    out = np.array([envelope_at(t, x, c, frequency_Hz, noise=noise)[:2] for c in centres]).reshape(-1, 2)
    return centres, out[:, 0], out[:, 1]


def _line(tc, y, w=None):
    """Weighted least-squares line: (slope, its standard error, intercept)."""
    a = np.column_stack([np.ones_like(tc), tc - tc.mean()])
    w = np.ones_like(tc) if w is None else w
    aw = a * w[:, None]
    coef, *_ = np.linalg.lstsq(aw, y * w, rcond=None)
    res = (y - a @ coef) * w
    dof = max(tc.size - 2, 1)
    s2 = max(float(res @ res) / dof, 1.0)      # weights are 1/se: chi² per dof at least 1
    cov = s2 * np.linalg.inv(aw.T @ aw)
    return float(coef[1]), float(math.sqrt(cov[1, 1])), float(coef[0])


def _straight(tc, y, w) -> tuple[bool, float, float]:
    """Is the log-envelope ``y`` straight over ``tc`` (module docstring, step 3)? (straight,
    slope, slope standard error)."""
    slope, se, _ = _line(tc, y, w)
    u = (tc - tc.mean())
    a = np.column_stack([np.ones_like(u), u, u * u]) * w[:, None]
    coef, *_ = np.linalg.lstsq(a, y * w, rcond=None)
    cov = np.linalg.inv(a.T @ a)          # weights are 1/se: the errors are known
    span = tc[-1] - tc[0]
    change = abs(2 * coef[2] * span)
    change_se = 2 * span * math.sqrt(cov[2, 2])
    b = np.column_stack([np.ones_like(u), u]) * w[:, None]
    lc, *_ = np.linalg.lstsq(b, y * w, rcond=None)
    r = y * w - b @ lc
    dof = max(tc.size - 2, 1)
    fits = float(r @ r) / dof <= 1.0 + 3.0 * math.sqrt(2.0 / dof)      # the line within the errors
    return bool(fits and change <= STRAIGHT_FRACTION * abs(slope) + 2 * change_se), slope, se


def linear_phase(tc, env, se):
    """(start, end) [s] of the longest straight, not settled stretch of the log-envelope
    (points above the noise), and its slope; None where there is none."""
    ok = env > ABOVE_NOISE * se
    best = None
    idx = np.flatnonzero(ok)
    if idx.size < MIN_POINTS:
        return None
    # runs of consecutive points above the noise
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    for run in runs:
        if run.size < MIN_POINTS:
            continue
        y = np.log(env[run])
        w = 1.0 / np.hypot(se[run] / env[run], ENVELOPE_RESOLUTION)     # 1 / se of log A
        tt = tc[run]
        starts = range(0, run.size - MIN_POINTS + 1, max(1, run.size // 40))
        for s in starts:
            lo, hi = s + MIN_POINTS, run.size       # bisect the longest straight end
            if not _straight(tt[s:lo], y[s:lo], w[s:lo])[0]:
                continue
            while lo < hi:
                mid = (lo + hi + 1) // 2
                if _straight(tt[s:mid], y[s:mid], w[s:mid])[0]:
                    lo = mid
                else:
                    hi = mid - 1
            ok_, slope, sl_se = _straight(tt[s:lo], y[s:lo], w[s:lo])
            if abs(slope) <= max(SETTLED_PER_S, 3 * sl_se):
                continue
            length = tt[lo - 1] - tt[s]
            if best is None or length > best[2]:
                best = (s, lo, length, slope, run)
            if lo == run.size:
                break
    if best is None:
        return None
    s, e, _, slope, run = best
    return int(run[s]), int(run[e - 1]), slope


def measure_record(t, x, sample_rate_Hz: float, band_Hz=(20.0, 300.0)) -> Measurement:
    """The record's own measurement (module docstring)."""
    from ..estimators.batch import estimate_modes

    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    fs = float(sample_rate_Hz)
    s = noise_std(x, fs, band_Hz)
    f0 = dominant_frequency(x, fs, band_Hz)
    absent = {}
    empty = np.zeros(0)
    if not math.isfinite(f0):
        return Measurement(s, f0, empty, empty, empty, math.nan, math.nan, (math.nan, math.nan), False, None,
                           absent={"all": "no frequency in the band"})
    tc, env, se = envelope_track(t, x, f0, s)
    a_end, a_se, a_win = envelope_at(t, x, t[-1], f0, noise=s)
    above = bool(a_end > ABOVE_NOISE * a_se)
    m = Measurement(s, f0, tc, env, se, a_end, a_se, a_win, above, None)
    lp = linear_phase(tc, env, se)
    half = 0.5 * ENVELOPE_STEP_PERIODS / f0
    if lp is None:
        absent["linear phase"] = ("no straight, growing or decaying stretch of the log-envelope above the noise "
                                  f"(|slope| > {SETTLED_PER_S:g} 1/s)")
    else:
        i, j, slope = lp
        win = (max(float(tc[i] - half), float(t[0])), min(float(tc[j] + half), float(t[-1])))
        m.linear_window_s, m.envelope_slope_per_s = win, slope
        keep = (t >= win[0]) & (t <= win[1])
        try:
            est = estimate_modes(t[keep], x[keep], sample_rate_Hz=fs, freq_min_Hz=band_Hz[0],
                                 freq_max_Hz=band_Hz[1], max_modes=3)
            d = est.dominant_mode
        except ValueError as exc:
            d, absent["growth rate"] = None, f"batch fit failed: {exc}"
        if d is not None:
            m.growth_rate_per_s, m.growth_rate_se_per_s = d.growth_rate_per_s, d.growth_rate_se_per_s
            m.linear_frequency_Hz, m.linear_frequency_se_Hz = d.frequency_Hz, d.frequency_se_Hz
        else:
            absent.setdefault("growth rate", "no mode above the noise in the linear phase")
    # the end
    span = min(END_SPAN_S, (t[-1] - t[0]) / 3.0)
    end = tc >= t[-1] - span
    good = end & (env > ABOVE_NOISE * se)
    if not above or good.sum() < 3:
        m.regime, m.regime_reason = Regime.STABLE, "at the noise floor: the envelope at the end is not above the noise"
    else:
        slope, sl_se, _ = _line(tc[good], np.log(env[good]), env[good] / se[good])
        m.end_slope_per_s, m.end_slope_se_per_s = slope, sl_se
        m.end_window_s = (float(tc[good][0] - half), float(t[-1]))
        thr = max(SETTLED_PER_S, 3 * sl_se)
        if slope < -thr:
            m.regime, m.regime_reason = Regime.STABLE, "decaying"
        elif slope > thr:
            m.regime, m.regime_reason = Regime.GROWING, "growing"
        else:
            m.regime, m.regime_reason = Regime.LIMIT_CYCLE, "settled vibration"
    m.absent = absent
    return m
