"""A recording as the delayed model's history (docs/model.md section 4, "The record as the history").

The nip model is a delay-differential equation: its initial condition is not a state but a
function over one delay, the past of the only delayed quantity y = x1 − x2 (docs/model.md
eqs. (7), (11)-(12)), together with the state (x1, v1, x2, v2) at the start. A recording
holds that function: the twin can start from the recorded first revolution instead of a
state held constant over an invented past. :func:`history_from_record` turns the record's
samples into what :class:`~nip_twin.integrator.NipIntegrator` takes (``initial`` and a
callable ``past(theta) -> (y, y')``); :func:`twin_from_history` builds that integrator.

What the record holds decides what is measured and what is assumed; every assumption is
written into :attr:`RecordedHistory.assumed` in plain words:

* **both displacements** x1, x2: y = x1 − x2 and both roll states are measured;
* **x1 − x2 only** (``y=``): the split into x1 and x2 is assumed, the rolls moving only as
  the contact force drives them (no free symmetric motion): x1 = r y at the dominant
  frequency ω, r = H1/(H1 + H2), H_i(ω) = 1/(k_i − m_i ω² + i c_i ω) (identical rolls:
  x1 = y/2, x2 = −y/2);
* **the force only** (``force_N=``): the penetration δ = δ0 + y from the force by
  inverting the contact law (docs/model.md eq. (7)) revolution by revolution,
  a³(t) = (N(t) − D δ'(t))/S + c_e a³(t − τ), with the static law (13) (a³(t − τ) = a³(t))
  over the record's first revolution, whose error shrinks by c_e per revolution; the
  history is then the record's *second* revolution. Where the force reads 0 (contact
  lost) the penetration is not observable and is taken as 0 (the contact edge). The split
  into x1, x2 as for x1 − x2;
* **bearing accelerometers only** (``accel1=``, ``accel2=``): the displacements and
  velocities integrated in the nip band, in the frequency domain (X = −A/ω², V = A/(iω)
  for 0.4 f_d ≤ f ≤ 6 f_d around the dominant frequency f_d, raised-cosine band edges,
  nothing outside); the mean displacement and any motion below the band are not
  observable and are taken as 0.

**Noise filter.** Sensor noise is white; differentiating it for y′ amplifies it with
frequency. Displacements (and the force) are low-passed with a zero-phase Butterworth
filter (order 4, run forwards and backwards: ``scipy.signal.sosfiltfilt``) with its cut-off
at 6× the record's dominant frequency (capped at 0.4× the sample rate): zero phase keeps
the history in time (a phase lag would shift the delayed term), the pass band is flat
(gain 1 − 2e-6 at f_d) over the nip band and its first harmonics that contact loss makes,
and above it the white noise is cut. The filter runs over the record from its first
sample to ``lookahead_s`` past the start (0 for a causal, live use), so its edge transient
lies outside the history's end only when ``lookahead_s`` > 0.

**Interpolation.** The integrator asks for y and y′ at its own grid (docs/model.md section
4: RK4 with cubic Hermite interpolation of the delayed value, fourth order). The filtered
samples are interpolated by the interpolating cubic spline (a C² cubic Hermite whose
derivatives are the spline's; ``scipy.interpolate.CubicSpline``), whose error O(h⁴) is
that of the integrator's own interpolation; a linear interpolation (``interpolation=
"linear"``, for comparison only) is O(h²), (ω h)²/8 ≈ 0.5 % of the amplitude at 82 Hz and
2.5 kHz, and the delayed term carries that error into the twin.

**The state at the start.** The velocities of the filtered signal carry the noise
differentiated (≈ 3e-4 m/s for 0.2 µm at 2.5 kHz, cut-off 460 Hz), which starts the rolls'
free modes at ≈ 1 µm, five times the noise. So the start state (x1, v1, x2, v2) is refined
by least squares (Gauss-Newton, two iterations, finite-difference Jacobian): the twin from
the history over ``refine_s`` after the start (default 4 s, at least one delay) fitted to
the recorded signals there, each weighted by 1/its RMS. It uses record after the start (a smoother, not
a filter): ``refine_s=0`` gives a causal start from the filtered signal alone.

**Speed.** With the recorded surface speed (``speed_mps``, array or number) the delay at
the start is the recorded one, also during a speed change: the integrator's past at
θ ∈ [−τ, 0] is laid on arc length (docs/model.md eq. (10)) at the start speed v_s, so
past(θ) = y(t(θ)) with σ(t(θ)) = σ(t_s) + v_s θ, σ = ∫ v dt, and y′ scaled by v_s/v(t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Callable, Optional

import numpy as np

from .params import NipParameters

__all__ = ["RecordedHistory", "history_from_record", "twin_from_history", "refine_state", "twin_signals", "accel_margin_s",
           "DEFAULT_MARGIN_S"]

#: Record time [s] kept before the history window (after the first sample) and, with
#: accelerometers, more: the frequency-domain integration's edge lasts a few periods of the
#: band's lower edge.
DEFAULT_MARGIN_S = 0.01
#: Record after the start over which the start state is refined by default [s] (at least one
#: delay; less where the record is shorter). A record growing at +1 1/s into saturation
#: amplifies the start's error along the growing mode e^{σ t} until it saturates, so that
#: error must be estimated over the growth: on foreign rigs (tests/foreign) the true twin
#: was left at 3.9x the noise refined over one delay (0.2 s), and at 1.9x / 1.2x / 1.00x over
#: 1 / 2 / 4 s (rig 8, +0.99 1/s, 6 s record).
DEFAULT_REFINE_S = 4.0
#: Cut-off of the noise filter per dominant frequency, and its cap per sample rate.
CUTOFF_PER_DOMINANT = 6.0
CUTOFF_PER_RATE = 0.4
#: Nip band of the accelerometer integration, per dominant frequency.
ACCEL_BAND = (0.4, 6.0)
#: Record kept before the history window for the filter's edge transient [s].
_FILTER_PAD_S = 0.05
#: Extra integrator grid points the NipIntegrator asks for before −τ (its ring capacity is
#: ceil(C/(v dt)) + 8): the history must reach that far back in the record.
_INTEGRATOR_EXTRA_STEPS = 8


@dataclass(frozen=True)
class RecordedHistory:
    """The delayed model's initial condition taken from a record.

    ``past(theta) -> (y [m], y' [m/s])`` for θ ∈ [−τ, 0] [s] (arrays in, arrays out), as
    :class:`~nip_twin.integrator.NipIntegrator` takes it; ``initial`` = (x1 [m], v1 [m/s],
    x2 [m], v2 [m/s]) at the start; ``start_s`` the record time of the start (a sample
    time), ``start_index`` its sample index; ``delay_s`` the delay at the start;
    ``speed_mps`` the surface speed at the start (the twin must run at it); ``source``
    which signals gave y ("displacements", "difference", "force", "accelerations");
    ``cutoff_Hz`` the noise filter's cut-off (or the accelerometer band's upper edge);
    ``dominant_Hz`` the record's dominant frequency; ``assumed`` plain-language notes of
    what was not measured and what was assumed for it.
    """

    past: Callable
    initial: tuple
    start_s: float
    start_index: int
    delay_s: float
    speed_mps: float
    source: str
    cutoff_Hz: float
    dominant_Hz: float
    assumed: list = field(default_factory=list)


def _as_signal(name, v, n):
    if v is None:
        return None
    a = np.asarray(v, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{name} has shape {a.shape}; must be one value per sample time ({n},)")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ValueError(f"{name} has {bad.size} non-finite value(s) (first at sample {bad[0]}); "
                         "the history needs a gap-free record")
    return a


def _dominant_Hz(sig, fs, params):
    """Frequency of the largest spectral peak of ``sig`` (Hann window), above 5 Hz."""
    x = sig - sig.mean()
    if not np.any(x):
        return float(params.nip_mode_frequency_Hz)
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    spec[f < 5.0] = 0.0
    return float(f[int(np.argmax(spec))]) or float(params.nip_mode_frequency_Hz)


@lru_cache(maxsize=64)
def _butter_low(fs, fc):
    # designed once per (rate, cut-off): a fit rebuilds the history of every run many times
    from scipy.signal import butter

    return butter(4, fc, btype="low", fs=fs, output="sos")


def _lowpass(sig, fs, fc):
    from scipy.signal import sosfiltfilt

    return sosfiltfilt(_butter_low(float(fs), float(fc)), sig, padtype="odd",
                       padlen=min(sig.size - 1, int(3 * fs / fc) + 1))


def _band_integrate(acc, fs, f_lo, f_hi):
    """(displacement, velocity) from an acceleration by frequency-domain integration in the
    band [f_lo, f_hi] (raised-cosine edges one octave wide inside the band, zero outside);
    zero-padded to twice the length so the circular wrap stays off the signal."""
    n = acc.size
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    a = np.fft.rfft(acc - acc.mean(), nfft)
    f = np.fft.rfftfreq(nfft, 1.0 / fs)
    w = np.zeros_like(f)
    lo2, hi2 = 2.0 * f_lo, 0.5 * f_hi
    up = (f >= f_lo) & (f < lo2)
    w[up] = 0.5 * (1 - np.cos(np.pi * (f[up] - f_lo) / (lo2 - f_lo)))
    w[(f >= lo2) & (f <= hi2)] = 1.0
    dn = (f > hi2) & (f <= f_hi)
    w[dn] = 0.5 * (1 + np.cos(np.pi * (f[dn] - hi2) / (f_hi - hi2)))
    om = 2 * np.pi * f
    om[0] = 1.0
    x = np.fft.irfft(-w * a / om**2, nfft)[:n]
    v = np.fft.irfft(w * a / (1j * om), nfft)[:n]
    return x, v


def accel_margin_s(dominant_Hz: float) -> float:
    """Record [s] the accelerometer integration needs on each side of the part it is used on:
    its edge transient lasts about three periods of the band's lower edge (ACCEL_BAND)."""
    return max(DEFAULT_MARGIN_S, 3.0 / (ACCEL_BAND[0] * dominant_Hz))


