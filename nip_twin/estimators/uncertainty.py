"""Standard errors of the online estimates, from the noise floor (:mod:`.noise`) and the
stages' own weights. Symbols: ``A_y^2 = A_raw^2 - floor^2`` the vibration's part of the
envelope (signal units squared), ``P_n = floor^2/2`` the in-band noise power on ``y``,
``N0 = P_n / B_bp`` its one-sided density (units^2/Hz), ``P_chi = N0 int|H_bp|^4 df``.

Amplitude. ``y^2 = s^2 + 2 s n + n^2``; near DC the fluctuating part has the one-sided density
``2 N0 (A_y^2 + P_chi)`` (the ``2sn`` term shifts the noise at ``f`` to DC; ``n^2`` is a
chi-square). The envelope cascade passes it with its noise bandwidth
``B_A = fs/2 sum h_A^2 = fs/2 b^4 (1 + lam^2)/(1 - lam^2)^3 ~ 1/(8 tau_A)``, so::

    var(A_raw^2) = 8 N0 (A_y^2 + P_chi) B_A + floor^4 rv_n

(the second term: the floor estimate's own error, relative variance ``rv_n`` of
:meth:`.noise.NoiseFloor.relative_variance_at`, larger in its first ``tau_n``) and ``se(A) = A sd(A_raw^2) / (2 A_y^2)``.
High SNR: ``se(A) ~ floor / sqrt(8 B_bp 4 tau_A)`` -- the floor over the square root of the
envelope's effective number of independent samples ``2 B_bp 4 tau_A``. Where the growth rate
corrects the amplitude (:mod:`.envelope`), its error adds ``A k se(sigma)``, ``k ~ 2 tau_A``
(:meth:`StandardErrors.amplitude_with_growth`).

Frequency. A crossing of ``y`` is displaced by the noise there, ``dt = -n / (A_y 2 pi f)``:
``se_t^2 = P_n / (A_y 2 pi f)^2`` (independent between crossings a period apart), or half
the weighted variance of the averaged periods if that is larger (a frequency that wanders).
The mean period ``Pbar = num/den`` of :mod:`.crossings` is ``sum c_k e_k / den`` in the crossing
errors ``e_k``; the stage tracks ``Q = sum c_k^2`` exactly (successive periods share a crossing,
so the errors telescope), and ``se(f) = f^2 se_t sqrt(Q) / den``.

Growth rate. ``L = log A_y`` carries noise of two-sided density near DC
``S_L = N0 (A_y^2 + P_chi) / A_y^4`` (white on the regression's scale ``tau_s >> tau_A``),
growing with age ``a`` as ``e^(2 sigma a)`` (the vibration was larger in the past when it
decays). The weighted least-squares slope with weights ``e^(-a/tau_s)`` over the ``T`` seconds
since the regression (re)started has::

    var(sigma) = S_L int w^2 e^(2 sigma a) (a - abar)^2 da / (int w (a - abar)^2 da)^2

(closed form below; ``1/(4 tau_s^3)`` times ``S_L`` for ``T -> inf``, ``sigma = 0``).
All functions take floats or numpy arrays and return NaN where a quantity is not defined.
"""

from __future__ import annotations

import math

import numpy as np


def _arrays(*values):
    return [np.asarray(v, dtype=float) for v in values]


def _moments(r, T):
    """(J0, J1, J2) with J_k = int_0^T a^k e^(-r a) da (r may be <= 0; series near r T = 0)."""
    r = np.asarray(r, dtype=float)
    T = np.asarray(T, dtype=float)
    x = r * T
    small = np.abs(x) < 1e-3
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        e = np.exp(-x)
        j0 = np.where(small, T * (1 - x / 2 + x * x / 6), (1 - e) / r)
        j1 = np.where(small, T * T * (0.5 - x / 3 + x * x / 8), (1 - e * (1 + x)) / r ** 2)
        j2 = np.where(small, T ** 3 * (1 / 3 - x / 4 + x * x / 10),
                      (2 - e * (2 + 2 * x + x * x)) / r ** 3)
    return j0, j1, j2


