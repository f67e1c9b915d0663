"""Replay of a plant recording against the twin (``nip-twin replay BAG --x1 ... --force ...``;
docs/bags.md, "A plant recording, from inspection to report").

The signals come from :func:`nip_twin.bags.selection.load_selection` (any message type, by
topic and field, in stated units). Measured amplitude, frequency and growth rate come from
the batch damped-sinusoid fit (:func:`nip_twin.estimators.batch.estimate_modes`) of the
analysed signal over the record, or, where its dominant mode decays into the noise, over the
part where that mode stands above the noise (refitted there). The amplitude is the envelope
of the dominant mode's cluster (the fitted modes within :data:`CLUSTER_HZ` of it: one
vibration split into close poles by the fit) at the stated time, the end of the fit window;
from a velocity or acceleration it is turned into a displacement amplitude with the measured
frequency and growth rate (:func:`nip_twin.signals.displacement_amplitude`).

The twin runs at the recorded operating points (speed, load from their topics; thickness and
hold from the parameters), from the first recorded state where both displacements exist
(x and its velocity by a sinusoid fit at the measured frequency over the first
:data:`START_PERIODS` periods, or a cubic over 4 ms where the start holds several modes), else
from the x1 whose contact force equals the first recorded force, else (accelerations only)
not at all, which the report says. Prediction and regime are the monitor's
(:func:`nip_twin.monitor.predict`, :func:`nip_twin.monitor.classify`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Optional

import numpy as np

from .bags import BagError
from .bags.selection import Selection, load_selection
from .estimators.batch import estimate_modes
from .estimators import EstimatorConfig, OnlineVibrationEstimator
from .integrator import sample_step, simulate_sampled
from .monitor import Regime, Thresholds, classify, predict
from .params import NipParameters
from .signal_checks import force_unit_problem
from .signals import displacement_amplitude
from .twin_replay import ReplayReport, _kick_from_force, _rms, prediction_fields
from .web_marks import for_params as marks_for

__all__ = ["CLUSTER_HZ", "MAX_MODES", "START_PERIODS", "replay_plant", "measure"]

#: Fitted modes this close to the dominant one [Hz] count as one vibration.
CLUSTER_HZ = 1.0
#: Modes the batch fit may use: the nip mode and its nearest neighbours (6 cost ~5x the
#: time; on the test recordings the dominant mode's growth rate moved by < 0.005 1/s).
MAX_MODES = 3
#: Periods of the measured frequency the twin's initial state is fitted on.
START_PERIODS = 2.0
_SIGNAL_NAME = {"x1_minus_x2": "y", "x1": "x1", "force": "force"}


def _envelope(est, t: float) -> float:
    """|Σ A_k e^{σ_k u} e^{i(ω_k u + φ_k)}| over the dominant mode's cluster at time t."""
    m = est.dominant_mode
    z = 0j
    for q in est.modes:
        if abs(q.frequency_Hz - m.frequency_Hz) < CLUSTER_HZ:
            u = t - q.reference_time_s
            z += q.amplitude * math.exp(q.growth_rate_per_s * u) * np.exp(1j * (2 * math.pi * q.frequency_Hz * u
                                                                               + q.phase_rad))
    return float(abs(z))


