"""Online, constant-cost vibration estimators: envelope, dominant frequency, growth rate.

No ROS imports: the monitor node is a thin adapter over :class:`OnlineVibrationEstimator`.

Input: a scalar signal ``x[n]`` (displacement in m, ``x1 - x2``, or a force in N -- any unit;
every estimate is *scale-free*: multiplying the signal by ``c`` multiplies the amplitude by
``|c|`` and leaves frequency and growth rate unchanged) with strictly increasing timestamps
``t[n]`` in seconds, sampled uniformly or nearly uniformly at the configured nominal rate
``fs = 1/h`` (1-10 kHz intended). The linear filters assume the nominal step ``h``; the
zero-crossing times and the growth-rate regression use the real timestamps.

Pipeline (all recursions have a fixed number of state variables; cost per sample is constant):

1. **Band-pass** (DC removal + noise limiting): Butterworth high-pass of order ``order`` at
   ``f_hp`` followed by a Butterworth low-pass of order ``order`` at ``f_lp`` (scipy
   ``butter(..., output='sos')``), ``y = BP{x}``. The filter state is initialised at the
   steady state of the first sample (``sosfilt_zi * x[0]``) so a DC offset (e.g. a 60 kN static
   force) causes no start-up transient.
2. **Envelope** (mean square with exponential forgetting, two cascaded first-order sections,
   time constant ``tau_A`` each, ``lam_A = exp(-h/tau_A)``, ``b_A = 1 - lam_A``)::

       q1[n] = b_A*y[n]^2 + lam_A*q1[n-1]        g1[n] = b_A + lam_A*g1[n-1]
       m[n]  = b_A*q1[n]  + lam_A*m[n-1]         g[n]  = b_A*g1[n] + lam_A*g[n-1]
       A_raw[n] = sqrt(2*m[n]/g[n])

   ``g`` is the same filter applied to ones (start-up normalisation, -> 1). For a sinusoid
   ``y^2 = A^2/2 (1 - cos 2wt)``: the cascade passes the mean with gain 1 and the ripple at
   ``2f`` with gain ``|H_A(2f)| ~ 1/(1 + (4 pi f tau_A)^2)``. For an exponentially growing
   sinusoid ``A e^(sigma t) sin(wt)`` the input to the cascade is ``e^(2 sigma t)`` times a
   constant, and a linear filter returns it multiplied by ``H_A(z = e^(2 sigma h)) =
   (b_A / (1 - lam_A e^(-2 sigma h)))^2 ~ (1 + 2 sigma tau_A)^-2`` -- a pure factor (so the
   log-envelope slope is unbiased) which the reported amplitude divides out using the
   estimated ``sigma``; likewise the band-pass gain ``|H_BP(e^((sigma + j 2 pi f) h))|`` at the
   estimated frequency. Reported::

       amplitude = A_raw / sqrt(H_A(e^(2 sigma_c h))) / |H_BP(e^((sigma_c + j 2 pi f) h))|

   with ``sigma_c`` the growth estimate clipped to ``|sigma_c| <= 0.4/tau_A`` (0 until the
   regression has run ``4 tau_A``) and the band-pass factor 1 while the frequency is not valid.
   Why RMS and not quadrature demodulation: squaring is memoryless and the rest is linear, so
   the envelope does not depend on a frequency estimate (no lock-in, no loop), the block path
   is exact (``sosfilt``), and its response to exponential envelopes is known in closed form.
   Noise inside the pass band adds to the mean square (bias
   ``sqrt(1 + P_noise,in-band/P_signal) - 1``).
3. **Dominant frequency** by zero crossings with hysteresis and sub-sample interpolation: an
   upward crossing ``y[n-1] <= 0 < y[n]`` is located by linear interpolation
   ``tc = t[n-1] + (t[n]-t[n-1]) * (-y[n-1]) / (y[n]-y[n-1])``; it is committed when ``y``
   next exceeds ``+kappa*A_raw`` after having been below ``-kappa*A_raw`` (so noise cannot
   produce extra crossings). Periods ``P_k = tc_k - tc_(k-1)`` inside
   ``[0.5/f_max, 2/f_min]`` are averaged with a normalised exponential forgetting of time
   constant ``tau_f`` (``beta_k = 1 - exp(-P_k/tau_f)``)::

       num_k = (1-beta_k) num_(k-1) + beta_k P_k ;  den_k = (1-beta_k) den_(k-1) + beta_k
       f = den_k / num_k

   (the mean period, not the mean of 1/P: the sum of periods telescopes, so bounded
   crossing-time errors do not bias it).
4. **Growth rate** ``sigma`` (1/s): exponentially weighted least-squares line through
   ``L[n] = log A_raw[n]`` (fed only while ``A_raw`` is above the floor) against time,
   forgetting ``lam_s = exp(-h/tau_s)`` per sample (window: weight ``e^(-age/tau_s)``).
   With ``u = t - t_ref`` and ``Lc = L - L_ref`` (origins moved forward every ``tau_s`` of
   samples, exactly, to keep the sums well conditioned) five first-order sums
   ``S_v[n] = (1-lam_s) v[n] + lam_s S_v[n-1]`` for ``v in {1, u, u^2, Lc, u*Lc}`` give
   ``sigma = (S_1 S_uL - S_u S_L) / (S_1 S_uu - S_u^2)``.

Warm-up (elapsed time since the first sample after a (re)start, ``T_bp`` = time for the slowest
band-pass pole to decay by 1e-3; each threshold is reached at the next sample):

* envelope and crossing detection start at ``T_bp``; the envelope is warmed up at
  ``T_bp + 4 tau_A``;
* the regression starts ``6 tau_A`` after the envelope is (again) above the floor, i.e. at
  ``T_bp + 6 tau_A`` on a live signal (after the envelope's start-up drift); an envelope at or
  below the floor (see ``EstimatorConfig.relative_floor``) clears it;
* the growth rate is valid ``2 tau_s`` after the regression (re)started:
  ``T_bp + 6 tau_A + 2 tau_s``;
* the regression's ``sigma`` corrects the amplitude ``4 tau_A`` after the regression
  started; the amplitude is valid when the envelope is warmed up and either that correction
  is available (``T_bp + 10 tau_A``) or the envelope is at/below the floor (no vibration);
* frequency valid once at least 3 periods and ``2 tau_f`` of period time have been averaged,
  and while the last committed crossing is not older than ``3/f_hp`` (stale otherwise).

Input handling (both paths identical): a sample with a NaN/inf timestamp or value (or
``|value| > 1e150``) is skipped and counted (``samples_nonfinite``); a sample whose timestamp
is not strictly greater than the last accepted one (duplicate or out of order) is skipped
and counted (``samples_out_of_order``); if the step to the last accepted sample exceeds
``max_gap_s`` the estimator restarts at that sample (all estimates invalid again until
warm-up; counted in ``resets``). Shorter gaps are bridged (the filters treat the next sample
as the next uniform one) and the samples never received in them are counted
(``samples_missing``: a step of round(dt·fs) = k > 1 sample periods counts k − 1, less the
samples that did arrive inside it with a finite stamp but were skipped as non-finite), so
samples lost in transport are not silent and are not confused with bad values.

``update_block`` gives the same result as calling ``update`` sample by sample (same
recursions; ``scipy.signal.sosfilt`` with carried ``zi`` for the linear parts, the same scalar
operations in the same order in the sample path), for any split of the data into blocks.

Run ``python -m nip_twin.estimators --accuracy-table`` for the measured accuracy table on
synthetic signals and ``--simulator-table`` for the estimates on the twin's own output
against its rightmost characteristic root (both in docs/monitor.md).
"""

