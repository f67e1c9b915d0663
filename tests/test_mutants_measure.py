"""The replay's measurement (nip_twin/replay/measure.py) against signals whose answers are known
in closed form: the tests behind its mutation score (docs/RELIABILITY.md "Mutation testing").

Every expected value here comes from the signal's own definition, never from the module:
a tone's frequency and amplitude, an exponential's rate, a Landau (Stuart) saturation
``A(t) = A0 e^{σt} / sqrt(1 + A0² (e^{2σt} − 1))`` (unit saturated amplitude), white noise
of a given standard deviation, the half peak-to-peak of a harmonic waveform evaluated on a
fine grid. Tolerances are stated per test: a standard error of the estimate (closed form,
``s sqrt(2/n)`` for an amplitude from ``n`` samples with noise ``s``) times a factor, or a
small factor above the error measured when the test was written.

The fixtures are function-scoped on purpose: mutmut maps each test to the functions called
while it runs, so a module-scoped fixture's work would count for its first test only.
"""
import math

import numpy as np
import pytest

from nip_twin.monitor import Regime
from nip_twin.replay import measure as M

FS = 2000.0      # sample rate [Hz]
F = 97.3         # the tone's frequency [Hz], inside the default band (20, 300) Hz
SIGMA = 3.0      # growth/decay rate [1/s]


def _t(seconds):
    return np.arange(int(round(seconds * FS))) / FS


def _window_n(periods=M.ENVELOPE_PERIODS):
    """Samples in one envelope window of ``periods`` periods at F."""
    return periods / F * FS


@pytest.fixture
def settled():
    """A steady tone of unit amplitude plus white noise s = 2e-3 (3 s)."""
    t = _t(3.0)
    s = 2e-3
    x = np.cos(2 * np.pi * F * t + 0.7) + s * np.random.default_rng(1).standard_normal(t.size)
    return t, x, s, M.measure_record(t, x, FS)


@pytest.fixture
def growing():
    """1e-2 e^{σt} cos(2πFt + 0.3) with noise 1e-5 (3 s)."""
    t = _t(3.0)
    x = 1e-2 * np.exp(SIGMA * t) * np.cos(2 * np.pi * F * t + 0.3)
    x = x + 1e-5 * np.random.default_rng(2).standard_normal(t.size)
    return t, x, M.measure_record(t, x, FS)


@pytest.fixture
def saturating():
    """The Landau saturation (module docstring), σ = 3 1/s, A0 = 1e-3, 4 s: exponential growth
    until about ln(1/A0)/σ = 2.3 s, settled at amplitude 1 after."""
    t = _t(4.0)
    g = np.exp(SIGMA * t)
    a = 1e-3 * g / np.sqrt(1 + 1e-6 * (g * g - 1))
    x = a * np.cos(2 * np.pi * F * t) + 1e-6 * np.random.default_rng(3).standard_normal(t.size)
    return t, x, a, M.measure_record(t, x, FS)


# --- step 1: noise floor, dominant frequency


def test_noise_std_of_white_noise_beside_a_tone():
    """White noise s under an in-band tone 500x larger: the out-of-band estimate is s. The
    high-passed part (above 600 Hz up to 1000 Hz, 3 s) has ~2400 independent samples: the
    estimate's relative standard error is ~1.5 %; 5 % is >3 of them (measured 0.3 %)."""
    t = _t(3.0)
    s = 2e-3
    rng = np.random.default_rng(11)
    x = s * rng.standard_normal(t.size) + np.cos(2 * np.pi * F * t)
    assert M.noise_std(x, FS) == pytest.approx(s, rel=0.05)
    # the band moves the high-pass edge (2 x 400 Hz = 800 Hz): still the same white noise
    assert M.noise_std(x, FS, band_Hz=(20.0, 400.0)) == pytest.approx(s, rel=0.05)
    # a tone at the band's end is an octave below the edge (order 6, twice: -144 dB): not noise
    y = s * rng.standard_normal(t.size) + 0.1 * np.cos(2 * np.pi * 300.0 * t)
    assert M.noise_std(y, FS) == pytest.approx(s, rel=0.05)


def test_highpass_edge_rule():
    """f_n = max(2 f_max, f_max + 50 Hz), capped at 0.45 fs (module docstring, step 1)."""
    assert M._highpass_edge(2000.0, (20.0, 300.0)) == 600.0
    assert M._highpass_edge(10000.0, (20.0, 30.0)) == 80.0
    assert M._highpass_edge(1000.0, (20.0, 300.0)) == 450.0


def test_highpass_bandwidth_closed_form():
    """B_eff = ∫|H|⁴ df of an order-6 Butterworth high-pass, |H|² = 1/(1 + (f_c/f)^12):
    integrated here independently on a fine grid (0 .. fs/2)."""
    fs, edge = 2000.0, 600.0
    f = np.linspace(1e-9, fs / 2, 400001)
    # the digital filter is bilinear-warped: |H(f)|² = 1/(1 + (tan(πf_c/fs)/tan(πf/fs))^12)
    r = np.tan(np.pi * edge / fs) / np.tan(np.pi * f / fs)
    ref = np.trapezoid(1.0 / (1.0 + r ** 12) ** 2, f)
    assert M._highpass_bandwidth(fs, edge) == pytest.approx(ref, rel=1e-4)


def test_noise_std_too_short_is_nan():
    assert math.isnan(M.noise_std(np.ones(63), FS))
    assert math.isfinite(M.noise_std(np.random.default_rng(0).standard_normal(64), FS))


