"""nip_twin.estimators.regression on its own: the slope of an exact exponential, the weighted
least-squares line, exact re-centring, sample vs block path."""

import math

import numpy as np
import pytest

from nip_twin.estimators.regression import LogEnvelopeRegression


@pytest.mark.parametrize("t0", [0.0, 100.0, 1.7e9])
@pytest.mark.parametrize("sigma", [-1.5, 0.0, 0.7])
def test_exact_exponential_slope(sigma, t0):
    """L = log(A e^(sigma t)) at 1 kHz over 3 s (six re-centrings): sigma exact to 1e-9 1/s
    (epoch stamps 1.7e9 s: to 1e-6, float64 resolves them to 0.24 us) from the second point on."""
    fs = 1000.0
    reg = LogEnvelopeRegression(fs, 0.5)
    t = t0 + np.arange(3000) / fs
    L = math.log(2e-6) + sigma * (t - t0)
    got = []
    for ti, Li in zip(t.tolist(), L.tolist()):
        reg.step(ti, Li)
        got.append(reg.sigma())
    assert math.isnan(got[0])
    tol = 1e-6 if t0 > 1e6 else 1e-9
    assert np.max(np.abs(np.array(got[1:]) - sigma)) < tol
    assert reg.n == 3000 and reg.t_start == t0


def test_slope_is_the_exponentially_weighted_least_squares_line():
    """Noisy points: sigma equals numpy's weighted polyfit with weights lam_s^age (1e-9)."""
    fs, tau = 1000.0, 0.2
    reg = LogEnvelopeRegression(fs, tau)
    rng = np.random.default_rng(4)
    t = 5.0 + np.arange(700) / fs + rng.uniform(-0.1, 0.1, 700) / fs
    L = -3.0 + 0.8 * (t - 5.0) + 0.05 * rng.standard_normal(700)
    reg.block(t, L, trace=False)
    w = reg.lam ** np.arange(699, -1, -1)
    slope = np.polyfit(t - t[0], L, 1, w=np.sqrt(w))[0]
    assert reg.sigma() == pytest.approx(slope, rel=1e-9)


def test_recentre_is_exact():
    reg = LogEnvelopeRegression(1000.0, 0.5)
    rng = np.random.default_rng(5)
    for ti in np.arange(300) / 1000.0:
        reg.step(ti, 0.3 * ti + 0.01 * rng.standard_normal())
    before = reg.sigma()
    reg.recentre(0.123, -7.0)
    assert reg.sigma() == pytest.approx(before, rel=1e-12)
    reg.clear()
    assert not reg.started and math.isnan(reg.sigma()) and reg.n == 0


def test_step_equals_block():
    """step() per point and block(trace=True) in pieces (across re-centrings): sigma per point
    and the sums agree to 1e-12."""
    fs = 1000.0
    rng = np.random.default_rng(6)
    t = 2.0 + np.arange(2600) / fs
    L = 0.4 * t + 0.02 * rng.standard_normal(t.size)
    a, b = LogEnvelopeRegression(fs, 0.5), LogEnvelopeRegression(fs, 0.5)
    one = []
    for ti, Li in zip(t.tolist(), L.tolist()):
        a.step(ti, Li)
        one.append(a.sigma())
    blk = np.concatenate([b.block(tp, Lp, trace=True)
                          for tp, Lp in zip(np.split(t, [3, 499, 500, 1800]),
                                            np.split(L, [3, 499, 500, 1800]))])
    one = np.array(one)
    assert np.isnan(one[0]) and np.isnan(blk[0])
    assert np.max(np.abs(one[1:] - blk[1:])) <= 1e-12 * max(1.0, np.max(np.abs(one[1:])))
    np.testing.assert_allclose(a.S, b.S, rtol=1e-12, atol=1e-15)
    assert (a.n, a.t_ref, a.L_ref) == (b.n, b.t_ref, pytest.approx(b.L_ref, rel=1e-15))


@pytest.mark.parametrize("read_every", [1, 7, 300, 5000])
def test_stored_points_give_the_sums_of_step_to_the_last_bit(read_every):
    """add() stores points and brings the sums up to date when sigma is read (by step() for a
    few points, by the block path for many, every DEFER_MAX points regardless): the sums and
    sigma equal step()'s exactly, whatever the reads' spacing (re-centring every 500 points)."""
    rng = np.random.default_rng(3)
    t = 1.7e9 + np.arange(12000) / 1000.0
    L = -12.0 + 0.4 * (t - t[0]) + 0.05 * rng.standard_normal(t.size)
    ref, got = LogEnvelopeRegression(1000.0, 0.5), LogEnvelopeRegression(1000.0, 0.5)
    for i, (ti, Li) in enumerate(zip(t.tolist(), L.tolist())):
        ref.step(ti, Li)
        got.add(ti, Li)
        if i % read_every == read_every - 1:
            assert repr(got.sigma()) == repr(ref.sigma())     # NaN at the first point
    assert got.sigma() == ref.sigma() and got.S == ref.S and got.n == ref.n
    assert got.t_start == ref.t_start and (got.t_ref, got.L_ref) == (ref.t_ref, ref.L_ref)
