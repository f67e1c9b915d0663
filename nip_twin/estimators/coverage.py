"""Coverage of the online estimator's intervals: how often ``estimate ± 1.96 se`` holds the
truth among the seeds where the estimate is flagged valid (docs/monitor.md, "Valid means
within its interval"; issue 22 item 1).

Record: ``x = A(t) sin(2π f t + 0.3) + 3 + w``, ``A(t) = e^(σ (t − t_end))`` (1 at the record's
end), ``w`` white Gaussian noise whose in-band SNR at the end, ``A² / F²`` with ``F² = 2 P_n``
(``P_n`` the noise power the default band-pass passes, :mod:`.noise`), is ``snr_dB``: the
SNR the estimator itself reports (``VibrationEstimate.snr_dB``). The estimates are read at
``checks_s`` (seconds from the record's start) through the sample/block path (``estimate()``
after ``update_block`` up to that sample), one estimator per seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import EstimatorConfig
from .online import OnlineVibrationEstimator

__all__ = ["QUANTITIES", "Coverage", "interval_coverage", "noise_std_for_inband_snr"]

#: the three estimates, in the order of the Coverage arrays' last axis
QUANTITIES = ("amplitude", "frequency", "growth rate")


@dataclass(frozen=True)
class Coverage:
    """Counts over the seeds at each checkpoint (rows) for each quantity (columns:
    :data:`QUANTITIES`): ``valid`` flagged valid, ``covered`` valid and within ``z·se``."""

    checks_s: tuple
    seeds: int
    valid: np.ndarray
    covered: np.ndarray

    def fraction(self) -> np.ndarray:
        """covered / valid (NaN where none is valid)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.valid > 0, self.covered / np.maximum(self.valid, 1), np.nan)

    def worst(self) -> np.ndarray:
        """Per quantity, the lowest coverage over the checkpoints where it is valid in at least
        10 % of the seeds (NaN if nowhere): below that the fraction is a handful of seeds."""
        frac = np.where(self.valid >= 0.1 * self.seeds, self.fraction(), np.nan)
        with np.errstate(invalid="ignore"):
            return np.array([np.nanmin(c) if np.isfinite(c).any() else np.nan for c in frac.T])


def noise_std_for_inband_snr(fs_Hz: float, amplitude: float, snr_dB: float,
                             config: EstimatorConfig = None) -> float:
    """Std of white noise per sample whose in-band SNR ``A²/F²`` (F² = 2 P_n, P_n = s² B/(fs/2),
    B the band-pass's noise bandwidth) is ``snr_dB`` for a sinusoid of ``amplitude``."""
    cfg = config or EstimatorConfig(sample_rate_Hz=fs_Hz)
    bandwidth = OnlineVibrationEstimator(cfg).noise.bandwidth_bp_Hz
    return amplitude * math.sqrt(0.25 * fs_Hz / bandwidth / 10 ** (snr_dB / 10))


def interval_coverage(fs_Hz: float, snr_dB: float, sigma_per_s: float = 0.0, f_Hz: float = 83.0,
                      seeds=range(200), duration_s: float = 3.0, checks_s=(1.0, 2.0, 3.0),
                      z: float = 1.96, config: EstimatorConfig = None) -> Coverage:
    """Count, per checkpoint and quantity, the seeds whose estimate is valid and those whose
    ``|estimate − truth| <= z·se`` (truth: the amplitude A(t) at that sample, f, σ)."""
    cfg = config or EstimatorConfig(sample_rate_Hz=fs_Hz)
    n = int(round(duration_s * fs_Hz))
    t = np.arange(n) / fs_Hz
    env = np.exp(sigma_per_s * (t - t[-1]))
    clean = env * np.sin(2 * np.pi * f_Hz * t + 0.3) + 3.0
    std = noise_std_for_inband_snr(fs_Hz, 1.0, snr_dB, cfg)
    ends = [min(n, int(round(c * fs_Hz))) for c in checks_s]
    seeds = list(seeds)
    valid = np.zeros((len(ends), 3), dtype=int)
    covered = np.zeros((len(ends), 3), dtype=int)
    for seed in seeds:
        x = clean + std * np.random.default_rng(seed).standard_normal(n)
        est = OnlineVibrationEstimator(cfg)
        i0 = 0
        for k, i1 in enumerate(ends):
            est.update_block(t[i0:i1], x[i0:i1])
            i0 = i1
            e = est.estimate()
            ok = np.array([e.amplitude_valid, e.frequency_valid, e.growth_rate_valid])
            err = np.abs([e.amplitude - env[i1 - 1], e.frequency_Hz - f_Hz,
                          e.growth_rate_per_s - sigma_per_s])
            se = np.array([e.amplitude_se, e.frequency_se_Hz, e.growth_rate_se_per_s])
            valid[k] += ok
            with np.errstate(invalid="ignore"):
                covered[k] += ok & (err <= z * se)
    return Coverage(tuple(checks_s), len(seeds), valid, covered)
