"""Sliding-window damped-sinusoid least squares: the online estimator's efficient stage
(docs/monitor.md, "Near the bound: the window fit"; issue 22 item 2).

Input: the band-passed signal ``y`` of :mod:`.bandpass` (signal units) after the envelope has
started, with the flag of :mod:`.online` that the sample is above the noise floor and follows
the previous one by one sample period (no sample missing or skipped: the band-pass assumes
the nominal step, so a gap breaks the window's model; such a sample, like one below the
floor, empties the window). Every ``D``-th sample is kept
(``D = max(1, floor(fs / (4 f_lp)))``, ``f_lp`` the band-pass's upper edge, so the kept rate
``fs_d = fs / D`` is at least ``4 f_lp``: the 2nd-order low-pass leaves < 1 % of the noise
density at any frequency of the band to alias onto it). The last ``N = round(T_w fs_d)``
kept samples (``T_w`` = ``EstimatorConfig.window_s``) form the window; every
``hop = round(T_hop fs_d)`` kept samples, once the window holds ``N`` samples all taken above
the noise floor (a sample below empties it), the window of that hop is due for a fit. It is
fitted when the fit is first read after the hop (:attr:`WindowFit.result`: the estimator's
``estimate()`` or a trace, which reads it after every sample), not at the hop: a hop nobody
reads costs no fit, and the monitor, which reads at its status rate (10 Hz), fits every hop
(0.2 s). The ring buffer holds the window of the last hop, the kept samples since then wait
in lists. The fit is Gauss–Newton (a fit counts when it has converged and its residual power
is at most twice the noise power the floor gives, :meth:`WindowFit.fit`; otherwise the
recursive values stand)::

    y_k = e^(sigma u_k) (a cos(w u_k) + b sin(w u_k)) = Re(c e^(q k')),   u_k = k' h_w <= 0

(``c = a - j b``, ``q = (sigma + j w) h_w``; ``k' = k - (n - 1)`` counts kept samples back
from the newest, ``u = 0`` at the fit's time ``t_fit``, the newest sample's stamp; ``h_w`` the
window's mean step, its stamps' span over ``n - 1``: a rate off the nominal one scales
``sigma`` and ``w`` right), started from the last fit's ``q`` (or, without one, from the
largest periodogram bin in ``[freq_min, freq_max]``, zero-padded four times and interpolated
by a parabola, and ``sigma = 0``).

The least squares of all ``n`` kept samples, through sums over blocks: the newest
``n = nb M`` kept samples of the window (``M = round(BLOCK_S fs_d)`` a block, 20 ms; at least
16 blocks) in ``nb`` blocks ``w_(k,i)`` (``i = 0 .. M-1``). The model factorises,
``c e^(q k') = c E_k e_i`` with ``E_k = e^(q d_k)``, ``e_i = e^(q i)``,
``d_k = k M - (n - 1)``, so every sum the Gauss–Newton step needs is a sum over the blocks of
sums within a block:

* the data, ``U_k = sum_i w_(k,i) e_i`` and ``U'_k = sum_i i w_(k,i) e_i`` (one product of
  the ``nb x M`` blocks with ``M x 4`` real columns), then ``T0 = sum_k E_k U_k``,
  ``T1 = sum_k d_k E_k U_k``, ``T0' = sum_k E_k U'_k``;
* the model, ``A_j = sum_k d_k^j E_k^2``, ``B_j = sum_k d_k^j |E_k|^2``,
  ``I_l = sum_i i^l e_i^2``, ``R_l = sum_i i^l |e_i|^2`` (j, l = 0..2).

With the complex derivatives ``X = E_k e_i`` (of ``c``) and ``Y = c (d_k + i) E_k e_i`` (of
``q``) and ``S(Z, W) = sum Z W``, ``H(Z, W) = sum Z conj(W)``: ``S(X, X) = A0 I0``,
``S(X, Y) = c (A1 I0 + A0 I1)``, ``S(Y, Y) = c^2 (A2 I0 + 2 A1 I1 + A0 I2)``,
``H(X, X) = B0 R0``, ``H(X, Y) = conj(c) (B1 R0 + B0 R1)``,
``H(Y, Y) = |c|^2 (B2 R0 + 2 B1 R1 + B0 R2)``; the real parameters ``(a, b, q_r, q_i)`` have
the Jacobian columns ``Re(al_p Z_p)``, ``al = (1, -j, 1, j)``, ``Z = (X, X, Y, Y)``, so the
normal matrix is ``N_pq = Re(al_p al_q S(Z_p, Z_q) + al_p conj(al_q) H(Z_p, Z_q)) / 2``, the
data's projections ``Re(al_p (T0, T0, c (T1 + T0'), c (T1 + T0'))_p)``, and
``RSS = |w|^2 - 2 Re(c T0) + Re(c^2 S(X, X) + |c|^2 H(X, X)) / 2``. Each step first solves
``c`` for the current ``q`` (the 2 x 2 normal equations of ``(a, b)``: a start's phase and
amplitude do not matter), then takes the Gauss–Newton step of all four through N's 2 x 2
blocks (``P = N_aa^-1 N_aq``, the Schur complement ``U = N_qq - N_qa P``: ``dq = U^-1 g``,
``d(a, b) = -P dq``; ``U^-1`` is N^-1's ``(q, q)`` block); the residual after the step is
the linearised one, ``RSS - g . dq`` (the step is at most :data:`STEP_TOL` se when the fit
counts). This is the fit on all the window's samples exactly (the same optimum as
Gauss–Newton on the samples, commit 0eb5c27, to 2e-5 se; the earlier fit on two projections
a block was off by up to 0.035 se) at the cost of ~20 numpy operations on arrays of ``nb``
and ``M`` a step. Least squares of a sinusoid in stationary noise reaches the Cramér–Rao
bound of the window asymptotically (Whittle); the band-pass changes neither the signal's nor
the noise's density near ``f`` relative to each other, so the fit is efficient for the raw
samples of the same window (measured: docs/monitor.md).

Outputs at ``t_fit``: growth rate ``sigma`` (1/s), frequency ``f = w/(2 pi)`` (Hz) and the
amplitude ``A = sqrt(a^2 + b^2) / |H_BP(e^((sigma + j w) h))|`` (band-pass gain divided out,
:meth:`.bandpass.BandPass.gain`); reported at a later time ``t`` as ``A e^(sigma (t - t_fit))``.
Standard errors: ``C = s_e^2 N^-1`` (at the last step's point) with
``s_e^2 = RSS/(n - 4) |H_BP(f)|^2 (fs_d/2) / B_bp`` -- the residual power of ``y`` is
``N0 B_bp`` (``B_bp`` the band-pass's noise bandwidth, :mod:`.noise`), and ``s_e^2`` is the
white-noise variance per kept sample with the density ``N0 |H_BP(f)|^2`` that ``y`` has at
``f``. Cost: one fit per hop read, 2 Gauss–Newton steps from the previous fit (it stops at a
step of at most :data:`STEP_TOL` se; the 2nd moves 0.0002-0.03 se, median, measured),
0.05-0.10 ms at 1-10 kHz (bench/bench_estimators.py); the sample path only stores every
``D``-th sample.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

#: at most this many Gauss–Newton steps from the previous fit and from the periodogram's peak
WARM_STEPS = 3
COLD_STEPS = 8
#: length of the blocks the window is projected on (s)
BLOCK_S = 0.02
#: the fit counts when its last step moved sigma and w by at most this many of their
#: standard errors (plus 1e-10 w: a noiseless record); the steps stop there
STEP_TOL = 0.05
#: ... and its residual power is at most this multiple of the floor's noise power
RESIDUAL_TOL = 2.0


class WindowFit:
    """The sliding window and its fit (see the module docstring for the equations)."""

    def __init__(self, sample_rate_Hz: float, window_s: float, hop_s: float, lowpass_Hz: float,
                 freq_min_Hz: float, freq_max_Hz: float, bandpass, bandwidth_bp_Hz: float):
        fs = sample_rate_Hz
        self.decimation = max(1, int(fs // (4.0 * lowpass_Hz)))
        fs_d = fs / self.decimation
        self.h = 1.0 / fs_d
        self.n = int(round(window_s * fs_d))
        self.hop = max(1, int(round(hop_s * fs_d)))
        # blocks of M kept samples (BLOCK_S, at least 16 blocks a window): the newest nb M of
        # the window are fitted
        self.m = max(1, min(int(round(BLOCK_S * fs_d)), self.n // 16))
        self.nb = self.n // self.m
        # i = 0..M-1 within a block, d_k = k M - (n - 1) of the blocks; their powers 0..2
        self._i = np.arange(self.m, dtype=float)
        self._d = np.arange(self.nb, dtype=float) * self.m - (self.nb * self.m - 1)
        self._ipow = np.vstack([self._i ** j for j in range(3)]).astype(complex)
        self._dpow = np.vstack([self._d ** j for j in range(3)]).astype(complex)
        nb, m = self.nb, self.m
        self._di = np.concatenate((self._d, self._i))      # E_k = e^(q d_k), then e_i = e^(q i)
        self._eb = np.empty((m, 2), dtype=complex)          # e_i, i e_i
        self._ebf = self._eb.view(float)                     # ... as 4 real columns
        self._fk = np.empty((2, nb), dtype=complex)         # E_k, d_k E_k
        self._w = np.empty((nb + m, 2), dtype=complex)      # E_k^2, |E_k|^2, then of e_i
        # the powers d_k^j (rows 0-2) and i^l (rows 3-5), one product for all six sums
        self._pw = np.zeros((6, nb + m), dtype=complex)
        self._pw[:3, :nb], self._pw[3:, nb:] = self._dpow, self._ipow
        self.noise_scale = 0.5 * fs_d / bandwidth_bp_Hz
        self.f_band = (freq_min_Hz, freq_max_Hz)
        self.bandpass = bandpass
        self._ty, self._yy = [], []   # kept samples since the last hop (not yet in the ring)
        self._t_add, self._y_add = self._ty.append, self._yy.append
        if self.decimation == 1:      # every sample kept: no phase to count
            self.step = self._step_all
        self.reset()

    def reset(self) -> None:
        """Empty the window and forget the last fit."""
        self.buf = np.zeros(self.n)    # ring buffer of the kept samples
        self.tbuf = np.zeros(self.n)   # ... and their timestamps (s)
        self.pos = 0          # next slot of the ring buffer
        self._ty.clear()
        self._yy.clear()
        self.fill = 0         # kept samples since the last sample below the floor
        self.phase = 0        # samples since the envelope started, modulo D
        self.kept = 0         # kept samples since the envelope started, modulo hop
        self.clear_fit()

    def span(self, t_fit: float) -> tuple:
        """(t0, t1): the raw samples the window ending at ``t_fit`` spans, ``N D`` of them at
        the nominal step (its effective window: the Cramér–Rao bound it is compared with)."""
        return t_fit - (self.nb * self.m * self.decimation - 1) * self.h / self.decimation, t_fit

    def clear_fit(self) -> None:
        self.t_fit = math.nan
        self.params = None    # (a, b, sigma, w) of the last fit
        # (t_fit, A, sigma, f, C_AA, C_As, C_ss, C_ff): C the covariance of (A, sigma, f)
        self._result = None
        self._due = None      # floor^2 at the last hop while its window awaits its fit

    @property
    def result(self):
        """The fit in effect (see ``_result`` in :meth:`clear_fit`; None: none): the window of
        the last hop is fitted here, when the fit is first read after that hop (the ring
        holds that window), not at the hop itself -- a hop nobody reads costs no fit."""
        if self._due is not None:
            floor2, self._due = self._due, None
            p = self.pos
            self.fit(np.concatenate((self.tbuf[p:], self.tbuf[:p])),
                     np.concatenate((self.buf[p:], self.buf[:p])), floor2)
        return self._result

    # ------------------------------------------------------------------ sample path
    def step(self, t: float, y: float, above: bool, floor2: float) -> None:
        """One sample (after the envelope started; ``floor2`` the noise floor squared, F^2 of
        :mod:`.noise`); fits when a hop is complete."""
        if not above:
            self._below()
        self.phase += 1
        if self.phase < self.decimation:
            return
        self.phase = 0
        self._t_add(t)
        self._y_add(y)
        if above:
            self.fill += 1
        self.kept += 1
        if self.kept == self.hop:
            self._hop(floor2)

    def _step_all(self, t: float, y: float, above: bool, floor2: float) -> None:
        """:meth:`step` where every sample is kept (D = 1)."""
        if above:
            self.fill += 1
        else:
            self._below()
        self._t_add(t)
        self._y_add(y)
        self.kept += 1
        if self.kept == self.hop:
            self._hop(floor2)

    def _below(self) -> None:
        """A sample below the floor: the window empties, the fit is forgotten."""
        self.fill = 0
        if self.params is not None or self._result is not None or self._due is not None:
            self.clear_fit()

    def _hop(self, floor2: float) -> None:
        """A hop complete: the ring takes the kept samples since the last; its window is due
        for a fit when full (fitted when read, :attr:`result`)."""
        self.kept = 0
        self._drain()
        self._due = floor2 if self.fill >= self.n else None

    def _drain(self) -> None:
        """Write the kept samples held in lists (those since the last hop) into the ring
        buffers, at a hop (a list append costs a third of a numpy item write)."""
        if self._yy:
            self._write(np.array(self._ty), np.array(self._yy))
            self._ty.clear()
            self._yy.clear()

    def _write(self, t: np.ndarray, y: np.ndarray) -> None:
        """Append kept samples to the ring buffers (the oldest overwritten)."""
        k, n = y.size, self.n
        if k >= n:
            self.buf[:] = y[-n:]
            self.tbuf[:] = t[-n:]
            self.pos = 0
            return
        p = self.pos
        first = min(k, n - p)
        self.buf[p:p + first] = y[:first]
        self.tbuf[p:p + first] = t[:first]
        self.buf[:k - first] = y[first:]
        self.tbuf[:k - first] = t[first:]
        self.pos = (p + k) % n

    # ------------------------------------------------------------------ block path
    def block(self, t: np.ndarray, y: np.ndarray, above: np.ndarray, floor2: np.ndarray,
              read: bool = False):
        """The same as :meth:`step` on each sample in order; with ``read`` also the fit read
        after each sample (:attr:`result`: every due hop fitted, as a trace needs). Returns
        the fits made, a list of (index into the block, result)."""
        m = t.size
        d, hop = self.decimation, self.hop
        first = (d - 1 - self.phase) % d          # the block's first kept sample
        idx = np.arange(first, m, d)              # the kept samples
        k = idx.size
        below = np.flatnonzero(~above)
        # the hops: kept samples q (0 .. k-1) with (kept + 1 + q) % hop == 0
        hq = np.arange((hop - 1 - self.kept) % hop, k, hop)
        if below.size:
            # the last sample below the floor up to each hop (-1: none in the block), and the
            # kept samples after it up to the hop
            nb_ = np.searchsorted(below, idx[hq], side="right")
            lb = np.where(nb_ > 0, below[np.maximum(nb_ - 1, 0)], -1)
            fill = np.where(lb >= 0, hq + 1 - np.where(lb >= first, (lb - first) // d + 1, 0),
                            self.fill + hq + 1)
        else:
            fill = self.fill + hq + 1
        due = fill >= self.n
        fits = []
        yk, tk = y[first::d], t[first::d]
        if read and hq.size:    # the windows of the block's hops: the ring, the lists, the block's
            p = self.pos
            full = np.concatenate((self.buf[p:], self.buf[:p], self._yy, yk))
            tfull = np.concatenate((self.tbuf[p:], self.tbuf[:p], self._ty, tk))
            base = self.n + len(self._yy)         # full's index of the block's kept sample 0
        if read:
            if self._due is not None:             # a hop before the block, not yet read
                self.result
            hops, lbd = hq[due], (lb[due] if below.size else None)
            last = -1      # block index of the last fit, -1: the block's start
            for h, q in enumerate(hops.tolist()):
                i = int(idx[q])
                if below.size and lbd[h] > last:
                    self.clear_fit()       # a sample below the floor since the last fit
                end = base + q + 1
                self.fit(tfull[end - self.n:end], full[end - self.n:end], float(floor2[i]))
                fits.append((i, self._result))
                last = i
            if below.size and below[-1] > last:
                self.clear_fit()
        else:
            if below.size:
                self.clear_fit()
            if hq.size:
                iq = int(idx[hq[-1]])
                self._due = (float(floor2[iq]) if due[-1] and not (below.size and below[-1] > iq)
                             else None)
        self.phase = (self.phase + m) % d
        self.kept = (self.kept + k) % hop
        if below.size:
            lastb = int(below[-1])
            self.fill = (k - ((lastb - first) // d + 1 if lastb >= first else 0)
                         if k and lastb <= idx[-1] else 0)
        else:
            self.fill += k
        if hq.size:        # the ring: the window of the last hop; the lists: the samples after
            upto = int(hq[-1]) + 1
            self._drain()
            self._write(tk[:upto], yk[:upto])
            self._yy[:] = yk[upto:].tolist()
            self._ty[:] = tk[upto:].tolist()
        else:
            self._yy.extend(yk.tolist())
            self._ty.extend(tk.tolist())
        return fits

    # ------------------------------------------------------------------ the fit
    def _start(self, w: np.ndarray):
        """(sigma, omega) to start from (1/s, rad/s): the previous fit's, or the
        periodogram's peak in the band with sigma = 0."""
        if self.params is not None:
            return self.params[2], self.params[3]
        nfft = 4 << int(math.ceil(math.log2(self.n)))
        p = np.abs(np.fft.rfft(w, nfft))
        df = 1.0 / (nfft * self.h)
        k0 = max(1, int(math.ceil(self.f_band[0] / df)))
        k1 = min(p.size - 2, int(self.f_band[1] / df))
        k = k0 + int(np.argmax(p[k0:k1 + 1]))
        den = p[k - 1] - 2 * p[k] + p[k + 1]
        dk = 0.5 * (p[k - 1] - p[k + 1]) / den if den < 0 else 0.0
        return 0.0, 2 * math.pi * (k + dk) * df

    def _sums(self, q: complex, blocks: np.ndarray):
        """The window's sums at ``q`` (module docstring): ``(T0, T1, T0')`` of the data and
        ``(A_j I_l)``, ``(B_j R_l)`` of the model, j, l = 0..2."""
        nb, eb, fk, w = self.nb, self._eb, self._fk, self._w
        z = np.exp(q * self._di)
        e = eb[:, 0]
        e[:] = z[nb:]
        np.multiply(e, self._i, out=eb[:, 1])
        uu = (blocks @ self._ebf).view(complex)          # (nb, 2): U_k and U'_k
        fk[0] = z[:nb]
        np.multiply(fk[0], self._d, out=fk[1])
        (t0, t0p), (t1, _) = (fk @ uu).tolist()
        np.multiply(z, z, out=w[:, 0])
        np.multiply(z, z.conjugate(), out=w[:, 1])
        (a0, b0), (a1, b1), (a2, b2), (i0, r0), (i1, r1), (i2, r2) = (self._pw @ w).tolist()
        b0, b1, b2, r0, r1, r2 = b0.real, b1.real, b2.real, r0.real, r1.real, r2.real
        return (t0, t1, t0p, a0 * i0, a1 * i0 + a0 * i1, a2 * i0 + 2.0 * a1 * i1 + a0 * i2,
                b0 * r0, b1 * r0 + b0 * r1, b2 * r0 + 2.0 * b1 * r1 + b0 * r2)

    def fit(self, tw: np.ndarray, w: np.ndarray, floor2: float) -> None:
        """Fit the window ``w`` (oldest first) at its timestamps ``tw`` (s), the newest at
        ``t_fit = tw[-1]``: the least squares of all its kept samples through the block sums
        (module docstring); at each step the amplitude ``c`` solved for the current ``q``,
        then a Gauss–Newton step of all four parameters (at most :data:`WARM_STEPS` from the
        previous fit, :data:`COLD_STEPS` from the periodogram) until a step moves sigma and w
        by at most :data:`STEP_TOL` of their standard errors (the sample and the block path,
        whose ``y`` agree to rounding, take the same steps but where a step lies within
        rounding of that tolerance); the fit counts when its last step did so and its residual
        power is at most :data:`RESIDUAL_TOL` times the noise power ``P_n = floor2/2`` the
        floor says ``y`` carries (otherwise the window holds more than one damped sinusoid: a
        step of frequency or amplitude inside it, and the recursive values stand)."""
        m, nb = self.m, self.nb
        n = m * nb
        if tw.size != n:
            tw, w = tw[-n:], w[-n:]
        t_fit = float(tw[-1])
        hh = (t_fit - float(tw[0])) / (n - 1)     # the window's mean step (s)
        cold = self.params is None
        steps = COLD_STEPS if cold else WARM_STEPS
        q = complex(*self._start(w)) * hh         # sigma~ + j omega~ per kept sample
        blocks = w.reshape(nb, m)
        ww = float(w @ w)
        moved, a, b, rss = math.inf, 0.0, 0.0, math.nan
        for _ in range(steps):
            t0, t1, t0p, sxx, sxy, syy, hxx, hxy, hyy = self._sums(q, blocks)
            # c = a - j b for this q: the 2 x 2 normal equations of (a, b)
            naa, nab, nbb = 0.5 * (sxx.real + hxx), 0.5 * sxx.imag, 0.5 * (hxx - sxx.real)
            det = naa * nbb - nab * nab
            if not det > 0.0:
                moved = math.inf
                break
            da, db = t0.real, t0.imag
            a, b = (da * nbb - db * nab) / det, (naa * db - nab * da) / det
            c = complex(a, -b)
            cc = c.conjugate()
            # S and H of the pairs (X, X), (X, Y), (Y, Y) at c; the normal matrix
            # N_pq = Re(al_p al_q S + al_p conj(al_q) H) / 2, al = (1, -j, 1, j)
            s01, h01, h10 = c * sxy, cc * hxy, c * hxy
            s11, h11 = c * c * syy, (c * cc).real * hyy
            n22 = 0.5 * (s11.real + h11)
            n23 = 0.5 * (-s11.imag)
            n33 = 0.5 * (h11 - s11.real)
            n02 = 0.5 * (s01.real + h01.real)
            n03 = 0.5 * (-s01.imag + h01.imag)
            n12 = 0.5 * (s01.imag + h01.imag)
            n13 = 0.5 * (s01.real - h01.real)
            dy = c * (t1 + t0p)
            # the gradient at the optimal c: zero for (a, b); (q_r, q_i): data minus model
            cs, ch = c * s01, cc * h10
            gr = dy.real - 0.5 * (cs.real + ch.real)
            gi = -dy.imag + 0.5 * (cs.imag + ch.imag)
            rss = ww - 2.0 * (c * t0).real + 0.5 * ((c * c * sxx).real + (c * cc).real * hxx)
            # the step (0, 0, gr, gi) through N's blocks: P = N_aa^-1 N_aq, the Schur
            # complement U = N_qq - N_qa P (its inverse is N^-1's (q, q) block), dq = U^-1 g,
            # d(a, b) = -P dq
            p00, p01 = (nbb * n02 - nab * n12) / det, (nbb * n03 - nab * n13) / det
            p10, p11 = (naa * n12 - nab * n02) / det, (naa * n13 - nab * n03) / det
            u00 = n22 - (n02 * p00 + n12 * p10)
            u01 = n23 - (n02 * p01 + n12 * p11)
            u11 = n33 - (n03 * p01 + n13 * p11)
            dets = u00 * u11 - u01 * u01
            if not dets > 0.0:
                moved = math.inf
                break
            i22, i23, i33 = u11 / dets, -u01 / dets, u00 / dets
            ds, dw = i22 * gr + i23 * gi, i23 * gr + i33 * gi
            a, b = a - (p00 * ds + p01 * dw), b - (p10 * ds + p11 * dw)
            rss -= ds * gr + dw * gi          # the Gauss–Newton decrease of the residual
            q = complex(q.real + ds, q.imag + dw)
            if not (math.isfinite(q.imag) and abs(q.real) * n < 20):
                moved = math.inf
                break
            # the step in units of the fit's own standard errors (white-noise form)
            s2 = max(rss, 0.0) / (n - 4)
            moved = max(abs(ds) / (math.sqrt(s2 * i22) + 1e-10 * abs(q.imag)),
                        abs(dw) / (math.sqrt(s2 * i33) + 1e-10 * abs(q.imag)))
            if moved <= STEP_TOL:
                break
        sg, om = q.real / hh, q.imag / hh
        f = om / (2 * math.pi)
        if not (moved <= STEP_TOL and 0.5 * self.f_band[0] <= f <= 2.0 * self.f_band[1]):
            self.clear_fit()        # not converged: the next fit starts from the periodogram
            return
        self.params = (a, b, sg, om)
        self.t_fit = t_fit
        rss = max(rss, 0.0)
        if rss / (n - 4) > RESIDUAL_TOL * 0.5 * floor2:
            self._result = None     # converged, but more than one damped sinusoid in the window
            return
        g = self.bandpass.gain(sg, f)
        se2 = rss / (n - 4) * g * g * self.noise_scale
        ay = math.hypot(a, b)
        # (A, sigma, f) = (hypot(a, b)/g, sigma~/hh, omega~/(2 pi hh)): with the gradient's
        # rows (ga, gb, 0, 0), (0, 0, 1/hh, 0), (0, 0, 0, 1/(2 pi hh)), grad C grad^T's entries
        # N^-1 from its blocks (at the last step's point): C_qq = U^-1, C_aq = -P U^-1,
        # C_aa = N_aa^-1 + P U^-1 P^T
        c22, c33 = i22, i33
        c02, c03 = -(p00 * i22 + p01 * i23), -(p00 * i23 + p01 * i33)
        c12, c13 = -(p10 * i22 + p11 * i23), -(p10 * i23 + p11 * i33)
        c00 = nbb / det - (p00 * c02 + p01 * c03)
        c01 = -nab / det - (p00 * c12 + p01 * c13)
        c11 = naa / det - (p10 * c12 + p11 * c13)
        ga, gb = a / ay / g, b / ay / g
        self._result = (t_fit, ay / g, float(sg), float(f),
                        se2 * (ga * ga * c00 + 2 * ga * gb * c01 + gb * gb * c11),
                        se2 * (ga * c02 + gb * c12) / hh, se2 * c22 / (hh * hh),
                        se2 * c33 / (2 * math.pi * hh) ** 2)


def at_time(result, t):
    """(amplitude, sigma, f, se_A, se_sigma, se_f) of a fit ``result`` reported at time(s) ``t``
    (s; a float or an array): the amplitude carried by ``e^(sigma (t - t_fit))``, its variance
    with the growth rate's share (``dA/dsigma = A (t - t_fit)``). With an array ``t`` the
    result's fields may be arrays of its length too (a fit per sample)."""
    t_fit, amp, sg, f, caa, cas, css, cff = result
    if isinstance(t, float):
        dt = t - t_fit
        grow = math.exp(sg * dt)
        sqrt = math.sqrt
    else:
        dt = np.asarray(t, dtype=float) - t_fit
        grow = np.exp(sg * dt)
        sqrt = np.sqrt
    var_a = grow * grow * (caa + 2 * amp * dt * cas + (amp * dt) ** 2 * css)
    return amp * grow, sg, f, sqrt(var_a), sqrt(css), sqrt(cff)
