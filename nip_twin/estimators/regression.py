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
path (``sosfilt`` of the first-order sections performs the operations of :meth:`step` in its
order: the same sums to the last bit, tested) or, for fewer than :data:`DEFER_SMALL` points,
through :meth:`step`. The estimator reads ``sigma`` at its status rate, not per sample.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from .envelope import ema_sos

#: points stored by add() before the sums are brought up to date regardless
DEFER_MAX = 2048
#: fewer stored points than this are brought up to date by step(): below ~400 points the
#: scalar loop costs less than the block path's sosfilt call (measured; the monitor node's
#: status at 1 kHz reads sigma every 100 points)
DEFER_SMALL = 400


class LogEnvelopeRegression:
    """The five sums above; cleared by :meth:`clear`, started by the first :meth:`step`."""

    def __init__(self, sample_rate_Hz: float, tau_s: float):
        h = 1.0 / sample_rate_Hz
        self.lam = math.exp(-h / tau_s)
        self.b = 1.0 - self.lam
        self.sos = ema_sos(self.lam)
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
        out = np.full(n, np.nan) if trace else None
        if not self.started:
            self._begin(float(t[0]), float(L[0]))
        lam = self.lam
        i = 0
        while i < n:
            room = self.recentre_every - (self.n % self.recentre_every)
            j = min(n, i + room)
            u = t[i:j] - self.t_ref
            Lc = L[i:j] - self.L_ref
            inp = np.stack([np.ones(j - i), u, u * u, Lc, u * Lc], axis=1)
            zi = np.zeros((1, 2, 5))  # (section, state 0/1, column)
            zi[0, 0, :] = lam * np.array(self.S)
            S, _ = signal.sosfilt(self.sos, inp, axis=0, zi=zi)
            self.S = [float(v) for v in S[-1]]
            self.n += j - i
            if trace:
                s1, su, suu, sl, sul = S.T
                den = s1 * suu - su * su
                with np.errstate(invalid="ignore", divide="ignore"):
                    out[i:j] = np.where(den > 0, (s1 * sul - su * sl) / den, np.nan)
            if self.n % self.recentre_every == 0:
                self.recentre(float(t[j - 1]), float(L[j - 1]))
            i = j
        return out