def measure(t_s, x, sample_rate_Hz: float, band_Hz=(20.0, 300.0)) -> dict:
    """Batch estimate of one signal (module docstring): ``amplitude`` (signal units, at
    ``t_amplitude_s``), ``frequency_Hz``, ``growth_rate_per_s`` (with standard errors),
    ``window_s`` (the fitted span), ``estimate`` (the BatchEstimate); NaN where no mode
    stands above the noise."""
    nan = math.nan
    out = {"amplitude": nan, "t_amplitude_s": nan, "frequency_Hz": nan, "growth_rate_per_s": nan,
           "frequency_se_Hz": nan, "growth_rate_se_per_s": nan, "window_s": (float(t_s[0]), float(t_s[-1])),
           "estimate": None}
    kw = dict(sample_rate_Hz=sample_rate_Hz, freq_min_Hz=band_Hz[0], freq_max_Hz=band_Hz[1],
              max_modes=MAX_MODES)
    est = estimate_modes(t_s, x, **kw)
    m = est.dominant_mode
    if m is not None and m.growth_rate_per_s < 0 and m.above_noise_s[1] < t_s[-1] - 0.1 * (t_s[-1] - t_s[0]):
        keep = t_s <= m.above_noise_s[1]
        if keep.sum() > 200:
            est = estimate_modes(t_s[keep], x[keep], **kw)
            out["window_s"] = (float(t_s[0]), float(t_s[keep][-1]))
    m = est.dominant_mode
    out["estimate"] = est
    if m is None:
        return out
    t_a = out["window_s"][1]
    out.update(amplitude=_envelope(est, t_a), t_amplitude_s=t_a, frequency_Hz=m.frequency_Hz,
               growth_rate_per_s=m.growth_rate_per_s, frequency_se_Hz=m.frequency_se_Hz,
               growth_rate_se_per_s=m.growth_rate_se_per_s)
    return out


def _start_state(ps, fs, frequency_Hz, noise_std):
    """(x1, v1, x2, v2) at t = 0 and how they were found. Small starts in noise: each
    displacement fitted over the first :data:`START_PERIODS` periods of the measured
    frequency by c + a cos ωt + b sin ωt + d t (x(0) = c + a, v(0) = ωb + d), kept while its
    residual stays within twice the fit's noise ``noise_std``; a start made of several modes
    (a kick) fits no single sinusoid: then a cubic (Savitzky–Golay) over the first 4 ms."""
    from scipy.signal import savgol_filter

    if math.isfinite(frequency_Hz) and frequency_Hz > 0:
        w = 2 * math.pi * frequency_Hz
        keep = ps.t_s <= START_PERIODS / frequency_Hz
        u = ps.t_s[keep]
        basis = np.column_stack([np.ones_like(u), np.cos(w * u), np.sin(w * u), u])
        st, res = [], []
        for x in (ps.x1[keep], ps.x2[keep]):
            coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
            c, a, b, d = coef
            st += [float(c + a), float(w * b + d)]
            res.append(float(np.std(x - basis @ coef)))
        if max(res) <= 2.0 * noise_std:
            return tuple(st), f"fitted by a sinusoid at the measured frequency over the first {START_PERIODS:g} periods"
    n = max(7, int(round(0.004 * fs)) | 1)
    h = float(np.median(np.diff(ps.t_s[:n])))
    st = []
    for x in (ps.x1[:n], ps.x2[:n]):
        st += [float(savgol_filter(x, n, 3, mode="interp")[0]),
               float(savgol_filter(x, n, 3, deriv=1, delta=h, mode="interp")[0])]
    return tuple(st), f"fitted by a cubic over the first {n} samples (several modes at the start)"


def _check_force_level(path, ps, params: NipParameters) -> None:
    """The recorded force's mean against the twin's static force: far off is a unit or
    field mistake (:func:`nip_twin.signal_checks.force_unit_problem`, as the live monitor)."""
    if ps.force is None:
        return
    c = next(c for c in ps.channels if c.role == "force")
    problem = force_unit_problem(f"topic {c.ref.topic!r} field {c.ref.field!r}", float(np.mean(ps.force)),
                                 c.unit, params.static_force_N)
    if problem:
        raise BagError(path, problem + " (--force-unit / --unit)")


