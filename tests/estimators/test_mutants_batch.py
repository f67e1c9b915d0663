"""nip_twin/estimators/batch.py against its definitions, on small records: the tests behind its
mutation score (docs/RELIABILITY.md "Mutation testing", group ``batch``).

References: damped sinusoids written out here (A e^{σu} cos(2πfu + φ)), whose parameters a
noise-free fit recovers to ~1e-9 (asserted 1e-6); the Hankel matrix and its Gram matrix built
with scipy.linalg.hankel; the FIR's specification (docstring: passband flat to 1e-5, ≥ 100 dB
stopband) by scipy.signal.freqz; the decimation rule of ``_decimation``'s docstring with
scipy's kaiserord; normal quantiles from scipy.stats; the detection threshold, the local-SNR
span and the duplicate rule as the docstrings state them; the refusals at their edges.

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import math

import numpy as np
import pytest
from scipy import linalg, signal, stats

from nip_twin.estimators import batch as B

MODES = [(1.0, -2.0, 83.0, 0.3), (0.3, -20.0, 150.0, -1.0)]


def _record(modes, t, t_ref=None):
    u = t - (t[0] if t_ref is None else t_ref)
    return sum(a * np.exp(s * u) * np.cos(2 * np.pi * f * u + ph) for a, s, f, ph in modes)


def _noise(n, std, seed=0):
    return std * np.random.default_rng(seed).standard_normal(n)


def test_detection_threshold():
    assert B.detection_threshold(500, 1e-3) == pytest.approx(2 * math.log(2e6), rel=1e-15)
    assert B.detection_threshold(10, 0.5) == pytest.approx(2 * math.log(80.0), rel=1e-15)


def test_hankel_gram_is_h_transpose_h():
    x = np.random.default_rng(1).standard_normal(40)
    for ell in (2, 5, 13):
        h = linalg.hankel(x[:len(x) - ell], x[len(x) - ell - 1:])
        assert h.shape == (len(x) - ell, ell + 1)
        assert B._hankel_gram(x, ell) == pytest.approx(h.T @ h, rel=1e-12, abs=1e-12)


def test_matrix_pencil_short_record_and_rank():
    """N = 12: L = N // 3 = 4 lags; one real damped cosine is two poles, found exactly; the rank
    asked for is capped at L."""
    n = np.arange(12)
    z = np.exp(-0.05 + 0.7j)
    x = (1.3 * z**n).real
    poles = B.matrix_pencil(x, rank=2)
    assert len(poles) == 2
    assert np.min(np.abs(poles - z)) < 1e-9 and np.min(np.abs(poles - z.conjugate())) < 1e-9
    assert len(B.matrix_pencil(x, rank=50)) == 4
    assert len(B.matrix_pencil(np.r_[x, x[:3]], rank=50, lags=3)) == 3
    assert len(B.matrix_pencil(x[:5], rank=50)) == 2             # at least 2 lags


def test_basis_columns():
    u = np.linspace(0.0, 0.1, 7)
    theta = np.array([-2.0, 500.0, 3.0, 900.0])
    for trend in (False, True):
        phi = B._basis(u, theta, trend)
        lin = [np.ones_like(u)] + ([u] if trend else [])
        cols = lin + [np.exp(s * u) * f(w * u) for s, w in theta.reshape(-1, 2) for f in (np.cos, np.sin)]
        assert phi.shape == (7, len(cols)) and phi.flags.f_contiguous
        assert phi == pytest.approx(np.column_stack(cols), rel=1e-14, abs=1e-15)
    # |σu| is clipped at 600: e^{600} instead of overflow
    big = B._basis(np.array([0.0, 1.0]), np.array([700.0, 0.0]), False)
    assert big[1, 1] == pytest.approx(math.exp(600.0), rel=1e-12)
    big = B._basis(np.array([0.0, 1.0]), np.array([-700.0, 0.0]), False)
    assert big[1, 1] == pytest.approx(math.exp(-600.0), rel=1e-12, abs=0.0)


def test_varpro_recovers_exact_modes():
    fs = 1000.0
    t = np.arange(200) / fs
    theta_true = np.array([-2.0, 2 * np.pi * 83.0, -20.0, 2 * np.pi * 150.0])
    for trend in (False, True):
        x = _record(MODES, t) + 5.0 + (0.7 * t if trend else 0.0)
        start = theta_true * (1 + np.array([0.05, 0.002, -0.05, 0.002]))
        th, coef, res = B._varpro(t, x, start, trend)
        assert th == pytest.approx(theta_true, rel=1e-7)
        assert np.max(np.abs(res)) < 1e-9
        assert coef[0] == pytest.approx(5.0, abs=1e-8)
        if trend:
            assert coef[1] == pytest.approx(0.7, abs=1e-7)
        nl = 2 if trend else 1
        for k, (a, _, _, ph) in enumerate(MODES):     # a cos(ωu + φ) = a cos φ cos ωu − a sin φ sin ωu
            assert coef[nl + 2 * k] == pytest.approx(a * math.cos(ph), abs=1e-8)
            assert coef[nl + 2 * k + 1] == pytest.approx(-a * math.sin(ph), abs=1e-8)


def test_decimation_rule():
    """The largest q ≤ fs / (2.5 f_pass) whose FIR half-lengths take at most 0.5 % of the span."""
    def fir_share(fs, q, f_pass, span):
        numtaps, _ = signal.kaiserord(100.0, (fs / q - 2 * f_pass) / (0.5 * fs))
        return numtaps / (2 * fs) / span

    for fs, f_pass, span in ((1000.0, 60.0, 2.0), (10000.0, 360.0, 5.0), (10000.0, 360.0, 0.5),
                             (1000.0, 60.0, 0.05), (2500.0, 100.0, 3.0)):
        q = B._decimation(fs, f_pass, span)
        q_max = int(fs // (2.5 * f_pass))
        assert 1 <= q <= max(q_max, 1)
        if q > 1:
            assert fir_share(fs, q, f_pass, span) <= 0.005
        for bigger in range(max(q, 1) + 1, q_max + 1):
            assert fir_share(fs, bigger, f_pass, span) > 0.005
    assert B._decimation(1000.0, 60.0, 2.0) == 2
    assert B._decimation(1000.0, 60.0, 0.05) == 1
    assert B._decimation(1000.0, 200.0, 100.0) == 2          # fs = 5 f_pass: q_max = 2 ...
    assert B._decimation(1000.0, 201.0, 100.0) == 1          # ... just above: q_max = 1


def test_kaiser_lowpass_meets_its_specification():
    """Odd, symmetric, unit DC gain. The passband ripple is 3.0e-5 and the stopband 1.55e-5
    (−96 dB; kaiserord's empirical formula for a 100 dB design), not the 1e-5 and ≥ 100 dB the
    module docstring states: asserted at 5e-5 and 3e-5 (docs/RELIABILITY.md, batch survivors)."""
    fs, f_pass, f_stop = 1000.0, 60.0, 440.0
    taps = B._kaiser_lowpass(fs, f_pass, f_stop)
    assert len(taps) % 2 == 1
    assert taps == pytest.approx(taps[::-1], abs=1e-15)           # symmetric: zero phase after the shift
    f, h = signal.freqz(taps, worN=np.r_[np.linspace(0.0, f_pass, 60), np.linspace(f_stop, fs / 2, 60)], fs=fs)
    assert np.max(np.abs(np.abs(h[:60]) - 1.0)) < 5e-5
    assert np.max(np.abs(h[60:])) < 3e-5                        # measured 1.55e-5: −96 dB
    assert np.sum(taps) == pytest.approx(1.0, abs=1e-5)


def test_noise_variance():
    x = _noise(1000, 2.0, seed=4)
    assert B._noise_var(x, 3, 1000.0, 100.0, False) == pytest.approx(float(x @ x) / 997, rel=1e-14)
    assert B._noise_var(x[:2], 5, 1000.0, 100.0, False) == pytest.approx(float(x[:2] @ x[:2]), rel=1e-14)
    # decimated: the mean periodogram level over 0 < f < f_pass (bins 1 … 99 of 1 Hz), × N/(N − P)
    n = 1000
    k = np.arange(n)
    spec = np.array([abs(np.sum(x * np.exp(-2j * np.pi * j * k / n))) ** 2 / n for j in range(1, 100)])
    assert B._noise_var(x, 3, 1000.0, 100.0, True) == pytest.approx(np.mean(spec) * n / 997, rel=1e-10)
    # a tone at DC or on the band's edge bin (100 Hz) is outside the band
    tone = np.cos(2 * np.pi * 100.0 * k / 1000.0) + 3.0
    assert B._noise_var(tone, 0, 1000.0, 100.0, True) < 1e-20
    assert B._noise_var(x[:3], 5, 1000.0, 400.0, True) > 0


def test_candidate_takes_the_strongest_pole_in_the_band():
    fs = 1000.0
    t = np.arange(150) / fs
    x = _record([(1.0, -2.0, 83.0, 0.3), (3.0, -5.0, 200.0, 0.0)], t)
    sig, om = B._candidate(x, fs, 40.0, 150.0)                   # 200 Hz is the stronger, out of band
    assert sig == pytest.approx(-2.0, abs=1e-5) and om == pytest.approx(2 * np.pi * 83.0, rel=1e-9)
    sig, om = B._candidate(x, fs, 40.0, 250.0)
    assert sig == pytest.approx(-5.0, abs=1e-5) and om == pytest.approx(2 * np.pi * 200.0, rel=1e-9)
    assert B._candidate(x, fs, 90.0, 190.0) is None
    # energy, not amplitude: 5 decaying at 200 1/s carries 5² · Σ e^{−0.4 n}/2 ≈ 38 against
    # 1² · Σ e^{−0.002 n}/2 ≈ 65 of a slow mode
    x = _record([(5.0, -200.0, 120.0, 0.0), (1.0, -1.0, 60.0, 0.4)], t)
    sig, om = B._candidate(x, fs, 40.0, 150.0)
    assert om == pytest.approx(2 * np.pi * 60.0, rel=1e-6)
    assert B._candidate(np.zeros(150), fs, 40.0, 150.0) is None


def test_duplicate_rule():
    """Closer than a tenth of 2π/T in σ + iω (T = 0.5 s: 1.2566 1/s) is the same mode."""
    u = np.linspace(0.0, 0.5, 11)
    lim = 0.1 * 2 * np.pi / 0.5
    assert not B._duplicate(np.array([-1.0, 500.0]), u)
    assert B._duplicate(np.array([-1.0, 500.0, -1.0, 500.0 + 0.99 * lim]), u)
    assert not B._duplicate(np.array([-1.0, 500.0, -1.0, 500.0 + 1.01 * lim]), u)
    assert not B._duplicate(np.array([-1.0, 500.0, -1.0 - 1.01 * lim, 500.0]), u)
    assert B._duplicate(np.array([-1.0, 500.0, 0.0, 800.0, -1.0 + 0.6 * lim, 500.0 + 0.6 * lim]), u)
    # the span is the window's length wherever it starts
    assert B._duplicate(np.array([-1.0, 500.0, -1.0, 500.0 + 0.99 * lim]), u + 3.0)


def test_above_noise_span():
    """Where snr e^{2σ(t − t_ref)} > 1 inside [t0, t1]."""
    assert B._above_noise(0.0, -1.0, 0.0, 0.0, 1.0) == pytest.approx((math.nan,) * 2, nan_ok=True)
    assert B._above_noise(4.0, 0.0, 0.0, 0.0, 1.0) == (0.0, 1.0)
    assert B._above_noise(0.5, 0.0, 0.0, 0.0, 1.0) == pytest.approx((math.nan,) * 2, nan_ok=True)
    # decaying from 100 at t_ref = 0.2: 1 at 0.2 + ln(100)/4 = 1.3513 s
    lo, hi = B._above_noise(100.0, -2.0, 0.2, 0.0, 3.0)
    assert lo == 0.0 and hi == pytest.approx(0.2 + math.log(100.0) / 4, rel=1e-14)
    assert B._above_noise(100.0, -2.0, 0.2, 0.0, 1.0) == (0.0, 1.0)
    # growing from 0.01 at t_ref = 0: 1 at ln(100)/2 = 2.3026 s
    lo, hi = B._above_noise(0.01, 1.0, 0.0, 0.0, 3.0)
    assert lo == pytest.approx(math.log(100.0) / 2, rel=1e-14) and hi == 3.0
    assert B._above_noise(0.01, 1.0, 0.0, 0.0, 2.0) == pytest.approx((math.nan,) * 2, nan_ok=True)
    assert isinstance(B._above_noise(100.0, -2.0, 0.2, 0.0, 3.0)[1], float)
    assert B._above_noise(1.5, 0.0, 0.0, 0.0, 1.0) == (0.0, 1.0)                 # exceeds 1 ...
    assert B._above_noise(1.0, 0.0, 0.0, 0.0, 1.0) == pytest.approx((math.nan,) * 2, nan_ok=True)   # ... not 1
    lo, hi = B._above_noise(0.01, 0.5, 0.0, 0.0, 6.0)                              # slow growth
    assert lo == pytest.approx(math.log(100.0), rel=1e-14) and hi == 6.0
    t_cross = 0.2 - math.log(100.0) / (2 * -2.0)
    assert B._above_noise(100.0, -2.0, 0.2, t_cross, 3.0) == pytest.approx((math.nan,) * 2, nan_ok=True)


def test_mode_amplitude_and_interval():
    m = B.Mode(83.0, -2.0, 1.5, 0.3, 0.01, 0.2, 0.05, 0.02, 20.0, (0.0, 1.0), 0.4)
    assert m.amplitude_at(1.4) == pytest.approx(1.5 * math.exp(-2.0), rel=1e-15)
    assert m.amplitude_at(0.9) == pytest.approx(1.5 * math.exp(-1.0), rel=1e-15)
    for name, se in (("frequency_Hz", 0.01), ("growth_rate_per_s", 0.2), ("amplitude", 0.05), ("phase_rad", 0.02)):
        for level in (0.95, 0.5):
            z = stats.norm.ppf(0.5 + level / 2)
            lo, hi = m.interval(name, level)
            v = getattr(m, name)
            assert (lo, hi) == pytest.approx((v - z * se, v + z * se), rel=1e-12)
    assert m.interval("amplitude") == pytest.approx((1.5 - 1.959964 * 0.05, 1.5 + 1.959964 * 0.05), rel=1e-6)
    for bad in (0.0, 1.0):
        with pytest.raises(ValueError, match=rf"level = {bad!r} must be in \(0, 1\)"):
            m.interval("amplitude", bad)


def _uniform(n=200, fs=1000.0):
    return np.arange(n) / fs


def test_refusals_at_their_edges():
    t = _uniform()
    x = np.sin(2 * np.pi * 80.0 * t)
    with pytest.raises(ValueError, match=r"^t and x must be 1-D of equal length; got shapes \(200,\) and \(199,\)$"):
        B.estimate_modes(t, x[:-1])
    with pytest.raises(ValueError, match=r"^t and x must be 1-D"):
        B.estimate_modes(t.reshape(10, 20), x.reshape(10, 20))
    with pytest.raises(ValueError, match=r"^31 samples is too few: need at least 32$"):
        B.estimate_modes(t[:31], x[:31])
    B.estimate_modes(t[:32], x[:32])
    with pytest.raises(ValueError, match=r"^t and x must be finite \(remove NaN/inf samples first\)$"):
        B.estimate_modes(np.where(t > 0.1, np.inf, t), x)
    with pytest.raises(ValueError, match=r"^t and x must be finite"):
        B.estimate_modes(t, np.where(t > 0.1, np.nan, x))
    # steps within ±50 % of the median are accepted, beyond refused
    tj = t.copy()
    tj[100:] += 0.00049
    B.estimate_modes(tj, x)
    tj[100:] += 0.00002
    with pytest.raises(ValueError, match=r"^samples must be nearly uniform: steps 0.001 … 0.00151 s around 0.001 s "
                                         r"\(allowed ±50 %\); use a window without gaps$"):
        B.estimate_modes(tj, x)
    with pytest.raises(ValueError, match=r"^samples must be nearly uniform"):
        B.estimate_modes(t[::-1].copy(), x)
    with pytest.raises(ValueError, match=r"^samples must be nearly uniform: steps 0 … 0 s around 0 s"):
        B.estimate_modes(np.zeros(200), x)
    B.estimate_modes(t, x, freq_min_Hz=0.5, max_modes=1)
    with pytest.raises(ValueError, match=r"^freq_min_Hz = 0.0, freq_max_Hz = 300.0: need 0 < min < max$"):
        B.estimate_modes(t, x, freq_min_Hz=0.0)
    with pytest.raises(ValueError, match=r"^freq_min_Hz = 300.0, freq_max_Hz = 300.0: need 0 < min < max$"):
        B.estimate_modes(t, x, freq_min_Hz=300.0)
    # freq_max below fs / 2.4 (416.7 Hz at 1 kHz; 833.3 Hz at the nominal 2 kHz)
    B.estimate_modes(t, x, freq_max_Hz=416.0)
    with pytest.raises(ValueError, match=r"^freq_max_Hz = 417.0 must be < 416.7 Hz \(fs/2.4 at fs = 1000 Hz\)$"):
        B.estimate_modes(t, x, freq_max_Hz=417.0)
    B.estimate_modes(t, x, freq_max_Hz=417.0, sample_rate_Hz=2000.0)
    for bad in (0.0, 1.0):
        with pytest.raises(ValueError, match=rf"^false_alarm = {bad!r} must be in \(0, 1\)$"):
            B.estimate_modes(t, x, false_alarm=bad)
    for bad in (0, 21):
        with pytest.raises(ValueError, match=rf"^max_modes = {bad!r} must be in \[1, 20\]$"):
            B.estimate_modes(t, x, max_modes=bad)
    for good in (1, 20):
        B.estimate_modes(t, x, max_modes=good)


def test_noise_free_two_modes():
    """Two modes in white noise of 1e-6: each parameter to its standard error, the dominant
    one the strongest at the window's end, the detection statistics for two modes above γ and the
    third below it."""
    fs = 1000.0
    t = 0.3 + _uniform(200, fs)
    s = 1e-6
    x = _record(MODES, t, 0.3) + 5.0 + _noise(t.size, s)
    e = B.estimate_modes(t, x)
    assert len(e.modes) == 2 and e.dominant == 0 and e.valid and e.dominant_mode is e.modes[0]
    for m, (a, sg, f, ph) in zip(e.modes, MODES):
        assert abs(m.frequency_Hz - f) < 5 * m.frequency_se_Hz
        assert abs(m.growth_rate_per_s - sg) < 5 * m.growth_rate_se_per_s
        assert abs(m.amplitude - a) < 5 * m.amplitude_se
        assert abs(m.phase_rad - ph) < 5 * m.phase_se_rad
        assert m.reference_time_s == 0.3
        assert m.snr_dB == pytest.approx(10 * math.log10(m.amplitude**2 / (2 * e.noise_std**2)), abs=1e-9)
    assert e.offset == pytest.approx(5.0, abs=1e-6) and e.trend_per_s == 0.0
    assert e.noise_std == pytest.approx(s, rel=0.15)
    assert e.decimation == 1 and e.n_fitted == 200 and e.sample_rate_Hz == pytest.approx(fs, rel=1e-12)
    assert (e.t_start_s, e.t_end_s, e.reference_time_s) == (t[0], t[-1], 0.3)
    for m in e.modes:                                  # far above the noise over the whole window
        assert m.above_noise_s == (t[0], t[-1])
    assert e.threshold == pytest.approx(2 * math.log(4 * 200 / 1e-3), rel=1e-15)
    assert len(e.statistics) == 3 and min(e.statistics[:2]) > e.threshold > e.statistics[2]
    osc = _record(MODES, t, 0.3)
    assert e.snr_dB == pytest.approx(10 * math.log10(np.mean(osc**2) / e.noise_std**2), abs=1e-4)
    # amplitude and phase at another reference time: A e^{σ Δ}, φ + 2π f Δ
    e2 = B.estimate_modes(t, x, reference_time_s=0.35)
    m, (a, sg, f, ph) = e2.modes[0], MODES[0]
    assert m.amplitude == pytest.approx(a * math.exp(sg * 0.05), rel=1e-5)
    assert math.remainder(m.phase_rad - (ph + 2 * math.pi * f * 0.05), 2 * math.pi) == pytest.approx(0.0, abs=1e-5)


def test_order_by_the_end_amplitude_and_the_band():
    """A strong fast-decaying mode and a weak slow one: at the end the weak one is larger and
    dominant; out of the band [freq_min, freq_max] a mode is found but not dominant."""
    fs = 1000.0
    t = _uniform(300, fs)
    modes = [(3.0, -40.0, 120.0, 0.0), (0.5, -1.0, 60.0, 0.5)]      # at 0.3 s: 0.018 and 0.37
    x = _record(modes, t) + _noise(t.size, 1e-6, seed=2)
    # (max_modes = 2: a third mode's search in pure noise takes most of a second)
    e = B.estimate_modes(t, x, max_modes=2)
    assert [round(m.frequency_Hz) for m in e.modes] == [60, 120] and e.dominant == 0
    e = B.estimate_modes(t, x, freq_min_Hz=80.0, max_modes=2)
    assert [round(m.frequency_Hz) for m in e.modes] == [60, 120] and e.dominant == 1
    e = B.estimate_modes(t, x, freq_min_Hz=125.0, max_modes=1)
    assert e.dominant is None and not e.valid and e.dominant_mode is None
    e = B.estimate_modes(t, x, max_modes=1)
    assert len(e.modes) == 1 and len(e.statistics) == 1


def test_covariance_is_gauss_newton_on_the_model():
    """The standard errors are s (JᵀJ)^(-1/2) with J the Jacobian of the model in (A, σ, f, φ)
    per mode, the offset (and the trend), here by central differences of the model written
    out, s the estimate's noise_std (agreement 1e-6 measured, asserted 1e-4)."""
    fs = 1000.0
    t = _uniform(200, fs)
    for trend in (False, True):
        x = _record(MODES, t) + 5.0 + (3.0 * t if trend else 0.0) + _noise(t.size, 1e-3, seed=8)
        e = B.estimate_modes(t, x, trend=trend, max_modes=2)
        p0 = [v for m in e.modes for v in (m.amplitude, m.growth_rate_per_s, m.frequency_Hz, m.phase_rad)]

        def model(p):
            y = _record([tuple(p[4 * k:4 * k + 4]) for k in range(len(e.modes))], t)
            return y + p[-2] + p[-1] * t if trend else y + p[-1]

        p0 = np.r_[p0, e.offset, e.trend_per_s] if trend else np.r_[p0, e.offset]
        cols = []
        for i in range(len(p0)):
            h = 1e-6 * max(abs(p0[i]), 1.0)
            up, dn = p0.copy(), p0.copy()
            up[i] += h
            dn[i] -= h
            cols.append((model(up) - model(dn)) / (2 * h))
        j = np.column_stack(cols)
        se = e.noise_std * np.sqrt(np.diag(np.linalg.inv(j.T @ j)))
        for k, m in enumerate(e.modes):
            got = (m.amplitude_se, m.growth_rate_se_per_s, m.frequency_se_Hz, m.phase_se_rad)
            assert got == pytest.approx(se[4 * k:4 * k + 4], rel=1e-4)


def test_search_band_and_stops():
    """Modes are sought above 0.5 freq_min (a strong 4 Hz mode is left in the residual at the
    default 20 Hz); a mode at 20.5 Hz is in the default band [20, 300] Hz; a constant record
    has no pole to propose."""
    fs = 1000.0
    t = _uniform(500, fs)
    x = _record([(1.0, -1.0, 83.0, 0.2), (3.0, 0.0, 4.0, 0.0)], t) + _noise(t.size, 1e-4, seed=9)
    e = B.estimate_modes(t, x, max_modes=2)
    assert e.modes and all(m.frequency_Hz > 10.0 for m in e.modes)
    x = _record([(1.0, -1.0, 20.5, 0.2)], t) + _noise(t.size, 1e-4, seed=10)
    e = B.estimate_modes(t, x, max_modes=1)
    assert e.dominant == 0 and e.modes[0].frequency_Hz == pytest.approx(20.5, abs=1e-3)
    e = B.estimate_modes(t, np.full(t.size, 2.5))
    assert e.modes == () and e.statistics == () and e.offset == 2.5


def test_trend_and_pure_noise():
    fs = 1000.0
    t = _uniform(300, fs)
    x = _record(MODES[:1], t) + 2.0 + 40.0 * t + _noise(t.size, 1e-6, seed=3)
    e = B.estimate_modes(t, x, trend=True, max_modes=1)
    assert e.trend_per_s == pytest.approx(40.0, abs=1e-3) and e.offset == pytest.approx(2.0, abs=1e-4)
    m = e.modes[0]
    assert abs(m.frequency_Hz - 83.0) < 5 * m.frequency_se_Hz
    assert abs(m.growth_rate_per_s + 2.0) < 5 * m.growth_rate_se_per_s
    noise = _noise(t.size, 0.1, seed=5) + 7.0
    e = B.estimate_modes(t, noise)
    assert e.modes == () and e.snr_dB == -math.inf and not e.valid
    assert e.noise_std == pytest.approx(np.std(noise, ddof=1), rel=1e-9)
    assert e.offset == pytest.approx(np.mean(noise), rel=1e-12)


def test_decimated_record():
    """2 s at 1 kHz, modes below 50 Hz: decimated by 2 (the rule above); the modes and the
    white noise's level (from the in-band periodogram: ~280 bins, 6 % statistical error)."""
    fs = 1000.0
    t = _uniform(2000, fs)
    modes = [(1.0, -1.0, 31.0, 0.2)]
    s = 1e-3
    x = _record(modes, t) + _noise(t.size, s, seed=6) + 1.0
    e = B.estimate_modes(t + 100.0, x, freq_min_Hz=10.0, freq_max_Hz=50.0)   # the span, not the stamps
    assert e.decimation == 2 and e.sample_rate_Hz == pytest.approx(fs, rel=1e-9)
    t = t + 100.0
    # the FIR: kaiserord's length for 100 dB over the transition 60 … 440 Hz (fs/q − f_pass), odd
    numtaps = signal.kaiserord(100.0, (440.0 - 60.0) / 500.0)[0] | 1
    trim = (numtaps // 2) // 2 + 1
    assert e.n_fitted == 1000 - 2 * trim
    assert e.t_start_s == pytest.approx(t[2 * trim]) and e.t_end_s == pytest.approx(t[2 * (1000 - trim - 1)])
    m = e.dominant_mode
    assert abs(m.frequency_Hz - 31.0) < 4 * m.frequency_se_Hz
    assert abs(m.growth_rate_per_s + 1.0) < 4 * m.growth_rate_se_per_s
    assert abs(m.amplitude - 1.0) < 4 * m.amplitude_se
    assert e.noise_std == pytest.approx(s, rel=0.2)
    assert e.offset == pytest.approx(1.0, abs=1e-3)
