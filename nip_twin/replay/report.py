"""The replay's report: :class:`ReplayReport` (SI, JSON-ready) and its text, one line per
quantity (what was measured, over which window, with its uncertainty, in the user's units:
µm, Hz, 1/s, kN, m/min; issue 20 item 4, issue 23 item 12). A quantity the record cannot
give is said absent, never printed as a number."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

__all__ = ["ReplayReport", "format_report", "prediction_fields", "SIGNAL_NAMES"]

#: The analysed signal as the report names it.
SIGNAL_NAMES = {"y": "x1 − x2", "x1": "x1", "force": "contact force"}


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
    """A recording replayed against the twin (SI units; NaN / None: not measured, see
    ``absent``; docs/bags.md "Offline replay against the twin")."""

    path: str
    signal: str                       # analysed signal: 'y' (= x1 − x2, m), 'x1' (m) or 'force' (N)
    samples: int
    duration_s: float
    sample_rate_Hz: float
    speed_mpm: float
    thickness_mm: float
    operating_points: int
    operating_point_source: str       # 'recording' or 'parameters'
    twin_start: str                   # how the twin was started (the recorded history)
    # --- measured from the record alone (nip_twin.replay.measure)
    noise_std: float                  # sensor noise of the signal per sample (out of band)
    measured_amplitude: float         # envelope (half peak-to-peak) at the record's end
    measured_amplitude_se: float
    amplitude_window_s: list          # the window it was fitted on
    measured_frequency_Hz: float      # batch fit over the linear phase (NaN: no linear phase)
    measured_frequency_se_Hz: float
    measured_growth_rate_per_s: float
    measured_growth_rate_se_per_s: float
    linear_phase_s: object            # [start, end] or None
    dominant_frequency_Hz: float      # spectral peak of the whole record
    end_slope_per_s: float            # slope of the log-envelope over the end window
    end_slope_se_per_s: float
    end_window_s: list
    measured_regime: str              # a Regime name, from the data alone
    measured_regime_reason: str
    # --- the twin
    predicted_growth_rate_per_s: float   # Re λ
    predicted_frequency_Hz: float        # Im λ / 2π
    predicted_limit_cycle_amplitude: float   # signal units; NaN where no cycle
    limit_cycle: str                  # 'stable cycle (attractor)', 'unstable cycle (threshold)' or 'none'
    limit_cycle_x1_m: float
    limit_cycle_extrapolated: bool
    predicted_regime: str             # 'stable' / 'unstable' ('unknown' if the prediction failed)
    regime_agreement: bool
    regime_agreement_text: str
    # --- the synchronised twin (nip_twin.replay.sync): one revolution ahead
    innovation_rms: float             # m (x1 − x2); NaN: not computed (see notes)
    innovation_noise_std: float       # the floor it is compared with: sensor noise of x1 − x2 (+ restart resolution)
    innovation_ratio: float
    model_mismatch: bool
    innovation_revolutions: int
    innovation_window_s: list
    # --- the free-running twin from the recorded first revolution
    free_run_start_s: float
    rms_x1_residual_m: float          # RMS of x1 (recorded) − x1 (twin); NaN without x1
    rms_x1_m: float                   # RMS of the recorded x1 (minus its mean)
    x1_noise_std_m: float             # the sensor noise of x1 (out of band)
    rms_force_residual_N: float
    rms_force_dev_N: float            # RMS of the recorded force minus its mean
    max_abs_x1_residual_m: float
    max_abs_force_residual_N: float
    twin_amplitude: float             # the free run's envelope at the record's end
    twin_growth_rate_per_s: float     # the free run's log-envelope slope over the linear phase
    monitor_regime: str               # last regime the recorded monitor reported, '' if none
    estimator_seconds: float          # wall time of the measurement
    notes: list
    absent: dict = field(default_factory=dict)     # quantity -> why the record cannot give it
    limit_cycle_source: str = ""
    stable_limit_cycle_amplitude: float = math.nan
    web_marks: dict = field(default_factory=dict)   # barring on the web at the measured frequency (web_marks.for_params)

    def as_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


def _fin(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def _amp(v, signal: str, se=None) -> str:
    """An amplitude in the user's unit: µm for displacements, kN for a force."""
    scale, unit = (1e-3, "kN") if signal == "force" else (1e6, "µm")
    text = f"{v * scale:.4g}"
    if se is not None and _fin(se):
        text += f" ± {se * scale:.2g}"
    return f"{text} {unit}"


def _win(w) -> str:
    return f"t = {w[0]:.3f} … {w[1]:.3f} s"