from __future__ import annotations

import argparse
import cmath
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy import signal

__all__ = [
    "EstimatorConfig",
    "VibrationEstimate",
    "EstimateTrace",
    "OnlineVibrationEstimator",
    "synthetic_signal",
    "measure_accuracy",
    "accuracy_row",
    "accuracy_table",
    "simulator_table",
]


@dataclass(frozen=True)
class EstimatorConfig:
    """Tuning of :class:`OnlineVibrationEstimator` (SI units).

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
    amplitude_floor, relative_floor: an envelope A_raw at or below
        ``floor = max(amplitude_floor, relative_floor * |x0|, 1e-150)`` (``x0`` the first sample
        of the run, i.e. about the DC level) counts as *no vibration*: the growth regression is
        cleared and restarts ``6 tau_A`` after the envelope rises above the floor again (so an
        exactly-still signal, or the rounding residue ~1e-14 |DC| of removing a constant,
        followed by a kick does not poison the log-envelope fit). Defaults 0 and 1e-12.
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
        for name in ("envelope_tau_s", "frequency_tau_s", "growth_tau_s"):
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

    @property
    def highpass_hz_eff(self) -> float:
        return self.freq_min_Hz / 2 if self.highpass_Hz is None else float(self.highpass_Hz)

    @property
    def lowpass_hz_eff(self) -> float:
        if self.lowpass_Hz is not None:
            return float(self.lowpass_Hz)
        return min(2 * self.freq_max_Hz, 0.45 * self.sample_rate_Hz)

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
        skipped samples; samples_missing: samples never received inside bridged gaps (a
        step of k = round(dt·fs) > 1 periods, dt ≤ ``max_gap_s``, counts k − 1 less the
        non-finite samples received inside it); resets: restarts caused by longer gaps; last_time: timestamp (s) of the last
        accepted sample (NaN if none); time_since_start_s: elapsed since the last (re)start;
        mean_sample_rate_Hz: (samples - 1)/elapsed since the last (re)start (NaN below two
        samples) -- compare with the configured rate to detect a misconfiguration.
    below_floor: the envelope is at or below the floor (``EstimatorConfig.relative_floor``,
        ``amplitude_floor``): no measurable vibration; the growth fit is cleared meanwhile.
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

    @property
    def valid(self) -> bool:
        """All three estimates valid."""
        return self.amplitude_valid and self.frequency_valid and self.growth_rate_valid


@dataclass(frozen=True)
class EstimateTrace:
    """Per-accepted-sample history returned by ``update_block(..., trace=True)``: element i
    equals what ``estimate()`` would have returned right after accepted sample i."""

    t: np.ndarray
    amplitude: np.ndarray
    amplitude_valid: np.ndarray
    frequency_Hz: np.ndarray
    frequency_valid: np.ndarray
    growth_rate_per_s: np.ndarray
    growth_rate_valid: np.ndarray

    @staticmethod
    def concatenate(parts) -> "EstimateTrace":
        names = ("t", "amplitude", "amplitude_valid", "frequency_Hz", "frequency_valid",
                 "growth_rate_per_s", "growth_rate_valid")
        if not parts:
            return EstimateTrace(*[np.zeros(0, dtype=bool if n.endswith("valid") else float)
                                   for n in names])
        return EstimateTrace(*[np.concatenate([getattr(p, n) for p in parts]) for n in names])


def _ema_sos(lam: float) -> np.ndarray:
    """One first-order section y[n] = (1-lam) x[n] + lam y[n-1] in sosfilt layout."""
    return np.array([[1.0 - lam, 0.0, 0.0, 1.0, -lam, 0.0]])


class OnlineVibrationEstimator:
    """Online amplitude / frequency / growth-rate estimator (see the module docstring for the
    recursions, time constants and warm-up). Constant memory, constant cost per sample.

    Usage::

        est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=1000.0))
        est.update(t_s, force_N)                  # one sample
        est.update_block(t_array, force_array)    # many; same result as a loop of update()
        e = est.estimate()                        # VibrationEstimate (frozen dataclass)
        if e.amplitude_valid: ...

    The sample path is plain Python arithmetic that mirrors, operation by operation,
    ``scipy.signal.sosfilt``'s transposed direct form II (a call of sosfilt costs ~50 us, too
    much per sample); the block path calls sosfilt with the carried ``zi``. The two agree to
    rounding (tested to 1e-12 relative). Blocks of at most ``SMALL_BLOCK`` samples without a
    trace are run through the sample path (less call overhead).
    """

    #: update_block without trace runs blocks up to this size through the sample path
    SMALL_BLOCK = 200
    #: larger |value| counts as non-finite (its square would overflow)
    MAX_ABS_VALUE = 1e150

    def __init__(self, config: EstimatorConfig):
        self.config = c = config
        fs = c.sample_rate_Hz
        self.h = h = 1.0 / fs
        sos_hp = signal.butter(c.filter_order, c.highpass_hz_eff, "highpass", fs=fs, output="sos")
        sos_lp = signal.butter(c.filter_order, c.lowpass_hz_eff, "lowpass", fs=fs, output="sos")
        self.sos_bp = np.vstack([sos_hp, sos_lp])
        self._sos_bp_tuple = [tuple(float(v) for v in row) for row in self.sos_bp]
        self._zi_unit = signal.sosfilt_zi(self.sos_bp)  # steady state for unit DC input
        poles = np.concatenate([np.roots(np.r_[1.0, s[4:]]) for s in self.sos_bp])
        rate = -math.log(float(np.max(np.abs(poles)))) * fs  # slowest decay rate, 1/s
        self.t_bp = math.log(1e3) / rate
        self.lam_A = math.exp(-h / c.envelope_tau_s)
        self.b_A = 1.0 - self.lam_A
        self.sos_A = np.vstack([_ema_sos(self.lam_A), _ema_sos(self.lam_A)])
        self.lam_s = math.exp(-h / c.growth_tau_s)
        self.b_s = 1.0 - self.lam_s
        self.sos_s = _ema_sos(self.lam_s)
        self.recentre_every = max(1, int(round(c.growth_tau_s * fs)))
        self._max_gap = c.max_gap_s_eff
        self._fs = float(fs)
        self._kappa = float(c.hysteresis)
        # elapsed-time thresholds after a (re)start
        self.t_env = self.t_bp
        self.t_env_warm = self.t_bp + 4 * c.envelope_tau_s  # envelope warmed up
        self.reg_delay = 6 * c.envelope_tau_s  # above the floor this long -> regression runs
        self.corr_delay = 4 * c.envelope_tau_s  # regression this long -> sigma corrects A
        self.growth_delay = 2 * c.growth_tau_s  # regression this long -> sigma valid
        self.p_min = 0.5 / c.freq_max_Hz
        self.p_max = 2.0 / c.freq_min_Hz
        self.f_stale_s = 3.0 / c.highpass_hz_eff
        self.f_acc_min = 2 * c.frequency_tau_s
        self.sigma_clip = 0.4 / c.envelope_tau_s
        self.samples_seen = 0
        self.samples_nonfinite = 0
        self.samples_out_of_order = 0
        self.samples_missing = 0
        self._skipped_inside = 0     # non-finite samples with a finite stamp since the last accepted
        self.resets = 0
        self.t_last = -math.inf
        self._started = False
        self._init_run_state()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget all signal state (counters kept); the next sample starts a new run."""
        self._started = False
        self.t_last = -math.inf
        self._skipped_inside = 0
        self._init_run_state()

    def _init_run_state(self) -> None:
        ns = self.sos_bp.shape[0]
        self.t0 = math.nan
        self.n_run = 0
        self.floor2 = 1e-300
        self.above_since = math.nan
        self.zi_bp = [[0.0, 0.0] for _ in range(ns)]
        self.env_started = False
        self.zA = [0.0, 0.0, 0.0, 0.0]  # states: q1, m (for y^2), g1, g (for ones): lam*output
        self.m = 0.0
        self.g = 0.0
        # crossings
        self.zc_yprev = math.nan
        self.zc_tprev = math.nan
        self.armed = False
        self.pending = math.nan
        # frequency average
        self.f_num = 0.0
        self.f_den = 0.0
        self.f_acc = 0.0
        self.f_nper = 0
        self.last_tc = math.nan
        self._clear_regression()

    def _clear_regression(self) -> None:
        self.reg_started = False
        self.t_reg_start = math.nan
        self.n_reg = 0
        self.t_ref = 0.0
        self.L_ref = 0.0
        self.S = [0.0, 0.0, 0.0, 0.0, 0.0]  # S_1, S_u, S_uu, S_L, S_uL (outputs)

    def _start(self, t: float, x: float) -> None:
        self._init_run_state()
        self._started = True
        self.t0 = t
        c = self.config
        self.floor2 = max(c.amplitude_floor, c.relative_floor * abs(x), 1e-150) ** 2
        self.zi_bp = [[float(self._zi_unit[s, 0] * x), float(self._zi_unit[s, 1] * x)]
                      for s in range(self.sos_bp.shape[0])]

    # ------------------------------------------------------------ shared scalar pieces
    def _commit(self, tc: float) -> None:
        """Frequency average update at a committed upward crossing time tc (s)."""
        last = self.last_tc
        self.last_tc = tc
        if last != last:  # NaN: first crossing
            return
        p = tc - last
        if not (self.p_min <= p <= self.p_max):
            return
        beta = 1.0 - math.exp(-p / self.config.frequency_tau_s)
        self.f_num = (1.0 - beta) * self.f_num + beta * p
        self.f_den = (1.0 - beta) * self.f_den + beta
        self.f_acc += p
        self.f_nper += 1

    def _recentre(self, t: float, L: float) -> None:
        """Move the regression origin to (t, L) exactly (algebraic shift of the sums)."""
        c = t - self.t_ref
        d = L - self.L_ref
        s1, su, suu, sl, sul = self.S
        self.S = [s1, su - c * s1, suu - 2.0 * c * su + c * c * s1, sl - d * s1,
                  sul - c * sl - d * su + c * d * s1]
        self.t_ref = t
        self.L_ref = L

    def _sigma(self) -> float:
        s1, su, suu, sl, sul = self.S
        den = s1 * suu - su * su
        return (s1 * sul - su * sl) / den if den > 0 else math.nan

    # ------------------------------------------------------------------ sample path
    def update(self, t: float, value: float) -> None:
        """Process one sample: ``t`` timestamp (s), ``value`` in signal units. Constant cost,
        no allocation that grows.

        * ``t`` or ``value`` NaN/inf, or ``|value| > MAX_ABS_VALUE`` (1e150, its square would
          overflow): sample skipped, ``samples_nonfinite += 1``;
        * ``t <= last accepted t`` (duplicate or out of order): skipped,
          ``samples_out_of_order += 1``;
        * ``t - last accepted t > max_gap_s``: the estimator restarts at this sample
          (``resets += 1``; every ``*_valid`` flag false until the warm-up has passed again);
        * otherwise the sample is accepted (``samples_seen += 1``, ``last_time = t``), and a
          step of k = round((t − last t)·fs) > 1 periods adds to ``samples_missing`` the k − 1
          samples it spans, less those received in it and skipped as non-finite.

        The recursions are listed in the module docstring.
        """
        t = float(t)
        x = float(value)
        if not (math.isfinite(t) and abs(x) <= self.MAX_ABS_VALUE):
            self.samples_nonfinite += 1
            if t > self.t_last:          # received inside the coming step: not missing
                self._skipped_inside += 1
            return
        if t <= self.t_last:
            self.samples_out_of_order += 1
            return
        if not self._started:
            self._start(t, x)
        elif t - self.t_last > self._max_gap:
            self.resets += 1
            self._start(t, x)
        else:
            k = round((t - self.t_last) * self._fs)
            if k > 1:
                self.samples_missing += max(k - 1 - self._skipped_inside, 0)
        self._skipped_inside = 0
        self.t_last = t
        self.samples_seen += 1
        self.n_run += 1
        # band-pass, same operation order as scipy's sosfilt
        for s, (b0, b1, b2, _, a1, a2) in enumerate(self._sos_bp_tuple):
            z = self.zi_bp[s]
            y = b0 * x + z[0]
            z[0] = b1 * x - a1 * y + z[1]
            z[1] = b2 * x - a2 * y
            x = y
        y = x
        el = t - self.t0
        if el < self.t_env:
            return
        self.env_started = True
        lam, b = self.lam_A, self.b_A
        zA = self.zA
        v = y * y
        q1 = b * v + zA[0]
        zA[0] = lam * q1
        m = b * q1 + zA[1]
        zA[1] = lam * m
        g1 = b * 1.0 + zA[2]
        zA[2] = lam * g1
        g = b * g1 + zA[3]
        zA[3] = lam * g
        self.m, self.g = m, g
        a2x = 2.0 * m / g
        a_raw = math.sqrt(a2x)
        # crossings with hysteresis
        yp, tp = self.zc_yprev, self.zc_tprev
        if yp <= 0.0 and y > 0.0:
            self.pending = tp + (t - tp) * (-yp) / (y - yp)
        thr = self._kappa * a_raw
        if y < -thr:
            self.armed = True
        elif y > thr and self.armed:
            self.armed = False
            self._commit(self.pending)
        self.zc_yprev, self.zc_tprev = y, t
        if a2x > self.floor2:
            if self.above_since != self.above_since:  # NaN: just rose above the floor
                self.above_since = t
            if t - self.above_since < self.reg_delay:
                return
        else:
            self.above_since = math.nan
            if self.reg_started:
                self._clear_regression()
            return
        L = 0.5 * math.log(a2x)
        if not self.reg_started:
            self.reg_started = True
            self.t_reg_start = t
            self.t_ref, self.L_ref = t, L
        u = t - self.t_ref
        Lc = L - self.L_ref
        lam, b = self.lam_s, self.b_s
        S = self.S
        S[0] = b * 1.0 + lam * S[0]
        S[1] = b * u + lam * S[1]
        S[2] = b * (u * u) + lam * S[2]
        S[3] = b * Lc + lam * S[3]
        S[4] = b * (u * Lc) + lam * S[4]
        self.n_reg += 1
        if self.n_reg % self.recentre_every == 0:
            self._recentre(t, L)

    # ------------------------------------------------------------------ block path
    def update_block(self, t, values, trace: bool = False) -> Optional[EstimateTrace]:
        """Process arrays of timestamps (s) and values (1-D, equal length): the same result
        as ``update`` called on each pair in order (same skipping, counting and restarts;
        agreement to rounding, tested to 1e-12 relative), for any split into blocks. Linear
        parts run in ``scipy.signal.sosfilt`` with carried ``zi``; the crossing detector is
        vectorised; the few period updates per block are a short Python loop.

        With ``trace=True`` returns an :class:`EstimateTrace` over the accepted samples
        (element i equals ``estimate()`` right after accepted sample i); otherwise None.
        """
        t = np.asarray(t, dtype=float).ravel()
        x = np.asarray(values, dtype=float).ravel()
        if t.shape != x.shape:
            raise ValueError(f"t and values differ in length: {t.size} vs {x.size}")
        if not trace and t.size <= self.SMALL_BLOCK:
            # per-call overhead of the vectorised path exceeds the scalar loop here
            up = self.update
            for ti, xi in zip(t.tolist(), x.tolist()):
                up(ti, xi)
            return None
        with np.errstate(invalid="ignore"):
            finite = np.isfinite(t) & (np.abs(x) <= self.MAX_ABS_VALUE)
        self.samples_nonfinite += int(np.count_nonzero(~finite))
        tf = np.where(finite, t, -np.inf)
        prev_max = np.maximum.accumulate(np.concatenate([[self.t_last], tf]))[:-1]
        accepted = finite & (t > prev_max)
        self.samples_out_of_order += int(np.count_nonzero(finite & ~accepted))
        ta, xa = t[accepted], x[accepted]
        # non-finite samples with a finite stamp, received inside the step to the next accepted one
        with np.errstate(invalid="ignore"):
            inside = np.cumsum(~finite & (t > prev_max))
        parts = []
        if not ta.size:
            self._skipped_inside += int(inside[-1]) if inside.size else 0
        else:
            steps = np.diff(np.concatenate([[self.t_last], ta]))
            gap = steps > self._max_gap
            if not self._started:
                gap[0] = False
            at = inside[np.flatnonzero(accepted)]
            received = np.diff(np.concatenate([[-self._skipped_inside], at]))
            self._skipped_inside = int(inside[-1] - at[-1])
            bridged = ~gap & np.isfinite(steps)          # the first step of a fresh start is inf
            lost = np.rint(steps[bridged] * self._fs) - 1 - received[bridged]
            self.samples_missing += int(np.sum(lost[lost > 0]))
            starts = np.flatnonzero(gap)
            bounds = np.concatenate([[0], starts, [ta.size]])
            for k in range(bounds.size - 1):
                i0, i1 = int(bounds[k]), int(bounds[k + 1])
                if i1 <= i0:
                    continue
                if not self._started:
                    self._start(float(ta[i0]), float(xa[i0]))
                elif gap[i0]:
                    self.resets += 1
                    self._start(float(ta[i0]), float(xa[i0]))
                tr = self._run(ta[i0:i1], xa[i0:i1], trace)
                if trace:
                    parts.append(tr)
        return EstimateTrace.concatenate(parts) if trace else None

    def _run(self, t: np.ndarray, x: np.ndarray, trace: bool) -> Optional[EstimateTrace]:
        """Process a gap-free run of accepted samples (estimator already started)."""
        n = t.size
        self.t_last = float(t[-1])
        self.samples_seen += n
        self.n_run += n
        zi = np.array(self.zi_bp)
        y, zi = signal.sosfilt(self.sos_bp, x, zi=zi)
        self.zi_bp = zi.tolist()
        el = t - self.t0
        nan = np.full(n, np.nan)
        amp_raw2 = nan.copy()
        f_tr = nan.copy()
        f_val = np.zeros(n, dtype=bool)
        sig_tr = nan.copy()
        treg_tr = nan.copy()
        i_env = int(np.argmax(el >= self.t_env)) if el[-1] >= self.t_env else n
        if i_env < n:
            self.env_started = True
            ye, te = y[i_env:], t[i_env:]
            ne = ye.size
            # envelope: cascade on [y^2, 1]
            inp = np.stack([ye * ye, np.ones(ne)], axis=1)
            # zi layout for axis=0: (section, state 0/1, column)
            zA = np.array([[[self.zA[0], self.zA[2]], [0.0, 0.0]],
                           [[self.zA[1], self.zA[3]], [0.0, 0.0]]])
            out, zA = signal.sosfilt(self.sos_A, inp, axis=0, zi=zA)
            self.zA = [float(zA[0, 0, 0]), float(zA[1, 0, 0]), float(zA[0, 0, 1]),
                       float(zA[1, 0, 1])]
            m, g = out[:, 0], out[:, 1]
            self.m, self.g = float(m[-1]), float(g[-1])
            a2x = 2.0 * m / g
            a_raw = np.sqrt(a2x)
            amp_raw2[i_env:] = a2x
            # crossings
            commits_idx, commits_t = self._crossings_block(ye, te, a_raw)
            # frequency: per-commit scalar updates (few per block)
            f0 = self.f_den / self.f_num if self.f_nper else np.nan
            ok0 = self.f_nper >= 3 and self.f_acc >= self.f_acc_min
            nc = len(commits_t)
            f_after = np.empty(nc + 1)
            ok_after = np.zeros(nc + 1, dtype=bool)
            tc_after = np.empty(nc + 1)
            f_after[0], ok_after[0], tc_after[0] = f0, ok0, self.last_tc
            for k, tc in enumerate(commits_t):
                self._commit(float(tc))
                f_after[k + 1] = self.f_den / self.f_num if self.f_nper else np.nan
                ok_after[k + 1] = self.f_nper >= 3 and self.f_acc >= self.f_acc_min
                tc_after[k + 1] = self.last_tc
            if trace:
                j = np.searchsorted(commits_idx, np.arange(ne), side="right")
                f_tr[i_env:] = f_after[j]
                f_val[i_env:] = ok_after[j] & ((te - tc_after[j]) <= self.f_stale_s)
            # regression over the stretches above the floor (usually one per block)
            above = a2x > self.floor2
            edges = np.flatnonzero(above[1:] != above[:-1]) + 1
            bounds = np.concatenate([[0], edges, [ne]])
            for k in range(bounds.size - 1):
                i, j = int(bounds[k]), int(bounds[k + 1])
                if not above[i]:
                    self.above_since = math.nan
                    if self.reg_started:
                        self._clear_regression()
                    continue
                if self.above_since != self.above_since:
                    self.above_since = float(te[i])
                ok = (te[i:j] - self.above_since) >= self.reg_delay
                if not ok[-1]:
                    continue
                k0 = i + int(np.argmax(ok))
                sig_reg = self._regress_block(te[k0:j], 0.5 * np.log(a2x[k0:j]), trace)
                if trace:
                    sig_tr[i_env + k0:i_env + j] = sig_reg
                    treg_tr[i_env + k0:i_env + j] = self.t_reg_start
        if not trace:
            return None
        return self._make_trace(t, el, amp_raw2, f_tr, f_val, sig_tr, treg_tr)

    def _crossings_block(self, y, t, a_raw):
        """Vectorised hysteresis crossing detector; returns (sample indices, times) of the
        committed crossings and updates the carried detector state."""
        n = y.size
        yp = np.concatenate([[self.zc_yprev], y[:-1]])
        tp = np.concatenate([[self.zc_tprev], t[:-1]])
        with np.errstate(invalid="ignore", divide="ignore"):
            zc = (yp <= 0.0) & (y > 0.0)
            tcand = tp + (t - tp) * (-yp) / (y - yp)
        thr = self._kappa * a_raw
        ev = np.where(y < -thr, -1, np.where(y > thr, 1, 0))
        idx = np.arange(n)
        last_nz = np.maximum.accumulate(np.where(ev != 0, idx, -1))
        prev_nz = np.concatenate([[-1], last_nz[:-1]])
        carried_ev = -1 if self.armed else 1
        prev_ev = np.where(prev_nz >= 0, ev[np.maximum(prev_nz, 0)], carried_ev)
        commit = (ev == 1) & (prev_ev == -1)
        last_zc = np.maximum.accumulate(np.where(zc, idx, -1))
        ci = np.flatnonzero(commit)
        lz = last_zc[ci]
        ct = np.where(lz >= 0, tcand[np.maximum(lz, 0)], self.pending)
        # carried state
        if last_nz[-1] >= 0:
            self.armed = bool(ev[last_nz[-1]] == -1)
        if last_zc[-1] >= 0:
            self.pending = float(tcand[last_zc[-1]])
        self.zc_yprev, self.zc_tprev = float(y[-1]), float(t[-1])
        return ci, ct

    def _regress_block(self, t, L, trace):
        """Regression sums over a run, split at the re-centring points; returns sigma per
        sample if trace else None."""
        n = t.size
        out_sig = np.full(n, np.nan) if trace else None
        i = 0
        if not self.reg_started:
            self.reg_started = True
            self.t_reg_start = float(t[0])
            self.t_ref, self.L_ref = float(t[0]), float(L[0])
        lam = self.lam_s
        while i < n:
            room = self.recentre_every - (self.n_reg % self.recentre_every)
            j = min(n, i + room)
            u = t[i:j] - self.t_ref
            Lc = L[i:j] - self.L_ref
            inp = np.stack([np.ones(j - i), u, u * u, Lc, u * Lc], axis=1)
            zi = np.zeros((1, 2, 5))  # (section, state 0/1, column)
            zi[0, 0, :] = lam * np.array(self.S)
            S, _ = signal.sosfilt(self.sos_s, inp, axis=0, zi=zi)
            self.S = [float(v) for v in S[-1]]
            self.n_reg += j - i
            if trace:
                s1, su, suu, sl, sul = S.T
                den = s1 * suu - su * su
                with np.errstate(invalid="ignore", divide="ignore"):
                    out_sig[i:j] = np.where(den > 0, (s1 * sul - su * sl) / den, np.nan)
            if self.n_reg % self.recentre_every == 0:
                self._recentre(float(t[j - 1]), float(L[j - 1]))
            i = j
        return out_sig

    # ------------------------------------------------------------------ outputs
    def _correct_scalar(self, a2x, sigma, use_sigma, f, f_ok):
        """Scalar twin of :meth:`_correct` (used by :meth:`estimate`)."""
        sc = min(max(sigma, -self.sigma_clip), self.sigma_clip) if use_sigma else 0.0
        h = self.h
        hA = (self.b_A / (1.0 - self.lam_A * math.exp(-2.0 * sc * h))) ** 2
        gbp = 1.0
        if f_ok:
            zinv = 1.0 / cmath.exp(complex(sc, 2.0 * math.pi * f) * h)
            hbp = 1.0
            for b0, b1, b2, _, a1, a2 in self._sos_bp_tuple:
                hbp = hbp * (b0 + b1 * zinv + b2 * zinv * zinv) / (1.0 + a1 * zinv
                                                                 + a2 * zinv * zinv)
            gbp = abs(hbp)
        return math.sqrt(a2x / hA) / gbp

    def _correct(self, a2x, sigma, sig_ok, f, f_ok):
        """Amplitude from A_raw^2 = 2m/g with the exponential-growth gain H_A(e^(2 sigma h))
        and the band-pass gain |H_BP(e^((sigma + j 2 pi f) h))| divided out (vectorised; see
        the module docstring). sigma is used where sig_ok, f where f_ok."""
        h = self.h
        sc = np.where(sig_ok, np.clip(np.nan_to_num(sigma), -self.sigma_clip, self.sigma_clip),
                      0.0)
        lam = self.lam_A
        hA = (self.b_A / (1.0 - lam * np.exp(-2.0 * sc * h))) ** 2
        z = np.exp((sc + 2j * np.pi * np.where(f_ok, f, 0.0)) * h)
        zinv = 1.0 / z
        hbp = np.ones_like(z)
        for b0, b1, b2, _, a1, a2 in self.sos_bp:
            hbp = hbp * (b0 + b1 * zinv + b2 * zinv * zinv) / (1.0 + a1 * zinv + a2 * zinv * zinv)
        gbp = np.where(f_ok, np.abs(hbp), 1.0)
        return np.sqrt(a2x / hA) / gbp

    def _make_trace(self, t, el, amp_raw2, f, f_ok, sig, treg):
        with np.errstate(invalid="ignore"):
            dreg = t - treg  # NaN where the regression is not running
            fin = np.isfinite(sig)
            sig_ok = (dreg >= self.growth_delay) & fin
            use_sig = (dreg >= self.corr_delay) & fin
            amp_ok = ((el >= self.t_env_warm) & np.isfinite(amp_raw2)
                      & (use_sig | (amp_raw2 <= self.floor2)))
        amp = self._correct(amp_raw2, sig, use_sig, f, f_ok)
        return EstimateTrace(t=t.copy(), amplitude=amp, amplitude_valid=amp_ok,
                             frequency_Hz=f, frequency_valid=f_ok, growth_rate_per_s=sig,
                             growth_rate_valid=sig_ok)

    def estimate(self) -> VibrationEstimate:
        """Current estimates (see :class:`VibrationEstimate`); O(1), does not change state."""
        el = self.t_last - self.t0 if self._started else math.nan
        started = self._started and self.env_started
        a2x = 2.0 * self.m / self.g if started else math.nan
        sigma = self._sigma() if self.reg_started else math.nan
        dreg = self.t_last - self.t_reg_start if self.reg_started else math.nan
        fin = math.isfinite(sigma)
        sig_ok = bool(fin and dreg >= self.growth_delay)
        use_sig = bool(fin and dreg >= self.corr_delay)
        f = self.f_den / self.f_num if self.f_nper else math.nan
        f_ok = bool(self.f_nper >= 3 and self.f_acc >= self.f_acc_min
                    and (self.t_last - self.last_tc) <= self.f_stale_s)
        amp_ok = bool(started and el >= self.t_env_warm and (use_sig or a2x <= self.floor2))
        amp = self._correct_scalar(a2x, sigma, use_sig, f, f_ok) if started else math.nan
        return VibrationEstimate(
            amplitude=amp,
            amplitude_valid=amp_ok,
            frequency_Hz=float(f),
            frequency_valid=f_ok,
            growth_rate_per_s=float(sigma),
            growth_rate_valid=sig_ok,
            samples_seen=self.samples_seen,
            samples_nonfinite=self.samples_nonfinite,
            samples_out_of_order=self.samples_out_of_order,
            samples_missing=self.samples_missing,
            resets=self.resets,
            last_time=self.t_last if self._started else math.nan,
            time_since_start_s=el,
            mean_sample_rate_Hz=(self.n_run - 1) / el if self.n_run >= 2 else math.nan,
            below_floor=bool(started and a2x <= self.floor2),
        )