def _split_ratio(params, omega):
    """r = H1/(H1 + H2) at ω: x1 = r y when the rolls move only as the contact drives them."""
    h1 = 1.0 / (params.stiffness1_N_per_m - params.mass1_kg * omega**2 + 1j * params.damping1_Ns_per_m * omega)
    h2 = 1.0 / (params.stiffness2_N_per_m - params.mass2_kg * omega**2 + 1j * params.damping2_Ns_per_m * omega)
    return h1 / (h1 + h2)


def _penetration_from_force(force, t, fs, params, lag_samples):
    """y = δ − δ0 from the contact force by inverting docs/model.md eq. (7) revolution by
    revolution (the static law (13) over the first revolution); see the module docstring."""
    s = params.force_scale_N_per_m3
    two_r = 2.0 * params.equivalent_radius_m
    ce = params.relaxation_fraction
    d_total = params.nip_damping_total_Ns_per_m
    n = np.maximum(force, 0.0)
    lost = n <= 0.0
    u = n / (s * (1.0 - ce))                    # a³ by the static law (13)
    for _ in range(3):
        delta = np.cbrt(u) ** 2 / two_r
        rate = np.gradient(delta, t)
        u_delayed = u.copy()
        u_delayed[lag_samples:] = u[:-lag_samples]   # a³(t − τ); the first revolution: a³(t)
        u = np.maximum((n - d_total * rate) / s + ce * u_delayed, 0.0)
        u[lost] = 0.0
    delta = np.cbrt(u) ** 2 / two_r
    return delta - params.penetration_m