def test_dominant_frequency_of_tones():
    """A tone's frequency (parabolic interpolation on a 4x zero-padded Hann spectrum: error
    measured 4e-5 Hz at 3 s; asserted 2e-3 Hz, 1/60 of a padded bin of 0.125 Hz), the larger of
    two tones, and nothing where the band holds under 3 bins."""
    t = _t(3.0)
    for f in (F, 41.25, 233.7):
        assert M.dominant_frequency(np.cos(2 * np.pi * f * t + 1.0), FS) == pytest.approx(f, abs=2e-3)
    two = 0.5 * np.cos(2 * np.pi * 60.0 * t) + np.cos(2 * np.pi * 150.0 * t)
    assert M.dominant_frequency(two, FS) == pytest.approx(150.0, abs=2e-3)
    # the band excludes the larger tone: the smaller one is found
    assert M.dominant_frequency(two, FS, band_Hz=(20.0, 100.0)) == pytest.approx(60.0, abs=2e-3)
    assert math.isnan(M.dominant_frequency(np.cos(2 * np.pi * F * t), FS, band_Hz=(100.0, 100.1)))


# --- step 2: the envelope


def test_envelope_of_a_harmonic_waveform_is_its_half_peak_to_peak():
    """cos θ + 0.3 cos(2θ + 0.5) + 0.1 sin 3θ: the envelope is half its peak-to-peak (the
    orbits' convention), here from the waveform on a 10^6-point grid (no noise: the fit is
    exact to ~1e-4, measured 5e-5)."""
    t = _t(2.0)
    th = 2 * np.pi * F * t
    x = 0.2 + np.cos(th) + 0.3 * np.cos(2 * th + 0.5) + 0.1 * np.sin(3 * th)
    g = np.linspace(0.0, 2 * np.pi, 10 ** 6)
    ref = 0.5 * np.ptp(np.cos(g) + 0.3 * np.cos(2 * g + 0.5) + 0.1 * np.sin(3 * g))
    a, se, win = M.envelope_at(t, x, 1.0, F)
    assert a == pytest.approx(ref, rel=2e-4)
    # centred window of ENVELOPE_PERIODS periods
    assert win[0] == pytest.approx(1.0 - 2.0 / F, abs=1.5 / FS)
    assert win[1] == pytest.approx(1.0 + 2.0 / F, abs=1.5 / FS)
    # the fit is exact: the standard error is tiny
    assert se < 1e-6


def test_envelope_windows_at_the_record_edges():
    """At either end the window of 4 periods is shifted inside the record. (The half
    peak-to-peak is taken on 256 phases: up to 1 − cos(π/256) = 7.5e-5 low, hence 1e-4.)"""
    t = _t(1.0)
    x = 0.5 * np.cos(2 * np.pi * F * t)
    w = 4.0 / F
    a0, _, win0 = M.envelope_at(t, x, t[0], F)
    a1, _, win1 = M.envelope_at(t, x, t[-1], F)
    assert a0 == pytest.approx(0.5, rel=1e-4) and a1 == pytest.approx(0.5, rel=1e-4)
    assert win0[0] == t[0] and win0[1] == pytest.approx(t[0] + w, abs=1.5 / FS)
    assert win1[1] == t[-1] and win1[0] == pytest.approx(t[-1] - w, abs=1.5 / FS)
    # a record shorter than the window: the whole record, no more
    short = t[: int(2.0 / F * FS)]
    a, _, win = M.envelope_at(short, x[: short.size], short[-1], F)
    assert win == (short[0], short[-1]) and a == pytest.approx(0.5, rel=1e-4)


def test_envelope_standard_error_closed_form():
    """The standard error of the fundamental's amplitude is s sqrt(2/n) (s the residual, or
    the given noise where larger; n samples in the window)."""
    t = _t(1.0)
    s = 1e-2
    x = np.cos(2 * np.pi * F * t) + s * np.random.default_rng(5).standard_normal(t.size)
    a, se, win = M.envelope_at(t, x, 0.5, F)
    n = int(round((win[1] - win[0]) * FS)) + 1
    # the fit's residual estimates s (n − 16 dof, ~80 samples: ±10 %)
    assert se == pytest.approx(s * math.sqrt(2.0 / n), rel=0.25)
    assert abs(a - 1.0) < 4 * s * math.sqrt(2.0 / n)
    # a larger declared noise floor replaces the residual
    _, se_big, _ = M.envelope_at(t, x, 0.5, F, noise=10 * s)
    assert se_big == pytest.approx(10 * s * math.sqrt(2.0 / n), rel=1e-9)
    # a smaller one does not
    _, se_small, _ = M.envelope_at(t, x, 0.5, F, noise=s / 10)
    assert se_small == pytest.approx(se, rel=1e-12)


def test_envelope_needs_enough_samples():
    """Under 4 x HARMONICS + 4 = 16 samples in the window: no envelope."""
    t = np.arange(15) / FS
    a, se, _ = M.envelope_at(t, np.cos(2 * np.pi * F * t), t[7], F)
    assert math.isnan(a) and math.isnan(se)


def test_envelope_track_points_on_disjoint_windows(settled):
    """Points every ENVELOPE_STEP_PERIODS periods, centred half a step in; each point the
    tone's unit amplitude within 5 of its closed-form standard errors."""
    t, x, s, m = settled
    step = M.ENVELOPE_STEP_PERIODS / m.frequency_Hz
    assert m.t_env[0] == pytest.approx(t[0] + 0.5 * step, rel=1e-9)
    assert np.allclose(np.diff(m.t_env), step, rtol=1e-9)
    assert m.t_env[-1] <= t[-1] - 0.5 * step + 1e-9 and m.t_env[-1] + step > t[-1] - 0.5 * step
    se_cf = s * math.sqrt(2.0 / _window_n())
    assert np.max(np.abs(m.env - 1.0)) < 5 * se_cf
    assert np.allclose(m.env_se, se_cf, rtol=0.25)