# ---------------------------------------------------------------------- accuracy table
def synthetic_signal(fs_Hz, f_Hz, sigma_per_s, amplitude, duration_s=3.0, dc=0.0,
                     snr_dB=None, seed=0, t_start=100.0, phase=0.3):
    """Test signal ``x = A e^(sigma t') sin(2 pi f t' + phase) + dc + noise``, ``t' = t - t_start``.

    Returns ``(t, x, true_amplitude)``. ``snr_dB``: white Gaussian noise (full Nyquist band)
    with ``10 log10((A_min^2/2) / var_noise) = snr_dB``, ``A_min`` the smallest true amplitude
    in the record, so the SNR is at least ``snr_dB`` everywhere.
    """
    n = int(round(duration_s * fs_Hz))
    tp = np.arange(n) / fs_Hz
    env = amplitude * np.exp(sigma_per_s * tp)
    x = env * np.sin(2 * np.pi * f_Hz * tp + phase) + dc
    if snr_dB is not None:
        rng = np.random.default_rng(seed)
        std = float(np.min(env)) * math.sqrt(0.5 / 10 ** (snr_dB / 10))
        x = x + std * rng.standard_normal(n)
    return tp + t_start, x, env


def measure_accuracy(fs_Hz, f_Hz, sigma_per_s, amplitude=1.0, snr_dB=None, seed=0,
                     duration_s=3.0, dc_factor=50.0, config=None):
    """Run the estimator over a synthetic record; return the worst errors over all samples at
    which each estimate is flagged valid: ``(amp_rel, freq_abs_Hz, growth_abs_per_s)``.

    Raises if an estimate never becomes valid (a silent pass would hide it)."""
    cfg = config or EstimatorConfig(sample_rate_Hz=fs_Hz)
    t, x, env = synthetic_signal(fs_Hz, f_Hz, sigma_per_s, amplitude, duration_s,
                                 dc=dc_factor * amplitude, snr_dB=snr_dB, seed=seed)
    tr = OnlineVibrationEstimator(cfg).update_block(t, x, trace=True)
    out = []
    for err, ok in ((np.abs(tr.amplitude / env - 1), tr.amplitude_valid),
                    (np.abs(tr.frequency_Hz - f_Hz), tr.frequency_valid),
                    (np.abs(tr.growth_rate_per_s - sigma_per_s), tr.growth_rate_valid)):
        if not ok.any():
            raise RuntimeError("estimate never became valid")
        out.append(float(np.max(err[ok])))
    return tuple(out)


