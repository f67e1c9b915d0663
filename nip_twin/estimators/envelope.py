"""Stage 2 of the estimators: the envelope (mean square with exponential forgetting).

Two cascaded first-order sections, time constant ``tau_A`` (s) each, ``lam_A = exp(-h/tau_A)``,
``b_A = 1 - lam_A``, on the band-passed signal ``y`` (signal units)::

    q1[n] = b_A*y[n]^2 + lam_A*q1[n-1]        g1[n] = b_A + lam_A*g1[n-1]
    m[n]  = b_A*q1[n]  + lam_A*m[n-1]         g[n]  = b_A*g1[n] + lam_A*g[n-1]
    A_raw[n] = sqrt(2*m[n]/g[n])

``g`` is the same filter applied to ones (start-up normalisation, -> 1). For a sinusoid
``y^2 = A^2/2 (1 - cos 2wt)``: the cascade passes the mean with gain 1 and the ripple at ``2f``
with gain ``|H_A(2f)| ~ 1/(1 + (4 pi f tau_A)^2)``. For an exponentially growing sinusoid
``A e^(sigma t) sin(wt)`` the input to the cascade is ``e^(2 sigma t)`` times a constant, and a
linear filter returns it multiplied by ``H_A(z = e^(2 sigma h)) = (b_A / (1 - lam_A e^(-2 sigma
h)))^2 ~ (1 + 2 sigma tau_A)^-2`` (:meth:`Envelope.growth_gain`) -- a pure factor (so the
log-envelope slope is unbiased) which the reported amplitude divides out using the estimated
``sigma``; likewise the band-pass gain (:mod:`.bandpass`). Reported::

    amplitude = A_raw / sqrt(H_A(e^(2 sigma_c h))) / |H_BP(e^((sigma_c + j 2 pi f) h))|

with ``sigma_c`` the growth estimate clipped to ``|sigma_c| <= 0.4/tau_A`` (0 until the
regression has run ``4 tau_A``) and the band-pass factor 1 while the frequency is not valid.
Why RMS and not quadrature demodulation: squaring is memoryless and the rest is linear, so the
envelope does not depend on a frequency estimate (no lock-in, no loop), the block path is exact
(``sosfilt``), and its response to exponential envelopes is known in closed form. Noise inside
the pass band adds to the mean square (bias ``sqrt(1 + P_noise,in-band/P_signal) - 1``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal


def ema_sos(lam: float) -> np.ndarray:
    """One first-order section y[n] = (1-lam) x[n] + lam y[n-1] in sosfilt layout."""
    return np.array([[1.0 - lam, 0.0, 0.0, 1.0, -lam, 0.0]])


def ema_filter(b: float, lam: float, x: np.ndarray, z):
    """One first-order section ``y[n] = b x[n] + z``, ``z = lam y[n]`` along axis 0 of ``x``
    (1-D, or one column per signal), from the carried state ``z`` (``lam y`` before the first
    sample; a float, or one per column); returns ``(y, z after the last sample)``. Through
    ``scipy.signal.lfilter``, whose transposed direct form II performs exactly these
    operations (the same floats as sosfilt of :func:`ema_sos` and as the stages' scalar
    ``step``, tested), at a third to a half of sosfilt's cost per call."""
    y, zf = signal.lfilter((b,), (1.0, -lam), x, axis=0, zi=np.reshape(z, (1,) + x.shape[1:]))
    return y, zf[0]


class Envelope:
    """The cascade above; :meth:`step` and :meth:`block` return ``A_raw^2 = 2m/g``."""

    def __init__(self, sample_rate_Hz: float, tau_s: float):
        self.h = 1.0 / sample_rate_Hz
        self.lam = math.exp(-self.h / tau_s)
        self.b = 1.0 - self.lam
        self.sos = np.vstack([ema_sos(self.lam), ema_sos(self.lam)])
        self.reset()

    def reset(self) -> None:
        self.z = [0.0, 0.0, 0.0, 0.0]  # states: q1, m (for y^2), g1, g (for ones): lam*output
        self.m = 0.0
        self.g = 0.0

    def step(self, y: float) -> float:
        """One band-passed sample; returns A_raw^2 (same operations as sosfilt)."""
        lam, b = self.lam, self.b
        z = self.z
        q1 = b * (y * y) + z[0]
        z[0] = lam * q1
        m = b * q1 + z[1]
        z[1] = lam * m
        g1 = b + z[2]
        z[2] = lam * g1
        g = b * g1 + z[3]
        z[3] = lam * g
        self.m, self.g = m, g
        return 2.0 * m / g

    def block(self, y: np.ndarray) -> np.ndarray:
        """Many band-passed samples; returns A_raw^2 per sample (sosfilt on [y^2, 1])."""
        inp = np.stack([y * y, np.ones(y.size)], axis=1)
        # zi layout for axis=0: (section, state 0/1, column)
        z = self.z
        zi = np.array([[[z[0], z[2]], [0.0, 0.0]], [[z[1], z[3]], [0.0, 0.0]]])
        out, zi = signal.sosfilt(self.sos, inp, axis=0, zi=zi)
        self.z = [float(zi[0, 0, 0]), float(zi[1, 0, 0]), float(zi[0, 0, 1]), float(zi[1, 0, 1])]
        m, g = out[:, 0], out[:, 1]
        self.m, self.g = float(m[-1]), float(g[-1])
        return 2.0 * m / g

    def growth_gain(self, sigma: float) -> float:
        """``H_A(e^(2 sigma h))``, the cascade's gain on ``e^(2 sigma t)`` (sigma in 1/s)."""
        return (self.b / (1.0 - self.lam * math.exp(-2.0 * sigma * self.h))) ** 2

    def growth_gain_array(self, sigma: np.ndarray) -> np.ndarray:
        """:meth:`growth_gain` elementwise over an array."""
        return (self.b / (1.0 - self.lam * np.exp(-2.0 * sigma * self.h))) ** 2