# --- the whole measurement: settled, growing, decaying, saturating, noise only


def test_settled_tone(settled):
    """Amplitude 1, frequency F, noise s, no linear phase, LIMIT_CYCLE at the end."""
    t, x, s, m = settled
    assert m.noise_std == pytest.approx(s, rel=0.05)
    assert m.frequency_Hz == pytest.approx(F, abs=2e-3)
    se_cf = s * math.sqrt(2.0 / _window_n())
    assert m.amplitude_end == pytest.approx(1.0, abs=4 * se_cf)
    assert m.amplitude_end_se == pytest.approx(se_cf, rel=0.25)
    assert m.amplitude_end_window_s[1] == t[-1]
    assert m.amplitude_end_window_s[0] == pytest.approx(t[-1] - 4.0 / F, abs=1.5 / FS)
    assert m.amplitude_above_noise is True
    assert m.linear_window_s is None and "linear phase" in m.absent
    assert math.isnan(m.growth_rate_per_s) and math.isnan(m.envelope_slope_per_s)
    assert m.regime == Regime.LIMIT_CYCLE and m.regime_reason == "settled vibration"
    # the end's slope of a steady tone is 0 within its error; its window is the last second
    assert abs(m.end_slope_per_s) < max(M.SETTLED_PER_S, 3 * m.end_slope_se_per_s)
    assert m.end_window_s[1] == t[-1]
    assert m.end_window_s[0] == pytest.approx(t[-1] - M.END_SPAN_S, abs=4.0 / F)


def test_growing_exponential(growing):
    """Rate σ, frequency F, envelope 1e-2 e^{σ t} at every point, GROWING at the end. The
    batch fit's errors are ~1e-6 (measured growth −4e-7 1/s, frequency −3e-8 Hz): asserted at
    1e-4; the envelope's relative error (measured 5e-4 mid-record, 7e-4 at the end: the
    linear amplitude term against a curved exponential over a window, (σ·2/F)²/2 ~ 2e-3) at 2e-3."""
    t, x, m = growing
    assert m.linear_window_s is not None
    lo, hi = m.linear_window_s
    assert lo == pytest.approx(t[0], abs=1e-12) and hi > t[-1] - 0.1
    assert m.growth_rate_per_s == pytest.approx(SIGMA, abs=1e-4)
    assert 0 < m.growth_rate_se_per_s < 1e-4
    assert m.linear_frequency_Hz == pytest.approx(F, abs=1e-4)
    assert 0 < m.linear_frequency_se_Hz < 1e-4
    assert m.envelope_slope_per_s == pytest.approx(SIGMA, rel=1e-3)
    assert np.allclose(m.env / (1e-2 * np.exp(SIGMA * m.t_env)), 1.0, rtol=2e-3, atol=0)
    assert m.amplitude_end == pytest.approx(1e-2 * math.exp(SIGMA * t[-1]), rel=2e-3)
    assert m.regime == Regime.GROWING and m.regime_reason == "growing"
    assert m.end_slope_per_s == pytest.approx(SIGMA, rel=1e-3)
    assert "growth rate" not in m.absent and "linear phase" not in m.absent


def test_decaying_exponential():
    """Rate −σ, STABLE ("decaying") at the end."""
    t = _t(2.0)
    x = np.exp(-SIGMA * t) * np.cos(2 * np.pi * F * t) + 1e-7 * np.random.default_rng(4).standard_normal(t.size)
    m = M.measure_record(t, x, FS)
    assert m.growth_rate_per_s == pytest.approx(-SIGMA, abs=1e-4)
    assert m.envelope_slope_per_s == pytest.approx(-SIGMA, rel=1e-3)
    assert m.regime == Regime.STABLE and m.regime_reason == "decaying"
    assert m.end_slope_per_s == pytest.approx(-SIGMA, rel=1e-3)


def test_slow_growth_counts_as_settled():
    """A rate of 0.01 1/s (below SETTLED_PER_S = 0.02 1/s) is a settled vibration."""
    t = _t(3.0)
    x = np.exp(0.01 * t) * np.cos(2 * np.pi * F * t) + 1e-6 * np.random.default_rng(6).standard_normal(t.size)
    m = M.measure_record(t, x, FS)
    assert m.linear_window_s is None
    assert m.regime == Regime.LIMIT_CYCLE
    # ... and 0.1 1/s is growth, measured as such
    x = np.exp(0.1 * t) * np.cos(2 * np.pi * F * t) + 1e-6 * np.random.default_rng(6).standard_normal(t.size)
    m = M.measure_record(t, x, FS)
    assert m.regime == Regime.GROWING
    assert m.growth_rate_per_s == pytest.approx(0.1, abs=1e-3)


def test_saturation_ends_the_linear_phase(saturating):
    """The linear phase is the exponential part: it starts at the record's start and ends where
    the saturation has slowed the growth, d ln A/dt = σ (1 − A²), by a few per cent (the module
    ends it at a 1 % change of slope across the window, plus 2 standard errors: A² ≤ 0.05 at its
    end, measured A² = 0.015 at 1.6 s); the growth over it is σ within 1 % (measured −0.37 %);
    the end is the settled cycle of amplitude 1."""
    t, x, a, m = saturating
    assert m.linear_window_s is not None
    lo, hi = m.linear_window_s
    assert lo == pytest.approx(t[0], abs=1e-12)
    assert 1.0 < hi and np.interp(hi, t, a) ** 2 <= 0.05
    assert m.growth_rate_per_s == pytest.approx(SIGMA, rel=0.01)
    assert m.regime == Regime.LIMIT_CYCLE and m.regime_reason == "settled vibration"
    assert m.amplitude_end == pytest.approx(a[-1], rel=1e-4)


