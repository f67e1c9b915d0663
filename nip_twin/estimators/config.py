"""Configuration and outputs of the online estimators: :class:`EstimatorConfig` (tuning, SI
units, validated with one-line errors), :class:`VibrationEstimate` (a snapshot) and
:class:`EstimateTrace` (per-sample history of the block path)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass(frozen=True)
class EstimatorConfig:
    """Tuning of :class:`~nip_twin.estimators.online.OnlineVibrationEstimator` (SI units).

    sample_rate_Hz: nominal sampling rate fs (the filter coefficients assume h = 1/fs).
    freq_min_Hz, freq_max_Hz: expected vibration band (default 20-300 Hz).
    highpass_Hz: band-pass lower edge (default freq_min_Hz/2).
    lowpass_Hz: band-pass upper edge (default min(2*freq_max_Hz, 0.45*fs)).
    filter_order: Butterworth order of each of the high- and low-pass (default 2).
    envelope_tau_s: tau_A, time constant of each of the two envelope sections (default 0.05 s).
    frequency_tau_s: tau_f, forgetting time of the period average (default 0.2 s).
    growth_tau_s: tau_s, forgetting time of the log-envelope regression (default 0.5 s).
    hysteresis: kappa, crossing hysteresis as a fraction of the envelope (default 0.3).
    max_gap_s: a timestamp step above this restarts the estimator (default 10/fs).
    noise_tau_s: tau_n, forgetting time of the online noise-floor estimate (default 1 s;
        :mod:`.noise`).
    snr_margin_dB: the signal stands *above the noise floor* where its in-band SNR
        ``(A_raw^2 - floor^2) / floor^2`` is at least this (default 6 dB: A_raw >= 2.24 floor);
        only there are estimates valid (:mod:`.online`).
    frequency_snr_dB: the frequency is valid only where the in-band SNR is at least this
        (default 12 dB; never below ``snr_margin_dB``): nearer the floor noise crossings bias
        the period average more than its se says (valid from 6 dB, at 2.5 kHz 6-7 dB the
        ±1.96 se interval held the truth in 58-83 % of seeds; from 10 dB, 78 % on a 10 kHz
        record growing at +0.5 1/s; docs/monitor.md, "Valid means within its interval").
    amplitude_floor, relative_floor: the noise floor (in-band noise amplitude, signal units) is
        ``max(F, relative_floor * |x0|, 1e-150)`` with ``F`` the online estimate of
        :mod:`.noise`, or ``amplitude_floor`` instead of it when that is > 0 (an override: a
        noise the out-of-band estimate cannot see, or a disturbance above the band it would
        count as noise); ``x0`` is the first sample of the run (about the DC level), so the
        rounding residue ~1e-14 |DC| of removing a constant is never a vibration. Below the
        margin the growth regression and the period average are cleared and restart when the
        signal rises above it again. Defaults 0 and 1e-12.
    window_s: T_w, length of the sliding window fitted by damped-sinusoid least squares
        (:mod:`.window`; default 1.5 s): where a fit is in effect (the window full and above
        the noise floor) it gives the amplitude, frequency and growth rate and their standard
        errors, near the Cramér–Rao bound of that window; 0 turns the stage off (the recursive
        values only). The stage runs only where the window holds at least 3 periods of
        ``freq_min_Hz`` and its hop at least 8 samples (:attr:`window_active`; otherwise off,
        not an error: the monitor node derives its parameter ranges from what this class
        accepts). 1.5 s: about the growth
        regression's effective length (an exponential weight of tau_s = 0.5 s has the slope
        variance of a 1.8 s rectangle), so the growth rate keeps its accuracy while the
        frequency gains the window's.
    window_hop_s: time between two windows fitted (default 0.2 s; each fitted when the
        estimate is first read after its hop).
    """

    sample_rate_Hz: float
    freq_min_Hz: float = 20.0
    freq_max_Hz: float = 300.0
    highpass_Hz: Optional[float] = None
    lowpass_Hz: Optional[float] = None
    filter_order: int = 2
    envelope_tau_s: float = 0.05
    frequency_tau_s: float = 0.2
    growth_tau_s: float = 0.5
    hysteresis: float = 0.3
    max_gap_s: Optional[float] = None
    amplitude_floor: float = 0.0
    relative_floor: float = 1e-12
    noise_tau_s: float = 1.0
    snr_margin_dB: float = 6.0
    frequency_snr_dB: float = 12.0
    window_s: float = 1.5
    window_hop_s: float = 0.2

    def __post_init__(self) -> None:
        def bad(name, value, rng):
            raise ValueError(f"EstimatorConfig.{name} = {value!r} out of range: must be {rng}")

        fs = self.sample_rate_Hz
        if not (math.isfinite(fs) and fs > 0):
            bad("sample_rate_Hz", fs, "> 0")
        if not (0 < self.freq_min_Hz < self.freq_max_Hz < fs / 2):
            bad("freq_min_Hz/freq_max_Hz", (self.freq_min_Hz, self.freq_max_Hz),
                f"0 < freq_min_Hz < freq_max_Hz < fs/2 = {fs / 2}")
        hp, lp = self.highpass_hz_eff, self.lowpass_hz_eff
        if not (0 < hp < self.freq_min_Hz):
            bad("highpass_Hz", hp, f"0 < highpass_Hz < freq_min_Hz = {self.freq_min_Hz}")
        if not (self.freq_max_Hz < lp < fs / 2):
            bad("lowpass_Hz", lp, f"freq_max_Hz = {self.freq_max_Hz} < lowpass_Hz < fs/2")
        if self.filter_order not in (1, 2, 3, 4):
            bad("filter_order", self.filter_order, "1..4")
        for name in ("envelope_tau_s", "frequency_tau_s", "growth_tau_s", "noise_tau_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 2.0 / fs):
                bad(name, v, f"> 2 sample periods ({2.0 / fs} s)")
        if not (0 <= self.hysteresis < 1):
            bad("hysteresis", self.hysteresis, "in [0, 1)")
        if not (self.max_gap_s_eff > 1.0 / fs):
            bad("max_gap_s", self.max_gap_s, f"> one sample period ({1.0 / fs} s)")
        if not (math.isfinite(self.amplitude_floor) and self.amplitude_floor >= 0):
            bad("amplitude_floor", self.amplitude_floor, ">= 0")
        if not (0 <= self.relative_floor < 1e-3):
            bad("relative_floor", self.relative_floor, "in [0, 1e-3)")
        if not (math.isfinite(self.snr_margin_dB) and 0 <= self.snr_margin_dB <= 40):
            bad("snr_margin_dB", self.snr_margin_dB, "in [0, 40] dB")
        if not (math.isfinite(self.frequency_snr_dB) and 0 <= self.frequency_snr_dB <= 40):
            bad("frequency_snr_dB", self.frequency_snr_dB, "in [0, 40] dB")
        if not (math.isfinite(self.window_s) and self.window_s >= 0):
            bad("window_s", self.window_s, ">= 0 s (0: off)")
        if not (math.isfinite(self.window_hop_s) and self.window_hop_s > 0):
            bad("window_hop_s", self.window_hop_s, "> 0 s")

    @property
    def highpass_hz_eff(self) -> float:
        return self.freq_min_Hz / 2 if self.highpass_Hz is None else float(self.highpass_Hz)

    @property
    def lowpass_hz_eff(self) -> float:
        if self.lowpass_Hz is not None:
            return float(self.lowpass_Hz)
        return min(2 * self.freq_max_Hz, 0.45 * self.sample_rate_Hz)

    @property
    def noise_highpass_hz_eff(self) -> float:
        """Edge of the noise floor's out-of-band high-pass (Hz): the band-pass's upper edge,
        at least ``min(2 freq_max_Hz, 0.45 fs)``."""
        return max(self.lowpass_hz_eff, min(2 * self.freq_max_Hz, 0.45 * self.sample_rate_Hz))

    @property
    def window_active(self) -> bool:
        """The window fit runs: ``window_s >= 3/freq_min_Hz`` (> 0) and ``window_hop_s >= 8/fs``."""
        return (self.window_s > 0 and self.window_s >= 3.0 / self.freq_min_Hz
                and self.window_hop_s >= 8.0 / self.sample_rate_Hz)

    @property
    def max_gap_s_eff(self) -> float:
        return 10.0 / self.sample_rate_Hz if self.max_gap_s is None else float(self.max_gap_s)


@dataclass(frozen=True)
class VibrationEstimate:
    """Snapshot of the estimates after the last accepted sample.

    amplitude: peak amplitude of the oscillating part (signal units), NaN before the envelope
        starts; ``amplitude_valid`` after warm-up.
    frequency_Hz: dominant frequency (Hz), NaN before the first two committed crossings.
    growth_rate_per_s: slope sigma of log-amplitude (1/s), NaN before the regression starts.
    samples_seen: accepted samples (all time); samples_nonfinite, samples_out_of_order:
        skipped samples; samples_missing: samples never received in gaps of the stamps (transport
        loss: a step of k = round(dt·fs) > 1 periods counts k − 1 less the non-finite samples
        received inside it, bridged or not); resets: restarts caused by gaps longer than
        ``max_gap_s``; last_time: timestamp (s) of the last accepted sample (NaN if none);
        time_since_start_s: elapsed since the last (re)start; mean_sample_rate_Hz: the rate
        received, (samples - 1)/elapsed since the last (re)start (NaN below two samples);
        with the samples missing in that run (the estimator's ``missing_in_run``) it is the
        rate of the stamps -- the monitor tells a transport loss from a misconfigured rate
        by the two.
    below_floor: after the envelope's warm-up, the signal does not stand above the noise floor
        by ``EstimatorConfig.snr_margin_dB``: no vibration above the noise (a statement, not an
        unknown); no estimate is valid meanwhile and the growth fit and the period average are
        cleared.
    noise_floor: in-band noise amplitude (signal units): the envelope noise alone reads
        (:mod:`.noise`; ``amplitude_floor`` if set), NaN before the envelope starts.
    snr_dB: in-band signal-to-noise ratio ``10 log10((A_raw^2 - floor^2) / floor^2)`` (dB;
        -inf when the envelope is at or below the floor).
    amplitude_se, frequency_se_Hz, growth_rate_se_per_s: standard errors of the three
        estimates (their units), from the noise floor and the stages' weights
        (:mod:`.uncertainty`); NaN where not defined. ``estimate +- 1.96 se`` is a 95 %
        interval (calibration tested over 200 seeds).
    """

    amplitude: float
    amplitude_valid: bool
    frequency_Hz: float
    frequency_valid: bool
    growth_rate_per_s: float
    growth_rate_valid: bool
    samples_seen: int
    samples_nonfinite: int
    samples_out_of_order: int
    resets: int
    last_time: float
    time_since_start_s: float
    mean_sample_rate_Hz: float
    below_floor: bool = False
    samples_missing: int = 0
    noise_floor: float = math.nan
    snr_dB: float = math.nan
    amplitude_se: float = math.nan
    frequency_se_Hz: float = math.nan
    growth_rate_se_per_s: float = math.nan

    @property
    def valid(self) -> bool:
        """All three estimates valid."""
        return self.amplitude_valid and self.frequency_valid and self.growth_rate_valid


@dataclass(frozen=True)
class EstimateTrace:
    """Per-accepted-sample history returned by ``update_block(..., trace=True)``: element i
    equals what ``estimate()`` would have returned right after accepted sample i (the
    fields of :class:`VibrationEstimate` of the same names)."""

    t: np.ndarray
    amplitude: np.ndarray
    amplitude_valid: np.ndarray
    frequency_Hz: np.ndarray
    frequency_valid: np.ndarray
    growth_rate_per_s: np.ndarray
    growth_rate_valid: np.ndarray
    below_floor: np.ndarray
    noise_floor: np.ndarray
    snr_dB: np.ndarray
    amplitude_se: np.ndarray
    frequency_se_Hz: np.ndarray
    growth_rate_se_per_s: np.ndarray

    NAMES = ("t", "amplitude", "amplitude_valid", "frequency_Hz", "frequency_valid",
             "growth_rate_per_s", "growth_rate_valid", "below_floor", "noise_floor", "snr_dB",
             "amplitude_se", "frequency_se_Hz", "growth_rate_se_per_s")
    FLAGS = ("amplitude_valid", "frequency_valid", "growth_rate_valid", "below_floor")

    @staticmethod
    def concatenate(parts) -> "EstimateTrace":
        names = EstimateTrace.NAMES
        if not parts:
            return EstimateTrace(*[np.zeros(0, dtype=bool if n in EstimateTrace.FLAGS else float)
                                   for n in names])
        if len(parts) == 1:
            return parts[0]
        return EstimateTrace(*[np.concatenate([getattr(p, n) for p in parts]) for n in names])