ACCURACY_HEADER = ("| fs (kHz) | f (Hz) | sigma (1/s) | noise | amplitude err (%) | "
                   "frequency err (Hz) | growth err (1/s) |\n|---:|---:|---:|---|---:|---:|---:|")


def accuracy_row(fs_Hz, f_Hz, sigma_per_s, snr_dB=None, seeds=(0, 1, 2)) -> str:
    """One markdown row of :func:`accuracy_table` (worst over ``seeds`` when noisy)."""
    runs = [measure_accuracy(fs_Hz, f_Hz, sigma_per_s, snr_dB=snr_dB, seed=s)
            for s in (seeds if snr_dB is not None else (0,))]
    a, fr, g = (max(r[i] for r in runs) for i in range(3))
    noise = "none" if snr_dB is None else f"{snr_dB:g} dB"
    return (f"| {fs_Hz / 1000:g} | {f_Hz:g} | {sigma_per_s:+g} | {noise} | "
            f"{100 * a:.3f} | {fr:.4f} | {g:.4f} |")


def accuracy_table(seeds=(0, 1, 2)) -> str:
    """Markdown table of worst-case errors (see :func:`measure_accuracy`) on the test grid:
    fs in {1, 10} kHz, f in {40, 80, 200} Hz, sigma in {-1, 0, +1} 1/s, noise-free and SNR
    20 dB (worst over ``seeds``), plus 80 Hz at SNR 10 dB; 3 s records, DC offset
    50 x amplitude, default config."""
    cases = [(fs, f, sg, snr) for fs in (1000.0, 10000.0) for f in (40.0, 80.0, 200.0)
             for sg in (-1.0, 0.0, 1.0) for snr in (None, 20.0)]
    cases += [(fs, 80.0, 0.0, 10.0) for fs in (1000.0, 10000.0)]  # beyond the test grid
    return "\n".join([ACCURACY_HEADER] + [accuracy_row(*c, seeds=seeds) for c in cases])


