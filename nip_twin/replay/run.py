"""The replay, one code path for every recording (``nip-twin replay BAG``; docs/bags.md).

A recording comes in as :class:`nip_twin.bags.selection.PlantSignals`: a plant selection
(``--x1 … --force …``, :func:`nip_twin.bags.selection.load_selection`) directly, the
project's own recordings (the choice by type, :func:`nip_twin.bags.load_recording`) through
:func:`signals_from_recording`. Then, in :func:`replay_signals`:

1. the record's own measurement (:func:`nip_twin.replay.measure.measure_record`): noise,
   envelope at the end, linear phase, growth rate and frequency there, regime -- the twin
   is not consulted;
2. the twin's prediction at the last operating point (:func:`nip_twin.monitor.predict`) and
   whether it agrees with what was measured;
3. the synchronised twin (:func:`nip_twin.replay.sync.synchronised_twin`): restarted from
   the record every revolution, its one-revolution-ahead error (the innovation) against the
   sensor noise -- "model mismatch" far above it; needs both displacements;
4. the free-running twin from the recorded first revolution
   (:func:`nip_twin.history.history_from_record`, :func:`nip_twin.replay.sync.free_run`) and
   its residuals against the record.
"""

from __future__ import annotations

import math
import time
from typing import Iterable, Optional

import numpy as np

from ..bags import BagError, load_recording
from ..bags.selection import PlantSignals, Selection, load_selection
from ..monitor import Regime, Thresholds, operating_point_mismatch, predict
from ..params import NipParameters
from ..signals import displacement_amplitude
from ..web_marks import for_params as marks_for
from .measure import envelope_at, envelope_track, measure_record, noise_std
from .report import ReplayReport, prediction_fields
from .sync import free_run, synchronised_twin

__all__ = ["replay_recording", "replay_plant", "replay_signals", "signals_from_recording"]

_SIGNAL_NAME = {"x1_minus_x2": "y", "x1": "x1", "force": "force"}


