"""nip_twin.estimators.crossings on its own: the frequency of a pure tone, with hysteresis
under noise, the period window, validity and staleness, sample vs block path."""

import math

import numpy as np
import pytest

from nip_twin.estimators.crossings import CrossingFrequency


def make(kappa=0.3):
    return CrossingFrequency(kappa, 20.0, 300.0, 0.2, 0.3)


def tone(fs, f, seconds, noise_std=0.0, seed=0):
    t = 3.0 + np.arange(int(seconds * fs)) / fs
    y = np.sin(2 * np.pi * f * t + 0.4)
    if noise_std:
        y = y + noise_std * np.random.default_rng(seed).standard_normal(t.size)
    return t, y


def run_steps(cf, t, y, a_raw=1.0):
    f, ok, commits = [], [], 0
    for ti, yi in zip(t.tolist(), y.tolist()):
        n = cf.nper
        cf.step(ti, yi, a_raw)
        commits += cf.nper != n
        f.append(cf.frequency_Hz)
        ok.append(cf.valid_at(ti))
    return np.array(f), np.array(ok), commits


@pytest.mark.parametrize("fs,f", [(1000.0, 80.0), (10000.0, 41.3), (10000.0, 200.0)])
def test_pure_tone_frequency(fs, f):
    """Noise-free tone: valid after 3 periods and 2 tau_f = 0.4 s of periods, then within
    5e-3 Hz (the error of interpolating the crossings linearly; 2e-3 Hz at 1 kHz)."""
    t, y = tone(fs, f, 1.5)
    est, ok, _ = run_steps(make(), t, y)
    assert ok.any() and not ok[t - t[0] < 0.4].any()
    assert np.max(np.abs(est[ok] - f)) < 5e-3


def test_hysteresis_under_noise():
    """80 Hz at 10 kHz with white noise at SNR 20 dB (std 0.07 of a unit tone): with
    kappa = 0.3 one commit per period and the frequency within 0.25 Hz; with kappa = 0 the
    noise adds crossings (20 % more commits than periods, frequency off by more than 1 Hz:
    the control shows the test can fail)."""
    fs, f, secs = 10000.0, 80.0, 2.0
    t, y = tone(fs, f, secs, noise_std=math.sqrt(0.5 / 100), seed=3)
    est, ok, commits = run_steps(make(0.3), t, y)
    assert abs(commits - f * secs) <= 2
    assert ok.any() and np.max(np.abs(est[ok] - f)) < 0.25
    est0, ok0, commits0 = run_steps(make(0.0), t, y)
    assert commits0 > 1.2 * f * secs
    assert np.max(np.abs(est0[ok0] - f)) > 1.0


def test_period_window_and_staleness():
    """Periods outside [0.5/f_max, 2/f_min] are not averaged (but move the last crossing);
    the frequency goes stale stale_s after the last commit."""
    cf = make()
    cf.commit(1.0)
    assert cf.nper == 0 and math.isnan(cf.frequency_Hz)
    cf.commit(1.0 + 0.5 / 300.0 / 2)  # too short
    cf.commit(1.5)  # too long (> 2/20 s)
    assert cf.nper == 0 and cf.last_tc == 1.5
    for k in range(1, 101):
        cf.commit(1.5 + k / 50.0)
    assert cf.frequency_Hz == pytest.approx(50.0, rel=1e-12) and cf.settled
    assert cf.valid_at(cf.last_tc + 0.3) and not cf.valid_at(cf.last_tc + 0.3001)


def test_step_equals_block():
    """step() per sample and block(trace=True) in pieces, with a varying envelope: the same
    commits, frequency (1e-12) and validity per sample."""
    fs = 2000.0
    t, y = tone(fs, 63.0, 2.0, noise_std=0.1, seed=8)
    a_raw = 0.8 + 0.2 * np.sin(t)
    one = make()
    f1, ok1 = [], []
    for ti, yi, ai in zip(t.tolist(), y.tolist(), a_raw.tolist()):
        one.step(ti, yi, ai)
        f1.append(one.frequency_Hz)
        ok1.append(one.valid_at(ti))
    blk = make()
    cuts = [1, 333, 334, 2100, 3999]
    parts = [blk.block(a, b, c, trace=True)
             for a, b, c in zip(np.split(t, cuts), np.split(y, cuts), np.split(a_raw, cuts))]
    f2 = np.concatenate([p[0] for p in parts])
    ok2 = np.concatenate([p[1] for p in parts])
    np.testing.assert_allclose(f2, f1, rtol=1e-12)
    assert np.array_equal(ok2, ok1) and ok2.any()
    assert (one.nper, one.armed, one.pending, one.last_tc) == (blk.nper, blk.armed,
                                                               blk.pending, blk.last_tc)