def replay_plant(path, selection: Selection, base_params: Optional[NipParameters] = None,
                 thresholds: Thresholds = Thresholds(), band_Hz=(20.0, 300.0), keep_traces: bool = False):
    """Replay a plant recording (module docstring); returns a
    :class:`~nip_twin.twin_replay.ReplayReport` (and the traces if ``keep_traces``)."""
    ps = load_selection(path, selection)
    base = base_params or NipParameters.default()
    notes = list(ps.chosen) + list(ps.notes)
    fs = ps.sample_rate_Hz
    t, sig = ps.t_s, ps.value
    dur = float(t[-1])
    first = {k: v for ts, c in ps.op_changes if ts <= 0.0 for k, v in c.items()}
    try:
        params0 = base.with_values(**first) if first else base
    except ValueError as exc:
        raise BagError(path, f"recorded operating point {first} does not fit the twin: {exc}") from None
    _check_force_level(path, ps, params0)
    if not ps.op_changes:
        notes.append(f"no speed or operating-point topic: the twin runs at the given parameters "
                     f"({base.speed_mps * 60:g} m/min, {base.thickness_m * 1e3:g} mm, hold {base.hold})")
    notes.append(f"thickness {params0.thickness_m * 1e3:g} mm and hold '{params0.hold}' from the parameters"
                 if "thickness_mm" not in first else "thickness from the operating-point topic")

    c0 = time.perf_counter()
    meas = measure(t, sig, fs, band_Hz)
    est_s = time.perf_counter() - c0
    amp = meas["amplitude"]
    if ps.derivative:
        amp = displacement_amplitude(amp, meas["frequency_Hz"], meas["growth_rate_per_s"], ps.derivative)
        notes.append(f"amplitude: the measured {('velocity', 'acceleration')[ps.derivative - 1]} amplitude "
                     f"{meas['amplitude']:.4g} {('m/s', 'm/s^2')[ps.derivative - 1]} divided by |λ|^{ps.derivative} "
                     f"(f = {meas['frequency_Hz']:.3f} Hz, σ = {meas['growth_rate_per_s']:+.3f} 1/s): a displacement")
    if meas["estimate"] is None or not meas["estimate"].valid:
        notes.append("no mode above the noise in the band: amplitude, frequency and growth rate not measured")
    else:
        w = meas["window_s"]
        notes.append(f"measured by the batch damped-sinusoid fit over t = {w[0]:.3f}..{w[1]:.3f} s "
                     f"(f ± {meas['frequency_se_Hz']:.2g} Hz, σ ± {meas['growth_rate_se_per_s']:.2g} 1/s, "
                     f"amplitude at t = {meas['t_amplitude_s']:.3f} s)")

    # the twin at the recorded operating points
    dt, every = sample_step(1.0 / fs)
    tw = None
    if ps.x1 is not None and ps.x2 is not None:
        est = meas["estimate"]
        initial, how = _start_state(ps, fs, meas["frequency_Hz"], est.noise_std if est is not None else 0.0)
        start = (f"twin from the first recorded state: x1, x2 and their velocities {how}, held over the past "
                 "revolution; t = 0 at the first sample")
    elif ps.force is not None and ps.derivative == 0:
        k = _kick_from_force(params0, float(ps.force[0]), dt, every)
        initial = (k, 0.0, 0.0, 0.0)
        start = (f"twin from x1 = {k:.4g} m at rest (its contact force equals the first recorded force), held "
                 "over the past revolution; t = 0 at the first sample")
    else:
        initial = None
        start = ("twin not re-simulated: no recorded state (a single displacement or accelerations only); "
                 "residuals not compared")
    if initial is not None:
        changes, q = [], params0
        for ts, c in (e for e in ps.op_changes if e[0] > 0.0):    # each change on top of the last
            try:
                q = q.with_values(**c)
            except ValueError as exc:
                notes.append(f"operating point at t = {ts:.3f} s not applied: {exc}")
                continue
            changes.append((int(round(ts * fs)), q))
        run, p_end, not_applied = simulate_sampled(params0, fs, int(round(dur * fs)) + 1, initial, changes)
        notes += not_applied
        tw = {f: getattr(run, f) for f in ("t", "x1", "x2", "force")}
    p_last = p_end if tw is not None else params0.with_values(
        **{k: v for _, c in ps.op_changes for k, v in c.items()}) if ps.op_changes else params0

    nan = math.nan
    x_res = f_res = np.zeros(0)
    twin_meas = {"amplitude": nan, "frequency_Hz": nan, "growth_rate_per_s": nan}
    twin_sig = None
    if tw is not None:
        def at(ts):
            idx = np.rint(ts * fs).astype(np.int64)
            ok = (idx >= 0) & (idx < tw["t"].size)
            return idx, ok
        if ps.x1 is not None:
            idx, ok = at(t)
            x_res = ps.x1[ok] - tw["x1"][idx[ok]]
        if ps.force is not None:
            idx, ok = at(ps.force_t_s)
            f_res = ps.force[ok] - tw["force"][idx[ok]]
        twin_sig = {"x1_minus_x2": tw["x1"] - tw["x2"], "x1": tw["x1"], "force": tw["force"]}[ps.signal]
        w = meas["window_s"]
        keep = (tw["t"] >= w[0]) & (tw["t"] <= w[1])
        try:
            twin_meas = measure(tw["t"][keep], twin_sig[keep], fs, band_Hz)
        except ValueError as exc:
            notes.append(f"twin not measured: {exc}")

    # the monitor's prediction and question
    signal = ps.signal
    try:
        pred = predict(p_last)
    except Exception as exc:  # noqa: BLE001 - reported; the measurement still stands
        pred = None
        notes.append(f"no prediction at this operating point: {type(exc).__name__}: {exc}")
    online = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    online.update_block(t, sig)
    est_end = online.estimate()
    if ps.derivative:
        est_end = dataclasses.replace(est_end, amplitude=displacement_amplitude(
            est_end.amplitude, est_end.frequency_Hz, est_end.growth_rate_per_s, ps.derivative))
    f_rec = ps.force
    lost = bool(f_rec is not None and np.any(f_rec <= 0.0)
                and est_end.last_time - ps.force_t_s[f_rec <= 0.0][-1] <= thresholds.contact_lost_hold_s)
    m_regime, m_reason = classify(est_end, pred, signal, lost, thresholds)
    p_regime = "unknown" if pred is None else ("stable" if pred.stable else "unstable")
    agree = (p_regime == "stable" and m_regime in (Regime.STABLE, Regime.STABLE_NEAR_CYCLE)) or \
            (p_regime == "unstable" and m_regime in (Regime.GROWING, Regime.LIMIT_CYCLE, Regime.CONTACT_LOST))
    f_dev = _rms(f_rec - np.mean(f_rec)) if f_rec is not None else nan
    rep = ReplayReport(
        path=str(path), signal=_SIGNAL_NAME[signal], samples=int(t.size), duration_s=dur, sample_rate_Hz=fs,
        speed_mpm=p_last.speed_mps * 60.0, thickness_mm=p_last.thickness_m * 1e3,
        operating_points=len(ps.op_changes), operating_point_source="recording" if ps.op_changes else "parameters",
        twin_start=start, rms_x1_residual_m=_rms(x_res) if x_res.size else nan,
        rms_x1_m=_rms(ps.x1) if ps.x1 is not None else nan,
        rms_force_residual_N=_rms(f_res) if f_res.size else nan, rms_force_dev_N=f_dev,
        max_abs_x1_residual_m=float(np.max(np.abs(x_res))) if x_res.size else nan,
        max_abs_force_residual_N=float(np.max(np.abs(f_res))) if f_res.size else nan,
        measured_amplitude=amp, twin_amplitude=twin_meas["amplitude"],
        measured_frequency_Hz=meas["frequency_Hz"], twin_frequency_Hz=twin_meas["frequency_Hz"],
        measured_frequency_linear_Hz=meas["frequency_Hz"],
        measured_growth_rate_per_s=meas["growth_rate_per_s"], twin_growth_rate_per_s=twin_meas["growth_rate_per_s"],
        **prediction_fields(pred, signal),
        predicted_regime=p_regime, measured_regime=Regime.NAMES[m_regime], measured_regime_reason=m_reason,
        regime_agreement=bool(agree), monitor_regime="", estimator_seconds=est_s, notes=notes,
        web_marks=marks_for(p_last, meas["frequency_Hz"], meas["frequency_se_Hz"]).as_dict())
    if not keep_traces:
        return rep
    traces = {"t": t, "meas": sig, "t_twin": tw["t"] if tw else t, "twin": twin_sig if tw else np.full(t.size, nan),
              "measurement": meas, "twin_measurement": twin_meas, "signals": ps}
    return rep, traces
