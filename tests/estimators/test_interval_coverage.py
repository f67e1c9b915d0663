"""Valid means within its interval (issue 22 item 1; docs/monitor.md, "Valid means within its
interval"): where the online estimator flags an estimate valid, estimate ± 1.96·se holds the
truth in >= 90 % of 200 seeds, near the floor (6-10 dB in-band SNR) where it used not to.
The whole table (fs 1, 2.5, 10 kHz × σ −0.5, 0, +0.5 × 6-30 dB) is
docs/scripts/coverage_table.py; here the rows nearest the floor that failed before (2.5 kHz
frequency: 0.67 on a growing record whose SNR passed 8 dB) and one per rate, 200 seeds each (a 3 s record costs
~15 ms of CPU per seed: seconds per row)."""
from __future__ import annotations

import numpy as np
import pytest

from nip_twin.estimators.coverage import QUANTITIES, interval_coverage

CHECKS_S = (1.5, 2.0, 2.5, 3.0)


def _assert_covered(c):
    worst = c.worst()
    frac = c.fraction()
    for q, w in zip(QUANTITIES, worst):
        assert not (w < 0.90), (q, w, frac)
    # 1.96 se is not inflated either: well under all-covered where every seed is valid
    full = c.valid[-1] == c.seeds
    assert np.all(frac[-1][full] <= 0.99), frac


@pytest.mark.parametrize("fs,sigma,snr", [
    (2500.0, 0.5, 15.0),                      # frequency 0.667 before (valid from 6 dB)
    (1000.0, 0.0, 7.0),                       # amplitude, growth partly valid at the floor
    pytest.param(2500.0, 0.0, 10.0, marks=pytest.mark.slow),   # frequency half valid
    pytest.param(2500.0, -0.5, 7.0, marks=pytest.mark.slow),
    pytest.param(10000.0, 0.0, 10.0, marks=pytest.mark.slow),
    pytest.param(10000.0, 0.5, 15.0, marks=pytest.mark.slow),  # frequency 0.78 from 10 dB
])
def test_valid_estimates_hold_the_truth_in_90_percent_of_200_seeds(fs, sigma, snr):
    _assert_covered(interval_coverage(fs, snr, sigma, seeds=range(200), checks_s=CHECKS_S))


def test_the_flags_are_python_bools():
    """A message field takes a Python bool only (rosidl asserts PyBool_Check: a numpy bool
    aborted the monitor); estimate()'s flags are bool on both paths."""
    from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator
    fs = 2500.0
    t = np.arange(int(3 * fs)) / fs
    for block in (False, True):
        est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
        x = np.sin(2 * np.pi * 83.0 * t)
        if block:
            est.update_block(t, x)
        else:
            for ti, xi in zip(t.tolist(), x.tolist()):
                est.update(ti, xi)
        e = est.estimate()
        assert e.valid
        assert all(type(getattr(e, f)) is bool for f in ("amplitude_valid", "frequency_valid",
                                                         "growth_rate_valid", "below_floor"))
