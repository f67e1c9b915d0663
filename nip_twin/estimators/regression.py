"""Stage 4 of the estimators: the growth rate ``sigma`` (1/s) from the log-envelope.

An exponentially weighted least-squares line through ``L[n] = log A_raw[n]`` against time
(real timestamps, s), forgetting ``lam_s = exp(-h/tau_s)`` per sample (window: weight
``e^(-age/tau_s)``). With ``u = t - t_ref`` and ``Lc = L - L_ref`` (origins moved forward every
``tau_s`` of samples, exactly, to keep the sums well conditioned) five first-order sums
``S_v[n] = (1-lam_s) v[n] + lam_s S_v[n-1]`` for ``v in {1, u, u^2, Lc, u*Lc}`` give::

    sigma = (S_1 S_uL - S_u S_L) / (S_1 S_uu - S_u^2)

For an exact exponential ``L = L0 + sigma t`` the line is exact, whatever the weights.

The sample path :meth:`LogEnvelopeRegression.add` only stores the point: the sums are brought
up to date when something reads them (:meth:`~LogEnvelopeRegression.sigma`, the next
:meth:`~LogEnvelopeRegression.block`) or every :data:`DEFER_MAX` points, through the block
path (:func:`.envelope.ema_filter` performs the operations of :meth:`step` in its order: the
same sums to the last bit, tested) or, for fewer than :data:`DEFER_SMALL` points,
through :meth:`step`. The estimator reads ``sigma`` at its status rate, not per sample.
"""

from __future__ import annotations

import math

import numpy as np
from .envelope import ema_filter

#: points stored by add() before the sums are brought up to date regardless
DEFER_MAX = 2048
#: fewer stored points than this are brought up to date by step(): below ~400 points the
#: scalar loop costs less than the block path's filter call (measured; the monitor node's
#: status at 1 kHz reads sigma every 100 points)
DEFER_SMALL = 400


class LogEnvelopeRegression:
    """The five sums above; cleared by :meth:`clear`, started by the first :meth:`step`."""

    def __init__(self, sample_rate_Hz: float, tau_s: float):
        h = 1.0 / sample_rate_Hz
        self.lam = math.exp(-h / tau_s)
        self.b = 1.0 - self.lam
        self.recentre_every = max(1, int(round(tau_s * sample_rate_Hz)))
        self.clear()

    def clear(self) -> None:
        self.started = False
        self.t_start = math.nan
        self.n = 0
        self.t_ref = 0.0
        self.L_ref = 0.0
        self.S = [0.0, 0.0, 0.0, 0.0, 0.0]  # S_1, S_u, S_uu, S_L, S_uL (outputs)
        self._t = []   # points stored by add(), not yet in the sums
        self._L = []

    def _begin(self, t: float, L: float) -> None:
        self.started = True
        self.t_start = t
        self.t_ref, self.L_ref = t, L

    def recentre(self, t: float, L: float) -> None:
        """Move the origin to (t, L) exactly (algebraic shift of the sums)."""
        if self._t:              # the stored points first: they belong to the old origin
            self.flush()
        c = t - self.t_ref
        d = L - self.L_ref
        s1, su, suu, sl, sul = self.S
        self.S = [s1, su - c * s1, suu - 2.0 * c * su + c * c * s1, sl - d * s1,
                  sul - c * sl - d * su + c * d * s1]
        self.t_ref = t
        self.L_ref = L

    def add(self, t: float, L: float) -> None:
        """One point, stored (the sums updated later, the same as by :meth:`step`)."""
        if not self.started:
            self._begin(t, L)
        self._t.append(t)
        self._L.append(L)
        if len(self._t) >= DEFER_MAX:
            self.flush()

    def flush(self) -> None:
        """Bring the sums up to date with the points stored by :meth:`add`."""
        ts, Ls = self._t, self._L
        if not ts:
            return
        self._t, self._L = [], []
        if len(ts) < DEFER_SMALL:
            step = self._step
            for t, L in zip(ts, Ls):
                step(t, L)
        else:
            self._block(np.array(ts), np.array(Ls), False)

    def sigma(self) -> float:
        """Current slope (1/s); NaN while the sums do not determine it."""
        if self._t:
            self.flush()
        s1, su, suu, sl, sul = self.S
        den = s1 * suu - su * su
        return (s1 * sul - su * sl) / den if den > 0 else math.nan

    def step(self, t: float, L: float) -> None:
        """One point (t in s, L = log A_raw)."""
        if self._t:
            self.flush()
        self._step(t, L)

    def _step(self, t: float, L: float) -> None:
        if not self.started:
            self._begin(t, L)
        u = t - self.t_ref
        Lc = L - self.L_ref
        lam, b = self.lam, self.b
        S = self.S
        S[0] = b + lam * S[0]
        S[1] = b * u + lam * S[1]
        S[2] = b * (u * u) + lam * S[2]
        S[3] = b * Lc + lam * S[3]
        S[4] = b * (u * Lc) + lam * S[4]
        self.n += 1
        if self.n % self.recentre_every == 0:
            self.recentre(t, L)

    def block(self, t: np.ndarray, L: np.ndarray, trace: bool):
        """Many points, split at the re-centring points; returns sigma per point if trace
        else None."""
        if self._t:
            self.flush()
        return self._block(t, L, trace)

    def _block(self, t: np.ndarray, L: np.ndarray, trace: bool):
        n = t.size
        if not self.started:
            self._begin(float(t[0]), float(L[0]))
        lam, every = self.lam, self.recentre_every
        # the stretches between re-centring points; the origin of each is the last point of
        # the one before (recentre() there, as step() does), so all the inputs at once
        first = every - (self.n % every)
        ends = np.r_[np.arange(first, n, every), n] if first < n else np.array([n])
        starts = np.r_[0, ends[:-1]]
        t_ref = np.r_[self.t_ref, t[ends[:-1] - 1]]
        L_ref = np.r_[self.L_ref, L[ends[:-1] - 1]]
        lens = ends - starts
        inp = np.empty((n, 5))
        inp[:, 0] = 1.0
        u = np.subtract(t, np.repeat(t_ref, lens), out=inp[:, 1])
        Lc = np.subtract(L, np.repeat(L_ref, lens), out=inp[:, 3])
        np.multiply(u, u, out=inp[:, 2])
        np.multiply(u, Lc, out=inp[:, 4])
        parts = []
        for i, j in zip(starts.tolist(), ends.tolist()):
            S, _ = ema_filter(self.b, lam, inp[i:j], [lam * v for v in self.S])
            self.S = S[-1].tolist()
            self.n += j - i
            if trace:
                parts.append(S)
            if self.n % every == 0:
                self.recentre(float(t[j - 1]), float(L[j - 1]))
        if not trace:
            return None
        s1, su, suu, sl, sul = (parts[0] if len(parts) == 1 else np.concatenate(parts)).T
        den = s1 * suu - su * su
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(den > 0, (s1 * sul - su * sl) / den, np.nan)