def test_linear_phase_is_the_longest_straight_run():
    """Two straight growing runs above the noise with a gap at the floor between them: the
    longer one is the linear phase (its span and slope from the constructed envelope)."""
    step = 4.0 / F
    tc = np.arange(60) * step
    env = np.full(tc.size, 1e-3)
    se = np.full(tc.size, 1e-6)
    env[2:14] = 1e-2 * np.exp(SIGMA * tc[2:14])             # 12 points
    env[14:20] = 1e-9                                       # at the floor (below 10 se)
    env[20:55] = 1e-2 * np.exp(-2.0 * tc[20:55])            # 35 points, decaying
    lp = M.linear_phase(tc, env, se)
    assert lp is not None
    i, j, slope = lp
    assert (i, j) == (20, 54)
    assert slope == pytest.approx(-2.0, rel=1e-6)
    # fewer than MIN_POINTS above the noise: none
    few = np.full(tc.size, 1e-9)
    few[:M.MIN_POINTS - 1] = 1.0
    assert M.linear_phase(tc, few, se) is None


def test_straight_rejects_a_bend():
    """A log-envelope with a kink is not straight; a straight one is, with its slope."""
    tc = np.linspace(0.0, 1.0, 20)
    w = np.full(tc.size, 1e3)                              # se of log A: 1e-3
    ok, slope, se = M._straight(tc, 2.0 * tc, w)
    assert ok and slope == pytest.approx(2.0, rel=1e-9) and se > 0
    bent = np.where(tc < 0.5, 2.0 * tc, 1.0 + 1.0 * (tc - 0.5))
    assert not M._straight(tc, bent, w)[0]


def test_line_slope_and_error():
    """The weighted line's slope, and its standard error for known weights (χ²/dof floored at
    1: the weights are the inverse errors): se = 1/sqrt(Σ w² (t − t̄)²)."""
    tc = np.linspace(0.0, 2.0, 11)
    w = np.full(tc.size, 100.0)
    slope, se, icpt = M._line(tc, 3.0 * tc + 1.0, w)
    assert slope == pytest.approx(3.0, rel=1e-12)
    assert icpt == pytest.approx(3.0 * tc.mean() + 1.0, rel=1e-12)
    assert se == pytest.approx(1.0 / math.sqrt(np.sum(w ** 2 * (tc - tc.mean()) ** 2)), rel=1e-9)
    # unweighted, with scatter: se from the residual (ordinary least squares)
    y = 3.0 * tc + np.array([0.1, -0.1] * 5 + [0.1]) * 10
    slope, se, _ = M._line(tc, y)
    r = y - np.polyval(np.polyfit(tc, y, 1), tc)
    s2 = max(float(r @ r) / (tc.size - 2), 1.0)
    assert se == pytest.approx(math.sqrt(s2 / np.sum((tc - tc.mean()) ** 2)), rel=1e-9)


def test_noise_only_is_at_the_floor():
    """White noise only: not above the noise, STABLE at the floor, no linear phase."""
    t = _t(2.0)
    x = 1e-6 * np.random.default_rng(7).standard_normal(t.size)
    m = M.measure_record(t, x, FS)
    assert m.amplitude_above_noise is False
    assert m.regime == Regime.STABLE and m.regime_reason.startswith("at the noise floor")
    assert m.linear_window_s is None
    assert math.isnan(m.end_slope_per_s)


def test_no_frequency_in_the_band():
    """A band holding under 3 spectral bins: nothing is measured, the reason is given."""
    t = _t(1.0)
    m = M.measure_record(t, np.cos(2 * np.pi * F * t), FS, band_Hz=(100.0, 100.1))
    assert math.isnan(m.frequency_Hz) and m.absent == {"all": "no frequency in the band"}
    assert m.env.size == 0 and math.isnan(m.amplitude_end) and m.regime == Regime.UNKNOWN


# --- edges and thresholds the cases above do not reach (each names the rule it holds)


def test_half_peak_to_peak_on_the_phase_grid():
    """The amplitude of cos θ and of sin θ is exactly 1: their extremes (0, π/2, π, 3π/2) lie on
    the 256-phase grid over one period [0, 2π), so no grid error (docstring step 2)."""
    for k in (1, 2, 3):
        for col in (0, 1):
            coef = np.zeros(2 + 4 * M.HARMONICS)
            coef[2 + 4 * (k - 1) + col] = 1.0
            assert M._half_p2p(coef) == pytest.approx(1.0, abs=1e-12)


def test_envelope_fit_has_three_harmonics():
    """A 4th harmonic is outside the basis (k = 1..3): it stays in the residual and so in the
    standard error, s sqrt(2/n) with s = 0.2/√2 the 4th harmonic's rms (times sqrt(n/dof))."""
    t = _t(1.0)
    th = 2 * np.pi * F * t
    x = np.cos(th) + 0.2 * np.cos(4 * th)
    a, se, win = M.envelope_at(t, x, 0.5, F)
    n = int(round((win[1] - win[0]) * FS)) + 1
    s = 0.2 / math.sqrt(2) * math.sqrt(n / (n - 2 - 4 * M.HARMONICS))
    assert se == pytest.approx(s * math.sqrt(2.0 / n), rel=0.1)
    assert a == pytest.approx(1.0, rel=0.02)      # the fundamental (4 periods: orthogonal to the 4th)


