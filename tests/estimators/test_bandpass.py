"""nip_twin.estimators.bandpass on its own: gain against scipy, sample path against sosfilt,
start at the DC steady state, settling time."""

import numpy as np
import pytest
from scipy import signal

from nip_twin.estimators.bandpass import BandPass


@pytest.fixture(params=[(1000.0, 10.0, 450.0, 2), (10000.0, 10.0, 600.0, 2),
                        (10000.0, 5.0, 1200.0, 3), (2000.0, 20.0, 800.0, 1)])
def bp(request):
    """(a fresh BandPass, fs, its constructor arguments)"""
    return BandPass(*request.param), request.param[0], request.param


def test_gain_on_the_unit_circle_equals_sosfreqz(bp):
    """sigma = 0: |H_BP(e^(j 2 pi f h))| equals scipy's sosfreqz at 1, 10, 80, 300 Hz (to 1e-9
    relative: the high-pass's zeros at z = 1 cancel digits near DC)."""
    b, fs, _ = bp
    f = np.array([1.0, 10.0, 80.0, 300.0])
    _, h = signal.sosfreqz(b.sos, worN=f, fs=fs)
    np.testing.assert_allclose([b.gain(0.0, fi) for fi in f], np.abs(h), rtol=1e-9)
    np.testing.assert_allclose(b.gain_array(np.zeros(4), f), np.abs(h), rtol=1e-9)


def test_gain_off_the_unit_circle_equals_the_transfer_function(bp):
    """sigma != 0: the gain at z = e^((sigma + j 2 pi f) h) equals B(z)/A(z) of the same
    filter as one polynomial ratio (scipy's sos2tf)."""
    b, fs, _ = bp
    num, den = signal.sos2tf(b.sos)
    for sigma, f in ((-3.0, 80.0), (2.0, 40.0), (5.0, 200.0)):
        zinv = np.exp(-(sigma + 2j * np.pi * f) / fs)
        ref = abs(np.polyval(num[::-1], zinv) / np.polyval(den[::-1], zinv))
        assert b.gain(sigma, f) == pytest.approx(ref, rel=1e-9)
        assert b.gain_array(np.array([sigma]), np.array([f]))[0] == pytest.approx(ref, rel=1e-9)


def test_step_equals_sosfilt_from_the_dc_steady_state(bp):
    """step() per sample, block() in pieces and scipy's sosfilt (zi = sosfilt_zi * x0) agree
    to 1e-12 on a noisy signal with a large DC offset."""
    b, fs, args = bp
    rng = np.random.default_rng(1)
    x = 6e4 + 150.0 * np.sin(2 * np.pi * 80.0 * np.arange(3000) / fs) + rng.standard_normal(3000)
    ref, _ = signal.sosfilt(b.sos, x, zi=signal.sosfilt_zi(b.sos) * x[0])
    b.start(float(x[0]))
    one = np.array([b.step(v) for v in x.tolist()])
    b2 = BandPass(*args)
    b2.start(float(x[0]))
    blk = np.concatenate([b2.block(part) for part in np.split(x, [7, 1000, 1001, 2500])])
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(one - ref)) <= 1e-12 * scale
    assert np.max(np.abs(blk - ref)) <= 1e-12 * scale


def test_constant_input_gives_no_transient(bp):
    """Started at a constant 60 kN, the output stays at the rounding level of the DC."""
    b, fs, _ = bp
    b.start(6e4)
    y = np.array([b.step(6e4) for _ in range(500)])
    assert np.max(np.abs(y)) < 1e-9 * 6e4


def test_settle_time_is_the_slowest_pole_decaying_by_1e3(bp):
    b, fs, _ = bp
    poles = np.concatenate([np.roots(np.r_[1.0, s[4:]]) for s in b.sos])
    assert np.max(np.abs(poles)) ** (b.settle_s * fs) == pytest.approx(1e-3, rel=1e-9)


def test_steady_sinusoid_is_scaled_by_the_gain(bp):
    """An 80 Hz sinusoid after settling comes out with amplitude gain(0, 80 Hz)."""
    b, fs, _ = bp
    n = int(2 * fs)
    t = np.arange(n) / fs
    b.start(0.0)
    y = b.block(np.sin(2 * np.pi * 80.0 * t))
    late = y[n // 2:]
    assert np.max(np.abs(late)) == pytest.approx(b.gain(0.0, 80.0), rel=2e-3)