def _rms(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


def operating_point_values(op) -> dict:
    """A recorded ``OperatingPoint`` as :meth:`NipParameters.with_values` arguments (m/min, mm,
    and the hold where it is one the parameters know)."""
    return {"speed_mpm": op.speed_mps * 60.0, "thickness_mm": op.thickness_m * 1e3,
            **({"hold": op.held} if op.held in ("load", "penetration") else {})}


def signals_from_recording(path, topics: Optional[Iterable[str]] = None,
                           base_params: Optional[NipParameters] = None):
    """The project's own recording (NipState / contact force / OperatingPoint topics, chosen by
    type) as :class:`PlantSignals`, the last monitor regime it recorded ('' if none), and notes
    (a recorded operating point that does not fit the twin's parameters)."""
    rec = load_recording(path, topics)
    base = base_params or NipParameters.default()
    notes = list(rec.problems)
    has_x = rec.t_state.size > 0
    t_meas = rec.t_state if has_x else rec.t_force
    if t_meas.size < 10:
        raise BagError(path, f"holds only {t_meas.size} nip samples: too few to replay")
    order = np.argsort(t_meas, kind="stable")
    if np.any(order != np.arange(order.size)):
        notes.append("samples were not in stamp order: sorted by stamp")
    t_sorted = t_meas[order]
    pos = np.diff(t_sorted)
    pos = pos[pos > 0]
    if pos.size == 0:
        raise BagError(path, "all sample stamps are equal: no sample rate")
    fs = float(1.0 / np.median(pos))
    fs = float(round(fs)) if abs(fs - round(fs)) < 1e-6 * fs else fs
    t0 = float(t_sorted[0])
    ops = sorted(rec.operating_points, key=lambda o: o.t_s)
    op_changes = [(max(o.t_s - t0, 0.0), operating_point_values(o)) for o in ops]
    if ops:
        try:
            first = base.with_values(**op_changes[0][1])
            bad = operating_point_mismatch(first, ops[0].delay_s, ops[0].nominal_force_N)
        except ValueError:
            bad = []
        if bad:
            notes.append("the recorded operating point does not match the twin's parameters: "
                         + "; ".join(bad) + ": pass the plant's parameters (--config)")
    if has_x:
        x1, x2 = rec.x1[order], rec.x2[order]
        force_t, force = t_sorted - t0, rec.force_state[order]
        value, signal = x1 - x2, "x1_minus_x2"
    else:
        x1 = x2 = None
        force_t, force = t_sorted - t0, rec.force[order]
        value, signal = force, "force"
    ps = PlantSignals(path=str(path), signal=signal, derivative=0, t_s=t_sorted - t0, value=value, x1=x1, x2=x2,
                      force_t_s=force_t, force=force, op_changes=op_changes,
                      op_source="recording" if ops else "parameters", sample_rate_Hz=fs,
                      origin_ns=int(rec.stamp_origin_ns), channels=[], chosen=list(rec.chosen), notes=notes)
    mon = Regime.NAMES.get(rec.status[-1]["regime"], str(rec.status[-1]["regime"])) if rec.status else ""
    return ps, mon


def replay_recording(path, base_params: Optional[NipParameters] = None, topics: Optional[Iterable[str]] = None,
                     thresholds: Thresholds = Thresholds(), keep_traces: bool = False):
    """Replay one of the project's recordings (signals chosen by type) against the twin."""
    ps, mon = signals_from_recording(path, topics, base_params)
    return replay_signals(ps, base_params, thresholds, monitor_regime=mon, keep_traces=keep_traces)


def replay_plant(path, selection: Selection, base_params: Optional[NipParameters] = None,
                 thresholds: Thresholds = Thresholds(), band_Hz=(20.0, 300.0), keep_traces: bool = False):
    """Replay a plant recording read by a selection (any message type) against the twin."""
    return replay_signals(load_selection(path, selection), base_params, thresholds, band_Hz=band_Hz,
                          keep_traces=keep_traces)


def _accelerations(ps: PlantSignals) -> dict:
    """Both bearing accelerations [m/s²] on the analysed samples' times (paired by stamp by
    the selection, from one topic or two: ``history_from_record``'s accel1/accel2), else {}."""
    if ps.derivative != 2 or ps.accel1 is None or ps.accel2 is None:
        return {}
    return dict(accel1=ps.accel1, accel2=ps.accel2)


def _check_force_level(ps: PlantSignals, params: NipParameters) -> None:
    """The recorded force's mean against the twin's static force: far off is a unit or
    field mistake (:func:`nip_twin.signal_checks.force_unit_problem`, as the live monitor)."""
    from ..signal_checks import force_unit_problem

    c = next((c for c in ps.channels if c.role == "force"), None)
    if ps.force is None or c is None:
        return
    problem = force_unit_problem(f"topic {c.ref.topic!r} field {c.ref.field!r}", float(np.mean(ps.force)),
                                 c.unit, params.static_force_N)
    if problem:
        raise BagError(ps.path, problem + " (--force-unit / --unit)")


def _marks(params: NipParameters, meas) -> dict:
    """Barring on the web (nip_twin.web_marks) at the measured frequency: the linear phase's
    batch fit where there is one (with its standard error), else the whole record's spectral peak."""
    if math.isfinite(meas.linear_frequency_Hz):
        return marks_for(params, meas.linear_frequency_Hz, meas.linear_frequency_se_Hz).as_dict()
    return marks_for(params, meas.frequency_Hz).as_dict()


def _agreement(m_regime: int, pred, pf: dict) -> tuple[bool, str]:
    """Does the twin's prediction agree with the regime measured from the data?"""
    name = Regime.NAMES[m_regime]
    if pred is None:
        return False, f"measured {name}; no prediction to compare"
    if pred.stable:
        ok = m_regime == Regime.STABLE or (m_regime == Regime.LIMIT_CYCLE
                                           and math.isfinite(pf["stable_limit_cycle_amplitude"]))
        why = ("the twin predicts a stable nip" + (" with a coexisting stable cycle"
               if math.isfinite(pf["stable_limit_cycle_amplitude"]) else ""))
    else:
        ok = m_regime in (Regime.GROWING, Regime.LIMIT_CYCLE, Regime.CONTACT_LOST)
        why = "the twin predicts an unstable nip (growth to a cycle)"
    return bool(ok), f"measured {name}, {why}: {'agree' if ok else 'DISAGREE'}"


def replay_signals(ps: PlantSignals, base_params: Optional[NipParameters] = None,
                   thresholds: Thresholds = Thresholds(), band_Hz=(20.0, 300.0), monitor_regime: str = "",
                   keep_traces: bool = False):
    """The replay of one record (module docstring); returns a :class:`ReplayReport` (and the
    traces for plotting if ``keep_traces``)."""
    path = ps.path
    base = base_params or NipParameters.default()
    notes = list(ps.chosen) + list(ps.notes)
    fs, t, sig = ps.sample_rate_Hz, ps.t_s, ps.value
    dur = float(t[-1] - t[0])
    nan = math.nan
    first = {k: v for ts, c in ps.op_changes if ts <= 0.0 for k, v in c.items()}
    try:
        params0 = base.with_values(**first) if first else base
    except ValueError as exc:
        raise BagError(path, f"recorded operating point {first} does not fit the twin: {exc}") from None
    _check_force_level(ps, params0)
    if not ps.op_changes:
        notes.append(f"no speed or operating-point topic: the twin runs at the given parameters "
                     f"({base.speed_mps * 60:g} m/min, {base.thickness_m * 1e3:g} mm, hold {base.hold})")
    changes, q = [], params0
    for ts, c in (e for e in ps.op_changes if e[0] > 0.0):       # each change on top of the last
        try:
            q = q.with_values(**c)
        except ValueError as exc:
            notes.append(f"operating point at t = {ts:.3f} s not applied: {exc}")
            continue
        changes.append((int(round(ts * fs)), q))
    p_last = changes[-1][1] if changes else params0

    # 1. the record alone
    c0 = time.perf_counter()
    meas = measure_record(t, sig, fs, band_Hz)
    est_s = time.perf_counter() - c0
    absent = dict(meas.absent)
    amp, amp_se = (meas.amplitude_end, meas.amplitude_end_se) if meas.amplitude_above_noise else (nan, nan)
    noise = meas.noise_std
    if not meas.amplitude_above_noise:
        absent["amplitude"] = "the envelope at the end is not above the noise (the sensor noise line)"
    if ps.derivative and math.isfinite(amp):
        sl = meas.end_slope_per_s if math.isfinite(meas.end_slope_per_s) else 0.0
        conv = displacement_amplitude(1.0, meas.frequency_Hz, sl, ps.derivative)
        notes.append(f"amplitude: the measured {('velocity', 'acceleration')[ps.derivative - 1]} amplitude "
                     f"{amp:.4g} {('m/s', 'm/s^2')[ps.derivative - 1]} divided by |λ|^{ps.derivative} "
                     f"(f = {meas.frequency_Hz:.3f} Hz, σ = {sl:+.3f} 1/s): a displacement")
        amp, amp_se = amp * conv, amp_se * conv
    if ps.derivative:     # the sensor noise in displacement terms at the nip frequency
        sl = meas.end_slope_per_s if math.isfinite(meas.end_slope_per_s) else 0.0
        noise = meas.noise_std * displacement_amplitude(1.0, meas.frequency_Hz, sl, ps.derivative)
        notes.append(f"sensor noise: the {('velocity', 'acceleration')[ps.derivative - 1]}'s divided by "
                     f"|λ|^{ps.derivative} at the nip frequency (displacement terms)")
    m_regime, m_reason = meas.regime, meas.regime_reason
    if ps.force is not None and np.any(ps.force <= 0.0):
        last_lost = float(ps.force_t_s[ps.force <= 0.0][-1])
        if t[-1] - last_lost <= thresholds.contact_lost_hold_s:
            m_regime, m_reason = Regime.CONTACT_LOST, f"contact lost (force ≤ 0 at t = {last_lost:.3f} s)"

    # 2. the twin's prediction
    signal = ps.signal
    try:
        pred = predict(p_last)
    except Exception as exc:  # noqa: BLE001 - reported; the measurement still stands
        pred = None
        notes.append(f"no prediction at this operating point: {type(exc).__name__}: {exc}")
    pf = prediction_fields(pred, signal)
    if pred is not None and pred.cycle_extrapolated:
        notes.append(f"limit cycle: {pred.cycle_meaning}")
    p_regime = "unknown" if pred is None else ("stable" if pred.stable else "unstable")
    agree, agree_text = _agreement(m_regime, pred, pf)

    def params_at(tt):
        cur = params0
        for k, qq in changes:
            if k <= tt * fs + 1e-9:
                cur = qq
        return cur

    # 3. the synchronised twin
    both = ps.x1 is not None and ps.x2 is not None and ps.derivative == 0
    accel = _accelerations(ps)
    sync = None
    f_sync = meas.frequency_Hz
    if both or accel:
        try:
            sync = synchronised_twin(t, ps.x1 if both else None, ps.x2 if both else None, fs, params0, f_sync,
                                     params_at=params_at, band_Hz=band_Hz, **accel)
            if sync.note and math.isfinite(sync.innovation_rms_m):
                notes.append(f"innovation {sync.note}")
            if not math.isfinite(sync.innovation_rms_m):
                absent["innovation"] = sync.note
        except ValueError as exc:
            absent["innovation"] = f"the twin could not be restarted from the record: {exc}"
    else:
        absent["innovation"] = ("needs both displacements (x1 and x2) or both bearing accelerations: the twin's "
                                "state is restarted from them every revolution")

    # 4. the free-running twin from the recorded first revolution
    from ..history import history_from_record

    free, hist = None, None
    kw = {}
    if both:
        kw = dict(x1=ps.x1, x2=ps.x2)
    elif ps.force is not None and ps.derivative == 0 and ps.force_t_s.size == t.size:
        kw = dict(force_N=ps.force)
    elif accel:
        kw = accel
    if kw:
        try:
            hist = history_from_record(t, params0, **kw)
            free, nn = free_run(hist, params0, fs, t.size - 1 - hist.start_index, changes)
            notes += nn
            start = (f"the twin's history is the recorded revolution before t = {hist.start_s:.3f} s "
                     f"({hist.source}; noise filter {hist.cutoff_Hz:.0f} Hz, cubic spline)"
                     + ("".join(f"; {a}" for a in hist.assumed)))
        except ValueError as exc:
            start = f"twin not started from the record: {exc}"
    else:
        start = ("twin not re-simulated: no recorded history it can start from (a single displacement, "
                 "or velocities); residuals not compared")
    x_res = f_res = np.zeros(0)
    twin_amp = twin_sigma = nan
    if free is not None:
        i0 = hist.start_index + 1
        n = min(free.t.size, t.size - i0)
        if ps.x1 is not None:
            x_res = ps.x1[i0:i0 + n] - free.x1[:n]
        if ps.force is not None and ps.force_t_s.size == t.size:
            f_res = ps.force[i0:i0 + n] - free.force[:n]
        twin_sig = {"x1_minus_x2": free.x1 - free.x2, "x1": free.x1, "force": free.force}[signal][:n]
        tt = t[i0:i0 + n]
        if tt.size > 32 and math.isfinite(meas.frequency_Hz):
            twin_amp = envelope_at(tt, twin_sig, tt[-1], meas.frequency_Hz)[0]
        if meas.linear_window_s is not None and math.isfinite(meas.frequency_Hz):
            # the twin's log-envelope slope over the same window (the record's own is the batch fit's)
            w = meas.linear_window_s
            keep = (tt >= w[0]) & (tt <= w[1])
            if keep.sum() > 200:
                tc, env, se = envelope_track(tt[keep], twin_sig[keep], meas.frequency_Hz, meas.noise_std)
                ok = env > 0
                if ok.sum() >= 3:
                    twin_sigma = float(np.polyfit(tc[ok], np.log(env[ok]), 1)[0])
    x1_noise = noise_std(ps.x1, fs, band_Hz) if ps.x1 is not None else nan
    f_dev = _rms(ps.force - np.mean(ps.force)) if ps.force is not None else nan
    lw = list(meas.linear_window_s) if meas.linear_window_s is not None else None
    rep = ReplayReport(
        path=str(path), signal=_SIGNAL_NAME[signal], samples=int(t.size), duration_s=dur, sample_rate_Hz=fs,
        speed_mpm=p_last.speed_mps * 60.0, thickness_mm=p_last.thickness_m * 1e3,
        operating_points=len(ps.op_changes), operating_point_source="recording" if ps.op_changes else "parameters",
        twin_start=start, noise_std=noise, measured_amplitude=amp, measured_amplitude_se=amp_se,
        amplitude_window_s=list(meas.amplitude_end_window_s),
        measured_frequency_Hz=meas.linear_frequency_Hz, measured_frequency_se_Hz=meas.linear_frequency_se_Hz,
        measured_growth_rate_per_s=meas.growth_rate_per_s, measured_growth_rate_se_per_s=meas.growth_rate_se_per_s,
        linear_phase_s=lw, dominant_frequency_Hz=meas.frequency_Hz, end_slope_per_s=meas.end_slope_per_s,
        end_slope_se_per_s=meas.end_slope_se_per_s, end_window_s=list(meas.end_window_s),
        measured_regime=Regime.NAMES[m_regime], measured_regime_reason=m_reason,
        **pf, predicted_regime=p_regime, regime_agreement=agree, regime_agreement_text=agree_text,
        innovation_rms=sync.innovation_rms_m if sync else nan,
        innovation_noise_std=sync.floor_rms_m if sync else nan,
        innovation_ratio=sync.innovation_ratio if sync else nan,
        model_mismatch=bool(sync.model_mismatch) if sync else False,
        innovation_revolutions=sync.revolutions if sync else 0,
        innovation_window_s=list(sync.window_s) if sync else [nan, nan],
        free_run_start_s=hist.start_s if free is not None else nan,
        rms_x1_residual_m=_rms(x_res) if x_res.size else nan,
        rms_x1_m=_rms(ps.x1 - np.mean(ps.x1)) if ps.x1 is not None else nan, x1_noise_std_m=x1_noise,
        rms_force_residual_N=_rms(f_res) if f_res.size else nan, rms_force_dev_N=f_dev,
        max_abs_x1_residual_m=float(np.max(np.abs(x_res))) if x_res.size else nan,
        max_abs_force_residual_N=float(np.max(np.abs(f_res))) if f_res.size else nan,
        twin_amplitude=twin_amp, twin_growth_rate_per_s=twin_sigma, monitor_regime=monitor_regime,
        estimator_seconds=est_s, notes=notes, absent=absent,
        web_marks=_marks(p_last, meas))
    if not keep_traces:
        return rep
    traces = {"t": t, "meas": sig, "measurement": meas, "sync": sync, "signals": ps,
              "t_twin": (hist.start_s + free.t) if free is not None else t,
              "twin": ({"x1_minus_x2": free.x1 - free.x2, "x1": free.x1, "force": free.force}[signal]
                       if free is not None else np.full(t.size, nan))}
    return rep, traces