def twin_signals(run, params):
    """The twin's samples as the recorded quantities (accelerations from docs/model.md (11)-(12))."""
    dn = run.force - params.static_force_N
    return {"x1": run.x1, "x2": run.x2, "y": run.x1 - run.x2, "force": run.force,
            "a1": (-params.damping1_Ns_per_m * run.v1 - params.stiffness1_N_per_m * run.x1 - dn) / params.mass1_kg,
            "a2": (-params.damping2_Ns_per_m * run.v2 - params.stiffness2_N_per_m * run.x2 + dn) / params.mass2_kg}


def refine_state(params, fs, initial, past, measured, iterations=2):
    """Gauss-Newton on the start state (x1, v1, x2, v2): the twin from (``initial``,
    ``past``) over the samples of ``measured`` (``{"x1"|"x2"|"y"|"force"|"a1"|"a2": array}``,
    the samples after the start at ``fs`` [Hz]) fitted to them by least squares, each signal
    weighted by 1/its RMS (finite-difference Jacobian, 4 columns). Returns the refined state."""
    from .integrator import DEFAULT_DT_S, NipIntegrator, sample_step

    dt, every = sample_step(1.0 / fs, DEFAULT_DT_S)
    m = next(iter(measured.values())).size
    w = {k: 1.0 / max(float(np.sqrt(np.mean((v - v.mean()) ** 2))), 1e-300) for k, v in measured.items()}

    def resid(z):
        run = NipIntegrator(params, dt_s=dt, initial=z, past=past, record_every=every).advance_steps(m * every)
        got = twin_signals(run, params)
        return np.concatenate([(got[k] - v) * w[k] for k, v in measured.items()])

    z = np.array(initial, dtype=float)
    omega = 2 * np.pi * max(params.nip_mode_frequency_Hz, 1.0)
    h = np.array([1e-8, 1e-8 * omega, 1e-8, 1e-8 * omega])
    for _ in range(iterations):
        r0 = resid(z)
        jac = np.stack([(resid(z + h[i] * np.eye(4)[i]) - r0) / h[i] for i in range(4)], axis=1)
        step = np.linalg.lstsq(jac, -r0, rcond=1e-10)[0]
        z = z + step
    return tuple(float(v) for v in z)


