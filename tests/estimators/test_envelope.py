"""nip_twin.estimators.envelope on its own: a constant-amplitude sinusoid's envelope (within
the cascade's ripple at 2f), the closed-form gain on an exponential, sample vs block path."""

import math

import numpy as np
import pytest

from nip_twin.estimators.envelope import Envelope


def ripple(env, f, fs):
    """|H_A(e^(j 4 pi f h))|: the cascade's gain at twice the signal frequency."""
    return abs(env.b / (1.0 - env.lam * np.exp(-2j * np.pi * 2 * f / fs))) ** 2


@pytest.mark.parametrize("fs,f,tau", [(1000.0, 80.0, 0.05), (10000.0, 40.0, 0.05),
                                      (10000.0, 200.0, 0.02)])
def test_constant_amplitude_sinusoid(fs, f, tau):
    """A sin(2 pi f t), A = 3: after 20 tau, A_raw = sqrt(2m/g) stays within A (1 +- r/2 + 1e-6)
    with r = |H_A(2f)| ~ 1/(1 + (4 pi f tau)^2), and does move by more than r/4 (the ripple
    is there, so the bound is not loose)."""
    env = Envelope(fs, tau)
    t = np.arange(int(2.0 * fs)) / fs
    a_raw = np.sqrt(env.block(3.0 * np.sin(2 * np.pi * f * t)))
    dev = np.abs(a_raw[t > 20 * tau] / 3.0 - 1)
    r = ripple(env, f, fs)
    assert r == pytest.approx(1 / (1 + (4 * math.pi * f * tau) ** 2), rel=0.15)  # h -> 0 limit
    assert np.max(dev) <= r / 2 + 1e-6
    assert np.max(dev) > r / 4


@pytest.mark.parametrize("sigma", [-4.0, -1.0, 1.0, 4.0])
def test_exponential_gain_in_closed_form(sigma):
    """Input y = e^(sigma t): after 60 tau (start-up gone), A_raw^2 / (2 y^2) equals
    H_A(e^(2 sigma h)) = (b_A / (1 - lam_A e^(-2 sigma h)))^2 to 1e-9, ~ (1 + 2 sigma tau)^-2."""
    fs, tau = 1000.0, 0.05
    env = Envelope(fs, tau)
    t = np.arange(int(4.0 * fs)) / fs
    y = np.exp(sigma * t)
    ratio = env.block(y) / (2 * y * y)
    gain = env.growth_gain(sigma)
    np.testing.assert_allclose(ratio[t > 60 * tau], gain, rtol=1e-9)
    assert gain == pytest.approx((1 + 2 * sigma * tau) ** -2, rel=0.05)
    assert env.growth_gain_array(np.array([sigma, 0.0])) == pytest.approx([gain, 1.0], rel=1e-15)


def test_step_equals_block():
    """step() per sample and block() in pieces: A_raw^2 and the state (m, g) agree to 1e-12."""
    fs = 2000.0
    rng = np.random.default_rng(2)
    y = np.sin(2 * np.pi * 60.0 * np.arange(2000) / fs) * np.exp(rng.uniform(-1, 1)) + \
        0.1 * rng.standard_normal(2000)
    a, b = Envelope(fs, 0.05), Envelope(fs, 0.05)
    one = np.array([a.step(v) for v in y.tolist()])
    blk = np.concatenate([b.block(p) for p in np.split(y, [1, 500, 1313])])
    np.testing.assert_allclose(one, blk, rtol=1e-12)
    assert (a.m, a.g) == pytest.approx((b.m, b.g), rel=1e-12)
    a.reset()
    assert (a.m, a.g, a.z) == (0.0, 0.0, [0.0] * 4)


def test_ema_filter_is_the_first_order_section_to_the_last_bit():
    """ema_filter (lfilter) gives sosfilt's floats of ema_sos, 1-D and per column, from a
    carried state, and its final state is the state sosfilt carries."""
    from scipy import signal

    from nip_twin.estimators.envelope import ema_filter, ema_sos

    lam = math.exp(-1.0 / 37.0)
    x = np.random.default_rng(3).standard_normal((500, 3)) ** 2
    z = [0.3, -0.1, 2.0]
    zi = np.zeros((1, 2, 3))
    zi[0, 0] = z
    ref, zref = signal.sosfilt(ema_sos(lam), x, axis=0, zi=zi)
    got, zf = ema_filter(1.0 - lam, lam, x, z)
    assert np.array_equal(got, ref) and np.array_equal(zf, zref[0, 0])
    got1, zf1 = ema_filter(1.0 - lam, lam, x[:, 1], 0.7)
    ref1, zr1 = signal.sosfilt(ema_sos(lam), x[:, 1], zi=[[0.7, 0.0]])
    assert np.array_equal(got1, ref1) and zf1 == zr1[0, 0]
