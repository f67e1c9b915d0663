"""The fit's measured noise floor (nip_twin.fit.dataset.out_of_band_std): the median of the
Welch periodogram between 60 % and 95 % of the Nyquist frequency, corrected by the median of
χ²_ν/ν (docs/calibration.md section 2)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal as sps

from nip_twin.fit import Dataset
from nip_twin.fit.dataset import out_of_band_std


@pytest.mark.parametrize("n", [2000, 15000])
def test_white_noise_reads_its_std(n):
    """Over 60 draws the mean estimate is the std within 3 standard errors of that mean (the
    χ² median correction matters: without it the estimate is low by 0.63 % at 15 000 samples,
    ν ≈ 53, and by 8.9 % at 2000, ν ≈ 3.8)."""
    rng = np.random.default_rng(7)
    est = np.array([out_of_band_std(rng.normal(0.0, 3.0, n), 2500.0) for _ in range(60)]) / 3.0
    assert abs(est.mean() - 1.0) < 3 * est.std(ddof=1) / np.sqrt(est.size), est.mean()
    assert est.std() < (0.02 if n == 15000 else 0.06)


def test_a_line_in_the_band_does_not_move_it():
    """A tone at 900 Hz of 40 times the noise's std (mains harmonics, a contact's harmonic
    lines): the median reads the floor within 3 %, a mean square over the band 28 times it."""
    rng = np.random.default_rng(8)
    n, fs = 15000, 2500.0
    t = np.arange(n) / fs
    x = rng.normal(0.0, 1.0, n) + 40.0 * np.sin(2 * np.pi * 900.0 * t)
    assert out_of_band_std(x, fs) == pytest.approx(1.0, rel=0.03)
    f, pxx = sps.welch(x, fs=fs, nperseg=1024)
    band = (f >= 750) & (f <= 1187.5)
    assert np.sqrt(np.mean(pxx[band]) * fs / 2) > 5.0


def test_a_given_level_is_kept_and_short_records_work():
    t = np.arange(40) / 2500.0
    rng = np.random.default_rng(9)
    d = Dataset(t, {"x1": rng.normal(0, 1e-6, 40)}, speed_mps=8.0, noise={"x1": 2e-7})
    assert d.noise_estimate("x1") == 2e-7
    assert 0.4e-6 < Dataset(t, {"x1": rng.normal(0, 1e-6, 40)}, speed_mps=8.0).noise_estimate("x1") < 2e-6
