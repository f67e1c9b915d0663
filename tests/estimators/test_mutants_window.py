"""nip_twin/estimators/window.py against independent references: the tests behind its mutation
score (docs/RELIABILITY.md "Mutation testing", group ``est_window``).

The references: damped sinusoids written out here with numpy (known amplitude, growth rate,
frequency; noise of a known variance from a seeded generator), the band-pass gain from
scipy's transfer-function polynomials (``sos2tf``, evaluated at ``z = e^((sigma + j w) h)``),
the covariance ``s^2 (J^T J)^-1`` of the model's analytic Jacobian with the delta method,
the sizes the module docstring states, and the stated equality of the sample path
(:meth:`WindowFit.step`) and the block path (:meth:`WindowFit.block`), here on blocks of 1 to
7 samples (every boundary a place where the carried phase, hop count and fill matter).
Function-scoped (mutmut maps a test to the functions called while it runs); ~1 s in all.
"""
import math

import numpy as np
import pytest
from scipy import signal

from nip_twin.estimators.bandpass import BandPass
from nip_twin.estimators.window import (COLD_STEPS, RESIDUAL_TOL, STEP_TOL, WARM_STEPS,
                                        WindowFit, at_time)

BW = 123.0        # a stand-in noise bandwidth of the band-pass (Hz): only scales s_e^2


def make(fs=1000.0, window_s=0.4, hop_s=0.05, lp=450.0, band=(20.0, 300.0)):
    bp = BandPass(fs, band[0] / 2, lp, 2)
    return WindowFit(fs, window_s, hop_s, lp, band[0], band[1], bp, BW), bp


def gain_tf(bp, sigma, f):
    """|H_BP(e^((sigma + j 2 pi f) h))| from the cascade's transfer-function polynomials."""
    b, a = signal.sos2tf(bp.sos)
    z = np.exp(complex(sigma, 2 * math.pi * f) * bp.h)
    return abs(np.polyval(b, z) / np.polyval(a, z))


def damped(u, a, b, sigma, w):
    return np.exp(sigma * u) * (a * np.cos(w * u) + b * np.sin(w * u))


def jacobian(u, a, b, sigma, w):
    """d y / d (a, b, sigma, w) of :func:`damped` (columns)."""
    e, c, s = np.exp(sigma * u), np.cos(w * u), np.sin(w * u)
    y = e * (a * c + b * s)
    return np.column_stack([e * c, e * s, u * y, u * e * (b * c - a * s)])


