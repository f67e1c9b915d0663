"""Stage 1b of the estimators: the noise floor, estimated online from the out-of-band residual.

The vibration the monitor measures lies below ``freq_max`` (the nip mode ~83 Hz, its first
harmonics); a sensor's noise is broadband. So the part of the input *above* the band-pass's
upper edge is noise: a Butterworth high-pass of order 6 at ``f_n`` (:attr:`EstimatorConfig.
noise_highpass_hz_eff`: the band-pass's upper edge, at least ``min(2 freq_max, 0.45 fs)``),
``v = HP{x}``, and its mean square with exponential forgetting (one first-order section, time
constant ``tau_n``, normalised at start-up like the envelope)::

    r[n] = b_n v[n]^2 + lam_n r[n-1]     g[n] = b_n + lam_n g[n-1]     lam_n = exp(-h/tau_n)

For white noise of variance ``s^2`` per sample (one-sided density ``N0 = 2 s^2/fs``) the
mean square of a filter's output is ``N0 B`` with ``B = int_0^(fs/2) |H(f)|^2 df`` its noise
bandwidth (Hz). Hence the in-band noise power on the band-passed signal ``y`` is
``P_n = (B_bp / B_hp) r/g``, and the *noise floor* reported is the envelope that noise alone
shows, in signal units::

    floor^2 = 2 P_n = 2 (B_bp / B_hp) r / g

(``A_raw`` of :mod:`.envelope` is ``sqrt(2 mean y^2)``, so pure noise reads ``A_raw ~ floor``;
the issue's 0.2 um at 2.5 kHz: ``floor = 0.2 um sqrt(2 B_bp/1250 Hz) ~ 1.94e-7 m``). B_bp and
B_hp are computed once from the designed filters (a 2^15-point frequency grid).

Why out-of-band, not a running minimum of the envelope: a minimum cannot tell a steady
vibration (a limit cycle, whose envelope never dips) from noise, and reads the vibration itself
as the floor; the spectrum can. The high-pass rejects the band ``f <= freq_max`` by
``(tan(pi f/fs)/tan(pi f_n/fs))^6`` (<= 1.5e-2 in amplitude at ``f_n = 2 f_max``, far less
near Nyquist), so a noise-free vibration reads a floor >= 30 dB below itself. Limits: noise
that is not white (a sensor's anti-alias filter, 1/f noise) or a disturbance above ``f_n``
(mains harmonics, impacts) is mis-scaled; ``EstimatorConfig.amplitude_floor`` then sets the
floor by hand.

Relative variance of ``floor^2`` in steady state: ``2 B_E / B_dof`` with ``B_E = fs b_n /
(2 (1 + lam_n)) ~ 1/(4 tau_n)`` the forgetting's noise bandwidth and ``B_dof = (int |H_hp|^2)^2
/ int |H_hp|^4`` (:attr:`NoiseFloor.relative_variance`; ~4 % rms at 2.5 kHz, ~10 % at 1 kHz
with the default ``tau_n = 1 s``).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import signal

from .bandpass import Sections
from .envelope import ema_filter

#: Butterworth order of the out-of-band high-pass
ORDER = 6


@functools.lru_cache(maxsize=32)
def _bandwidths(fs: float, bandpass_sos: tuple, highpass_sos: tuple):
    """The integrals of :class:`NoiseFloor` on a 2^15-point grid (cached: estimators are
    created often, the filters are few)."""
    n = 2 ** 15
    df = 0.5 * fs / n
    f = (np.arange(n) + 0.5) * df
    p_bp = np.abs(signal.sosfreqz(np.reshape(bandpass_sos, (-1, 6)), worN=f, fs=fs)[1]) ** 2
    p_hp = np.abs(signal.sosfreqz(np.reshape(highpass_sos, (-1, 6)), worN=f, fs=fs)[1]) ** 2
    return (float(np.sum(p_bp) * df), float(np.sum(p_hp) * df),
            float(np.sum(p_bp * p_bp) / np.sum(p_bp)),
            float(np.sum(p_hp) ** 2 / np.sum(p_hp * p_hp) * df))


class NoiseFloor:
    """The high-pass ``v = HP{x}`` (:attr:`highpass`, run on every sample) and the normalised
    mean square of ``v`` scaled to the in-band floor; :meth:`step` and :meth:`block` return
    ``floor^2`` (signal units squared)."""

    def __init__(self, sample_rate_Hz: float, edge_Hz: float, tau_s: float,
                 bandpass_sos: np.ndarray):
        fs = float(sample_rate_Hz)
        self.fs = fs
        self.highpass = Sections(signal.butter(ORDER, edge_Hz, "highpass", fs=fs, output="sos"))
        #: noise bandwidths (Hz): int |H|^2 df of the band-pass and of the high-pass;
        #: int |H_bp|^4 df / int |H_bp|^2 df (the chi-square bandwidth ratio of y^2);
        #: (int |H_hp|^2)^2 / int |H_hp|^4 (the degrees of freedom of v^2 per second / 2)
        (self.bandwidth_bp_Hz, self.bandwidth_hp_Hz, self.bp_fourth_ratio,
         self.dof_bandwidth_Hz) = _bandwidths(fs, tuple(np.ravel(bandpass_sos)),
                                              tuple(np.ravel(self.highpass.sos)))
        self.scale = 2.0 * self.bandwidth_bp_Hz / self.bandwidth_hp_Hz
        self.tau_s = tau_s
        self.lam = math.exp(-1.0 / (fs * tau_s))
        self.b = 1.0 - self.lam
        #: steady-state relative variance of floor^2 (white noise)
        self.relative_variance = self.relative_variance_at(math.inf)
        self.reset()

    def relative_variance_at(self, age_s):
        """Relative variance of floor^2 ``age_s`` seconds after the forgetting started (the
        normalised weights ``w_k = b lam^k / g``: ``fs sum w^2 / B_dof``, ``g = 1 - lam^K``)."""
        g = -np.expm1(-(np.asarray(age_s, dtype=float) + 1.0 / self.fs) / self.tau_s)
        return self.fs * self.b / (1.0 + self.lam) * (1.0 - (1.0 - g) ** 2) / (
            g * g * self.dof_bandwidth_Hz)

    def reset(self) -> None:
        self.z = [0.0, 0.0]  # states of the two columns (v^2, ones): lam * output
        self.r = 0.0
        self.g = 0.0

    def start(self, x0: float) -> None:
        """High-pass at the steady state of a constant input (no start-up transient)."""
        self.highpass.start(x0)

    @property
    def floor2(self) -> float:
        """Current estimate of floor^2 (0 before the first :meth:`step`)."""
        return self.scale * self.r / self.g if self.g > 0 else 0.0

    def step(self, v: float) -> float:
        """One high-passed sample; returns floor^2 (same operations as sosfilt)."""
        lam, b, z = self.lam, self.b, self.z
        r = b * (v * v) + z[0]
        z[0] = lam * r
        g = b + z[1]
        z[1] = lam * g
        self.r, self.g = r, g
        return self.scale * r / g

    def block(self, v: np.ndarray) -> np.ndarray:
        """Many high-passed samples; returns floor^2 per sample (:func:`.envelope.ema_filter` on
        [v^2, 1])."""
        inp = np.empty((v.size, 2))
        np.multiply(v, v, out=inp[:, 0])
        inp[:, 1] = 1.0
        out, zf = ema_filter(self.b, self.lam, inp, self.z)
        self.z = zf.tolist()
        self.r, self.g = float(out[-1, 0]), float(out[-1, 1])
        return self.scale * out[:, 0] / out[:, 1]