def test_local_fit_covariance():
    """The coefficients' covariance s² (AᵀA)⁻¹: on whole periods of equispaced samples the cos
    and sin columns are orthogonal with norm n/2, so var(a₁) = 2 s²/n; a singular design
    (frequency 0: the sin columns vanish) gives a NaN matrix of the basis's size."""
    t = _t(4.0 / F)
    rng = np.random.default_rng(9)
    s = 0.05
    x = np.cos(2 * np.pi * F * t) + s * rng.standard_normal(t.size)
    coef, cov, s_fit = M.local_fit(t, x, float(np.mean(t)), F)
    k = 2 + 4 * M.HARMONICS
    assert coef.shape == (k,) and cov.shape == (k, k)
    assert s_fit == pytest.approx(s, rel=0.25)
    assert cov[2, 2] == pytest.approx(2 * s_fit ** 2 / t.size, rel=0.1)
    assert cov[3, 3] == pytest.approx(2 * s_fit ** 2 / t.size, rel=0.1)
    assert np.allclose(cov, cov.T)
    _, cov0, _ = M.local_fit(t, x, float(np.mean(t)), 0.0)
    assert cov0.shape == (k, k) and np.all(np.isnan(cov0))


def test_envelope_window_inside_the_record():
    """A centred window inside the record is not shifted: it runs from the first sample at or
    after t_c − half to the first at or after t_c + half (half = 2 periods)."""
    t = _t(1.0)
    x = np.cos(2 * np.pi * F * t)
    half = 2.0 / F
    for t_c in (t[0] + half + 0.5 / FS, t[-1] - half - 0.9 / FS, 0.5):
        _, _, win = M.envelope_at(t, x, t_c, F)
        assert win[0] == t[np.searchsorted(t, t_c - half)]
        assert win[1] == t[np.searchsorted(t, t_c + half)]
    # at the end: the window ends at the last sample and starts 4 periods before it
    _, _, win = M.envelope_at(t, x, t[-1], F)
    assert win == (t[np.searchsorted(t, t[-1] - 2 * half)], t[-1])


def test_envelope_with_exactly_the_minimum_samples():
    """16 samples (4 x HARMONICS + 4) are enough for an envelope, 15 are not."""
    t = np.arange(16) / FS
    a, se, _ = M.envelope_at(t, np.cos(2 * np.pi * F * t), t[-1], F)
    assert math.isfinite(a) and math.isfinite(se)


def test_envelope_points_tile_a_record_of_whole_steps():
    """A record of exactly k steps (k x 4 periods) holds k disjoint envelope windows."""
    f = 100.0                                   # a step of 4 periods = 80 samples at 2 kHz
    k = 10
    t = np.arange(80 * k + 1) / FS
    tc, env, se = M.envelope_track(t, np.cos(2 * np.pi * f * t), f, noise=1e-6)
    assert tc.size == k
    assert tc[-1] == pytest.approx(t[-1] - 0.02, abs=1e-9)


def test_envelope_errors_are_at_least_the_noise_floor(settled):
    """Every envelope point's error, and the end amplitude's, is at least the out-of-band noise
    s sqrt(2/n) (the residual is used only where larger; docstring step 2)."""
    t, x, s, m = settled
    n = _window_n()
    floor = m.noise_std * math.sqrt(2.0 / (n + 2))       # n + 2: the window's samples at most
    assert np.all(m.env_se >= floor * (1 - 1e-12))
    assert m.amplitude_end_se >= floor * (1 - 1e-12)


def test_noise_std_trims_the_filters_start_up():
    """A tone 1e4 x the noise: the zero-phase filter's start-up at both ends (untrimmed it makes
    the estimate 1.66x too large, 1.36x with only the start trimmed) is left out: the estimate
    is the noise within 5 % (measured 0.25 % off)."""
    t = _t(3.0)
    s = 1e-3
    x = s * np.random.default_rng(11).standard_normal(t.size) + 10.0 * np.cos(2 * np.pi * F * t + 0.4)
    assert M.noise_std(x, FS) == pytest.approx(s, rel=0.05)


def test_dominant_frequency_edges():
    """The Nyquist tone (the spectrum's last bin: no interpolation, exactly fs/2), a tone of
    amplitude 1e-6 (interpolated like any other: the log spectrum's parabola does not depend on
    the scale), a band of exactly 3 padded bins (enough), and a large offset (removed first)."""
    t = _t(3.0)
    assert M.dominant_frequency(np.cos(np.pi * FS * t), FS, band_Hz=(20.0, FS / 2)) == FS / 2
    assert M.dominant_frequency(1e-6 * np.cos(2 * np.pi * F * t), FS) == pytest.approx(F, abs=2e-3)
    n = 1 << int(math.ceil(math.log2(t.size * 4)))          # the 4x zero-padded FFT length
    df = FS / n
    k = int(F / df)
    f3 = M.dominant_frequency(np.cos(2 * np.pi * F * t), FS, band_Hz=((k - 1.5) * df, (k + 1.5) * df))
    assert f3 == pytest.approx(F, abs=2e-3)
    short = _t(0.2)
    assert M.dominant_frequency(1e3 + np.cos(2 * np.pi * 60.0 * short), FS) == pytest.approx(60.0, abs=0.05)