def simulator_table(speeds_mpm=(480.0, 490.0, 510.0, 520.0, 540.0), duration_s=6.0,
                    kick_m=1e-10) -> str:
    """Markdown table: the estimators on the twin's own output (``y = x1 - x2`` after a
    ``kick_m`` kick, default parameters, recorded at 10 kHz and, decimated, 1 kHz) against the
    rightmost characteristic root lambda: worst |sigma - Re lambda| and |f - Im lambda/2pi|
    over t > 3 s, and the amplitude at t = duration - 1 s against the offline Hilbert envelope
    (``scipy.signal.hilbert`` over t >= duration - 2 s). Imports the twin's core lazily."""
    from scipy.signal import hilbert

    from nip_twin.analysis.roots import rightmost_roots
    from nip_twin.integrator import simulate
    from nip_twin.model import first_order_system
    from nip_twin.params import NipParameters

    lines = ["| speed (m/min) | fs (kHz) | Re λ (1/s) | max abs(σ̂ − Re λ) (1/s) | "
             "Im λ/2π (Hz) | max abs(f̂ − Im λ/2π) (Hz) | amplitude vs Hilbert (%) |",
             "|---:|---:|---:|---:|---:|---:|---:|"]
    base = NipParameters.default()
    for v in speeds_mpm:
        p = base.with_values(speed_mpm=v)
        a0, a1 = first_order_system(p)
        lam = rightmost_roots(a0, a1, p.delay_s, count=1)[0].value
        for every in (1, 10):
            s = simulate(p, duration_s, kick_m=kick_m, record_every=every,
                         include_initial=False)
            y = s.x1 - s.x2
            fs = float(round(1.0 / float(np.median(np.diff(s.t)))))
            tr = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs)).update_block(
                s.t, y, trace=True)
            late = s.t > 3.0
            es = np.max(np.abs(tr.growth_rate_per_s[late] - lam.real))
            ef = np.max(np.abs(tr.frequency_Hz[late] - lam.imag / (2 * np.pi)))
            seg = s.t >= duration_s - 2.0
            env = np.abs(hilbert(y[seg]))
            i = np.searchsorted(s.t[seg], duration_s - 1.0)
            j = np.searchsorted(s.t, duration_s - 1.0)
            ea = tr.amplitude[j] / env[i] - 1
            lines.append(f"| {v:g} | {fs / 1000:g} | {lam.real:+.4f} | {es:.2e} | "
                         f"{lam.imag / (2 * np.pi):.4f} | {ef:.2e} | {100 * ea:+.3f} |")
    return "\n".join(lines)