@pytest.mark.parametrize("fs, window_s, hop_s, lp, d, n, hop, m", [
    (1000.0, 0.4, 0.05, 450.0, 1, 400, 50, 20),      # D = floor(1000/1800) = 0 -> 1
    (10000.0, 0.4, 0.05, 600.0, 4, 1000, 125, 50),   # D = floor(10000/2400) = 4
    (10000.0, 0.4, 0.05, 625.0, 4, 1000, 125, 50),   # 10000/2500 = 4 exactly
    (10000.0, 0.4, 0.05, 626.0, 3, 1333, 167, 67),   # just above: 3
    (1000.0, 0.2, 0.05, 450.0, 1, 200, 50, 12),      # M = N // 16 = 12 < round(20 ms fs_d)
    (1000.0, 0.4, 1e-4, 450.0, 1, 400, 1, 20),       # a hop under half a kept sample: 1
    (1000.0, 0.02, 0.01, 450.0, 1, 20, 10, 1),       # N // 16 = 1: blocks of one sample
    (10000.0, 0.1, 0.02, 1000.0, 2, 500, 100, 31),   # D = 2
])
def test_sizes_are_the_docstrings(fs, window_s, hop_s, lp, d, n, hop, m):
    """D = max(1, floor(fs / (4 f_lp))), N = round(T_w fs_d), hop = max(1, round(T_hop fs_d)),
    M = max(1, min(round(0.02 fs_d), N // 16)), nb = N // M; the kept step h = D/fs; the
    noise scale (fs_d/2)/B_bp; the span of N D raw samples."""
    wf, _ = make(fs, window_s, hop_s, lp)
    assert (wf.decimation, wf.n, wf.hop, wf.m, wf.nb) == (d, n, hop, m, n // m)
    assert wf.h == pytest.approx(d / fs, rel=1e-15)
    assert wf.noise_scale == pytest.approx(0.5 * fs / d / BW, rel=1e-15)
    t0, t1 = wf.span(7.0)
    assert t1 == 7.0
    assert t0 == pytest.approx(7.0 - ((n // m) * m * d - 1) / fs, rel=1e-15)


def _exact_window(wf, a, b, sigma, f, t_fit=5.0, rate=1.0):
    """A noiseless damped sinusoid on the window's kept stamps (the newest at t_fit), the
    stamps spaced h/rate (a sample rate off the nominal one by ``rate``)."""
    u = (np.arange(wf.n) - (wf.n - 1)) * wf.h / rate
    return t_fit + u, damped(u, a, b, sigma, 2 * math.pi * f)


@pytest.mark.parametrize("fs, lp, rate", [(1000.0, 450.0, 1.0), (10000.0, 600.0, 1.0),
                                          (1000.0, 450.0, 1.003)])
def test_a_noiseless_damped_sinusoid_is_fitted_exactly(fs, lp, rate):
    """Cold (from the periodogram) and warm (from the last fit): the fit's (a, b, sigma, w) are
    the record's, the result (t_fit, A = hypot(a, b)/|H_BP|, sigma, f) with the gain from the
    transfer function; stamps at a rate off the nominal one give the true sigma and f (the
    window's own mean step)."""
    wf, bp = make(fs, 0.4, 0.05, lp)
    a, b, sigma, f = 0.8, -0.6, -1.3, 83.3
    tw, y = _exact_window(wf, a, b, sigma, f, rate=rate)
    wf.fit(tw, y, 1e-6)
    assert wf.params is not None and wf.result is not None
    ga, gb, gs, gw = wf.params
    assert (ga, gb) == pytest.approx((a, b), abs=1e-9)
    assert gs == pytest.approx(sigma, abs=1e-8)
    assert gw == pytest.approx(2 * math.pi * f, rel=1e-11)
    t_fit, amp, rs, rf = wf.result[:4]
    assert t_fit == tw[-1] == wf.t_fit
    assert amp == pytest.approx(1.0 / gain_tf(bp, sigma, f), rel=1e-9)
    assert (rs, rf) == pytest.approx((sigma, f), rel=1e-9)
    # warm: the next window (a later t_fit, the phase moved on) from these parameters
    dt = 0.05
    a2 = math.exp(sigma * dt) * (a * math.cos(2 * math.pi * f * dt) + b * math.sin(2 * math.pi * f * dt))
    b2 = math.exp(sigma * dt) * (b * math.cos(2 * math.pi * f * dt) - a * math.sin(2 * math.pi * f * dt))
    tw2, y2 = _exact_window(wf, a2, b2, sigma, f, t_fit=5.0 + dt, rate=rate)
    wf.fit(tw2, y2, 1e-6)
    assert wf.params[:2] == pytest.approx((a2, b2), abs=1e-9)
    assert wf.result[1] == pytest.approx(math.exp(sigma * dt) / gain_tf(bp, sigma, f), rel=1e-9)
    assert wf.result[3] == pytest.approx(f, rel=1e-11)


def test_a_longer_window_is_cut_to_its_newest_blocks():
    """fit() given more samples than nb M uses the newest nb M: garbage before them changes
    nothing (the same floats as the exact window alone)."""
    wf, _ = make(1000.0, 0.2, 0.05)          # N = 200 = nb M exactly? M = 12, nb = 16: 192
    assert wf.nb * wf.m < wf.n
    tw, y = _exact_window(wf, 1.0, 0.0, 0.0, 97.0)
    ref, _ = make(1000.0, 0.2, 0.05)
    k = wf.nb * wf.m
    ref.fit(tw[-k:], y[-k:], 1e-6)
    y = y.copy()
    y[:-k] = 50.0
    wf.fit(tw, y, 1e-6)
    assert wf.result == ref.result and wf.result is not None


def test_standard_errors_are_the_delta_method_of_the_samples_jacobian():
    """C = s_e^2 (J^T J)^-1 at the fit's parameters (J the analytic Jacobian of the samples,
    s_e^2 = RSS/(n - 4) |H_BP|^2 (fs_d/2)/B_bp); the amplitude's variance and its covariance
    with sigma by the gradient (a, b)/(hypot(a, b) |H_BP|): all four to 1e-4 relative (the fit
    takes N^-1 at its last step's start, within STEP_TOL se: measured 3e-5)."""
    wf, bp = make(1000.0, 0.4, 0.05)
    rng = np.random.default_rng(11)
    u = (np.arange(wf.n) - (wf.n - 1)) * wf.h
    y = damped(u, 0.6, 0.8, 0.7, 2 * math.pi * 61.0) + 0.1 * rng.standard_normal(wf.n)
    wf.fit(3.0 + u, y, 0.02)
    assert wf.result is not None
    a, b, sg, w = wf.params
    jac = jacobian(u, a, b, sg, w)
    r = damped(u, a, b, sg, w) - y
    g = gain_tf(bp, sg, w / (2 * math.pi))
    s2 = float(r @ r) / (wf.n - 4) * g * g * wf.noise_scale
    cov = s2 * np.linalg.inv(jac.T @ jac)
    grad = np.array([a, b]) / math.hypot(a, b) / g
    c_aa = grad @ cov[:2, :2] @ grad
    c_as = grad @ cov[:2, 2]
    _, amp, _, _, caa, cas, css, cff = wf.result
    assert amp == pytest.approx(math.hypot(a, b) / g, rel=1e-12)
    assert caa == pytest.approx(c_aa, rel=1e-4)
    assert cas == pytest.approx(c_as, rel=1e-4)
    assert css == pytest.approx(cov[2, 2], rel=1e-4)
    assert cff == pytest.approx(cov[3, 3] / (2 * math.pi) ** 2, rel=1e-4)


def test_the_parameters_are_the_least_squares_optimum():
    """All four of (a, b, sigma, w) at scipy's least_squares optimum of the window's samples
    to 1e-3 of their standard errors (s^2 (J^T J)^-1 there; measured 4e-4: the last step
    moves them by up to STEP_TOL se, its update of (a, b) by -P dq brings them there)."""
    from scipy.optimize import least_squares

    wf, _ = make(1000.0, 0.4, 0.05)
    rng = np.random.default_rng(12)
    u = (np.arange(wf.n) - (wf.n - 1)) * wf.h
    y = damped(u, 0.6, 0.8, 0.7, 2 * math.pi * 61.0) + 0.1 * rng.standard_normal(wf.n)
    wf.fit(3.0 + u, y, 0.02)
    ref = least_squares(lambda p: damped(u, *p) - y, list(wf.params), x_scale="jac",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    jac = jacobian(u, *ref.x)
    se = np.sqrt(np.diag(float(ref.fun @ ref.fun) / (wf.n - 4) * np.linalg.inv(jac.T @ jac)))
    assert np.all(np.abs(np.array(wf.params) - ref.x) <= 1e-3 * se), (np.array(wf.params) - ref.x) / se


@pytest.mark.parametrize("scale", [1e-6, 1e3])
def test_the_fit_is_scale_free(scale):
    """The same window times 1e-6 or 1e3 (noiseless, and with noise scaled alike): the same
    sigma and f to 1e-9, (a, b) and the amplitude scaled, the standard errors of A scaled and
    those of sigma, f the same to 1e-9 (the steps' tolerances are in units of the fit's own
    standard errors)."""
    rng = np.random.default_rng(8)
    for noise in (0.0, 0.05):
        wf, _ = make(1000.0, 0.4, 0.05)
        tw, y = _exact_window(wf, 0.8, -0.6, -1.3, 83.3)
        y = y + noise * rng.standard_normal(y.size)
        wf.fit(tw, y, 0.01)
        big, _ = make(1000.0, 0.4, 0.05)
        big.fit(tw, scale * y, 0.01 * scale * scale)
        assert big.result is not None and wf.result is not None
        assert big.params[2:] == pytest.approx(wf.params[2:], rel=1e-9)
        assert big.params[:2] == pytest.approx((scale * wf.params[0], scale * wf.params[1]), rel=1e-8)
        r0, r1 = wf.result, big.result
        assert r1[1] == pytest.approx(scale * r0[1], rel=1e-8)
        assert r1[2:4] == pytest.approx(r0[2:4], rel=1e-9)
        if noise:
            assert r1[4] == pytest.approx(scale * scale * r0[4], rel=1e-6)
            assert r1[6:] == pytest.approx(r0[6:], rel=1e-6)


@pytest.mark.parametrize("growth, kept", [(19.5, True), (20.5, False)])
def test_growth_over_e20_across_the_window_is_refused(growth, kept):
    """|sigma~| n < 20 (sigma~ = sigma h per kept sample): a window whose amplitude changes by
    more than e^20 across it is not fitted (the sums would lose their old end); from a warm
    start at the truth of a noiseless window, sigma n h = 19.5 is fitted, 20.5 cleared."""
    wf, _ = make(1000.0, 0.4, 0.05)
    sigma = growth / (wf.n * wf.h)
    tw, y = _exact_window(wf, 1.0, 0.0, sigma, 83.0)
    wf.params = (1.0, 0.0, sigma, 2 * math.pi * 83.0)
    wf.fit(tw, y, 1e-6)
    assert (wf.params is not None) == kept
    if kept:
        assert wf.params[2] == pytest.approx(sigma, rel=1e-9)


def test_a_window_of_zeros_is_not_fitted():
    """No amplitude, no step: the fit cleared, from the periodogram and from a last fit."""
    for warm in (False, True):
        wf, _ = make(1000.0, 0.4, 0.05)
        if warm:
            wf.params, wf.t_fit = (1.0, 0.0, 0.0, 2 * math.pi * 83.0), 1.0
        wf.fit(np.arange(wf.n) * wf.h, np.zeros(wf.n), 1.0)
        assert wf.params is None and wf.result is None and math.isnan(wf.t_fit)


def test_the_residual_test_at_its_edge():
    """A converged fit counts when RSS/(n - 4) <= RESIDUAL_TOL floor2/2: with the noise's
    measured residual power 0.1 % below and above that (a divisor n - 5 moves it 0.25 %), the result is kept or None (the
    parameters kept either way: the next fit starts from them)."""
    rng = np.random.default_rng(2)
    wf, _ = make(1000.0, 0.4, 0.05)
    u = (np.arange(wf.n) - (wf.n - 1)) * wf.h
    y = damped(u, 1.0, 0.2, 0.0, 2 * math.pi * 150.0) + 0.05 * rng.standard_normal(wf.n)
    wf.fit(u, y, 1.0)
    a, b, sg, w = wf.params
    r = damped(u, a, b, sg, w) - y
    p = float(r @ r) / (wf.n - 4)           # the residual power per kept sample
    edge = 2.0 * p / RESIDUAL_TOL           # floor2 at which p = RESIDUAL_TOL floor2/2
    for floor2, kept in ((1.001 * edge, True), (0.999 * edge, False)):
        wf.clear_fit()
        wf.fit(u, y, floor2)
        assert wf.params is not None and wf.t_fit == u[-1]
        assert (wf.result is not None) == kept, floor2


@pytest.mark.parametrize("band, kept", [
    ((166.0, 300.0), True), ((167.0, 300.0), False),     # 0.5 freq_min <= f: 83 vs 83.5
    ((20.0, 41.6), True), ((20.0, 41.4), False),         # f <= 2 freq_max: 83.2 vs 82.8
])
def test_the_frequency_must_lie_within_half_and_twice_the_band(band, kept):
    """From a warm start at the truth (83 Hz) the fit converges there; it counts only within
    [freq_min/2, 2 freq_max], otherwise the fit is cleared (no parameters: the next starts
    from the periodogram)."""
    wf, _ = make(1000.0, 0.4, 0.05, band=band)
    tw, y = _exact_window(wf, 0.3, 0.4, 0.2, 83.0)
    wf.params = (0.3, 0.4, 0.2, 2 * math.pi * 83.0)
    wf.fit(tw, y, 1e-6)
    assert (wf.result is not None) == kept
    assert (wf.params is not None) == kept
    assert math.isnan(wf.t_fit) != kept


@pytest.mark.parametrize("off_Hz, warm_ok", [(0.5, True), (1.0, False), (1.5, False)])
def test_a_warm_start_takes_at_most_warm_steps(off_Hz, warm_ok):
    """From the last fit at most WARM_STEPS (3) Gauss-Newton steps: a start 1 or 1.5 Hz off a
    61 Hz tone in a 0.4 s window (0.4-0.6 of its Fourier resolution) has not converged after
    3 (the fit is cleared), 0.5 Hz off has; from the periodogram (COLD_STEPS, 8) the same
    window converges to the tone (measured: 8 steps from 1.5 Hz off converge too, 2 Hz not)."""
    wf, _ = make(1000.0, 0.4, 0.05)
    rng = np.random.default_rng(4)
    u = (np.arange(wf.n) - (wf.n - 1)) * wf.h
    y = damped(u, 0.6, 0.8, 0.3, 2 * math.pi * 61.0) + 0.05 * rng.standard_normal(wf.n)
    wf.params = (0.6, 0.8, 0.3, 2 * math.pi * (61.0 + off_Hz))
    wf.fit(u, y, 1.0)
    assert (wf.params is not None) == warm_ok
    wf.clear_fit()
    wf.fit(u, y, 1.0)
    assert wf.params is not None and abs(wf.params[3] / (2 * math.pi) - 61.0) < 0.1


def test_the_cold_start_is_the_periodogram_peak_in_the_band():
    """sigma = 0 and the peak of |FFT| (zero-padded to 4 x the next power of two, interpolated
    by a parabola) in [freq_min, freq_max]: a tone on or off the padded FFT's bins within 0.05
    of a bin (measured: 0.025; the bin's own centre is up to 0.5 off); a tone ten times
    stronger outside the band is not taken (measured 0.015 bin off)."""
    wf, _ = make(1000.0, 0.4, 0.05)
    nfft = 4 * 2 ** math.ceil(math.log2(wf.n))
    df = 1.0 / (nfft * wf.h)
    u = np.arange(wf.n) * wf.h
    for f0 in (50 * df, 100.0, 100.0 + df / 2, 123.4, 201.3, 287.0):
        s, w = wf._start(np.cos(2 * math.pi * f0 * u + 0.3))
        assert s == 0.0 and abs(w / (2 * math.pi) - f0) < 0.05 * df, f0
    k1 = int(300.0 / df)                       # the band's top bin: a tone there is found
    s, w = wf._start(np.cos(2 * math.pi * k1 * df * u + 0.3))
    assert abs(w / (2 * math.pi) - k1 * df) < 0.05 * df
    for f0 in (100.0, 201.3):
        y = 0.1 * np.cos(2 * math.pi * f0 * u + 0.3) + np.cos(2 * math.pi * 420.0 * u)
        s, w = wf._start(y)
        assert s == 0.0 and abs(w / (2 * math.pi) - f0) < 0.05 * df, f0
    wf.params = (1.0, 2.0, -0.5, 600.0)          # warm: the last fit's (sigma, w)
    assert wf._start(np.zeros(wf.n)) == (-0.5, 600.0)


def test_at_time_carries_the_fit():
    """A(t) = A e^(sigma (t - t_fit)), var A(t) = e^(2 sigma dt) (C_AA + 2 A dt C_As
    + (A dt)^2 C_ss) (the delta method of A e^(sigma dt) in (A, sigma)); sigma, f and their
    errors unchanged; a float and an array of times alike."""
    res = (2.0, 1.5, -0.8, 97.0, 4e-4, -3e-4, 9e-4, 2.5e-3)
    for t in (2.0, 2.7, 1.1):
        dt = t - 2.0
        e = math.exp(-0.8 * dt)
        var = e * e * (4e-4 + 2 * 1.5 * dt * -3e-4 + (1.5 * dt) ** 2 * 9e-4)
        amp, sg, f, se_a, se_s, se_f = at_time(res, t)
        assert amp == pytest.approx(1.5 * e, rel=1e-14) and (sg, f) == (-0.8, 97.0)
        assert se_a == pytest.approx(math.sqrt(var), rel=1e-13)
        assert (se_s, se_f) == pytest.approx((0.03, 0.05), rel=1e-14)
        arr = at_time(res, np.array([t, t]))
        assert arr[0] == pytest.approx([1.5 * e] * 2, rel=1e-14)
        assert arr[3] == pytest.approx([math.sqrt(var)] * 2, rel=1e-13)
        assert arr[5] == pytest.approx(0.05, rel=1e-14)


def _state(wf):
    """The carried counters, the due window, the rings in order (oldest first), the lists."""
    return (wf.phase, wf.kept, wf.fill, wf._due, np.roll(wf.buf, -wf.pos).tolist(),
            np.roll(wf.tbuf, -wf.pos).tolist(), list(wf._yy), list(wf._ty))


@pytest.mark.parametrize("fs, lp", [(1000.0, 450.0), (10000.0, 1000.0), (10000.0, 600.0)])
def test_step_keeps_every_dth_sample_and_hops(fs, lp):
    """The sample path: every D-th sample kept (the D-th of the run first), a hop every
    ``hop`` kept samples, the ring holding the window of the last hop (oldest first) and
    the kept samples since in the lists; the window due for a fit at a hop where the fill
    (kept samples since the last one below the floor) is at least N (one short: not due); a
    sample below the floor clears the fit and the fill."""
    wf, _ = make(fs, 0.1, 0.02, lp)
    d, n, hop = wf.decimation, wf.n, wf.hop
    # one sample below the floor, the c-th kept one, so that at the hop of K kept samples
    # the fill is N - 1 (not due) and at the next N - 1 + hop (due)
    big_k = hop * (n // hop + 2)
    c = big_k - n + 1
    total = (big_k + 3 * hop) * d + d // 2
    t = 100.0 + np.arange(total) / fs
    y = np.arange(total, dtype=float)
    above = np.ones(total, bool)
    above[c * d - 1] = False
    kept_idx = np.arange(d - 1, total, d)
    hops_seen = dues = 0
    for i in range(total):
        wf.step(float(t[i]), float(y[i]), bool(above[i]), 0.5)
        k = int(np.searchsorted(kept_idx, i, side="right"))    # kept so far
        assert wf.kept == k % hop and wf.phase == (i + 1) % d
        if k and kept_idx[k - 1] == i and k % hop == 0:         # a hop at this sample
            hops_seen += 1
            ring = np.roll(wf.buf, -wf.pos)
            last = kept_idx[:k][-n:]
            assert ring[-last.size:].tolist() == y[last].tolist()
            assert np.roll(wf.tbuf, -wf.pos)[-last.size:].tolist() == t[last].tolist()
            assert wf._yy == [] and wf._ty == []
            lastb = np.flatnonzero(~above[:i + 1])
            fill = k - (int(np.searchsorted(kept_idx, lastb[-1], side="right")) if lastb.size else 0)
            assert wf.fill == fill
            assert (wf._due is not None) == (fill >= n), (i, fill)
            dues += wf._due is not None
            if wf._due is not None:
                assert wf._due == 0.5
                wf._due = None        # not read: the next hop's window
        elif k % hop:
            assert len(wf._yy) == k % hop and wf._yy[-1] == y[kept_idx[k - 1]]
    assert hops_seen >= 5 and dues >= 2
    assert (~above).sum() == 1 and wf.fill >= n
    # a sample below the floor forgets the fit and empties the window
    wf._result, wf.params, wf._due = (0.0,) * 8, (1, 2, 3, 4), 0.5
    wf.step(float(t[-1]) + 1 / fs, 0.0, False, 0.5)
    assert (wf._result, wf.params, wf._due, wf.fill) == (None, None, None, 0)


def _record(fs, n_raw, seed=5):
    rng = np.random.default_rng(seed)
    t = 50.0 + np.arange(n_raw) / fs
    u = t - t[0]
    return t, np.exp(0.2 * u) * np.sin(2 * math.pi * 83.0 * u) + 0.02 * rng.standard_normal(n_raw)


def _compare_paths(fs, lp, t, y, above, bounds, read):
    """step() on each sample (the fit read after each with ``read``) against block() on the
    blocks ``bounds``: the same state after every block, the same fits. Returns the fits."""
    floor2 = np.full(t.size, 0.01)
    ref, got = make(fs, 0.1, 0.02, lp)[0], make(fs, 0.1, 0.02, lp)[0]
    ref_fits, got_fits = [], []
    for b, (i0, i1) in enumerate(zip(bounds[:-1], bounds[1:])):
        if read == "mixed":                   # blocks read and not read in turn
            rd = b % 2 == 1
        else:
            rd = read
        for i in range(i0, i1):
            ref.step(float(t[i]), float(y[i]), bool(above[i]), float(floor2[i]))
            if rd:
                due = ref._due is not None
                res = ref.result
                if due:
                    ref_fits.append((i, res))
        fits = got.block(t[i0:i1], y[i0:i1], above[i0:i1], floor2[i0:i1], read=rd)
        got_fits += [(i0 + i, r) for i, r in fits]
        if read is False:         # (reading a result fits a due window: not in "mixed")
            assert got.result == ref.result
        assert _state(got) == _state(ref), (read, i0)
    if read == "mixed":     # (a due window carried into a read block: step()'s read fits it
        return None         # at the block's first sample, block() before the block's own hops)
    assert got_fits == ref_fits
    return ref_fits


@pytest.mark.parametrize("fs, lp", [(1000.0, 450.0), (10000.0, 600.0)])
def test_blocks_of_one_to_seven_samples_equal_the_sample_path(fs, lp):
    """block() on blocks of 1..7 samples, with and without ``read`` (and the two in turn),
    leaves the state step()
    leaves (phase, hop count, fill, due, ring and lists) after every block, through samples
    below the floor at random and three in a row; read, the same fits at the same samples
    as step() read after each sample."""
    rng = np.random.default_rng(5)
    wf0, _ = make(fs, 0.1, 0.02, lp)
    n_raw = 8 * wf0.n * wf0.decimation
    t, y = _record(fs, n_raw)
    above = np.ones(n_raw, bool)
    above[rng.choice(n_raw, 8, replace=False)] = False
    above[wf0.n * wf0.decimation + np.arange(3)] = False
    sizes = rng.integers(1, 8, size=n_raw)
    bounds = np.r_[0, np.cumsum(sizes)]
    bounds = np.r_[bounds[bounds < n_raw], n_raw]
    for read in (False, True, "mixed"):
        fits = _compare_paths(fs, lp, t, y, above, bounds, read)
        if read is True:
            assert sum(r is not None for _, r in fits) >= 5     # fits compared


@pytest.mark.parametrize("fs, lp", [(1000.0, 450.0), (10000.0, 600.0)])
@pytest.mark.parametrize("case", ["n at block start", "n, non-kept at block start",
                                  "n, non-kept after the first kept", "n-1, first kept",
                                  "n-1, an earlier block",
                                  "n-1, an earlier block, one below after the hop",
                                  "the hop's own sample"])
def test_the_fill_at_a_hop_at_its_edges(fs, lp, case):
    """One sample below the floor placed so that at the hop of K kept samples the fill (kept
    samples after it) is exactly N (due) or N - 1 (not due), the sample kept or not (D = 4),
    at a block's first sample, its first kept one, inside it, or in an earlier block (with
    or without one below after the hop in the hop's block), or the hop's own kept sample
    below (fill 0): block() (one block over the hop, read or not)
    decides as step() does."""
    wf0, _ = make(fs, 0.1, 0.02, lp)
    d, n, hop = wf0.decimation, wf0.n, wf0.hop
    if d == 1 and "non-kept" in case:
        pytest.skip("every sample is kept at D = 1")
    big_k = hop * (n // hop + 3)
    kept_raw = lambda j: j * d - 1            # raw index of the j-th kept sample (1-based)
    lb, start, fill = {
        "n at block start": (kept_raw(big_k - n), kept_raw(big_k - n), n),
        "n, non-kept at block start": (kept_raw(big_k - n) + 1, kept_raw(big_k - n) + 1, n),
        "n, non-kept after the first kept": (kept_raw(big_k - n) + 1, kept_raw(big_k - n) - 1, n),
        "n-1, first kept": (kept_raw(big_k - n + 1), kept_raw(big_k - n + 1) - (d > 1), n - 1),
        "n-1, an earlier block": (kept_raw(big_k - n + 1), kept_raw(big_k - n + 1) + 1, n - 1),
        "n-1, an earlier block, one below after the hop": (kept_raw(big_k - n + 1),
                                                          kept_raw(big_k - n + 1) + 1, n - 1),
        "the hop's own sample": (kept_raw(big_k), 0, 0),
    }[case]
    n_raw = (big_k + hop) * d + 3
    t, y = _record(fs, n_raw)
    above = np.ones(n_raw, bool)
    above[lb] = False
    if "after the hop" in case:
        above[kept_raw(big_k) + 1] = False
    bounds = [0, start, kept_raw(big_k) + 2, n_raw] if start else [0, kept_raw(big_k) + 2, n_raw]
    for read in (False, True):
        fits = _compare_paths(fs, lp, t, y, above, bounds, read)
        if read:
            assert (kept_raw(big_k) in [i for i, _ in fits]) == (fill >= n)


def test_a_sample_below_the_floor_forgets_any_part_of_a_fit():
    """The last fit's parameters, its result, a due window: each alone is forgotten at a
    sample below the floor (step() at D = 1 and 4, and block())."""
    for fs, lp in ((1000.0, 450.0), (10000.0, 600.0)):
        for attr, value in (("params", (1.0, 0.0, 0.0, 500.0)), ("_result", (0.0,) * 8),
                            ("_due", 0.5)):
            for path in ("step", "block"):
                wf, _ = make(fs, 0.1, 0.02, lp)
                setattr(wf, attr, value)
                if path == "step":
                    wf.step(1.0, 0.0, False, 0.5)
                else:
                    wf.block(np.array([1.0]), np.array([0.0]), np.array([False]), np.array([0.5]))
                assert (wf.params, wf._result, wf._due) == (None, None, None), (fs, attr, path)
                assert math.isnan(wf.t_fit) and wf.fill == 0


def test_write_wraps_and_overwrites():
    """The ring: k < N samples written from pos, wrapping past the end; k >= N: the last N."""
    wf, _ = make(1000.0, 0.1, 0.02)
    n = wf.n
    seq = np.arange(1.0, 3 * n + 1)
    wf._write(seq[:n - 3], seq[:n - 3] + 0.5)
    wf._write(seq[n - 3:n + 4], seq[n - 3:n + 4] + 0.5)     # wraps by 4
    assert wf.pos == 4
    assert np.roll(wf.tbuf, -wf.pos).tolist() == seq[4:n + 4].tolist()
    assert np.roll(wf.buf, -wf.pos).tolist() == (seq[4:n + 4] + 0.5).tolist()
    wf._write(seq, seq + 0.5)
    assert wf.pos == 0 and wf.tbuf.tolist() == seq[-n:].tolist()
    assert wf.buf.tolist() == (seq[-n:] + 0.5).tolist()


def test_steps_and_tolerances_are_the_docstrings():
    assert (WARM_STEPS, COLD_STEPS, STEP_TOL, RESIDUAL_TOL) == (3, 8, 0.05, 2.0)