def test_straight_line_criterion_at_its_threshold():
    """χ²/dof of the line against 1 + 3 sqrt(2/dof) (docstring step 3): a perturbation
    orthogonal to 1, u, u² (no curvature) scaled to 0.97 and 1.03 of the threshold."""
    n = 20
    tc = np.linspace(1.0, 2.5, n)
    u = tc - tc.mean()
    w = np.full(n, 50.0)
    basis = np.column_stack([np.ones(n), u, u * u])
    p = np.cos(7 * np.arange(n))
    p = p - basis @ np.linalg.lstsq(basis, p, rcond=None)[0]
    dof = n - 2
    thr = 1 + 3 * math.sqrt(2 / dof)
    for f, want in ((0.97, True), (1.03, False)):
        y = 2.0 * tc + math.sqrt(f * thr * dof / np.sum((w * p) ** 2)) * p
        ok, slope, _ = M._straight(tc, y, w)
        assert ok is want, f
        assert slope == pytest.approx(2.0, rel=1e-9)


def test_straight_curvature_criterion_at_its_threshold():
    """The quadratic's slope change across the window, |2 c₂ span|, against 1 % of the slope plus
    2 of its standard errors (docstring step 3), at 0.99 and 1.01 of that bound; the standard
    error from numpy's own weighted polyfit (its unscaled covariance: the weights are 1/se)."""
    n = 20
    tc = np.linspace(1.0, 2.5, n)
    u = tc - tc.mean()
    span = tc[-1] - tc[0]
    w = np.full(n, 500.0)
    b = 2.0
    _, cov = np.polyfit(u, b * u, 2, w=w, cov="unscaled")
    bound = M.STRAIGHT_FRACTION * b + 2 * 2 * span * math.sqrt(cov[0, 0])
    # both terms matter here: 0.02 and 0.0327
    for f, want in ((0.99, True), (1.01, False)):
        c2 = f * bound / (2 * span)
        ok, slope, _ = M._straight(tc, b * tc + c2 * u * u, w)
        assert ok is want, f


def test_line_with_weights_and_scatter():
    """Weighted scatter (χ²/dof > 1): se = sqrt(χ²/dof / Σ w²(t − t̄)²); with 3 points dof = 1."""
    for n in (3, 11):
        tc = np.linspace(0.0, 2.0, n)
        w = np.full(n, 20.0)
        y = 3.0 * tc + 0.2 * np.cos(np.arange(n) * 2.1)
        slope, se, _ = M._line(tc, y, w)
        coef = np.polyfit(tc, y, 1)
        r = (y - np.polyval(coef, tc)) * w
        chi2 = float(r @ r) / (n - 2)
        assert chi2 > 1
        assert slope == pytest.approx(coef[0], rel=1e-9)
        assert se == pytest.approx(math.sqrt(chi2 / np.sum(w ** 2 * (tc - tc.mean()) ** 2)), rel=1e-9)


def _env_line(n, slope, rel_se=1e-2, floor=(), seed=None):
    """A log-envelope line exp(slope t) on points every 4 periods, relative errors rel_se
    (scattered by them if seed is given), points in ``floor`` at the noise floor."""
    tc = np.arange(n) * 4.0 / F
    env = np.exp(slope * tc)
    if seed is not None:
        env = env * (1 + rel_se * np.random.default_rng(seed).standard_normal(n))
    se = rel_se * env
    env[list(floor)] = 1e-3 * se[list(floor)]
    return tc, env, se


def test_linear_phase_runs_split_at_the_floor():
    """One line interrupted by points at the noise floor: the runs either side are separate (a
    single missing point splits them); the longest run is reported, from its own first point."""
    tc, env, se = _env_line(60, SIGMA, floor=[14])
    assert M.linear_phase(tc, env, se)[:2] == (15, 59)
    tc, env, se = _env_line(60, SIGMA, floor=range(14, 20))
    assert M.linear_phase(tc, env, se)[:2] == (20, 59)


def test_linear_phase_with_exactly_min_points():
    """MIN_POINTS = 6 points above the noise are enough; a shorter run before them does not
    stop the search."""
    tc, env, se = _env_line(12, SIGMA, floor=[0, 1, 2, 3, 5])
    assert M.linear_phase(tc, env, se)[:2] == (6, 11)
    tc, env, se = _env_line(6, SIGMA)
    assert M.linear_phase(tc, env, se)[:2] == (0, 5)


def test_linear_phase_after_a_settled_stretch():
    """Settled for 12 points, then growing: the growth is the linear phase, from its first
    point (the search goes past starts that are settled or not straight, one by one)."""
    tc = np.arange(40) * 4.0 / F
    y = np.where(tc < tc[11], 0.0, SIGMA * (tc - tc[11]))
    env = np.exp(y)
    se = 1e-3 * env
    i, j, slope = M.linear_phase(tc, env, se)
    assert (i, j) == (11, 39)
    assert slope == pytest.approx(SIGMA, rel=1e-9)
    # only the last MIN_POINTS points grow: still found
    y = np.where(tc < tc[34], 0.0, SIGMA * (tc - tc[34]))
    env = np.exp(y)
    assert M.linear_phase(tc, env, 1e-3 * env)[:2] == (34, 39)
    # only the last 5: too few
    y = np.where(tc < tc[35], 0.0, SIGMA * (tc - tc[35]))
    env = np.exp(y)
    assert M.linear_phase(tc, env, 1e-3 * env) is None


