"""Stage 1 of the estimators: band-pass (DC removal and noise limiting).

A Butterworth high-pass of order ``order`` at ``f_hp`` followed by a Butterworth low-pass of
order ``order`` at ``f_lp`` (scipy ``butter(..., output='sos')``), ``y = BP{x}``, in signal
units. The filter state is initialised at the steady state of the first sample
(``sosfilt_zi * x[0]``), so a DC offset (e.g. a 60 kN static force) causes no start-up
transient. ``settle_s`` (``T_bp``) is the time for the slowest pole to decay by 1e-3.

The reported amplitude divides out the band-pass gain at the estimated growth rate ``sigma``
(1/s) and frequency ``f`` (Hz), ``|H_BP(e^((sigma + j 2 pi f) h))|`` (:meth:`BandPass.gain`).

The sample path (:meth:`BandPass.step`) is plain Python arithmetic that mirrors, operation by
operation, ``scipy.signal.sosfilt``'s transposed direct form II (a call of sosfilt costs ~50 us,
too much per sample); the block path (:meth:`BandPass.block`) calls sosfilt with the carried
``zi``. The two agree to rounding.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from scipy import signal


class Sections:
    """A cascade of second-order sections ``sos`` (scipy layout) with a carried state: the
    sample path :meth:`step` (plain Python, the operations of sosfilt's transposed direct form
    II in its order) and the block path :meth:`block` (sosfilt with the carried ``zi``) agree
    to rounding; :meth:`start` sets the steady state of a constant input."""

    def __init__(self, sos: np.ndarray):
        self.sos = np.asarray(sos, dtype=float)
        self._sections = [tuple(float(v) for v in row) for row in self.sos]
        self._zi_unit = signal.sosfilt_zi(self.sos)  # steady state for unit DC input
        self.zi = [[0.0, 0.0] for _ in self._sections]  # updated in place
        # (b0, b1, b2, a1, a2) and the state of each section, for step()
        self._step_sections = [((b0, b1, b2, a1, a2), z)
                               for (b0, b1, b2, _, a1, a2), z in zip(self._sections, self.zi)]
        if len(self._step_sections) <= 3:     # the estimators' filters: unrolled, same operations
            self.step = self._unrolled_step()

    def _unrolled_step(self):
        """:meth:`step` for one to three sections (the band-pass has two, the noise floor's
        high-pass three) with the coefficients bound as locals (the same operations in the
        same order; a third less time per sample than the loop)."""
        (b0, b1, b2, a1, a2), z = self._step_sections[0]
        if len(self._step_sections) == 1:
            def step(x: float) -> float:
                z0, z1 = z
                y = b0 * x + z0
                z[0] = b1 * x - a1 * y + z1
                z[1] = b2 * x - a2 * y
                return y
            return step
        (c0, c1, c2, d1, d2), w = self._step_sections[1]
        if len(self._step_sections) == 3:
            (e0, e1, e2, f1, f2), r = self._step_sections[2]

            def step3(x: float) -> float:
                z0, z1 = z
                y = b0 * x + z0
                z[0] = b1 * x - a1 * y + z1
                z[1] = b2 * x - a2 * y
                w0, w1 = w
                v = c0 * y + w0
                w[0] = c1 * y - d1 * v + w1
                w[1] = c2 * y - d2 * v
                r0, r1 = r
                u = e0 * v + r0
                r[0] = e1 * v - f1 * u + r1
                r[1] = e2 * v - f2 * u
                return u
            return step3

        def step2(x: float) -> float:
            z0, z1 = z
            y = b0 * x + z0
            z[0] = b1 * x - a1 * y + z1
            z[1] = b2 * x - a2 * y
            w0, w1 = w
            v = c0 * y + w0
            w[0] = c1 * y - d1 * v + w1
            w[1] = c2 * y - d2 * v
            return v
        return step2

    def start(self, x0: float) -> None:
        """State at the steady state of a constant input ``x0`` (no start-up transient)."""
        zu = self._zi_unit
        for s, z in enumerate(self.zi):
            z[:] = [float(zu[s, 0] * x0), float(zu[s, 1] * x0)]

    def step(self, x: float) -> float:
        """One sample through the filter (same operation order as scipy's sosfilt)."""
        for (b0, b1, b2, a1, a2), z in self._step_sections:
            z0, z1 = z
            y = b0 * x + z0
            z[0] = b1 * x - a1 * y + z1
            z[1] = b2 * x - a2 * y
            x = y
        return x

    def block(self, x: np.ndarray) -> np.ndarray:
        """Many samples through the filter (sosfilt with the carried state)."""
        y, zi = signal.sosfilt(self.sos, x, zi=np.array(self.zi))
        for z, new in zip(self.zi, zi.tolist()):
            z[:] = new
        return y


class BandPass(Sections):
    """Butterworth high-pass + low-pass in second-order sections, nominal step h = 1/fs (s)."""

    def __init__(self, sample_rate_Hz: float, highpass_Hz: float, lowpass_Hz: float,
                 order: int):
        fs = sample_rate_Hz
        self.h = 1.0 / fs
        sos_hp = signal.butter(order, highpass_Hz, "highpass", fs=fs, output="sos")
        sos_lp = signal.butter(order, lowpass_Hz, "lowpass", fs=fs, output="sos")
        super().__init__(np.vstack([sos_hp, sos_lp]))
        poles = np.concatenate([np.roots(np.r_[1.0, s[4:]]) for s in self.sos])
        rate = -math.log(float(np.max(np.abs(poles)))) * fs  # slowest decay rate, 1/s
        self.settle_s = math.log(1e3) / rate

    def gain(self, sigma: float, f: float) -> float:
        """``|H_BP(e^((sigma + j 2 pi f) h))|`` for scalars (sigma 1/s, f Hz)."""
        zinv = 1.0 / cmath.exp(complex(sigma, 2.0 * math.pi * f) * self.h)
        hbp = 1.0
        for b0, b1, b2, _, a1, a2 in self._sections:
            hbp = hbp * (b0 + b1 * zinv + b2 * zinv * zinv) / (1.0 + a1 * zinv
                                                             + a2 * zinv * zinv)
        return abs(hbp)

    def gain_array(self, sigma: np.ndarray, f: np.ndarray) -> np.ndarray:
        """:meth:`gain` elementwise over arrays."""
        zinv = 1.0 / np.exp((sigma + 2j * np.pi * f) * self.h)
        hbp = np.ones_like(zinv)
        for b0, b1, b2, _, a1, a2 in self.sos:
            hbp = hbp * (b0 + b1 * zinv + b2 * zinv * zinv) / (1.0 + a1 * zinv + a2 * zinv * zinv)
        return np.abs(hbp)