def plot_simulator_envelopes(path, speeds_mpm=(480.0, 490.0), duration_s=6.0,
                             kick_m=1e-10):
    """Figure (PNG/SVG by extension): the peaks of |y| of the twin's output, the online
    amplitude estimate (valid samples), and the prediction ``A e^(Re lambda t)`` of the
    rightmost root anchored at the peak nearest ``t = duration/2``; log scale. Needs
    matplotlib (imported here only)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from nip_twin.analysis.roots import rightmost_roots
    from nip_twin.integrator import simulate
    from nip_twin.model import first_order_system
    from nip_twin.params import NipParameters

    fig, axes = plt.subplots(1, len(speeds_mpm), figsize=(6 * len(speeds_mpm), 4),
                             squeeze=False)
    for ax, v in zip(axes[0], speeds_mpm):
        p = NipParameters.default().with_values(speed_mpm=v)
        a0, a1 = first_order_system(p)
        lam = rightmost_roots(a0, a1, p.delay_s, count=1)[0].value
        s = simulate(p, duration_s, kick_m=kick_m, include_initial=False)
        y = s.x1 - s.x2
        fs = float(round(1.0 / float(np.median(np.diff(s.t)))))
        tr = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs)).update_block(
            s.t, y, trace=True)
        ay = np.abs(y)
        pk = np.flatnonzero((ay[1:-1] > ay[:-2]) & (ay[1:-1] >= ay[2:])) + 1
        i = pk[np.argmin(np.abs(s.t[pk] - duration_s / 2))]
        pred = ay[i] * np.exp(lam.real * (s.t - s.t[i]))
        ok = tr.amplitude_valid
        ax.semilogy(s.t[pk], ay[pk], ".", color="0.6", ms=2,
                    label="peaks of |x1 − x2| (simulated)")
        ax.semilogy(s.t[ok], tr.amplitude[ok], "C0", lw=1.5, label="online amplitude estimate")
        ax.semilogy(s.t, pred, "C3--", lw=1, label=f"prediction e^(Re λ t), Re λ = "
                    f"{lam.real:+.3f} 1/s")
        ax.set_title(f"{v:g} m/min: σ̂ = {tr.growth_rate_per_s[-1]:+.4f} 1/s, "
                     f"f̂ = {tr.frequency_Hz[-1]:.3f} Hz")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("amplitude (m)")
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m nip_twin.estimators",
                                 description="Online vibration estimators: accuracy table.")
    ap.add_argument("--accuracy-table", action="store_true",
                    help="print the measured accuracy table (markdown) used in docs/monitor.md")
    ap.add_argument("--simulator-table", action="store_true",
                    help="print the estimators vs the twin's rightmost root on simulated output")
    ap.add_argument("--plot", metavar="PATH",
                    help="write a figure of the online envelope vs the prediction (matplotlib)")
    args = ap.parse_args(argv)
    if args.plot:
        plot_simulator_envelopes(args.plot)
    if args.accuracy_table:
        print(accuracy_table())
    if args.simulator_table:
        print(simulator_table())
    if not (args.accuracy_table or args.simulator_table or args.plot):
        ap.print_help()
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
