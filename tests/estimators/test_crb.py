"""Cramér–Rao bound of damped sinusoids (nip_twin.estimators.crb): closed forms and Monte-Carlo."""

import numpy as np
import pytest
from scipy import optimize

from nip_twin.estimators.crb import (covariance, crb, jacobian, model, rms_over_crb, synthetic_record,
                          undamped_crb)


def test_undamped_matches_the_closed_form():
    # Growth rate known (= 0), no offset: the Rife–Boorstyn form (large N, f away from 0, fs/2).
    n, fs, a, s = 2000, 1000.0, 1.0, 0.1
    u = np.arange(n) / fs
    sd = np.sqrt(np.diag(covariance(u, [(a, 0.0, 123.4, 0.3)], s, dc=False, growth=False)))
    ref = undamped_crb(n, fs, a, s)
    assert sd[0] == pytest.approx(ref.amplitude, rel=2e-3)
    assert sd[1] == pytest.approx(ref.frequency_Hz, rel=2e-3)
    assert sd[2] == pytest.approx(ref.phase_rad, rel=2e-3)


def test_damped_matches_the_block_form_of_the_docs():
    # docs/monitor.md: with S_k = Σ u^k e^{2σu}, D = S0 S2 − S1², var(σ) = var(ω) = 2s² S0/(A² D),
    # var(A) = 2 s² S2 / D, var(φ) = 2 s² S2 / (A² D) (the 2ω terms neglected).
    fs, a, s, sig = 2500.0, 2.0, 0.05, -1.5
    u = np.arange(int(2 * fs)) / fs
    w = np.exp(2 * sig * u)
    s0, s1, s2 = w.sum(), (u * w).sum(), (u * u * w).sum()
    d = s0 * s2 - s1**2
    b = crb(u, [(a, sig, 83.0, 1.0)], s)[0]
    assert b.growth_rate_per_s == pytest.approx(np.sqrt(2 * s**2 * s0 / (a**2 * d)), rel=5e-3)
    assert b.frequency_Hz == pytest.approx(np.sqrt(2 * s**2 * s0 / (a**2 * d)) / (2 * np.pi), rel=5e-3)
    assert b.amplitude == pytest.approx(np.sqrt(2 * s**2 * s2 / d), rel=5e-3)
    assert b.phase_rad == pytest.approx(np.sqrt(2 * s**2 * s2 / (a**2 * d)), rel=5e-3)


def test_jacobian_is_the_derivative_of_the_model():
    u = np.linspace(0, 0.3, 200)
    th = np.array([1.3, -2.0, 61.0, 0.4, 0.5, 0.7, 140.0, -1.0])
    j = jacobian(u, th.reshape(2, 4), dc=True)
    for i in range(8):
        e = np.zeros(8)
        e[i] = 1e-6 * max(1.0, abs(th[i]))
        num = (model(u, (th + e).reshape(2, 4), 0.7) - model(u, (th - e).reshape(2, 4), 0.7)) / (2 * e[i])
        assert np.allclose(j[:, i], num, rtol=1e-6, atol=1e-6)
    assert np.all(j[:, 8] == 1.0)


def test_monte_carlo_of_an_efficient_estimator_attains_the_bound():
    # Full maximum likelihood (least squares on all parameters, started at the truth) at high
    # SNR is efficient: its variance over 300 seeds matches the bound (sampling error ~8 %).
    fs, dur, truth = 1000.0, 0.4, np.array([1.0, -2.0, 70.0, 0.3])
    errs = []
    for seed in range(300):
        t, x, s = synthetic_record(fs, dur, [truth], 30.0, seed, dc=0.2)
        p0 = np.concatenate([truth, [0.2]])
        fit = optimize.least_squares(lambda p: model(t, [p[:4]], p[4]) - x, p0,
                                     jac=lambda p: jacobian(t, [p[:4]], dc=True), method="lm")
        errs.append(fit.x[:4] - truth)
    rms = np.sqrt(np.mean(np.square(errs), axis=0))
    b = crb(t, [truth], s)[0]
    ratio = rms / [b.amplitude, b.growth_rate_per_s, b.frequency_Hz, b.phase_rad]
    assert np.all(ratio > 0.85) and np.all(ratio < 1.15), ratio


def test_bound_scales_with_noise_over_amplitude():
    u = np.arange(1000) / 1000.0
    b1 = crb(u, [(1.0, 0.0, 80.0, 0.0)], 0.01)[0]
    b2 = crb(u, [(1e-6, 0.0, 80.0, 0.0)], 0.03e-6)[0]
    assert b2.frequency_Hz == pytest.approx(3 * b1.frequency_Hz, rel=1e-9)
    assert b2.growth_rate_per_s == pytest.approx(3 * b1.growth_rate_per_s, rel=1e-9)
    assert b2.amplitude == pytest.approx(3e-6 * b1.amplitude, rel=1e-9)


def test_rms_over_crb_counts_misses():
    r = rms_over_crb(lambda t, x: None, 1000.0, 0.2, [(1.0, 0.0, 80.0, 0.0)], 20.0, range(3))
    assert r["missed"] == 3 and r["n"] == 0 and np.isnan(r["frequency_Hz"])


def test_bad_input():
    u = np.arange(100) / 1000.0
    with pytest.raises(ValueError, match="noise_std"):
        covariance(u, [(1.0, 0.0, 80.0, 0.0)], 0.0)
    with pytest.raises(ValueError, match="modes must be rows"):
        jacobian(u, [(1.0, 0.0, 80.0)])
    with pytest.raises(ValueError, match="singular"):
        crb(u, [(0.0, 0.0, 80.0, 0.0)], 1.0)
