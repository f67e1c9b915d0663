"""Monitor logic: the twin's prediction for an operating point, its cache, and the
classification of the measured vibration against it (issue 5). No rclpy here: the
``monitor`` node (:mod:`nip_twin.nodes.monitor`) is a thin adapter over this module.

Pieces
------
* :func:`predict` (slow, ~1-2 s; :mod:`nip_twin.prediction`, re-exported here): stability of
  the operating point (:func:`.analysis.stability.assess`) and the periodic orbits at the
  current thickness from the exact branches (:func:`limit_cycle_at`) -> :class:`Prediction`.
* :class:`~nip_twin.prediction_worker.PredictionWorker` (its own module, importable from
  here): computes predictions off the sample path, latest request wins, an LRU cache per
  operating point, failures retried.
* :class:`VibrationMonitor`: the sample path (``add_sample`` / ``add_block``: only the
  constant-cost estimator update) and ``status(now)`` -> :class:`MonitorStatus` (regime,
  margins, diagnostic level and message), using the thresholds of :class:`Thresholds`.

Thresholds, regimes and levels are documented in docs/monitor.md ("Thresholds").
``nip-twin predict`` prints :func:`predict`; the offline replay (:mod:`nip_twin.replay`)
asks the same question of a recording through :func:`predict` and :func:`classify`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from .estimators import EstimatorConfig, OnlineVibrationEstimator, VibrationEstimate
from .params import NipParameters
from .prediction import (CHECKED_RELATIVE_DISTANCE, Prediction, cycle_extrapolation,  # noqa: F401 - re-exported
                         limit_cycle_at, predict)
from .prediction_worker import PredictionWorker
from .signal_checks import RATE_TOLERANCE, regular_holes
from .signals import SIGNAL_TEXT, SIGNAL_UNITS, SIGNALS  # measured quantities, units, names in text

__all__ = ["OPERATING_POINT_RTOL", "operating_point_mismatch", "SIGNALS", "SIGNAL_UNITS", "SIGNAL_TEXT", "Regime", "Level", "Prediction", "predict", "limit_cycle_at",
           "cycle_extrapolation", "CHECKED_RELATIVE_DISTANCE", "PredictionWorker", "Thresholds",
           "MonitorStatus", "VibrationMonitor", "classify", "growth_evidence",
           "format_summary"]


class Regime:
    """The regimes of the monitor, the one table of them: the REGIME_* constants of
    nip_twin_msgs/msg/VibrationStatus.msg have these values and names
    (tests/ros/test_regime_table.py checks it); the offline replay reports them by these names."""

    UNKNOWN = 0
    STABLE = 1
    STABLE_NEAR_CYCLE = 2
    GROWING = 3
    LIMIT_CYCLE = 4
    CONTACT_LOST = 5
    NAMES = {0: "UNKNOWN", 1: "STABLE", 2: "STABLE_NEAR_CYCLE", 3: "GROWING", 4: "LIMIT_CYCLE",
             5: "CONTACT_LOST"}


class Level:
    """Same values as diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR, STALE."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3
    NAMES = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


