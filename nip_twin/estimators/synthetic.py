"""Synthetic test signals for the estimators, and their worst-case errors on them.

:func:`synthetic_signal` is the exponentially growing (or decaying) sinusoid with a DC offset
and white noise used by the accuracy table (docs/scripts/estimator_tables.py), the benchmark
(bench/bench_estimators.py) and the tests; :func:`measure_accuracy` runs the estimator over one.
"""

from __future__ import annotations

import math

import numpy as np

from .config import EstimatorConfig
from .online import OnlineVibrationEstimator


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
