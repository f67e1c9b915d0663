"""Offline replay of a recording against the twin: the monitor's question asked of a whole
record (``nip-twin replay BAG``; docs/bags.md, "Offline replay against the twin").

The recording is read through :mod:`nip_twin.bags` (:func:`~nip_twin.bags.load_recording`),
the online estimators run over it (block path), the twin is re-simulated at the recorded
operating point(s) from the first recorded state, and the residuals (recorded − twin, x1 [m]
and contact force [N]) are reported beside measured vs twin vs predicted amplitude, frequency
[Hz] and growth rate [1/s]. The measured growth rate and frequency are the batch estimator's
(:func:`nip_twin.estimators.estimate_modes`, a damped-sinusoid fit with standard errors) over
the linear phase of the record, and the report says which mode it followed (frequency, growth,
amplitude, SNR, whether it is the twin's nip mode); the amplitude at the end and the regime
are the online estimator's, as the live monitor sees them. The prediction and the regime are
the monitor's own (:func:`nip_twin.monitor.predict`, :func:`nip_twin.monitor.classify`), so the
replay and the live monitor answer the same way at the same point.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Iterable, Optional

import numpy as np

from .bags import FORCE_TYPE, OP_TYPE, BagError, BagReader, OperatingPointRecord, load_recording
from .estimators import EstimatorConfig, OnlineVibrationEstimator, estimate_modes
from .integrator import NipIntegrator, sample_step, simulate_sampled
from .monitor import Regime, Thresholds, classify, operating_point_mismatch, predict
from .params import NipParameters
from .web_marks import for_params as marks_for

__all__ = ["ReplayReport", "replay_against_twin", "format_report", "plot_replay", "residuals_table",
           "prediction_fields"]


def prediction_fields(pred, signal: str) -> dict:
    """The :class:`ReplayReport` fields taken from the monitor's prediction (None: failed),
    amplitudes in the units of ``signal``. ``limit_cycle`` says what the predicted cycle is to
    the reader: 'stable cycle (attractor)', 'unstable cycle (threshold)' or 'none'."""
    nan = math.nan
    if pred is None:
        return dict(predicted_growth_rate_per_s=nan, predicted_frequency_Hz=nan, predicted_limit_cycle_amplitude=nan,
                    limit_cycle="none", limit_cycle_x1_m=nan, limit_cycle_extrapolated=False,
                    limit_cycle_source="none", stable_limit_cycle_amplitude=nan)
    cyc = pred.cycle_amplitude(signal)
    attractor = pred.cycle_orbit_stable if pred.cycle_orbit_stable is not None else pred.cycle_kind == "supercritical"
    text = "none" if not math.isfinite(cyc) else ("stable cycle (attractor)" if attractor
                                                  else "unstable cycle (threshold)")
    return dict(predicted_growth_rate_per_s=pred.growth_rate_per_s, predicted_frequency_Hz=pred.frequency_Hz,
                predicted_limit_cycle_amplitude=cyc, limit_cycle=text, limit_cycle_x1_m=pred.cycle_amplitude_x1_m,
                limit_cycle_extrapolated=bool(pred.cycle_extrapolated), limit_cycle_source=pred.cycle_source,
                stable_limit_cycle_amplitude=pred.stable_cycle_amplitude(signal))


@dataclass
class ReplayReport:
    """Offline replay of a recording against the twin (SI units; see docs/bags.md)."""

    path: str
    signal: str                       # estimators' input: 'y' (= x1 - x2, m) or 'force' (N)
    samples: int
    duration_s: float
    sample_rate_Hz: float
    speed_mpm: float
    thickness_mm: float
    operating_points: int
    operating_point_source: str       # 'recording' or 'parameters'
    twin_start: str                   # how the twin was started / aligned
    rms_x1_residual_m: float          # RMS of x1 (recorded) - x1 (twin); NaN without x1
    rms_x1_m: float                   # RMS of the recorded x1
    rms_force_residual_N: float       # RMS of force (recorded) - force (twin); NaN without force
    rms_force_dev_N: float            # RMS of the recorded force minus its mean
    max_abs_x1_residual_m: float
    max_abs_force_residual_N: float
    measured_amplitude: float         # final valid online amplitude of the signal (m or N)
    twin_amplitude: float
    measured_frequency_Hz: float      # final valid online frequency
    twin_frequency_Hz: float
    measured_frequency_linear_Hz: float   # batch fit's dominant mode over the linear phase
    measured_growth_rate_per_s: float  # the same mode's growth rate (batch fit, linear phase)
    twin_growth_rate_per_s: float      # the batch fit on the twin's signal over the same window
    predicted_growth_rate_per_s: float   # Re λ
    predicted_frequency_Hz: float        # Im λ / 2π
    predicted_limit_cycle_amplitude: float   # in signal units; NaN where no cycle (Prediction.cycle_amplitude)
    limit_cycle: str                  # 'stable cycle (attractor)', 'unstable cycle (threshold)' or 'none'
    limit_cycle_x1_m: float           # the same cycle as an x1 amplitude (Prediction.cycle_amplitude_x1_m)
    limit_cycle_extrapolated: bool    # no computed branch reaches the point (Prediction.cycle_extrapolated)
    predicted_regime: str             # 'stable' / 'unstable' ('unknown' if the prediction failed)
    measured_regime: str              # monitor.classify at the end of the recording: a Regime name
    measured_regime_reason: str       # classify's reason
    regime_agreement: bool
    monitor_regime: str               # last regime the recorded monitor reported (Regime name), '' if none
    estimator_seconds: float          # wall time of the estimator pass
    notes: list
    measured_frequency_se_Hz: float = math.nan       # standard errors of the batch fit
    measured_growth_rate_se_per_s: float = math.nan
    mode: dict = field(default_factory=dict)   # the mode followed: see _mode_report
    limit_cycle_source: str = ""      # 'orbit', 'normal form' or 'none' (Prediction.cycle_source)
    stable_limit_cycle_amplitude: float = math.nan   # signal units: the stable cycle (bistable at a stable point)
    web_marks: dict = field(default_factory=dict)   # barring on the web at the measured frequency (web_marks.for_params)

    def as_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


def _rms(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


def _params_for(op: OperatingPointRecord, base: NipParameters) -> NipParameters:
    p = base.with_values(speed_mpm=op.speed_mps * 60.0, thickness_mm=op.thickness_m * 1e3,
                         hold=op.held if op.held in ("load", "penetration") else base.hold)
    return p


def _kick_from_force(params, force0_N: float, dt: float, every: int) -> float:
    """x1 at rest (constant past) whose contact force equals ``force0_N`` (secant steps from
    the linear estimate; bounded to |x1| < half the static penetration)."""
    n0 = params.static_force_N
    lim = 0.5 * params.penetration_m

    def f(k):
        return float(NipIntegrator(params, dt_s=dt, initial=(k, 0.0, 0.0, 0.0),
                                   record_every=every).current_sample().force[0]) - force0_N

    k0, k1 = 0.0, 1e-7
    f0, f1 = n0 - force0_N, f(k1)
    for _ in range(8):
        if f1 == f0:
            break
        k2 = min(max(k1 - f1 * (k1 - k0) / (f1 - f0), -lim), lim)
        k0, f0, k1 = k1, f1, k2
        f1 = f(k1)
        if abs(f1) <= 1e-9 * max(abs(force0_N), 1.0):
            break
    return k1


def replay_against_twin(path, base_params: Optional[NipParameters] = None,
                        topics: Optional[Iterable[str]] = None, kick_m: Optional[float] = None,
                        thresholds: Thresholds = Thresholds(), keep_traces: bool = False):
    """Run the online estimators over a recording (block path, as fast as possible),
    re-simulate the twin at the recorded operating point(s) and compare.

    Alignment: the twin's t = 0 is the first recorded sample (its header stamp); the twin is
    sampled at the recording's rate and recorded sample i is compared with twin sample
    round((t_i - t_0) fs). With a displacement recording the twin starts from the first
    recorded state (x1, v1, x2, v2) held constant over the past revolution (exactly the
    simulator's own start when the recording begins with its first sample); with a force-only
    recording from x1 = ``kick_m`` at rest, by default the x1 whose contact force equals the
    first recorded force (again exact for a recording of the simulator from its start).
    Operating points: every OperatingPoint message applies from its stamp on
    (``NipIntegrator.set_parameters``); without any, ``base_params`` (default parameters).

    Prediction and regime are the monitor's (:mod:`nip_twin.monitor`): :func:`~nip_twin.monitor.predict`
    at the last operating point (Re λ, Im λ, the limit cycle of :func:`~nip_twin.monitor.limit_cycle_at`),
    and :func:`~nip_twin.monitor.classify` of the recorded signal's estimate at its end with
    ``thresholds``; contact counts as lost where the recorded contact force is ≤ 0 (what the
    simulator's ``contact_lost`` flag says).

    Returns a :class:`ReplayReport` (and the traces for plotting if ``keep_traces``)."""
    rec = load_recording(path, topics)
    base = base_params or NipParameters.default()
    notes = list(rec.chosen) + list(rec.problems)     # what the choice by type read, then problems
    has_x = rec.t_state.size > 0
    if has_x:
        t_meas = rec.t_state
        sig_name = "y"   # x1 - x2: the nip (antisymmetric) mode, decoupled for identical rolls
    else:
        t_meas = rec.t_force
        sig_name = "force"
    if t_meas.size < 10:
        raise BagError(path, f"holds only {t_meas.size} nip samples: too few to replay")
    order = np.argsort(t_meas, kind="stable")
    if np.any(order != np.arange(order.size)):
        notes.append("samples were not in stamp order: sorted by stamp")
    dts = np.diff(t_meas[order])
    pos = dts[dts > 0]
    if pos.size == 0:
        raise BagError(path, "all sample stamps are equal: no sample rate")
    fs = float(1.0 / np.median(pos))
    fs = float(round(fs)) if abs(fs - round(fs)) < 1e-6 * fs else fs
    t0 = float(t_meas[order[0]])
    dur = float(t_meas[order[-1]] - t0)

    # operating points
    ops = sorted(rec.operating_points, key=lambda o: o.t_s)
    if ops:
        src = "recording"
        params0 = _params_for(ops[0], base)
        bad = operating_point_mismatch(params0, ops[0].delay_s, ops[0].nominal_force_N)
        if bad:
            notes.append("the recorded operating point does not match the twin's parameters: "
                         + "; ".join(bad) + ": pass the plant's parameters (--config)")
    else:
        src = "parameters"
        params0 = base
        notes.append("no operating_point messages: the twin runs at the given parameters "
                     f"({base.speed_mps * 60:g} m/min, {base.thickness_m * 1e3:g} mm)")

    # twin
    dt, every = sample_step(1.0 / fs)
    if has_x:
        i0 = order[0]
        initial = (float(rec.x1[i0]), float(rec.v1[i0]), float(rec.x2[i0]), float(rec.v2[i0]))
        start = ("twin from the first recorded state (x1, v1, x2, v2) with that state held over "
                 "the past revolution; t = 0 at the first sample's stamp")
    else:
        if kick_m is None:
            k = _kick_from_force(params0, float(rec.force[order[0]]), dt, every)
            how = "fitted to the first recorded force"
        else:
            k, how = float(kick_m), "given"
        initial = (k, 0.0, 0.0, 0.0)
        start = (f"force-only recording: twin from x1 = {k:.4g} m ({how}) at rest with that state "
                 "held over the past revolution; t = 0 at the first sample's stamp")
    changes = []
    for o in ops[1:]:
        try:
            changes.append((int(round((o.t_s - t0) * fs)), _params_for(o, base)))
        except ValueError as exc:
            notes.append(f"operating point at t = {o.t_s - t0:.3f} s not applied: {exc}")
    run, p_end, not_applied = simulate_sampled(params0, fs, int(round(dur * fs)) + 1, initial, changes)
    notes += not_applied
    tw = {f: getattr(run, f) for f in ("t", "x1", "x2", "force")}
    n_twin = tw["t"].size

    def twin_at(t):
        idx = np.rint((t - t0) * fs).astype(np.int64)
        ok = (idx >= 0) & (idx < n_twin)
        return idx, ok

    x_res = f_res = np.zeros(0)
    if has_x:
        idx, ok = twin_at(rec.t_state)
        x_res = rec.x1[ok] - tw["x1"][idx[ok]]
        f_res = rec.force_state[ok] - tw["force"][idx[ok]]
        rms_x = _rms(rec.x1)
        f_rec = rec.force_state
    else:
        rms_x = math.nan
        f_rec = rec.force
    if not has_x or rec.t_force.size:
        if rec.t_force.size and not has_x:
            idx, ok = twin_at(rec.t_force)
            f_res = rec.force[ok] - tw["force"][idx[ok]]
    rms_fdev = _rms(f_rec - np.mean(f_rec)) if f_rec.size else math.nan

    # estimators (block path), on the recording and on the twin
    cfg = EstimatorConfig(sample_rate_Hz=fs)
    meas_sig = (rec.x1 - rec.x2)[order] if has_x else rec.force[order]
    twin_sig = (tw["x1"] - tw["x2"]) if has_x else tw["force"]
    t_sorted = t_meas[order]
    est_m = OnlineVibrationEstimator(cfg)
    c0 = time.perf_counter()
    tr_m = est_m.update_block(t_sorted - t0, meas_sig, trace=True)
    est_s = time.perf_counter() - c0
    tr_t = OnlineVibrationEstimator(cfg).update_block(tw["t"], twin_sig, trace=True)

    # the monitor's prediction at the (last) operating point
    signal = "x1_minus_x2" if has_x else "force"
    p_last = p_end
    try:
        pred = predict(p_last)
    except Exception as exc:  # noqa: BLE001 - reported, the residuals still stand
        pred = None
        notes.append(f"no prediction at this operating point: {type(exc).__name__}: {exc}")
    nan = math.nan
    pf = prediction_fields(pred, signal)
    re_l, f_l = pf["predicted_growth_rate_per_s"], pf["predicted_frequency_Hz"]
    cyc_amp, cyc_kind = pf["predicted_limit_cycle_amplitude"], pf["limit_cycle"]
    if pred is not None and pred.cycle_extrapolated:
        notes.append(f"limit cycle: {pred.cycle_meaning}")

    def final(tr, attr, valid):
        v = getattr(tr, attr)[getattr(tr, valid)]
        return float(v[-1]) if v.size else math.nan

    m_amp, m_f = final(tr_m, "amplitude", "amplitude_valid"), final(tr_m, "frequency_Hz", "frequency_valid")
    if not tr_m.growth_rate_valid.any():
        notes.append("the online growth rate never became valid (recording shorter than the "
                     "estimator's warm-up, about 1.5 s, or under the noise)")
    # batch fit over the linear phase (where the linearisation, λ, applies): up to where the
    # online amplitude first reaches LINEAR_FRACTION of a predicted stable cycle (else the
    # whole record)
    j = t_sorted.size
    if math.isfinite(cyc_amp) and cyc_kind.startswith("stable"):
        big = tr_m.amplitude_valid & (tr_m.amplitude >= LINEAR_FRACTION * cyc_amp)
        if big.any():
            j = int(np.argmax(big))
    fit_m = _batch_fit(t_sorted[:j] - t0, meas_sig[:j], cfg, notes, "recorded")
    fit_t = _batch_fit(tw["t"][:j], twin_sig[:j], cfg, [], "twin")
    mode = _mode_report(fit_m, f_l, re_l)
    dm = fit_m.dominant_mode if fit_m is not None else None
    tm = fit_t.dominant_mode if fit_t is not None else None
    # the monitor's question at the end of the recording
    est_end = est_m.estimate()
    lost_t = (t_sorted - t0)[f_rec[order] <= 0.0]
    lost = bool(lost_t.size and est_end.last_time - lost_t[-1] <= thresholds.contact_lost_hold_s)
    m_regime, m_reason = classify(est_end, pred, signal, lost, thresholds)
    p_regime = "unknown" if pred is None else ("stable" if pred.stable else "unstable")
    agree = (p_regime == "stable" and m_regime in (Regime.STABLE, Regime.STABLE_NEAR_CYCLE)) or \
            (p_regime == "unstable" and m_regime in (Regime.GROWING, Regime.LIMIT_CYCLE, Regime.CONTACT_LOST))
    mon = Regime.NAMES.get(rec.status[-1]["regime"], str(rec.status[-1]["regime"])) if rec.status else ""
    rep = ReplayReport(
        path=str(path), signal=sig_name, samples=int(t_meas.size), duration_s=dur,
        sample_rate_Hz=fs, speed_mpm=p_last.speed_mps * 60.0, thickness_mm=p_last.thickness_m * 1e3,
        operating_points=len(ops), operating_point_source=src, twin_start=start,
        rms_x1_residual_m=_rms(x_res) if has_x else math.nan, rms_x1_m=rms_x,
        rms_force_residual_N=_rms(f_res) if f_res.size else math.nan, rms_force_dev_N=rms_fdev,
        max_abs_x1_residual_m=float(np.max(np.abs(x_res))) if x_res.size else math.nan,
        max_abs_force_residual_N=float(np.max(np.abs(f_res))) if f_res.size else math.nan,
        measured_amplitude=m_amp, twin_amplitude=final(tr_t, "amplitude", "amplitude_valid"),
        measured_frequency_Hz=m_f, twin_frequency_Hz=final(tr_t, "frequency_Hz", "frequency_valid"),
        measured_frequency_linear_Hz=dm.frequency_Hz if dm else nan,
        measured_growth_rate_per_s=dm.growth_rate_per_s if dm else nan,
        twin_growth_rate_per_s=tm.growth_rate_per_s if tm else nan,
        measured_frequency_se_Hz=dm.frequency_se_Hz if dm else nan,
        measured_growth_rate_se_per_s=dm.growth_rate_se_per_s if dm else nan, mode=mode, **pf,
        predicted_regime=p_regime, measured_regime=Regime.NAMES[m_regime],
        measured_regime_reason=m_reason, regime_agreement=bool(agree),
        monitor_regime=mon, estimator_seconds=est_s, notes=notes,
        web_marks=marks_for(p_last, dm.frequency_Hz if dm else m_f, dm.frequency_se_Hz if dm else nan).as_dict())
    if keep_traces:
        traces = {"t": t_sorted - t0, "meas": meas_sig, "t_twin": tw["t"], "twin": twin_sig,
                  "trace_meas": tr_m, "trace_twin": tr_t,
                  "force_t": (rec.t_state - t0) if has_x else (rec.t_force - t0),
                  "force_meas": f_rec, "force_twin_t": tw["t"], "force_twin": tw["force"]}
        return rep, traces
    return rep


def _batch_fit(t, x, cfg: EstimatorConfig, notes: list, what: str):
    """:func:`~nip_twin.estimators.estimate_modes` of a window in the estimators' band, or None
    (with a note) where the window cannot be fitted."""
    if t.size < 32:
        notes.append(f"no batch fit of the {what} signal: {t.size} samples in the linear phase")
        return None
    try:
        return estimate_modes(t, x, sample_rate_Hz=cfg.sample_rate_Hz, freq_min_Hz=cfg.freq_min_Hz,
                              freq_max_Hz=cfg.freq_max_Hz)
    except ValueError as exc:
        notes.append(f"no batch fit of the {what} signal: {exc}")
        return None


#: The batch fit's window ends where the amplitude reaches this fraction of a predicted stable
#: cycle: the normal form's saturation dA/dt = σA(1 − A²/A_c²) slows the growth by ≤ 1 % there
#: (at 0.3 already by 9 %, which a fit weighting the largest samples most would read).
LINEAR_FRACTION = 0.1

#: A followed mode is the twin's nip mode when its frequency is within this of Im λ/2π [Hz]
NIP_MODE_TOLERANCE_HZ = 1.0


def _mode_report(fit, f_pred_Hz: float, re_pred_per_s: float) -> dict:
    """The mode the replay followed (the batch fit's dominant mode) as a JSON-ready dict (SI;
    None for what is not defined): frequency_Hz, growth_rate_per_s, amplitude (at the window's
    start) and their standard errors, snr_dB, above_noise_s, the window, modes_found, noise_std,
    and nip_mode: the mode is the one of the fit nearest Im λ/2π and within
    NIP_MODE_TOLERANCE_HZ of it (the twin's rightmost root; NaN prediction: None)."""
    def num(v):
        return float(v) if v is not None and math.isfinite(v) else None

    if fit is None:
        return {}
    out = {"window_s": [num(fit.t_start_s), num(fit.t_end_s)], "modes_found": len(fit.modes),
           "noise_std": num(fit.noise_std)}
    m = fit.dominant_mode
    if m is None:
        out["nip_mode"] = False
        out["text"] = "no mode above the noise"
        return out
    nearest = min(fit.modes, key=lambda k: abs(k.frequency_Hz - f_pred_Hz)) if math.isfinite(f_pred_Hz) else None
    nip = None if nearest is None else bool(nearest is m and abs(m.frequency_Hz - f_pred_Hz)
                                            <= NIP_MODE_TOLERANCE_HZ)
    out.update(frequency_Hz=num(m.frequency_Hz), frequency_se_Hz=num(m.frequency_se_Hz),
               growth_rate_per_s=num(m.growth_rate_per_s), growth_rate_se_per_s=num(m.growth_rate_se_per_s),
               amplitude=num(m.amplitude), amplitude_se=num(m.amplitude_se), snr_dB=num(m.snr_dB),
               above_noise_s=[num(v) for v in m.above_noise_s], nip_mode=nip)
    what = {True: "the twin's nip mode", False: "NOT the twin's nip mode", None: "no prediction to compare"}[nip]
    out["text"] = (f"{m.frequency_Hz:.4f} ± {m.frequency_se_Hz:.2g} Hz, {m.growth_rate_per_s:+.4f} ± "
                   f"{m.growth_rate_se_per_s:.2g} 1/s, amplitude {m.amplitude:.4g} ± {m.amplitude_se:.2g}, "
                   f"SNR {m.snr_dB:.1f} dB: {what}"
                   + (f" (Im λ/2π {f_pred_Hz:.4f} Hz, Re λ {re_pred_per_s:+.4f} 1/s)" if nip is not None else "")
                   + f"; {len(fit.modes)} mode(s) found")
    return out


def format_report(r: ReplayReport) -> str:
    u = "N" if r.signal == "force" else "m"
    g = lambda v, f=".4g": "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, f)  # noqa: E731
    lines = [
        f"recording {r.path}: {r.samples} samples over {r.duration_s:.3f} s at {r.sample_rate_Hz:g} Hz "
        f"(signal {r.signal})",
        f"operating point ({r.operating_point_source}, {r.operating_points} message(s)): "
        f"{r.speed_mpm:g} m/min, {r.thickness_mm:g} mm",
        f"alignment: {r.twin_start}",
        f"residual RMS x1: {g(r.rms_x1_residual_m)} m (recorded x1 RMS {g(r.rms_x1_m)} m; "
        f"max |res| {g(r.max_abs_x1_residual_m)} m)",
        f"residual RMS force: {g(r.rms_force_residual_N)} N (recorded force deviation RMS "
        f"{g(r.rms_force_dev_N)} N; max |res| {g(r.max_abs_force_residual_N)} N)",
        f"amplitude ({u}): measured {g(r.measured_amplitude)}, twin {g(r.twin_amplitude)}, "
        f"predicted cycle {g(r.predicted_limit_cycle_amplitude)} ({r.limit_cycle}"
        + (f", x1 {g(r.limit_cycle_x1_m)} m" if math.isfinite(r.limit_cycle_x1_m) else "")
        + (f", {r.limit_cycle_source}" if r.limit_cycle_source not in ("", "none") else "")
        + f"{', extrapolated' if r.limit_cycle_extrapolated else ''})"
        + (f", coexisting stable cycle {g(r.stable_limit_cycle_amplitude)}"
           if r.limit_cycle.startswith("unstable") and math.isfinite(r.stable_limit_cycle_amplitude) else ""),
        f"frequency (Hz): measured {g(r.measured_frequency_Hz, '.3f')} at the end, "
        f"{g(r.measured_frequency_linear_Hz, '.3f')} in the linear phase; twin {g(r.twin_frequency_Hz, '.3f')} "
        f"at the end; Im λ/2π {g(r.predicted_frequency_Hz, '.3f')}",
        f"growth rate (1/s, linear phase): measured {g(r.measured_growth_rate_per_s, '+.4f')} ± "
        f"{g(r.measured_growth_rate_se_per_s, '.2g')}, twin "
        f"{g(r.twin_growth_rate_per_s, '+.4f')}, Re λ {g(r.predicted_growth_rate_per_s, '+.4f')}",
        "mode followed (batch fit over t = "
        + (f"{g(r.mode['window_s'][0], '.3f')} … {g(r.mode['window_s'][1], '.3f')} s): {r.mode['text']}"
           if r.mode else "none): no batch fit"),
        f"regime: predicted {r.predicted_regime}, measured {r.measured_regime} "
        f"({r.measured_regime_reason}) -> "
        f"{'agree' if r.regime_agreement else 'DISAGREE'}"
        + (f"; recorded monitor said {r.monitor_regime}" if r.monitor_regime else ""),
        f"estimators: {r.samples} samples in {r.estimator_seconds * 1e3:.1f} ms "
        f"({r.samples / max(r.estimator_seconds, 1e-9) / 1e6:.2f} M samples/s)",
    ]
    lines.append(r.web_marks.get("text", "marks on the web: n/a"))
    lines += [f"note: {n}" for n in r.notes]
    return "\n".join(lines)


def plot_replay(report: ReplayReport, traces: dict, path) -> None:
    """Figure: recorded vs twin signal, their difference, and the online amplitude of both
    beside the prediction ``A e^(Re λ t)`` and the predicted cycle amplitudes (the orbits)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u = "N" if report.signal == "force" else "m"
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    ax[0].plot(traces["t"], traces["meas"], lw=0.6, label=f"recorded {report.signal}")
    ax[0].plot(traces["t_twin"], traces["twin"], lw=0.6, ls="--", label=f"twin {report.signal}")
    ax[0].set_ylabel(f"{report.signal} ({u})")
    ax[0].legend(loc="upper left", fontsize=8)
    ax[0].set_title(f"{Path(report.path).name}: {report.speed_mpm:g} m/min, {report.thickness_mm:g} mm; "
                    f"regime predicted {report.predicted_regime}, measured {report.measured_regime}")
    tt = traces["t_twin"]
    idx = np.clip(np.rint(traces["t"] * report.sample_rate_Hz).astype(int), 0, tt.size - 1)
    ax[1].plot(traces["t"], traces["meas"] - traces["twin"][idx], lw=0.6, color="C3")
    ax[1].set_ylabel(f"recorded − twin ({u})")
    for tr, lab, c in ((traces["trace_meas"], "recorded", "C0"), (traces["trace_twin"], "twin", "C1")):
        ok = tr.amplitude_valid
        ax[2].semilogy(tr.t[ok], tr.amplitude[ok], color=c, label=f"online amplitude, {lab}")
    ok = traces["trace_meas"].amplitude_valid
    if ok.any():
        i = int(np.flatnonzero(ok)[0])
        t_a, a0 = traces["trace_meas"].t[i], traces["trace_meas"].amplitude[i]
        tgrid = traces["trace_meas"].t[ok]
        ax[2].semilogy(tgrid, a0 * np.exp(report.predicted_growth_rate_per_s * (tgrid - t_a)), "k:",
                       label=f"e^(Re λ t), Re λ = {report.predicted_growth_rate_per_s:+.3f} 1/s")
    if math.isfinite(report.predicted_limit_cycle_amplitude):
        ax[2].axhline(report.predicted_limit_cycle_amplitude, color="C2", ls="--",
                      label=f"predicted ({report.limit_cycle_source}): {report.limit_cycle}")
    big = report.stable_limit_cycle_amplitude
    if math.isfinite(big) and big != report.predicted_limit_cycle_amplitude:
        ax[2].axhline(big, color="C4", ls="--", label="predicted: coexisting stable cycle")
    tops = [np.nanmax(tr.amplitude[tr.amplitude_valid]) for tr in (traces["trace_meas"], traces["trace_twin"])
            if tr.amplitude_valid.any()]
    if math.isfinite(report.predicted_limit_cycle_amplitude):
        tops.append(report.predicted_limit_cycle_amplitude)
    if tops:
        ax[2].set_ylim(top=3 * max(tops))
    ax[2].set_ylabel(f"amplitude ({u})")
    ax[2].set_xlabel("t from the first sample (s)")
    ax[2].legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)



def residuals_table(paths, base_params: Optional[NipParameters] = None) -> str:
    """Markdown table of :func:`replay_against_twin` on the given bags, each with all its nip
    topics (signal y) and with its force and operating-point topics only (docs/bags.md)."""
    rows = ["| bag | signal | samples | RMS x1 res. (m) | RMS x1 (m) | RMS force res. (N) | "
            "amplitude meas./twin/predicted cycle | f meas. end/linear, Im λ/2π (Hz) | σ meas./twin/Re λ (1/s) | "
            "regime pred./meas. |",
            "|---|---|---:|---:|---:|---:|---|---|---|---|"]
    for p in paths:
        for topics, label in ((None, "y"), ("force", "force")):
            sel = None
            if topics == "force":
                chans = BagReader(p).scan()
                sel = [k for k, c in chans.items() if c.msgtype in (FORCE_TYPE, OP_TYPE)]
            r = replay_against_twin(p, base_params=base_params, topics=sel)
            f = lambda v, s=".3g": "n/a" if not math.isfinite(v) else format(v, s)  # noqa: E731
            rows.append(
                f"| {Path(p).name} | {r.signal} | {r.samples} | {f(r.rms_x1_residual_m)} | {f(r.rms_x1_m)} | "
                f"{f(r.rms_force_residual_N)} | {f(r.measured_amplitude)} / {f(r.twin_amplitude)} / "
                f"{f(r.predicted_limit_cycle_amplitude)} | {f(r.measured_frequency_Hz, '.2f')} / "
                f"{f(r.measured_frequency_linear_Hz, '.2f')}, "
                f"{f(r.predicted_frequency_Hz, '.2f')} | {f(r.measured_growth_rate_per_s, '+.3f')} / "
                f"{f(r.twin_growth_rate_per_s, '+.3f')} / {f(r.predicted_growth_rate_per_s, '+.3f')} | "
                f"{r.predicted_regime} / {r.measured_regime} |")
    return "\n".join(rows)