# ---------------------------------------------------------------------- classification
@dataclass(frozen=True)
class Thresholds:
    """Decision thresholds (documented in docs/monitor.md, "Thresholds").

    growth_threshold_per_s: g, the smallest growth rate that matters [1/s] (default 0.02: a
        doubling in 35 s). The regime goes by the evidence of the estimate σ̂ ± z·se
        (se = the estimator's ``growth_rate_se_per_s``, z = ``growth_evidence_z``), not by
        σ̂ alone: *growing* once σ̂ − z·se > g (above g by its own uncertainty), and it stays
        growing until σ̂ + z·se < g (the envelope has stopped growing, with the same
        confidence): a hysteresis band of width 2·z·se around g, so a rig growing at
        +0.10 1/s does not flicker; *decaying* when σ̂ + z·se < −g; else *steady*.
    growth_evidence_z: z of those bounds (default 1.96: the 95 % interval of σ̂).
    near_cycle_fraction: a predicted-stable nip whose amplitude reaches this fraction of the
        subcritical (unstable) cycle is STABLE_NEAR_CYCLE, WARN [1] (default 0.5).
    growth_mismatch_per_s: |σ̂ − Re λ| above it (while the vibration is a free transient,
        |σ̂| > growth_threshold, below the cycle, and the prediction has been current for
        ``settle_s``) is a model mismatch, WARN [1/s] (default 0.3).
    min_amplitude: amplitudes at or below it count as no vibration (the sensor's noise
        level, signal units; default 0).
    stale_timeout_s: no accepted sample for this long (wall time) -> STALE (default 1 s).
    contact_lost_hold_s: CONTACT_LOST is held this long (signal time) after the last sample
        that showed contact loss (default 1 s).
    settle_s: after a new prediction, the growth comparison waits this long (signal time)
        for the estimator's regression window to see the new operating point (default 1 s =
        2 τ_σ).
    rate_tolerance: |measured − configured sample rate| above this fraction -> WARN (default
        :data:`nip_twin.signal_checks.RATE_TOLERANCE`, 0.02: the input checks' one threshold).
    """

    growth_threshold_per_s: float = 0.02
    near_cycle_fraction: float = 0.5
    growth_mismatch_per_s: float = 0.3
    min_amplitude: float = 0.0
    stale_timeout_s: float = 1.0
    contact_lost_hold_s: float = 1.0
    settle_s: float = 1.0
    rate_tolerance: float = RATE_TOLERANCE
    growth_evidence_z: float = 1.96

    RANGES = {
        "growth_threshold_per_s": (0.0, 100.0, "1/s"),
        "near_cycle_fraction": (0.0, 1.0, "1"),
        "growth_mismatch_per_s": (0.0, 100.0, "1/s"),
        "min_amplitude": (0.0, math.inf, "signal units"),
        "stale_timeout_s": (0.0, 3600.0, "s"),
        "contact_lost_hold_s": (0.0, 3600.0, "s"),
        "settle_s": (0.0, 3600.0, "s"),
        "rate_tolerance": (0.0, 10.0, "1"),
        "growth_evidence_z": (0.0, 10.0, "1"),
    }

    def __post_init__(self) -> None:
        for name, (lo, hi, unit) in self.RANGES.items():
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) \
                and lo <= v <= hi
            if name in ("growth_threshold_per_s", "near_cycle_fraction", "stale_timeout_s") and ok:
                ok = v > lo
            if not ok:
                low = "(" if name in ("growth_threshold_per_s", "near_cycle_fraction",
                                      "stale_timeout_s") else "["
                raise ValueError(f"threshold '{name}' = {v!r} is out of range: allowed "
                                 f"{low}{lo:g}, {hi:g}] [{unit}]")


def growth_evidence(est: VibrationEstimate, th: Thresholds, was_growing: bool = False) -> str:
    """"growing", "steady" or "decaying" from σ̂ ± z·se against g = ``growth_threshold_per_s``
    (the rule and its hysteresis: :class:`Thresholds`), or "undetermined": the interval
    straddles g and the envelope was not growing before. ``was_growing``: the previous
    decision was "growing" (the monitor keeps it; an offline call at the end of a record has
    none). A non-finite se counts as 0 (the point estimate alone)."""
    sigma, g = est.growth_rate_per_s, th.growth_threshold_per_s
    se = est.growth_rate_se_per_s
    dz = th.growth_evidence_z * (se if math.isfinite(se) else 0.0)
    if sigma - dz > g or (was_growing and not sigma + dz < g):
        return "growing"
    if sigma + dz < -g:
        return "decaying"
    if sigma + dz < g:
        return "steady"
    return "undetermined"