def format_report(r: ReplayReport) -> str:
    """The human-readable report: one line per quantity (module docstring)."""
    name = SIGNAL_NAMES.get(r.signal, r.signal)
    lines = [f"recording {r.path}: {r.samples} samples over {r.duration_s:.3f} s at {r.sample_rate_Hz:g} Hz; "
             f"analysed signal {name}",
             f"operating point ({r.operating_point_source}, {r.operating_points} message(s)): "
             f"{r.speed_mpm:.4g} m/min, {r.thickness_mm:.4g} mm",
             f"twin start: {r.twin_start}"]
    lines.append(f"sensor noise of {name} (out of band, per sample): {_amp(r.noise_std, r.signal)}")
    # measured
    if _fin(r.measured_amplitude):
        lines.append(f"measured amplitude of {name} (half peak-to-peak, envelope at the end, "
                     f"{_win(r.amplitude_window_s)}): {_amp(r.measured_amplitude, r.signal, r.measured_amplitude_se)}")
    else:
        lines.append(f"measured amplitude of {name}: absent ({r.absent.get('amplitude', 'not above the noise')})")
    if r.linear_phase_s is not None and _fin(r.measured_growth_rate_per_s):
        w = _win(r.linear_phase_s)
        lines.append(f"measured growth rate (linear phase, batch fit over {w}): "
                     f"{r.measured_growth_rate_per_s:+.4f} ± {r.measured_growth_rate_se_per_s:.2g} 1/s")
        lines.append(f"measured frequency (linear phase, batch fit over {w}): "
                     f"{r.measured_frequency_Hz:.4f} ± {r.measured_frequency_se_Hz:.2g} Hz")
    else:
        why = r.absent.get("linear phase") or r.absent.get("growth rate") or "no linear phase"
        lines.append(f"measured growth rate and frequency of the linear phase: absent ({why})")
        if _fin(r.dominant_frequency_Hz):
            res = r.sample_rate_Hz / max(r.samples, 1)
            lines.append(f"measured dominant frequency (spectral peak of the whole record): "
                         f"{r.dominant_frequency_Hz:.3f} Hz (bin {res:.2g} Hz)")
    if _fin(r.end_slope_per_s):
        lines.append(f"measured envelope slope at the end ({_win(r.end_window_s)}): "
                     f"{r.end_slope_per_s:+.4f} ± {r.end_slope_se_per_s:.2g} 1/s")
    lines.append(f"measured regime (from the data alone): {r.measured_regime} ({r.measured_regime_reason})"
                 + (f"; the recorded monitor said {r.monitor_regime}" if r.monitor_regime else ""))
    # the twin's prediction
    if _fin(r.predicted_growth_rate_per_s):
        lines.append(f"twin's rightmost root: Re λ = {r.predicted_growth_rate_per_s:+.4f} 1/s, "
                     f"Im λ/2π = {r.predicted_frequency_Hz:.4f} Hz ({r.predicted_regime})")
    else:
        lines.append("twin's prediction: absent (no prediction at this operating point, see notes)")
    if _fin(r.predicted_limit_cycle_amplitude):
        lines.append(f"twin's limit cycle of {name}: {_amp(r.predicted_limit_cycle_amplitude, r.signal)} "
                     f"({r.limit_cycle}, {r.limit_cycle_source}{', extrapolated' if r.limit_cycle_extrapolated else ''})"
                     + (f"; coexisting stable cycle {_amp(r.stable_limit_cycle_amplitude, r.signal)}"
                        if r.limit_cycle.startswith("unstable") and _fin(r.stable_limit_cycle_amplitude) else ""))
    lines.append(f"regime: {r.regime_agreement_text}")
    # the synchronised twin
    if _fin(r.innovation_rms):
        verdict = ("MODEL MISMATCH: the twin's dynamics are not the plant's" if r.model_mismatch
                   else "at the noise floor: the twin follows the plant")
        lines.append(f"innovation (one revolution ahead, {r.innovation_revolutions} revolutions, "
                     f"{_win(r.innovation_window_s)}): RMS {_amp(r.innovation_rms, 'y')} = "
                     f"{r.innovation_ratio:.3g} × the noise floor of x1 − x2 ({_amp(r.innovation_noise_std, 'y')}): "
                     f"{verdict}")
    else:
        lines.append(f"innovation: absent ({r.absent.get('innovation', 'not computed')})")
    if _fin(r.rms_x1_residual_m):
        lines.append(f"free-running twin from the recorded first revolution (t = {r.free_run_start_s:.3f} s on): "
                     f"residual RMS x1 {_amp(r.rms_x1_residual_m, 'x1')} "
                     f"(= {r.rms_x1_residual_m / r.x1_noise_std_m:.3g} × the sensor noise of x1; recorded x1 RMS "
                     f"{_amp(r.rms_x1_m, 'x1')})" if _fin(r.x1_noise_std_m) and r.x1_noise_std_m > 0 else
                     f"free-running twin: residual RMS x1 {_amp(r.rms_x1_residual_m, 'x1')}")
    if _fin(r.rms_force_residual_N):
        lines.append(f"free-running twin: residual RMS force {_amp(r.rms_force_residual_N, 'force')} "
                     f"(recorded force deviation RMS {_amp(r.rms_force_dev_N, 'force')})")
    if _fin(r.twin_amplitude):
        lines.append(f"free-running twin's amplitude of {name} at the end: {_amp(r.twin_amplitude, r.signal)}")
    lines.append(r.web_marks.get("text", "marks on the web: absent (no measured frequency)"))
    lines.append(f"measurement: {r.samples} samples in {r.estimator_seconds * 1e3:.0f} ms")
    lines += [f"note: {n}" for n in r.notes]
    return "\n".join(lines)
