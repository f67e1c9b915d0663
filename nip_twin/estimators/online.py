"""The online estimator: the stages wired together, warm-up, amplitude correction, outputs.

Input: a scalar signal ``x[n]`` (any unit; every estimate is *scale-free*) with strictly
increasing timestamps ``t[n]`` in seconds, sampled near the nominal rate ``fs = 1/h``. Each
sample is admitted by :mod:`.accounting`, then goes through :mod:`.bandpass` (``y``) and
:mod:`.noise` (the noise floor ``F`` from the out-of-band residual), :mod:`.envelope`
(``A_raw``), :mod:`.crossings` (frequency) and :mod:`.regression` (growth rate, fed
``L = log A_y``, ``A_y^2 = A_raw^2 - F^2``, only while the signal is above the floor); the
reported amplitude is ``A_y`` with the envelope's and the band-pass's gains divided out
(formula in :mod:`.envelope`); standard errors from :mod:`.uncertainty`. Where the window
fit of :mod:`.window` is in effect (its window full and above the floor, its last fit
accepted; the window of the last hop is fitted when ``estimate()`` or a trace reads it) its
amplitude, frequency, growth rate and standard errors replace these, and those it replaces
are not computed; the validity flags are those below either way.

Above the noise floor: ``SNR = A_y^2 / F^2 >= 10^(snr_margin_dB/10)`` (default 6 dB). Every
estimate is valid only there: the amplitude (besides its warm-up), the frequency (and only
from crossings committed there: a crossing below clears the period average), the growth rate
(its regression is cleared below and restarts when the signal rises above again, so all its
samples are above). Below it, after the envelope's warm-up, ``below_floor`` is set: no
vibration above the noise, a statement the monitor reports with the floor.

Warm-up (elapsed time since the first sample after a (re)start, ``T_bp`` = time for the slowest
band-pass pole to decay by 1e-3; each threshold is reached at the next sample):

* envelope and crossing detection start at ``T_bp``; the envelope is warmed up at
  ``T_bp + 4 tau_A``;
* the regression starts ``6 tau_A`` after the signal is (again) above the noise floor, i.e.
  at ``T_bp + 6 tau_A`` on a live signal (after the envelope's start-up drift); a signal
  below the floor clears it;
* the growth rate is valid ``2 tau_s`` after the regression (re)started:
  ``T_bp + 6 tau_A + 2 tau_s``;
* the regression's ``sigma`` corrects the amplitude ``4 tau_A`` after the regression
  started; the amplitude is valid when the envelope is warmed up, the signal is above the
  floor and the growth rate is valid (``T_bp + 6 tau_A + 2 tau_s``): before that its
  interval held the truth in only 88-90 % of seeds (the correction by a young regression;
  docs/monitor.md, "Valid means within its interval");
* frequency valid once at least 3 periods and ``2 tau_f`` of period time have been averaged
  above the floor, while the last committed crossing is not older than ``3/f_hp`` (stale
  otherwise) and the in-band SNR is at least ``frequency_snr_dB`` (default 12 dB: nearer the
  floor its interval does not hold the truth often enough).

``update_block`` gives the same result as calling ``update`` sample by sample (same
recursions; ``scipy.signal.sosfilt`` and ``lfilter`` with carried ``zi`` for the linear parts,
the same scalar operations in the same order in the sample path), for any split of the data
into blocks. ``update`` (and a block shorter than ``DEFER_MAX`` without a trace) admits each
sample at once and stores it; the stages run on the stored samples when read
(``estimate()``, a trace, a long block) or every ``DEFER_MAX`` samples (``_flush``).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .accounting import CONTINUE, SKIP, InputAccounting
from .bandpass import BandPass
from .config import EstimateTrace, EstimatorConfig, VibrationEstimate
from .crossings import CrossingFrequency
from .envelope import Envelope
from .noise import NoiseFloor
from .regression import LogEnvelopeRegression
from .uncertainty import StandardErrors
from .window import WindowFit, at_time


class OnlineVibrationEstimator(InputAccounting):
    """Online amplitude / frequency / growth-rate estimator (see the package and stage
    docstrings for the recursions, time constants and warm-up). Bounded memory (at most
    ``DEFER_MAX`` stored samples), constant cost per sample amortised.

    Usage::

        est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=1000.0))
        est.update(t_s, force_N)                  # one sample
        est.update_block(t_array, force_array)    # many; same result as a loop of update()
        e = est.estimate()                        # VibrationEstimate (frozen dataclass)
        if e.amplitude_valid: ...

    The sample path calls each stage's scalar ``step``; the block path each stage's
    vectorised ``block``. The two give the same floats (tested to the last bit on the
    estimator's state; the trace's outputs to 1e-12 relative). ``update`` and blocks shorter
    than ``DEFER_MAX`` samples without a trace are admitted at once and their stages run when
    read (:meth:`_flush`): fewer Python-level calls per sample.
    """

    #: fewer stored samples than this run through the sample path when flushed (below the
    #: block path's call overhead)
    SMALL_BLOCK = 200
    #: update() and update_block() without trace store at most this many admitted samples
    #: before their stages run (a block this long or longer runs at once)
    DEFER_MAX = 4096

    def __init__(self, config: EstimatorConfig):
        self.config = c = config
        fs = c.sample_rate_Hz
        super().__init__(fs, c.max_gap_s_eff)
        self.bandpass = BandPass(fs, c.highpass_hz_eff, c.lowpass_hz_eff, c.filter_order)
        self.envelope = Envelope(fs, c.envelope_tau_s)
        self.frequency = CrossingFrequency(c.hysteresis, c.freq_min_Hz, c.freq_max_Hz,
                                           c.frequency_tau_s, 3.0 / c.highpass_hz_eff)
        self.regression = LogEnvelopeRegression(fs, c.growth_tau_s)
        self.noise = NoiseFloor(fs, c.noise_highpass_hz_eff, c.noise_tau_s, self.bandpass.sos)
        self.errors = StandardErrors(fs, self.envelope, self.noise, c.growth_tau_s)
        self.fs_nominal = fs
        self.window = (WindowFit(fs, c.window_s, c.window_hop_s, c.lowpass_hz_eff,
                                 c.freq_min_Hz, c.freq_max_Hz, self.bandpass,
                                 self.noise.bandwidth_bp_Hz) if c.window_active else None)
        self.snr_min = 10.0 ** (c.snr_margin_dB / 10.0)
        self.snr_min_f = 10.0 ** (max(c.frequency_snr_dB, c.snr_margin_dB) / 10.0)
        self.override2 = c.amplitude_floor ** 2
        # bound once: the sample path runs at up to 10 kHz
        self._bp_step = self.bandpass.step
        self._hp_step = self.noise.highpass.step
        self._noise_step = self.noise.step
        self._env_step = self.envelope.step
        self._freq_step = self.frequency.step
        self._reg_step = self.regression.add
        self._win_step = self.window.step if self.window is not None else None
        self.t_bp = self.bandpass.settle_s
        # elapsed-time thresholds after a (re)start
        self.t_env = self.t_bp
        self.t_env_warm = self.t_bp + 4 * c.envelope_tau_s  # envelope warmed up
        self.reg_delay = 6 * c.envelope_tau_s  # above the floor this long -> regression runs
        self.corr_delay = 4 * c.envelope_tau_s  # regression this long -> sigma corrects A
        self.growth_delay = 2 * c.growth_tau_s  # regression this long -> sigma valid
        self.sigma_clip = 0.4 / c.envelope_tau_s
        self._init_run_state()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget all signal state (counters kept); the next sample starts a new run."""
        self.forget_stream()
        self._init_run_state()

    def _init_run_state(self) -> None:
        self.t0 = math.nan
        self.n_run = 0
        self.floor_fixed2 = 1e-300
        self.floor2 = math.nan  # current floor^2 (after the envelope started)
        self.above_since = math.nan
        self.env_started = False
        self.envelope.reset()
        self.noise.reset()
        self.frequency.reset()
        self.regression.clear()
        if self.window is not None:
            self.window.reset()
        self.t_win = math.nan   # last sample the window stage saw (s)
        # admitted samples whose stages have not run (_flush): blocks' arrays, then floats
        self._chunks, self._n_chunks = [], 0
        self._pt, self._px = [], []

    def _start(self, t: float, x: float) -> None:
        self._init_run_state()
        self.t0 = t
        c = self.config
        self.floor_fixed2 = max(c.relative_floor * abs(x), 1e-150) ** 2
        self.bandpass.start(x)
        self.noise.start(x)

    # ------------------------------------------------------------------ sample path
    def update(self, t: float, value: float) -> None:
        """Process one sample: ``t`` timestamp (s), ``value`` in signal units. Constant cost
        amortised, no allocation that grows. The sample is admitted by
        :meth:`~.accounting.InputAccounting.admit` at once (skipped and counted if non-finite
        or out of order, a restart after a step longer than ``max_gap_s``, the samples missing
        in a shorter step counted; see :mod:`.accounting`: the counters are up to date on
        return); an admitted sample is stored and goes through the stages (their recursions
        are in their modules) when something reads them (:meth:`estimate`, the next
        :meth:`update_block`, a restart) or every :data:`DEFER_MAX` samples, as a block
        (:meth:`_flush`: the same floats as one sample at a time).
        """
        t = float(t)
        x = float(value)
        verdict = self.admit(t, x)
        if verdict != CONTINUE:
            if verdict == SKIP:
                return
            self._flush()
            self._start(t, x)
        pt = self._pt
        pt.append(t)
        self._px.append(x)
        if len(pt) + self._n_chunks >= self.DEFER_MAX:
            self._flush()

    @property
    def _pending(self) -> int:
        """Admitted samples whose stages have not run."""
        return len(self._pt) + self._n_chunks

    def _store(self, t: np.ndarray, x: np.ndarray) -> None:
        """Store admitted samples of a block (copies, after those stored before)."""
        if self._pt:                   # update()'s samples first: the order kept
            self._chunks.append((np.array(self._pt), np.array(self._px)))
            self._n_chunks += len(self._pt)
            self._pt.clear()
            self._px.clear()
        self._chunks.append((np.array(t), np.array(x)))
        self._n_chunks += t.size

    def _flush(self) -> None:
        """Run the stages on the samples stored (:meth:`update`, :meth:`_store`): fewer than
        ``SMALL_BLOCK`` one at a time (:meth:`_process`), more through the block path
        (:meth:`_run`, less call overhead per sample); the two give the same floats."""
        pt, px, ch = self._pt, self._px, self._chunks
        if not ch:
            if not pt:
                return
            if len(pt) < self.SMALL_BLOCK:
                proc = self._process
                for t, x in zip(pt, px):
                    proc(t, x)
                pt.clear()
                px.clear()
                return
        if pt:
            ch.append((np.array(pt), np.array(px)))
            pt.clear()
            px.clear()
        if len(ch) == 1:
            t, x = ch[0]
        else:
            t, x = np.concatenate([c[0] for c in ch]), np.concatenate([c[1] for c in ch])
        ch.clear()
        self._n_chunks = 0
        if t.size < self.SMALL_BLOCK:
            proc = self._process
            for ti, xi in zip(t.tolist(), x.tolist()):
                proc(ti, xi)
        else:
            self._run(t, x, False)

    def _process(self, t: float, x: float) -> None:
        """One admitted sample through the stages (the estimator started)."""
        self.n_run += 1
        y = self._bp_step(x)
        v = self._hp_step(x)
        if t - self.t0 < self.t_env:
            return
        self.env_started = True
        a2x = self._env_step(y)
        f2 = self._noise_step(v)
        f2 = max(self.override2 if self.override2 > 0 else f2, self.floor_fixed2)
        self.floor2 = f2
        ay2 = a2x - f2
        above = ay2 >= self.snr_min * f2
        if self._win_step is not None:
            # a step of more than one sample period (samples missing or skipped: the
            # band-pass took it as one) breaks the window's model like a sample below the floor
            ok = above and not (t - self.t_win) * self.fs_nominal > 1.5
            self.t_win = t
            self._win_step(t, y, ok, f2)
        self._freq_step(t, y, math.sqrt(a2x), above)
        if above:
            if self.above_since != self.above_since:  # NaN: just rose above the floor
                self.above_since = t
            if t - self.above_since < self.reg_delay:
                return
        else:
            self.above_since = math.nan
            if self.regression.started:
                self.regression.clear()
            return
        self._reg_step(t, 0.5 * math.log(ay2))

    # ------------------------------------------------------------------ block path
    def update_block(self, t, values, trace: bool = False) -> Optional[EstimateTrace]:
        """Process arrays of timestamps (s) and values (1-D, equal length): the same result
        as ``update`` called on each pair in order (same skipping, counting and restarts;
        the same floats), for any split into blocks. Linear parts run in
        ``scipy.signal.sosfilt`` / ``lfilter`` with carried ``zi``; the crossing detector is
        vectorised; the few period updates per block are a short Python loop. A block shorter
        than ``DEFER_MAX`` samples without a trace is admitted and stored as by
        :meth:`update` (its stages run with the samples stored before and after it).

        With ``trace=True`` returns an :class:`EstimateTrace` over the accepted samples
        (element i equals ``estimate()`` right after accepted sample i); otherwise None.
        """
        t = np.asarray(t, dtype=float).ravel()
        x = np.asarray(values, dtype=float).ravel()
        if t.shape != x.shape:
            raise ValueError(f"t and values differ in length: {t.size} vs {x.size}")
        defer = not trace and t.size < self.DEFER_MAX
        accepted, starts = self.admit_block(t, x)
        if not accepted.all():
            pos = np.cumsum(accepted) - 1
            starts = [int(pos[i]) for i in starts]
            t, x = t[accepted], x[accepted]
        if not defer:
            self._flush()
        bounds = sorted(set([0, t.size] + starts))
        parts = []
        for i0, i1 in zip(bounds[:-1], bounds[1:]):
            if i0 in starts:
                self._flush()
                self._start(float(t[i0]), float(x[i0]))
            if defer:
                self._store(t[i0:i1], x[i0:i1])
                continue
            tr = self._run(t[i0:i1], x[i0:i1], trace)
            if trace:
                parts.append(tr)
        if defer and self._n_chunks >= self.DEFER_MAX:
            self._flush()
        return EstimateTrace.concatenate(parts) if trace else None

    def _run(self, t: np.ndarray, x: np.ndarray, trace: bool) -> Optional[EstimateTrace]:
        """Process a gap-free run of accepted samples (estimator already started)."""
        n = t.size
        self.n_run += n
        y = self.bandpass.block(x)
        v = self.noise.highpass.block(x)
        el = t - self.t0
        if trace:     # the trace's arrays (NaN / False before the envelope started)
            amp_raw2, floor2, f_tr, pvar_tr, qd_tr, sig_tr, treg_tr = np.full((7, n), np.nan)
            above_tr, f_val = np.zeros((2, n), dtype=bool)
        win_tr = None
        i_env = int(np.argmax(el >= self.t_env)) if el[-1] >= self.t_env else n
        if i_env < n:
            self.env_started = True
            ye, te = y[i_env:], t[i_env:]
            a2x = self.envelope.block(ye)
            f2 = self.noise.block(v[i_env:])
            if self.override2 > 0:
                f2 = np.full(f2.size, self.override2)
            f2 = np.maximum(f2, self.floor_fixed2)
            self.floor2 = float(f2[-1])
            ay2 = a2x - f2
            above = ay2 >= self.snr_min * f2
            if trace:
                amp_raw2[i_env:], floor2[i_env:], above_tr[i_env:] = a2x, f2, above
            if self.window is not None:
                carried = self.window.result if trace else None   # read: fitted if due
                with np.errstate(invalid="ignore"):
                    step = np.diff(te, prepend=self.t_win) * self.fs_nominal
                ok = above & ~(step > 1.5)     # as in update(): a gap breaks the window
                self.t_win = float(te[-1])
                fits = self.window.block(te, ye, ok, f2, read=trace)
                if trace:
                    win_tr = (i_env, self._window_trace(te, ok, carried, fits))
            fr = self.frequency.block(te, ye, np.sqrt(a2x), trace, above)
            if trace:
                f_tr[i_env:], f_val[i_env:], pvar_tr[i_env:], qd_tr[i_env:] = fr
            # regression over the stretches above the floor (usually one per block)
            reg = self.regression
            edges = np.flatnonzero(above[1:] != above[:-1]) + 1
            bounds = np.concatenate([[0], edges, [ye.size]])
            for k in range(bounds.size - 1):
                i, j = int(bounds[k]), int(bounds[k + 1])
                if not above[i]:
                    self.above_since = math.nan
                    if reg.started:
                        reg.clear()
                    continue
                if self.above_since != self.above_since:
                    self.above_since = float(te[i])
                ok = (te[i:j] - self.above_since) >= self.reg_delay
                if not ok[-1]:
                    continue
                k0 = i + int(np.argmax(ok))
                sig_reg = reg.block(te[k0:j], 0.5 * np.log(ay2[k0:j]), trace)
                if trace:
                    sig_tr[i_env + k0:i_env + j] = sig_reg
                    treg_tr[i_env + k0:i_env + j] = reg.t_start
        if not trace:
            return None
        return self._make_trace(t, el, amp_raw2, floor2, above_tr, f_tr, f_val, pvar_tr, qd_tr,
                                sig_tr, treg_tr, win_tr)

    @staticmethod
    def _window_trace(t, above, carried, fits):
        """Where a window fit is in effect over the block, as :meth:`estimate` reports it (the
        last fit, until a sample below the floor clears it; none where it gave no result):
        ``(idx, (amplitude, sigma, f, se_A, se_sigma, se_f))``, the block's samples (a slice
        where they are one stretch, else indices) and the fit's outputs there
        (:func:`.window.at_time` at each sample's time; None: no fit in effect)."""
        m = t.size
        # the stretches: from the block's start the fit carried in (row 1), from each sample
        # below the floor none (row 0), from each fit of the block that fit (row k + 2); at
        # one sample the later kind wins
        below = np.flatnonzero(~above)
        pts = np.concatenate(([0], below, [i for i, _ in fits])).astype(int)
        row = np.concatenate(([1], np.zeros(below.size, dtype=int), np.arange(len(fits)) + 2))
        order = np.argsort(pts, kind="stable")
        pts, row = pts[order], row[order]
        last = np.r_[pts[1:] != pts[:-1], True]
        pts, row = pts[last], row[last]
        lens = np.diff(np.r_[pts, m])
        results = [None, carried] + [r for _, r in fits]
        have = np.array([r is not None for r in results])[row] & (lens > 0)
        if not have.any():
            return slice(0, 0), None
        pts, row, lens = pts[have], row[have], lens[have]
        cols = np.repeat(np.array([results[r] for r in row.tolist()]).T, lens, axis=1)
        if np.array_equal(pts[1:], (pts + lens)[:-1]):     # one stretch
            idx = slice(int(pts[0]), int(pts[-1] + lens[-1]))
        else:
            idx = np.concatenate([np.arange(p, p + k) for p, k in zip(pts.tolist(), lens.tolist())])
        return idx, at_time(tuple(cols), t[idx])

    # ------------------------------------------------------------------ outputs
    def _correct_scalar(self, ay2, sigma, use_sigma, f, f_ok):
        """Scalar twin of :meth:`_correct` (used by :meth:`estimate`)."""
        sc = min(max(sigma, -self.sigma_clip), self.sigma_clip) if use_sigma else 0.0
        gbp = self.bandpass.gain(sc, f) if f_ok else 1.0
        return math.sqrt(max(ay2, 0.0) / self.envelope.growth_gain(sc)) / gbp

    def _correct(self, ay2, sigma, sig_ok, f, f_ok):
        """Amplitude from A_y^2 = A_raw^2 - F^2 with the exponential-growth gain
        H_A(e^(2 sigma h)) and the band-pass gain |H_BP(e^((sigma + j 2 pi f) h))| divided out
        (vectorised; see :mod:`.envelope`). sigma is used where sig_ok, f where f_ok."""
        sc = np.where(sig_ok, np.clip(np.nan_to_num(sigma), -self.sigma_clip, self.sigma_clip),
                      0.0)
        hA = self.envelope.growth_gain_array(sc)
        gbp = np.where(f_ok, self.bandpass.gain_array(sc, np.where(f_ok, f, 0.0)), 1.0)
        return np.sqrt(np.maximum(ay2, 0.0) / hA) / gbp

    def _errors(self, amp, ay2, f2, el, f, pvar, qd, sigma, dreg, use_sig):
        """(amplitude_se, frequency_se_Hz, growth_rate_se_per_s), see :mod:`.uncertainty`."""
        e = self.errors
        se_g = e.growth(ay2, f2, sigma, dreg)
        se_a = e.amplitude(amp, ay2, f2, el - self.t_env)
        sc = np.clip(np.nan_to_num(sigma), -self.sigma_clip, self.sigma_clip)
        se_a = np.where(use_sig, e.amplitude_with_growth(se_a, amp, sc, se_g), se_a)
        return se_a, e.frequency(f, ay2, f2, pvar, qd), se_g

    @staticmethod
    def _snr_dB(ay2, f2):
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(ay2 > 0, 10.0 * np.log10(ay2 / f2),
                            np.where(np.isnan(ay2), np.nan, -np.inf))

    def _make_trace(self, t, el, amp_raw2, f2, above, f, f_ok, pvar, qd, sig, treg, win=None):
        with np.errstate(invalid="ignore"):
            dreg = t - treg  # NaN where the regression is not running
            fin = np.isfinite(sig)
            sig_ok = (dreg >= self.growth_delay) & fin
            use_sig = (dreg >= self.corr_delay) & fin
            warm = (el >= self.t_env_warm) & np.isfinite(amp_raw2)
        f_ok = f_ok & above            # f corrects the amplitude from here
        amp_ok = warm & above & sig_ok
        ay2 = amp_raw2 - f2
        # the recursive amplitude and standard errors where no window fit replaces them all
        # (as estimate(): not computed where a fit is in effect)
        n = t.size
        sel = None
        if win is not None and win[1][1] is not None:
            i0, (idx, arrays) = win        # the samples where a fit is in effect
            idx = slice(idx.start + i0, idx.stop + i0) if isinstance(idx, slice) else idx + i0
            need = np.ones(n, dtype=bool)
            need[idx] = False
            sel = np.flatnonzero(need)
        rec = [v if sel is None else v[sel] for v in (ay2, sig, use_sig, f, f_ok)]
        amp_r = self._correct(*rec)
        se_r = self._errors(amp_r, rec[0], *(v if sel is None else v[sel]
                                             for v in (f2, el, f, pvar, qd, sig, dreg)), rec[2])
        if sel is None:
            amp, (se_a, se_f, se_g) = amp_r, se_r
        else:
            amp, se_a, se_f, se_g = (np.full(n, np.nan) for _ in range(4))
            for full, part in zip((amp, se_a, se_f, se_g), (amp_r,) + tuple(se_r)):
                full[sel] = part
            # the window fit replaces the recursive values where it is in effect
            for full, part in zip((amp, sig, f, se_a, se_g, se_f), arrays):
                full[idx] = part
        with np.errstate(invalid="ignore"):
            f_ok = f_ok & (ay2 >= self.snr_min_f * f2)   # valid from frequency_snr_dB
        return EstimateTrace(t=t.copy(), amplitude=amp, amplitude_valid=amp_ok,
                             frequency_Hz=f, frequency_valid=f_ok, growth_rate_per_s=sig,
                             growth_rate_valid=sig_ok, below_floor=warm & ~above,
                             noise_floor=np.sqrt(f2), snr_dB=self._snr_dB(ay2, f2),
                             amplitude_se=se_a, frequency_se_Hz=se_f, growth_rate_se_per_s=se_g)

    def estimate(self) -> VibrationEstimate:
        """Current estimates (see :class:`VibrationEstimate`); does not change the estimates.
        O(1) but for the samples :meth:`update` stored, whose stages run first (at most
        ``DEFER_MAX``), and the growth regression's stored points, which reading sigma brings
        into its sums (at most ``regression.DEFER_MAX``; the values of a step per point)."""
        self._flush()
        el = self.t_last - self.t0 if self._started else math.nan
        started = self._started and self.env_started
        env, fr, reg = self.envelope, self.frequency, self.regression
        nan = math.nan
        a2x = 2.0 * env.m / env.g if started else nan
        f2 = self.floor2 if started else nan
        ay2 = a2x - f2
        above = bool(started and ay2 >= self.snr_min * f2)
        warm = bool(started and el >= self.t_env_warm)
        sigma = reg.sigma() if reg.started else nan
        dreg = self.t_last - reg.t_start if reg.started else nan
        fin = math.isfinite(sigma)
        sig_ok = bool(fin and dreg >= self.growth_delay)
        use_sig = bool(fin and dreg >= self.corr_delay)
        f = fr.frequency_Hz
        f_ok = fr.valid_at(self.t_last) and above
        amp_ok = warm and above and sig_ok
        res = self.window.result if self.window is not None and started else None
        if res is not None:   # the window fit replaces the recursive values (not computed)
            amp, sigma, f, se_a, se_g, se_f = (float(v) for v in at_time(res, self.t_last))
            se = [se_a, se_f, se_g]
        else:
            amp = self._correct_scalar(ay2, sigma, use_sig, f, f_ok) if started else nan
            pvar, qd = fr.spread()
            se = [float(v) for v in self._errors(amp, ay2, f2, el, f, pvar, qd, sigma, dreg,
                                                  use_sig)]
        f_ok = bool(f_ok and ay2 >= self.snr_min_f * f2)    # valid from frequency_snr_dB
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
            last_time=self.t_last if self._started else nan,
            time_since_start_s=el,
            mean_sample_rate_Hz=(self.n_run - 1) / el if self.n_run >= 2 else nan,
            below_floor=warm and not above,
            noise_floor=math.sqrt(f2) if started else nan,
            snr_dB=(10.0 * math.log10(ay2 / f2) if ay2 > 0 else      # _snr_dB for scalars
                    math.nan if ay2 != ay2 else -math.inf),
            amplitude_se=se[0], frequency_se_Hz=se[1], growth_rate_se_per_s=se[2],
        )