def classify(est: VibrationEstimate, pred: Optional[Prediction], signal: str,
             contact_lost: bool, th: Thresholds, was_growing: bool = False) -> tuple[int, str]:
    """(regime, reason) from the estimates and the prediction (docs/monitor.md, "Thresholds").

    Order: CONTACT_LOST (seen within ``contact_lost_hold_s``); at the noise floor (the
    estimator's ``below_floor``: no vibration above the noise, reason "at the noise floor (≈ X
    unit)") -> STABLE if predicted stable, else UNKNOWN (a growth from under the noise cannot
    be seen yet); UNKNOWN while the amplitude is not valid; no vibration (amplitude ≤
    min_amplitude) -> STABLE if predicted stable; GROWING while :func:`growth_evidence` says
    "growing" (needs no prediction; ``was_growing`` its hysteresis); without a prediction
    UNKNOWN; predicted stable: amplitude ≥ the subcritical cycle and steady -> LIMIT_CYCLE (the
    nip has jumped), ≥ near_cycle_fraction of it -> STABLE_NEAR_CYCLE, else STABLE; predicted
    unstable: steady (the envelope has stopped growing, by its interval) -> LIMIT_CYCLE,
    undetermined -> UNKNOWN, decaying -> UNKNOWN (disagrees with the prediction or still
    settling).
    """
    if contact_lost:
        return Regime.CONTACT_LOST, "contact lost (rolls separated)"
    if est.below_floor:
        what = f"at the noise floor (≈ {est.noise_floor:.2g} {SIGNAL_UNITS.get(signal, '')})"
        if pred is not None and pred.stable:
            return Regime.STABLE, what
        return Regime.UNKNOWN, what + ("; predicted unstable" if pred is not None else "; no prediction")
    if not est.amplitude_valid:
        return Regime.UNKNOWN, "estimates warming up"
    amp = est.amplitude
    if not amp > th.min_amplitude:
        what = "no vibration above min_amplitude"
        if pred is not None and pred.stable:
            return Regime.STABLE, what
        return Regime.UNKNOWN, what + ("; predicted unstable" if pred is not None else "; no prediction")
    if not est.growth_rate_valid:
        return Regime.UNKNOWN, "growth rate warming up"
    sigma = est.growth_rate_per_s
    trend = growth_evidence(est, th, was_growing)
    if trend == "growing":
        return Regime.GROWING, f"growing at {sigma:+.3f} 1/s"
    if pred is None:
        return Regime.UNKNOWN, "no prediction"
    steady = trend != "decaying"
    cyc = pred.cycle_amplitude(signal)
    if pred.stable:
        if pred.cycle_is_threshold:
            if amp >= cyc and steady:
                return Regime.LIMIT_CYCLE, "amplitude above the subcritical cycle: jumped to large vibration"
            if amp >= th.near_cycle_fraction * cyc:
                return Regime.STABLE_NEAR_CYCLE, (f"amplitude {amp / cyc:.2f} of the subcritical cycle "
                                                  f"(warn at {th.near_cycle_fraction:g})")
        return Regime.STABLE, "decaying" if not steady else "steady small vibration"
    if trend == "steady":
        return Regime.LIMIT_CYCLE, "settled vibration at a predicted-unstable point"
    if trend == "undetermined":
        return Regime.UNKNOWN, (f"growth {sigma:+.3f} ± {th.growth_evidence_z * est.growth_rate_se_per_s:.3f} "
                                f"1/s: not yet known whether it still grows")
    return Regime.UNKNOWN, f"decaying at {sigma:+.3f} 1/s although predicted unstable"


#: Relative difference above which a received operating point's derived value (delay,
#: nominal force or penetration) disagrees with the receiver's own parameters.
OPERATING_POINT_RTOL = 1e-6


def operating_point_mismatch(params: NipParameters, delay_s: float, nominal_force_N: Optional[float] = None,
                             nominal_penetration_m: Optional[float] = None,
                             rtol: float = OPERATING_POINT_RTOL) -> list[str]:
    """What a received operating point (``OperatingPoint`` message, a recording's) states that
    ``params`` — the receiver's parameters at that point — do not give: the delay
    (cover_circumference_m / speed), the static force and the penetration (the contact law).
    A sender on other parameters (another parameter file) shows here; the prediction would
    then be for another nip. One text per disagreement (empty list: consistent)."""
    checks = [("delay", delay_s, params.delay_s, "s", "cover_circumference_m / speed"),
              ("nominal_force", nominal_force_N, params.static_force_N, "N", "the contact law at that point"),
              ("nominal_penetration", nominal_penetration_m, params.penetration_m, "m", "the contact law at that point")]
    return [f"{name} {got:.6g} {unit} received vs {own:.6g} {unit} from the parameters ({how})"
            for name, got, own, unit, how in checks
            if got is not None and not abs(got - own) <= rtol * abs(own)]