def slope_variance_factor(age_s, tau_s: float, sigma_per_s):
    """``int w^2 e^(2 sigma a) (a - abar)^2 da / (int w (a - abar)^2 da)^2`` for the weights
    ``w = e^(-a/tau_s)`` on ``0 <= a <= age_s`` (1/s^3); ``1/(4 tau_s^3)`` for a long window."""
    m0, m1, m2 = _moments(1.0 / tau_s, age_s)
    n0, n1, n2 = _moments(2.0 / tau_s - 2.0 * np.asarray(sigma_per_s, dtype=float), age_s)
    with np.errstate(invalid="ignore", divide="ignore"):
        abar = m1 / m0
        d = m2 - m1 * abar
        return (n2 - 2 * abar * n1 + abar * abar * n0) / (d * d)


class StandardErrors:
    """The constants of the formulas above for one estimator's filters."""

    def __init__(self, sample_rate_Hz: float, envelope, noise, growth_tau_s: float):
        lam, b = envelope.lam, envelope.b
        self.lam_h = (lam, envelope.h)
        self.envelope_bandwidth_Hz = 0.5 * sample_rate_Hz * b ** 4 * (1 + lam * lam) / (
            1 - lam * lam) ** 3
        self.inv_bandwidth = 1.0 / noise.bandwidth_bp_Hz
        self.fourth_ratio = noise.bp_fourth_ratio
        self.floor_relative_variance = noise.relative_variance_at
        self.growth_tau_s = growth_tau_s

    def _density_terms(self, ay2, floor2):
        n0 = 0.5 * np.asarray(floor2, dtype=float) * self.inv_bandwidth
        return n0, ay2 + n0 * self.fourth_ratio

    def amplitude(self, amplitude, ay2, floor2, noise_age_s):
        """se of the reported amplitude (its units); ``noise_age_s``: time since the floor's
        forgetting started (its start-up variance)."""
        amplitude, ay2, floor2 = _arrays(amplitude, ay2, floor2)
        n0, tot = self._density_terms(ay2, floor2)
        with np.errstate(invalid="ignore", divide="ignore"):
            rv = self.floor_relative_variance(noise_age_s)
        var = 8.0 * n0 * tot * self.envelope_bandwidth_Hz + floor2 * floor2 * rv
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(ay2 > 0, amplitude * np.sqrt(var) / (2.0 * ay2), np.nan)

    def amplitude_with_growth(self, se_amplitude, amplitude, sigma_c, se_growth):
        """Add the growth correction's share: the amplitude divides by ``sqrt(H_A(e^(2 sigma
        h)))``, whose log derivative is ``k = 2 h lam e^(-2 sigma h) / (1 - lam e^(-2 sigma h))``
        (~ 2 tau_A), so ``se += A k se(sigma)``: added, not in quadrature, because both errors
        come from the same recent envelope (in quadrature the interval held the truth in 88-89 %
        of seeds just after the growth rate became valid, 10 kHz, 10 dB; docs/monitor.md)."""
        lam, h = self.lam_h
        e = lam * np.exp(-2.0 * np.asarray(sigma_c, dtype=float) * h)
        k = 2.0 * h * e / (1.0 - e)
        return se_amplitude + np.abs(amplitude * k * se_growth)

    def frequency(self, f_Hz, ay2, floor2, period_var_s2, q_over_den2):
        """se of the frequency (Hz); ``period_var_s2`` and ``q_over_den2`` from
        :meth:`.crossings.CrossingFrequency.spread`."""
        f_Hz, ay2, floor2, period_var_s2, q_over_den2 = _arrays(f_Hz, ay2, floor2, period_var_s2,
                                                                q_over_den2)
        with np.errstate(invalid="ignore", divide="ignore"):
            st2 = 0.5 * floor2 / (ay2 * (2 * math.pi * f_Hz) ** 2)
            st2 = np.maximum(st2, 0.5 * period_var_s2)
            return np.where(ay2 > 0, f_Hz * f_Hz * np.sqrt(st2 * q_over_den2), np.nan)

    def growth(self, ay2, floor2, sigma_per_s, age_s):
        """se of the growth rate (1/s) of a regression running for ``age_s`` seconds."""
        ay2, floor2, age_s = _arrays(ay2, floor2, age_s)
        n0, tot = self._density_terms(ay2, floor2)
        sig = np.nan_to_num(sigma_per_s)
        with np.errstate(invalid="ignore", divide="ignore"):
            s_l = n0 * tot / (ay2 * ay2)
            v = s_l * slope_variance_factor(age_s, self.growth_tau_s, sig)
            return np.where((ay2 > 0) & (age_s > 0), np.sqrt(v), np.nan)