def test_linear_phase_the_longer_of_two_rates():
    """Growth at σ for 9 points, then at 2σ for 31: the longer straight stretch is reported
    (the search does not stop at a first stretch that ends before the run does)."""
    tc = np.arange(40) * 4.0 / F
    y = np.where(tc < tc[8], SIGMA * tc, SIGMA * tc[8] + 2 * SIGMA * (tc - tc[8]))
    env = np.exp(y)
    i, j, slope = M.linear_phase(tc, env, 1e-3 * env)
    assert (i, j) == (8, 39) and slope == pytest.approx(2 * SIGMA, rel=1e-9)


def test_linear_phase_of_a_scattered_line():
    """A line scattered by exactly its stated errors (1 %) is straight over all its 30 points,
    its slope within 3 of its standard errors."""
    tc, env, se = _env_line(30, SIGMA, seed=12)
    i, j, slope = M.linear_phase(tc, env, se)
    assert (i, j) == (0, 29)
    se_slope = 1e-2 / math.sqrt(np.sum((tc - tc.mean()) ** 2))
    assert abs(slope - SIGMA) < 3 * se_slope


def test_linear_phase_none_for_a_curved_envelope():
    """A Gaussian envelope (log quadratic, 0.1 % errors) is straight nowhere over 6 points."""
    tc = np.arange(40) * 4.0 / F
    env = np.exp(-((tc - 0.8) ** 2) / (2 * 0.2 ** 2))
    assert M.linear_phase(tc, env, 1e-3 * env) is None


def test_linear_phase_slope_against_its_standard_error():
    """A slope of 0.05 1/s is above SETTLED_PER_S; it counts only if also above 3 of its
    standard errors (se = 1/sqrt(Σ w²(t − t̄)²) for an exact line, w = 1/(relative error))."""
    tc = np.arange(8) * 4.0 / F
    denom = math.sqrt(np.sum((tc - tc.mean()) ** 2))
    for k, want in ((3.5, True), (2.5, False)):
        rel = 0.05 * denom / k                          # se_slope = 0.05 / k
        env = np.exp(0.05 * tc)
        lp = M.linear_phase(tc, env, rel * env)
        assert (lp is not None) is want, k


def test_windows_are_whole_envelope_windows(saturating):
    """The linear window and the end window are made of whole envelope windows: each starts half
    a step (2 periods) before an envelope point's time and the linear one ends half a step after
    one (or at the record's edges); the end window's first point is the first in the end span."""
    t, x, a, m = saturating
    half = 2.0 / m.frequency_Hz
    lo, hi = m.linear_window_s
    assert lo == t[0]
    assert np.min(np.abs(m.t_env + half - hi)) < 1e-9
    first = m.t_env[m.t_env >= t[-1] - M.END_SPAN_S][0]
    assert m.end_window_s[0] == pytest.approx(first - half, abs=1e-12)
    assert m.end_window_s[1] == t[-1]


def test_linear_window_of_a_growing_record(growing):
    """The growth is straight to the end: the linear window ends half a step (2 periods)
    after the last envelope point."""
    t, x, m = growing
    assert m.linear_window_s[1] == pytest.approx(m.t_env[-1] + 2.0 / m.frequency_Hz, abs=1e-12)


def test_growth_above_the_default_band():
    """A growing 350 Hz vibration measured with the band (20, 400) Hz: its rate and frequency
    (the batch fit gets the band; with the default 300 Hz top it would find no mode)."""
    t = _t(3.0)
    x = 1e-2 * np.exp(SIGMA * t) * np.cos(2 * np.pi * 350.0 * t)
    x = x + 1e-5 * np.random.default_rng(18).standard_normal(t.size)
    m = M.measure_record(t, x, FS, band_Hz=(20.0, 400.0))
    assert m.growth_rate_per_s == pytest.approx(SIGMA, abs=1e-4)
    assert m.linear_frequency_Hz == pytest.approx(350.0, abs=1e-4)


def test_end_span_of_a_short_record():
    """A record shorter than 3 s: the end's regime is read from its last third."""
    t = 10.0 + _t(1.5)
    x = np.cos(2 * np.pi * F * t) + 1e-6 * np.random.default_rng(13).standard_normal(t.size)
    m = M.measure_record(t, x, FS)
    half = 2.0 / m.frequency_Hz
    first = m.t_env[m.t_env >= t[-1] - 0.5][0]
    assert m.end_window_s[0] == pytest.approx(first - half, abs=1e-12)
    assert m.regime == Regime.LIMIT_CYCLE


def test_vibration_that_stops_at_the_end():
    """A tone that stops in the last window: the end is at the noise floor (STABLE), though
    earlier points of the end span are above it."""
    t = _t(2.0)
    x = np.where(t < t[-1] - 0.02, np.cos(2 * np.pi * F * t), 0.0)
    x = x + 1e-6 * np.random.default_rng(14).standard_normal(t.size)
    m = M.measure_record(t, x, FS)
    assert m.amplitude_above_noise is False
    assert m.regime == Regime.STABLE and m.regime_reason.startswith("at the noise floor")


def test_end_with_exactly_three_points_above_the_noise():
    """Three envelope points above the noise at the end are enough to read its slope."""
    t = _t(1.5)
    step = 4.0 / F
    tc, _, _ = M.envelope_track(t, np.cos(2 * np.pi * F * t), F, noise=0.0)
    onset = tc[-3] - 0.5 * step                    # the start of the 3rd-last window
    x = np.where(t >= onset, np.cos(2 * np.pi * F * t), 0.0)
    x = x + 1e-7 * np.random.default_rng(15).standard_normal(t.size)
    m = M.measure_record(t, x, FS)
    assert m.regime == Regime.LIMIT_CYCLE, m.regime_reason