@dataclass(frozen=True)
class MonitorStatus:
    """One status report (SI; amplitudes in the units of the signal)."""

    signal: str
    signal_unit: str
    estimate: VibrationEstimate
    prediction: Optional[Prediction]
    prediction_state: str             # "none", "pending", "ready", "failed"
    prediction_error: Optional[str]
    regime: int
    regime_reason: str
    level: int
    message: str
    limit_cycle_amplitude: float      # signal units (NaN if none)
    amplitude_ratio: float            # measured / predicted cycle amplitude (NaN if none)
    stability_margin_per_s: float     # −Re λ (NaN without a prediction)
    growth_rate_error_per_s: float    # σ̂ − Re λ (NaN unless both exist)
    input_age_s: float                # wall time since the last accepted sample (inf if none)
    contact_lost: bool
    new_nonfinite: int                # skipped samples since the previous status
    new_out_of_order: int
    new_resets: int
    new_missing: int = 0              # stamps absent in bridged gaps since the previous status

    @property
    def regime_name(self) -> str:
        return Regime.NAMES[self.regime]

    @property
    def level_name(self) -> str:
        return Level.NAMES[self.level]


class VibrationMonitor:
    """Sample path + status of one measured signal.

    signal: one of :data:`SIGNALS`; sample_rate_Hz: nominal rate of the input; ``worker``:
    a :class:`PredictionWorker` (default: a new one in ``worker_mode``). Call
    ``set_operating_point(params)`` whenever it changes, ``add_sample``/``add_block`` per
    sample (constant cost; ``now`` is the wall/monotonic time of arrival for staleness),
    ``status(now)`` at the report rate. Not thread-safe: call from one thread (the node's
    executor), except that the worker completes on its own thread (guarded by its lock).
    """

    def __init__(self, signal: str, sample_rate_Hz: float, thresholds: Thresholds = Thresholds(),
                 estimator_config: Optional[EstimatorConfig] = None,
                 worker: Optional[PredictionWorker] = None, worker_mode: str = "process",
                 clock: Callable[[], float] = time.monotonic):
        if signal not in SIGNALS:
            raise ValueError(f"signal = {signal!r} is not allowed: one of {', '.join(SIGNALS)}")
        self.signal = signal
        self.config = estimator_config or EstimatorConfig(sample_rate_Hz=float(sample_rate_Hz))
        self.estimator = OnlineVibrationEstimator(self.config)
        self.thresholds = thresholds
        self._own_worker = worker is None
        self.worker = worker or PredictionWorker(worker_mode)
        self._clock = clock
        self.params: Optional[NipParameters] = None
        self._created = clock()
        self._last_arrival = -math.inf
        self._last_lost_t = -math.inf
        self._pred_seen: Optional[Prediction] = None
        self._pred_since_t = math.nan     # signal time at which the current prediction was first seen
        self._reported = (0, 0, 0, 0)
        self.max_amplitude = 0.0          # largest valid amplitude seen (summary)
        # A publisher that restarts with earlier stamps (a simulator restarted with /clock from
        # 0, a replay started again) would otherwise be refused sample by sample for ever:
        # after this many consecutive out-of-order samples (0.1 s of input, at least 10) the
        # estimator restarts at the new stream.
        self.restart_after = max(10, int(round(0.1 * self.config.sample_rate_Hz)))
        self.restarts = 0
        self._ooo_run = 0
        self._growing = False             # the last regime was GROWING (its hysteresis)
        self._op_listeners: list = []     # add_listener: told every operating point
        self._sample_listeners: list = []  # ... and every sample

    def add_listener(self, listener, samples: bool = True) -> None:
        """``listener.set_parameters(params)`` at every operating point (at once with the
        current one); with ``samples`` also ``listener.add_sample(t, value)`` and
        ``listener.add_block(t, values)`` with every input, after the estimator has it (the
        live innovation, :func:`nip_twin.replay.live.attach`)."""
        self._op_listeners.append(listener)
        if samples:
            self._sample_listeners.append(listener)
        if self.params is not None:
            listener.set_parameters(self.params)

    # ---------------------------------------------------------------- inputs
    def set_operating_point(self, params: NipParameters) -> None:
        """New operating point: the prediction for it is requested (cached if seen before)."""
        self.params = params
        self.worker.request(params)
        for listener in self._op_listeners:
            listener.set_parameters(params)

    def add_sample(self, t: float, value: float, contact_lost: bool = False,
                   now: Optional[float] = None) -> None:
        """One sample (t [s], value in signal units): the estimator update only (and the
        sample listeners)."""
        self._add_sample(t, value, contact_lost, now)
        for listener in self._sample_listeners:
            listener.add_sample(t, value)

    def _add_sample(self, t, value, contact_lost, now) -> None:
        est = self.estimator
        n, o = est.samples_seen, est.samples_out_of_order
        est.update(t, value)
        if est.samples_seen != n:
            self._ooo_run = 0
            self._last_arrival = self._clock() if now is None else now
            if contact_lost:
                self._last_lost_t = est.t_last
        elif est.samples_out_of_order != o:
            self._ooo_run += 1
            if self._ooo_run >= self.restart_after:
                self._restart()
                self._add_sample(t, value, contact_lost, now)

    def _restart(self) -> None:
        self.estimator.reset()
        self.restarts += 1
        self._ooo_run = 0
        self._last_lost_t = -math.inf

    def add_block(self, t, values, contact_lost=None, now: Optional[float] = None) -> None:
        """Many samples (arrays); ``contact_lost`` a boolean array or None (and the sample
        listeners)."""
        self._add_block(t, values, contact_lost, now)
        for listener in self._sample_listeners:
            listener.add_block(t, values)

    def _add_block(self, t, values, contact_lost, now) -> None:
        est = self.estimator
        n, o = est.samples_seen, est.samples_out_of_order
        est.update_block(t, values)
        if est.samples_seen == n and est.samples_out_of_order != o:
            self._ooo_run += est.samples_out_of_order - o
            if self._ooo_run >= self.restart_after:
                self._restart()
                self._add_block(t, values, contact_lost, now)
            return
        if est.samples_seen != n:
            self._ooo_run = 0
            self._last_arrival = self._clock() if now is None else now
            if contact_lost is not None:
                lost = np.asarray(contact_lost, dtype=bool)
                tt = np.asarray(t, dtype=float)
                with np.errstate(invalid="ignore"):
                    ok = lost & np.isfinite(tt)
                if ok.any():
                    self._last_lost_t = max(self._last_lost_t, float(np.max(tt[ok])))

    # ---------------------------------------------------------------- output
    def status(self, now: Optional[float] = None) -> MonitorStatus:
        now = self._clock() if now is None else now
        th = self.thresholds
        est = self.estimator.estimate()
        pred, state, err = self.worker.lookup(self.params) if self.params is not None else (None, "none", None)
        if state == "failed":
            self.worker.request(self.params)   # recomputed once the worker's retry_after_s passed
        if pred is not None and pred is not self._pred_seen:
            self._pred_seen = pred
            # signal time from which the samples belong to this prediction (all, if none yet)
            self._pred_since_t = est.last_time if math.isfinite(est.last_time) else -math.inf
        t_last = est.last_time
        lost = bool(math.isfinite(t_last) and t_last - self._last_lost_t <= th.contact_lost_hold_s)
        regime, reason = classify(est, pred, self.signal, lost, th, self._growing)
        self._growing = regime == Regime.GROWING
        if est.amplitude_valid and math.isfinite(est.amplitude):
            self.max_amplitude = max(self.max_amplitude, est.amplitude)

        nan = math.nan
        cyc = pred.cycle_amplitude(self.signal) if pred is not None else nan
        ratio = est.amplitude / cyc if (est.amplitude_valid and math.isfinite(cyc) and cyc > 0) else nan
        margin = -pred.growth_rate_per_s if pred is not None else nan
        gerr = (est.growth_rate_per_s - pred.growth_rate_per_s
                if pred is not None and est.growth_rate_valid else nan)
        age = now - self._last_arrival
        counts = (est.samples_nonfinite, est.samples_out_of_order, est.resets + self.restarts,
                  est.samples_missing)
        new = tuple(c - r for c, r in zip(counts, self._reported))
        self._reported = counts

        # diagnostic level: the worst condition wins; the message lists them all
        level, notes = Level.OK, []

        def note(lv, text):
            nonlocal level
            level = max(level, lv)
            notes.append(text)

        if est.samples_seen == 0 or age > th.stale_timeout_s:
            since = now - self._created if est.samples_seen == 0 else age
            if since > th.stale_timeout_s:
                note(Level.STALE, ("no input yet" if est.samples_seen == 0 else "no input") +
                     f" for {since:.1f} s (stale_timeout_s {th.stale_timeout_s:g})")
            else:
                note(Level.WARN, "waiting for input")
        if regime in (Regime.GROWING, Regime.LIMIT_CYCLE, Regime.CONTACT_LOST):
            note(Level.ERROR, f"{Regime.NAMES[regime]}: {reason}")
        elif regime == Regime.STABLE_NEAR_CYCLE:
            note(Level.WARN, f"{Regime.NAMES[regime]}: {reason}")
        elif regime == Regime.UNKNOWN and est.samples_seen > 0:
            note(Level.WARN, f"regime unknown: {reason}")
        if self.params is None:
            note(Level.WARN, "no operating point yet")
        elif state == "pending":
            note(Level.WARN, "prediction pending")
        elif state == "failed":
            note(Level.WARN, f"prediction failed: {err}")
        elif pred is not None and not pred.stable:
            note(Level.WARN, f"predicted unstable (Re λ {pred.growth_rate_per_s:+.3f} 1/s)")
        if (pred is not None and est.growth_rate_valid and math.isfinite(gerr)
                and abs(est.growth_rate_per_s) > th.growth_threshold_per_s
                and regime in (Regime.STABLE, Regime.GROWING)
                and t_last - self._pred_since_t >= th.settle_s
                and not (math.isfinite(ratio) and ratio > th.near_cycle_fraction)
                and abs(gerr) > th.growth_mismatch_per_s):
            note(Level.WARN, f"growth {est.growth_rate_per_s:+.3f} 1/s differs from predicted "
                             f"Re λ {pred.growth_rate_per_s:+.3f} 1/s")
        if new[0] > 0:
            note(Level.WARN, f"{new[0]} non-finite samples skipped")
        if new[1] > 0:
            note(Level.WARN, f"{new[1]} out-of-order or duplicate samples skipped")
        if new[2] > 0:
            note(Level.WARN, f"{new[2]} input gaps or restarts (estimator restarted)")
        fs_cfg, fs_meas = self.config.sample_rate_Hz, est.mean_sample_rate_Hz
        rate_note = ""
        if (est.time_since_start_s >= 1.0 and math.isfinite(fs_meas)
                and abs(fs_meas / fs_cfg - 1.0) > th.rate_tolerance):
            # the stamps' own rate counts the samples lost in the run's gaps as well
            n_run = fs_meas * est.time_since_start_s + 1.0
            missed = self.estimator.missing_in_run
            # non-finite values arrived with their stamps: skipped (warned above), not lost
            fs_stamps = (n_run - 1.0 + missed + self.estimator.skipped_in_run) / est.time_since_start_s
            # more than a third lost, in holes at a third of the steps or more: regular holes,
            # most likely stamps at another rate; in fewer holes, a transport loss (over DDS a
            # burst overflowing the queue lost 1036 of 5000 in such holes: that is a loss)
            holes = self.estimator.holes_in_run
            if abs(fs_stamps / fs_cfg - 1.0) <= th.rate_tolerance and not regular_holes(n_run, missed, holes):
                rate_note = "" if not missed else (
                    f"received {fs_meas:.1f} Hz of the configured {fs_cfg:g} Hz: {missed} samples "
                    "lost in transport since the estimator started (the stamps' rate is right)")
            else:
                rate_note = f"input rate {fs_meas:.1f} Hz from the stamps, configured {fs_cfg:g} Hz"
        if new[3] > 0 and not rate_note.startswith("input rate"):
            # (stamps at another rate leave regular holes: that is the rate, not a loss)
            note(Level.WARN, f"{new[3]} samples missing (gaps in the stamps: transport loss, "
                             "e.g. a queue overflow)")
        if rate_note:
            note(Level.WARN, rate_note)
        if not notes:
            notes.append(f"{Regime.NAMES[regime]}: {reason}")
        return MonitorStatus(
            signal=self.signal, signal_unit=SIGNAL_UNITS[self.signal], estimate=est,
            prediction=pred, prediction_state=state, prediction_error=err, regime=regime,
            regime_reason=reason, level=level, message="; ".join(notes),
            limit_cycle_amplitude=cyc, amplitude_ratio=ratio, stability_margin_per_s=margin,
            growth_rate_error_per_s=gerr, input_age_s=age, contact_lost=lost,
            new_nonfinite=new[0], new_out_of_order=new[1], new_resets=new[2], new_missing=new[3])

    def close(self) -> None:
        if self._own_worker:
            self.worker.close()


