"""Stage 3 of the estimators: dominant frequency by zero crossings with hysteresis.

An upward crossing ``y[n-1] <= 0 < y[n]`` of the band-passed signal is located by linear
interpolation ``tc = t[n-1] + (t[n]-t[n-1]) * (-y[n-1]) / (y[n]-y[n-1])`` (real timestamps, s);
it is committed when ``y`` next exceeds ``+kappa*A_raw`` after having been below
``-kappa*A_raw`` (so noise cannot produce extra crossings). Periods ``P_k = tc_k - tc_(k-1)``
inside ``[0.5/f_max, 2/f_min]`` are averaged with a normalised exponential forgetting of time
constant ``tau_f`` (``beta_k = 1 - exp(-Pbar_(k-1)/tau_f)``, ``Pbar = num/den`` the mean period so
far, ``P_1`` for the first: a weight that grew with ``P_k`` itself would favour the periods
noise lengthens, a bias ``+var(P)/P`` of the mean)::

    num_k = (1-beta_k) num_(k-1) + beta_k P_k ;  den_k = (1-beta_k) den_(k-1) + beta_k
    f = den_k / num_k

(the mean period, not the mean of 1/P: the sum of periods telescopes, so bounded crossing-time
errors do not bias it). The frequency is valid once at least 3 periods and ``2 tau_f`` of
period time have been averaged, and while the last committed crossing is not older than
``stale_s`` (the estimator uses ``3/f_hp``).

A crossing committed while the signal is not above the noise floor (``above`` false) clears
the average: a frequency is never averaged from noise. For the standard error
(:mod:`.uncertainty`) the stage also keeps ``num2_k = (1-beta_k) num2_(k-1) + beta_k P_k^2``
(weighted period variance ``num2/den - (num/den)^2``) and ``Q = sum_j c_j^2``, the squared
coefficients of the crossing times in ``num`` (a new period ``P = tc_k - tc_(k-1)`` scales the
old ones by ``1-beta``, turns the last one ``w`` into ``(1-beta) w - beta`` and adds ``beta``)::

    Q_k = (1-beta)^2 (Q_(k-1) - w^2) + ((1-beta) w - beta)^2 + beta^2,   w <- beta

(``w = 0`` when the previous period was rejected: the chain of shared crossings is broken).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np


class CrossingFrequency:
    """Hysteresis crossing detector and period average (Hz); constant state."""

    def __init__(self, hysteresis: float, freq_min_Hz: float, freq_max_Hz: float,
                 tau_s: float, stale_s: float):
        self.kappa = float(hysteresis)
        self.p_min = 0.5 / freq_max_Hz
        self.p_max = 2.0 / freq_min_Hz
        self.tau_s = tau_s
        self.stale_s = stale_s
        self.acc_min = 2 * tau_s
        self.reset()

    def reset(self) -> None:
        self.yprev = math.nan
        self.tprev = math.nan
        self.armed = False
        self.pending = math.nan
        self.last_tc = math.nan
        self.clear_average()

    def clear_average(self) -> None:
        """Forget the period average (the detector state is kept)."""
        self.num = 0.0
        self.den = 0.0
        self.num2 = 0.0
        self.q = 0.0
        self.w_last = 0.0
        self.acc = 0.0
        self.nper = 0

    # ------------------------------------------------------------------ outputs
    @property
    def frequency_Hz(self) -> float:
        return self.den / self.num if self.nper else math.nan

    @property
    def settled(self) -> bool:
        """Enough periods averaged (validity before the staleness test)."""
        return self.nper >= 3 and self.acc >= self.acc_min

    def spread(self):
        """(weighted variance of the averaged periods [s^2], Q / den^2) -- NaN without a period."""
        return self.state()[3:]

    def state(self):
        """(frequency_Hz, settled, last_tc, period variance [s^2], Q / den^2) now: the
        outputs in one call (the block path's trace computes the same from the sums after
        every crossing, vectorised)."""
        nper = self.nper
        if not nper:
            return math.nan, False, self.last_tc, math.nan, math.nan
        num, den = self.num, self.den
        mean = num / den
        return (den / num, nper >= 3 and self.acc >= self.acc_min, self.last_tc,
                max(self.num2 / den - mean * mean, 0.0), self.q / (den * den))

    def valid_at(self, t: float) -> bool:
        """Frequency valid at time t (s): settled and the last crossing not stale."""
        return bool(self.settled and (t - self.last_tc) <= self.stale_s)

    # ------------------------------------------------------------------ sample path
    def commit(self, tc: float, above: bool = True) -> None:
        """Period average update at a committed upward crossing time tc (s); ``above``: the
        signal stands above the noise floor (else the average is cleared)."""
        self.commits((tc,), (above,))

    def commits(self, tcs, aboves, rows=None) -> None:
        """:meth:`commit` of each crossing time in ``tcs`` (s) with its ``aboves`` flag, in
        order (the recursion in local variables: the block path's loop); with a list
        ``rows``, appends ``(nper, num, den, num2, Q, acc, last_tc)`` after each."""
        last, num, den, num2 = self.last_tc, self.num, self.den, self.num2
        q, w, acc, nper = self.q, self.w_last, self.acc, self.nper
        p_min, p_max, tau, exp = self.p_min, self.p_max, self.tau_s, math.exp
        add = rows.append if rows is not None else None
        for tc, above in zip(tcs, aboves):
            prev, last = last, tc
            if not above:
                if nper:           # the average cleared (clear_average)
                    num = den = num2 = q = acc = 0.0
                    nper = 0
                w = 0.0
            elif prev == prev:     # not the first crossing (NaN)
                p = tc - prev
                if not (p_min <= p <= p_max):
                    w = 0.0
                else:
                    # weight from the mean period so far, not from p: a weight growing with
                    # p would favour the periods lengthened by noise (bias +var(P)/P)
                    beta = 1.0 - exp(-(num / den if nper else p) / tau)
                    keep = 1.0 - beta
                    num = keep * num + beta * p
                    den = keep * den + beta
                    num2 = keep * num2 + beta * (p * p)
                    c = keep * w - beta
                    q = keep * keep * (q - w * w) + c * c + beta * beta
                    w = beta
                    acc += p
                    nper += 1
            if add is not None:
                add((nper, num, den, num2, q, acc, last))
        self.last_tc, self.num, self.den, self.num2 = last, num, den, num2
        self.q, self.w_last, self.acc, self.nper = q, w, acc, nper

    def step(self, t: float, y: float, a_raw: float, above: bool = True) -> None:
        """One band-passed sample y at time t (s) with the current envelope a_raw; ``above``:
        the signal stands above the noise floor."""
        yp, tp = self.yprev, self.tprev
        if yp <= 0.0 and y > 0.0:
            self.pending = tp + (t - tp) * (-yp) / (y - yp)
        thr = self.kappa * a_raw
        if y < -thr:
            self.armed = True
        elif y > thr and self.armed:
            self.armed = False
            self.commit(self.pending, above)
        self.yprev, self.tprev = y, t

    # ------------------------------------------------------------------ block path
    def crossings_block(self, t: np.ndarray, y: np.ndarray, a_raw: np.ndarray):
        """Vectorised detector: (sample indices, times) of the committed crossings; updates
        the carried detector state (not the average: see :meth:`block`)."""
        n = y.size
        yp = np.concatenate([[self.yprev], y[:-1]])
        tp = np.concatenate([[self.tprev], t[:-1]])
        with np.errstate(invalid="ignore", divide="ignore"):
            zc = (yp <= 0.0) & (y > 0.0)
            tcand = tp + (t - tp) * (-yp) / (y - yp)
        thr = self.kappa * a_raw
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
        if last_nz[-1] >= 0:
            self.armed = bool(ev[last_nz[-1]] == -1)
        if last_zc[-1] >= 0:
            self.pending = float(tcand[last_zc[-1]])
        self.yprev, self.tprev = float(y[-1]), float(t[-1])
        return ci, ct

    def block(self, t: np.ndarray, y: np.ndarray, a_raw: np.ndarray, trace: bool,
              above: Optional[np.ndarray] = None):
        """Many samples: detector (vectorised) and the few period updates (a short loop);
        ``above`` per sample (the signal above the noise floor; None: everywhere). Returns (frequency_Hz, valid
        before the floor test, period variance, Q/den^2) per sample if trace, else None."""
        ci, ct = self.crossings_block(t, y, a_raw)
        ab = [True] * len(ct) if above is None else above[ci].tolist()
        if not trace:
            self.commits(ct.tolist(), ab)
            return None
        nc = len(ct)
        # the average's sums after each commit; its outputs (those of state()) from them at once
        rows = [(self.nper, self.num, self.den, self.num2, self.q, self.acc, self.last_tc)]
        self.commits(ct.tolist(), ab, rows)
        nper, num, den, num2, q, acc, last_tc = np.array(rows, dtype=float).reshape(nc + 1, 7).T
        have = nper > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = num / den
            f = np.where(have, den / num, np.nan)
            settled = have & (nper >= 3) & (acc >= self.acc_min)
            pvar = np.where(have, np.maximum(num2 / den - mean * mean, 0.0), np.nan)
            qd = np.where(have, q / (den * den), np.nan)
        lens = np.diff(np.r_[0, ci, y.size])     # the samples after 0, 1, ... nc commits
        f, settled, last_tc, pvar, qd = (np.repeat(v, lens) for v in (f, settled, last_tc, pvar, qd))
        return f, settled & ((t - last_tc) <= self.stale_s), pvar, qd
