"""The online estimator at the noise limit (issue 14): the noise floor it estimates itself
(nip_twin/estimators/noise.py), no valid estimate from noise alone, the standard errors'
calibration (nip_twin/estimators/uncertainty.py; the window fit's, nip_twin/estimators/window.py,
where it is in effect). Its RMS error against the Cramér–Rao bound: tests/estimators/test_window.py."""

import math

import numpy as np
import pytest

from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator

RATES = [1000.0, 2500.0, 10000.0]


def trace(fs, x, **cfg):
    t = 5.0 + np.arange(x.size) / fs
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs, **cfg))
    return t - 5.0, est.update_block(t, x, trace=True), est


def white_floor(est, std):
    """The in-band floor white noise of ``std`` per sample gives: std sqrt(2 B_bp / (fs/2))."""
    return std * math.sqrt(2.0 * est.noise.bandwidth_bp_Hz / (0.5 * est.config.sample_rate_Hz))


@pytest.mark.parametrize("fs", RATES)
def test_pure_noise_gives_no_valid_estimate_and_its_floor(fs):
    """6 s of white noise on a 10 µm offset, 5 seeds: no estimate is ever valid; after the
    warm-up the estimator says 'below the floor', and the floor is the white-noise value
    within 10 % (scale-free: 1e-7 m or 1e3 N alike)."""
    for seed in range(5):
        scale = 1e-7 if seed % 2 else 1e3
        x = scale * (100.0 + np.random.default_rng(seed).standard_normal(int(6 * fs)))
        t, tr, est = trace(fs, x)
        assert not (tr.amplitude_valid.any() or tr.frequency_valid.any() or tr.growth_rate_valid.any())
        late = t > 1.0
        assert tr.below_floor[late].all()
        assert np.all(tr.snr_dB[late] < 6.0)
        e = est.estimate()
        assert e.below_floor and not (e.amplitude_valid or e.frequency_valid or e.growth_rate_valid)
        assert e.noise_floor == pytest.approx(white_floor(est, scale), rel=0.1)


@pytest.mark.parametrize("fs", RATES)
def test_a_decay_into_the_noise_is_valid_above_and_never_below(fs):
    """83 Hz decaying at −2 1/s from 40 dB (in-band SNR) into white noise: valid while well
    above the floor, and no frequency, growth rate or amplitude valid once the vibration has
    been under the noise (true in-band SNR < 0 dB) for 0.25 s -- the issue's 'steady 2e-7 m
    at ~190 Hz' cannot happen."""
    for seed in range(3):
        n = int(6 * fs)
        t = np.arange(n) / fs
        std = 1e-7
        _, _, probe = trace(fs, np.zeros(64))
        floor = white_floor(probe, std)
        a0 = floor * 10 ** (40 / 20) * math.sqrt(2.0)  # A0^2/2 / (floor^2/2) = 40 dB
        env = a0 * np.exp(-2.0 * t)
        x = 1e-5 + env * np.sin(2 * np.pi * 83.0 * t) + std * np.random.default_rng(seed).standard_normal(n)
        t, tr, _ = trace(fs, x)
        true_snr = 10 * np.log10(env ** 2 / floor ** 2)
        t_under = t[np.argmax(true_snr < 0.0)]
        gone = t > t_under + 0.25
        for flag in (tr.amplitude_valid, tr.frequency_valid, tr.growth_rate_valid):
            assert not flag[gone].any()
        assert tr.below_floor[gone].all()
        well_above = (t > 1.5) & (true_snr > 15.0)
        assert well_above.any()
        for flag in (tr.amplitude_valid, tr.frequency_valid, tr.growth_rate_valid):
            assert flag[well_above].all()
        # accuracy where valid at >= 10 dB (between the 6 dB margin and 10 dB a crossing
        # missed or added by the noise can move the frequency by a few Hz: docs/monitor.md)
        ten = true_snr >= 10.0
        ok = tr.growth_rate_valid & ten
        assert np.max(np.abs(tr.growth_rate_per_s[ok] + 2.0)) < 0.3
        ok = tr.frequency_valid & ten
        assert np.max(np.abs(tr.frequency_Hz[ok] - 83.0)) < 1.0


def test_amplitude_floor_overrides_the_estimate():
    fs = 1000.0
    x = 1e-7 * np.random.default_rng(0).standard_normal(3000)
    _, tr, est = trace(fs, x, amplitude_floor=1e-9)
    assert est.estimate().noise_floor == 1e-9
    assert not tr.below_floor[1000:].any()           # the noise reads as a signal now


def test_snr_margin_is_checked():
    with pytest.raises(ValueError, match=r"snr_margin_dB = -1.0 out of range: must be in \[0, 40\] dB"):
        EstimatorConfig(sample_rate_Hz=1000.0, snr_margin_dB=-1.0)
    with pytest.raises(ValueError, match="noise_tau_s"):
        EstimatorConfig(sample_rate_Hz=1000.0, noise_tau_s=0.0)


# (fs [Hz], f [Hz], σ [1/s], noise std per sample, record [s]); A = 1 at t = 0
COVERAGE = [(1000.0, 80.0, -0.5, 0.04, 2.5),    # in-band SNR ~15 dB at the end (frequency valid from 12)
            pytest.param(2500.0, 120.0, 0.5, 0.1, 2.5, marks=pytest.mark.slow)]     # ~31 dB


@pytest.mark.parametrize("fs, f, sigma, std, dur", COVERAGE)
def test_95_percent_intervals_hold_in_90_to_99_percent_of_200_seeds(fs, f, sigma, std, dur):
    """estimate ± 1.96 se at the end of the record covers the truth (amplitude at that time,
    frequency, growth rate) in 180–198 of 200 seeds (measured with the window fit in effect:
    186–194)."""
    n = int(dur * fs)
    t = np.arange(n) / fs
    env = np.exp(sigma * t)
    clean = env * np.sin(2 * np.pi * f * t + 0.3) + 3.0
    cfg = EstimatorConfig(sample_rate_Hz=fs)
    hits = np.zeros(3, dtype=int)
    for seed in range(200):
        est = OnlineVibrationEstimator(cfg)
        est.update_block(t, clean + std * np.random.default_rng(seed).standard_normal(n))
        e = est.estimate()
        assert e.valid and e.snr_dB > 10
        err = np.abs([e.amplitude - env[-1], e.frequency_Hz - f, e.growth_rate_per_s - sigma])
        hits += err <= 1.96 * np.array([e.amplitude_se, e.frequency_se_Hz, e.growth_rate_se_per_s])
    print(f"\ncoverage of 200 seeds (amplitude, frequency, growth): {hits.tolist()}")
    assert np.all((180 <= hits) & (hits <= 198)), hits