def format_summary(st: MonitorStatus, params: Optional[NipParameters] = None, name: str = "nip") -> str:
    """One line comparing measured with predicted (the node prints it on shutdown)."""
    e, p, u = st.estimate, st.prediction, st.signal_unit
    where = (f" at {params.speed_mps * 60:g} m/min, {params.thickness_m * 1e3:g} mm"
             if params is not None else "")
    amp = (f"{e.amplitude:.3e} {u}" if e.amplitude_valid else
           f"at the noise floor (≈ {e.noise_floor:.3e} {u})" if e.below_floor else "n/a (not valid)")
    gr = f"{e.growth_rate_per_s:+.3f} 1/s" if e.growth_rate_valid else "n/a"
    fr = f"{e.frequency_Hz:.2f} Hz" if e.frequency_valid else "n/a"
    out = (f"nip '{name}'{where}: regime {st.regime_name} ({st.level_name}); measured "
           f"{SIGNAL_TEXT[st.signal]}: amplitude {amp}, growth {gr}, frequency {fr}")
    if p is None:
        return out + f"; prediction {st.prediction_state}"
    cyc = (f"{st.limit_cycle_amplitude:.3e} {u} ({p.cycle_kind}: {p.cycle_meaning})"
           if math.isfinite(st.limit_cycle_amplitude) else "none")
    out += (f"; predicted {'stable' if p.stable else 'unstable'}: Re λ {p.growth_rate_per_s:+.3f} 1/s, "
            f"{p.frequency_Hz:.2f} Hz, limit cycle {cyc}")
    notes = ([f"measured / predicted cycle amplitude = {st.amplitude_ratio:.3g}"] if math.isfinite(st.amplitude_ratio)
             else []) + (["extrapolated"] if p.cycle_extrapolated else [])
    pred_amp = (f"{st.limit_cycle_amplitude:.3e} {u}" + (f" ({', '.join(notes)})" if notes else "")
                if math.isfinite(st.limit_cycle_amplitude) else "none (no cycle)")
    out += f"; measured amplitude {amp} vs predicted {pred_amp}"
    if math.isfinite(st.growth_rate_error_per_s):
        out += f"; growth measured − predicted {st.growth_rate_error_per_s:+.1e} 1/s"
    return out