def history_from_record(t_s, params: NipParameters, *, x1=None, x2=None, y=None, force_N=None,
                        accel1=None, accel2=None, speed_mps=None, start_s: Optional[float] = None,
                        cutoff_Hz: Optional[float] = None, lookahead_s: float = 0.02,
                        interpolation: str = "hermite", refine_s: Optional[float] = None) -> RecordedHistory:
    """The twin's history from a record's first revolution (module docstring: what is
    measured, what is assumed, the filter and the interpolation).

    ``t_s``: sample times [s], uniform (a gap-free record). Signals in SI, deviations from
    the static equilibrium (as the twin's state; the force total, in N): give both ``x1``
    and ``x2`` [m], or ``y`` = x1 − x2 [m], or ``force_N``, or both ``accel1`` and ``accel2``
    [m/s²] (in this order of preference where several are given). ``params``: the twin's
    parameters (its roll data serve the assumed splits, its contact law the force
    inversion). ``speed_mps``: the recorded surface speed (array at ``t_s`` or a number;
    default ``params.speed_mps``). ``start_s``: where the twin starts (default: the first
    sample time at which one delay of record, and the margins, lies before it); rounded up
    to a sample time. ``cutoff_Hz``: the noise filter's cut-off (default 6x the dominant
    frequency). ``lookahead_s``: record past the start the filter may use. ``refine_s``:
    record after the start over which the start state is refined (default
    :data:`DEFAULT_REFINE_S`, at least one delay; 0: none). ``interpolation``: "hermite"
    (default) or "linear" (for comparison only).
    Raises ValueError naming the value when the record is too short, not uniform, has
    non-finite values, or no usable signal is given.
    """
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1 or t.size < 16:
        raise ValueError(f"t_s must be a 1-D array of at least 16 sample times, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t_s has non-finite sample times")
    n = t.size
    dts = np.diff(t)
    fs = 1.0 / float(np.median(dts))
    if not (np.all(dts > 0) and np.max(np.abs(dts * fs - 1.0)) < 1e-3):
        raise ValueError(f"t_s is not uniform (steps {dts.min():.6g}..{dts.max():.6g} s): "
                         "the history needs a gap-free record at one sample rate")
    if interpolation not in ("hermite", "linear"):
        raise ValueError(f"interpolation = {interpolation!r} must be 'hermite' or 'linear'")
    if not (math.isfinite(lookahead_s) and lookahead_s >= 0):
        raise ValueError(f"lookahead_s = {lookahead_s!r} must be >= 0")
    sig = {k: _as_signal(k, v, n) for k, v in
           (("x1", x1), ("x2", x2), ("y", y), ("force_N", force_N), ("accel1", accel1), ("accel2", accel2))}
    if sig["x1"] is not None and sig["x2"] is not None:
        source = "displacements"
    elif sig["y"] is not None:
        source = "difference"
    elif sig["force_N"] is not None:
        source = "force"
    elif sig["accel1"] is not None and sig["accel2"] is not None:
        source = "accelerations"
    else:
        given = [k for k, v in sig.items() if v is not None]
        raise ValueError(f"no usable signal (given: {', '.join(given) or 'none'}): give x1 and x2, or y = x1 − x2, "
                         "or force_N, or accel1 and accel2")

    # speed and arc length σ(t) = ∫ v dt
    if speed_mps is None:
        v = np.full(n, params.speed_mps)
    else:
        v = np.array(np.broadcast_to(np.asarray(speed_mps, dtype=float), (n,)))
        if not (np.all(np.isfinite(v)) and np.all(v > 0)):
            raise ValueError("speed_mps must be finite and > 0 at every sample")
    sigma = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dts)])
    circ = params.cover_circumference_m

    revolutions = 2 if source == "force" else 1
    margin = DEFAULT_MARGIN_S
    assumed = []
    # the signal whose spectrum gives the dominant frequency (the nip mode's y where it can)
    if source == "displacements":
        probe = sig["x1"] - sig["x2"]
    elif source == "accelerations":
        probe = sig["accel1"] - sig["accel2"]
    else:
        probe = sig["y"] if source == "difference" else sig["force_N"]
    n_probe = min(n, max(64, int(round(fs * 1.5 * circ / v[0]))))
    f_dom = _dominant_Hz(probe[:n_probe], fs, params)
    if source == "accelerations":
        margin = max(margin, accel_margin_s(f_dom))

    # the first sample at which `revolutions` delays plus the margins lie behind it
    extra_arc = v[0] * (margin + (_INTEGRATOR_EXTRA_STEPS + 2) / fs)
    need = revolutions * circ + extra_arc
    if start_s is None:
        k0 = int(np.searchsorted(sigma, need))
    else:
        if not math.isfinite(start_s):
            raise ValueError(f"start_s = {start_s!r} must be finite")
        k0 = int(np.searchsorted(t, start_s - 1e-9 / fs))
        if k0 < n and sigma[k0] < need:
            raise ValueError(f"start_s = {start_s:g} s leaves {sigma[k0] / v[k0]:.4f} s of record before it; "
                             f"the history needs {revolutions} revolution(s) + margin = "
                             f"{need / v[min(k0, n - 1)]:.4f} s (start at or after "
                             f"{t[min(int(np.searchsorted(sigma, need)), n - 1)]:.4f} s)")
    if k0 >= n:
        raise ValueError(f"the record ({t[-1] - t[0]:.4f} s, {n} samples) is shorter than the history it must hold: "
                         f"{revolutions} revolution(s) of the cover ({circ:g} m at {v[0]:g} m/s = "
                         f"{revolutions * circ / v[0]:.4f} s) + margin {margin:.3f} s"
                         + ("" if start_s is None else f", before start_s = {start_s:g} s"))
    v_s = float(v[k0])
    # the delayed time at the start: σ(t_d) = σ(t_s) − C (docs/model.md eq. (10))
    t_d = float(np.interp(sigma[k0] - circ, sigma, t))
    delay = float(t[k0] - t_d)
    k_end = min(n, k0 + int(round(lookahead_s * fs)) + 1)
    # the part of the record the history needs, with 50 ms more before it for the filter's
    # edge (a start late in a long record, e.g. a restart every revolution, costs the same)
    kb = max(0, int(np.searchsorted(sigma, sigma[k0] - need - v[0] * _FILTER_PAD_S)) - 1)
    seg = slice(kb, k_end)
    ts = t[seg]
    i0 = k0 - kb                     # the start's index in the segment

    from scipy.interpolate import CubicSpline

    if source == "accelerations":
        f_lo, f_hi = ACCEL_BAND[0] * f_dom, min(ACCEL_BAND[1] * f_dom, CUTOFF_PER_RATE * fs)
        fc = f_hi
        x1f, v1f = _band_integrate(sig["accel1"][seg], fs, f_lo, f_hi)
        x2f, v2f = _band_integrate(sig["accel2"][seg], fs, f_lo, f_hi)
        yf = x1f - x2f
        assumed.append(f"displacements and velocities integrated from the accelerations in the band "
                       f"{f_lo:.1f}..{f_hi:.1f} Hz (frequency domain); the mean displacement and motion below "
                       f"{f_lo:.1f} Hz are not observable: taken as 0")
    else:
        fc = float(cutoff_Hz) if cutoff_Hz is not None else min(CUTOFF_PER_DOMINANT * f_dom, CUTOFF_PER_RATE * fs)
        if not (0 < fc < 0.5 * fs):
            raise ValueError(f"cutoff_Hz = {fc!r} must lie in (0, {0.5 * fs:g}) Hz (half the sample rate)")
        if source == "displacements":
            x1f = _lowpass(sig["x1"][seg], fs, fc)
            x2f = _lowpass(sig["x2"][seg], fs, fc)
            yf = x1f - x2f
        else:
            if source == "force":
                lag = int(round(delay * fs))
                ff = _lowpass(sig["force_N"][seg], fs, fc)
                yf = _penetration_from_force(ff, ts, fs, params, lag)
                assumed.append("x1 − x2 from the force by inverting the contact law (docs/model.md eq. (7)) "
                               "revolution by revolution, the static law (13) over the record's first revolution; "
                               "the history is the second revolution; where the force reads 0 the penetration "
                               "is not observable: taken as 0 (the contact edge)")
            else:
                yf = _lowpass(sig["y"][seg], fs, fc)
            omega = 2 * np.pi * f_dom
            r = _split_ratio(params, omega)
            yp = CubicSpline(ts, yf).derivative()(ts)
            x1f = r.real * yf + (r.imag / omega) * yp
            x2f = x1f - yf
            assumed.append(f"x1 and x2 split from x1 − x2 as the contact force drives the rolls (no free "
                           f"symmetric motion): x1 = r·y at the dominant {f_dom:.2f} Hz, r = H1/(H1 + H2) = "
                           f"{r.real:.4f}{r.imag:+.4f}i from the twin's roll masses, stiffnesses and damping")
        assumed.append(f"noise filtered by a zero-phase low-pass (Butterworth order 4, forwards and backwards) "
                       f"at {fc:.1f} Hz; velocities are the derivatives of the filtered signal")
        v1f = v2f = None

    y_s = CubicSpline(ts, yf)
    if v1f is None:
        s1, s2 = CubicSpline(ts, x1f), CubicSpline(ts, x2f)
        v1_0, v2_0 = float(s1(t[k0], 1)), float(s2(t[k0], 1))
    else:
        v1_0, v2_0 = float(v1f[i0]), float(v2f[i0])
    initial = (float(x1f[i0]), v1_0, float(x2f[i0]), v2_0)

    t_start = float(t[k0])
    sig_start = float(sigma[k0])
    sig_first = float(sigma[kb])
    y_vals = yf

    def to_time(theta):
        th = np.asarray(theta, dtype=float)
        if np.any(th > 1e-12) or np.any(sig_start + v_s * th < sig_first - 1e-9 * max(1.0, sig_start)):
            raise ValueError(f"past(theta): θ must lie in [{(sig_first - sig_start) / v_s:.6g}, 0] s "
                             "(the record kept before the start)")
        tt = np.interp(sig_start + v_s * th, sigma[seg], ts)
        scale = v_s / np.interp(tt, ts, v[seg])
        return tt, scale

    if interpolation == "hermite":
        def past(theta):
            tt, scale = to_time(theta)
            return y_s(tt), y_s(tt, 1) * scale
    else:
        def past(theta):
            tt, scale = to_time(theta)
            idx = np.clip(np.searchsorted(ts, tt, side="right") - 1, 0, ts.size - 2)
            slope = (y_vals[idx + 1] - y_vals[idx]) / (ts[idx + 1] - ts[idx])
            return np.interp(tt, ts, y_vals), slope * scale

    if refine_s is None:
        refine_s = max(DEFAULT_REFINE_S, delay)
    if refine_s > 0:
        k_r = min(n, k0 + 1 + int(round(refine_s * fs)))
        if k_r - k0 - 1 < 16:
            assumed.append("the state at the start is the filtered signal's (too little record after the start "
                           "to refine it)")
        else:
            meas = {"displacements": {"x1": sig["x1"], "x2": sig["x2"]}, "difference": {"y": sig["y"]},
                    "force": {"force": sig["force_N"]},
                    "accelerations": {"a1": sig["accel1"], "a2": sig["accel2"]}}[source]
            initial = refine_state(params.with_values(speed_mpm=v_s * 60.0), fs, initial, past,
                                      {k: m[k0 + 1:k_r] for k, m in meas.items()})
            assumed.append(f"the state at the start (x1, v1, x2, v2) refined by least squares: the twin over the "
                           f"{(k_r - k0 - 1) / fs:.3f} s after the start against the recorded "
                           f"{', '.join(meas)} (the filtered derivative alone carries the noise into the "
                           "velocities, which excite the rolls' free modes)")
    if speed_mps is not None and np.ptp(v[: k0 + 1]) > 1e-9 * v_s:
        assumed.append(f"the speed changed over the history ({v[:k0 + 1].min():.4g}..{v[:k0 + 1].max():.4g} m/s): "
                       f"the past laid on arc length (docs/model.md eq. (10)); delay at the start {delay:.5f} s")
    return RecordedHistory(past=past, initial=initial, start_s=t_start, start_index=k0, delay_s=delay,
                           speed_mps=v_s, source=source, cutoff_Hz=float(fc), dominant_Hz=f_dom,
                           assumed=assumed)


def twin_from_history(hist: RecordedHistory, params: NipParameters, sample_rate_Hz: float,
                      max_step_s: Optional[float] = None):
    """A :class:`~nip_twin.integrator.NipIntegrator` at ``params`` (its speed set to the
    history's start speed) started from ``hist``, with a step dividing the sample period so
    that its samples fall on the record's sample times from ``hist.start_s`` on
    (:func:`~nip_twin.integrator.sample_step`; ``record_every`` = steps per sample).
    Sample k of ``advance_steps(n × record_every)`` is at record time ``hist.start_s + (k + 1)/fs``."""
    from .integrator import DEFAULT_DT_S, NipIntegrator, sample_step

    if abs(params.speed_mps - hist.speed_mps) > 1e-12 * hist.speed_mps:
        params = params.with_values(speed_mpm=hist.speed_mps * 60.0)
    dt, every = sample_step(1.0 / sample_rate_Hz, DEFAULT_DT_S if max_step_s is None else max_step_s)
    return NipIntegrator(params, dt_s=dt, initial=hist.initial, past=hist.past, record_every=every)