def test_band_moves_the_noise_edge():
    """With the band (20, 400) Hz the noise is above 800 Hz: a 520 Hz tone is not noise (above
    the default band's 600 Hz edge it would count: 2.7x the noise)."""
    t = _t(3.0)
    s = 2e-3
    x = (np.cos(2 * np.pi * F * t) + 0.1 * np.cos(2 * np.pi * 520.0 * t)
         + s * np.random.default_rng(16).standard_normal(t.size))
    m = M.measure_record(t, x, FS, band_Hz=(20.0, 400.0))
    assert m.noise_std == pytest.approx(s, rel=0.05)


def test_reasons_for_what_is_absent(settled):
    t, x, s, m = settled
    assert m.absent["linear phase"].startswith("no straight") and "0.02 1/s" in m.absent["linear phase"]


def test_no_frequency_keeps_what_it_can():
    """No frequency in the band: the noise is still measured; everything else is empty/NaN."""
    t = _t(1.0)
    x = np.cos(2 * np.pi * F * t) + 1e-3 * np.random.default_rng(17).standard_normal(t.size)
    m = M.measure_record(t, x, FS, band_Hz=(100.0, 100.1))
    assert m.noise_std == pytest.approx(1e-3, rel=0.1)
    assert m.t_env.size == 0 and m.env_se.size == 0
    assert math.isnan(m.amplitude_end_se) and all(math.isnan(v) for v in m.amplitude_end_window_s)
    assert m.amplitude_above_noise is False and m.linear_window_s is None


def test_growth_below_the_default_band():
    """A growing 15 Hz vibration measured with the band (10, 300) Hz: its rate and frequency
    (the batch fit gets the band's lower edge; with its own default 20 Hz the mode is out of
    band, no growth rate). Errors as in test_growing_exponential (measured 1e-7 1/s, 1e-8 Hz)."""
    t = _t(3.0)
    x = 1e-2 * np.exp(SIGMA * t) * np.cos(2 * np.pi * 15.0 * t + 0.3)
    x = x + 1e-5 * np.random.default_rng(19).standard_normal(t.size)
    m = M.measure_record(t, x, FS, band_Hz=(10.0, 300.0))
    assert "growth rate" not in m.absent
    assert m.growth_rate_per_s == pytest.approx(SIGMA, abs=1e-4)
    assert m.linear_frequency_Hz == pytest.approx(15.0, abs=1e-4)


def test_batch_fit_failure_is_said_absent():
    """At fs = 600 Hz the default band's top, 300 Hz, is above what the batch fit accepts
    (fs/2.4 = 250 Hz: estimate_modes raises ValueError): the record is still measured
    (envelope, linear phase, regime) and the growth rate is absent with the fit's own error."""
    fs = 600.0
    t = np.arange(int(3 * fs)) / fs
    x = 1e-2 * np.exp(SIGMA * t) * np.cos(2 * np.pi * F * t + 0.3)
    x = x + 1e-5 * np.random.default_rng(20).standard_normal(t.size)
    m = M.measure_record(t, x, fs)
    assert m.linear_window_s is not None and m.regime == Regime.GROWING
    assert set(m.absent) == {"growth rate"}
    assert m.absent["growth rate"].startswith("batch fit failed: freq_max_Hz = 300.0 must be < 250 Hz")
    assert math.isnan(m.growth_rate_per_s) and math.isnan(m.linear_frequency_Hz)


def test_no_mode_in_the_linear_phase_is_said_absent(monkeypatch):
    """The batch fit returns no dominant mode ("no mode above the noise", batch.py): the
    growth rate is absent with that reason. (Not reached by a record: a stretch above the
    envelope's noise criterion passes the fit's detection test by far; the fit's result is
    therefore given here, the real one with its dominant mode removed.)"""
    import dataclasses

    from nip_twin.estimators import batch

    real = batch.estimate_modes
    monkeypatch.setattr(batch, "estimate_modes", lambda *a, **k: dataclasses.replace(real(*a, **k), dominant=None))
    t = _t(2.0)
    x = 1e-2 * np.exp(SIGMA * t) * np.cos(2 * np.pi * F * t) + 1e-5 * np.random.default_rng(21).standard_normal(t.size)
    m = M.measure_record(t, x, FS)
    assert m.linear_window_s is not None
    assert m.absent == {"growth rate": "no mode above the noise in the linear phase"}
    assert math.isnan(m.growth_rate_per_s)


@pytest.mark.parametrize("rate, growing", [(0.04, True), (0.02, False)])
def test_end_slope_against_three_standard_errors(rate, growing):
    """The end is GROWING where its slope exceeds SETTLED_PER_S *and* 3 of its standard errors
    (module docstring, step 5). Noisy slow growth (s = 0.1 of the amplitude, seed 7) puts the
    measured end slope above 0.02 1/s at 3.9 of its standard errors (rate 0.04 1/s: GROWING) and
    at 2.5 (0.02 1/s: settled) when written; the test holds each ratio on its side of 3 with
    the regime the rule gives."""
    t = _t(3.0)
    x = np.exp(rate * t) * np.cos(2 * np.pi * F * t + 0.3) + 0.1 * np.random.default_rng(7).standard_normal(t.size)
    m = M.measure_record(t, x, FS)
    ratio = m.end_slope_per_s / m.end_slope_se_per_s
    assert m.end_slope_per_s > M.SETTLED_PER_S
    if growing:
        assert 3.0 < ratio < 4.0
        assert m.regime == Regime.GROWING and m.regime_reason == "growing"
    else:
        assert 2.0 < ratio < 3.0
        assert m.regime == Regime.LIMIT_CYCLE and m.regime_reason == "settled vibration"
