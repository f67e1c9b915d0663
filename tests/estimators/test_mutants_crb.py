"""nip_twin/estimators/crb.py against a Fisher information built here: the tests behind its
mutation score (docs/RELIABILITY.md "Mutation testing").

The reference covariance is s² (JᵀJ)⁻¹ with J the central differences of the model (the module
docstring's x_n = c + Σ A e^{σu} cos(2πfu + φ)), written out again below, and numpy's inverse
(columns equilibrated; the problems are small and well conditioned: relative error of the
differences ~1e-9 measured, asserted at 1e-6). A bound referred to another time follows by the
delta method (the CRB of a function g(θ) is ∇g C ∇gᵀ): A(τ) = A e^{στ}, φ(τ) = φ + 2πfτ.

Function-scoped (no fixtures at all): mutmut maps a test to the functions called while it runs.
"""
import importlib
import math

import numpy as np
import pytest

# (the package exports the function crb under the module's name)
C = importlib.import_module("nip_twin.estimators.crb")

FS = 1000.0
MODES = np.array([[1.3, -2.0, 70.0, 0.3], [0.4, 1.5, 143.0, -1.1]])


def _x(u, theta, dc):
    """The model, from the module docstring (not from C.model)."""
    x = np.full_like(u, dc)
    for a, sig, f, ph in theta.reshape(-1, 4):
        x = x + a * np.exp(sig * u) * np.cos(2 * np.pi * f * u + ph)
    return x


def _ref_jacobian(u, modes, dc=True):
    theta = np.asarray(modes, float).ravel()
    cols = []
    for i, v in enumerate(theta):
        h = 1e-6 * max(1.0, abs(v))
        e = np.zeros_like(theta)
        e[i] = h
        cols.append((_x(u, theta + e, 0.0) - _x(u, theta - e, 0.0)) / (2 * h))
    if dc:
        cols.append(np.ones_like(u))
    return np.column_stack(cols)


def _ref_cov(u, modes, s, dc=True):
    j = _ref_jacobian(u, modes, dc)
    d = np.linalg.norm(j, axis=0)
    return s * s * np.linalg.inv((j / d).T @ (j / d)) / np.outer(d, d)


def test_fisher_information_is_jtj_over_the_noise_variance():
    u = np.arange(400) / FS
    s = 0.05
    f = C.fisher_information(u, MODES, s)
    j = _ref_jacobian(u, MODES)
    ref = j.T @ j / s**2
    assert f.shape == (9, 9)
    assert np.allclose(f, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())
    # without the offset and with the growth rates known: the rows and columns dropped
    fg = C.fisher_information(u, MODES, s, dc=False, growth=False)
    keep = [0, 2, 3, 4, 6, 7]
    assert np.allclose(fg, ref[np.ix_(keep, keep)], rtol=1e-6, atol=1e-6 * np.abs(ref).max())


def test_covariance_is_the_inverse_fisher_information():
    u = np.arange(400) / FS
    s = 0.05
    cov = C.covariance(u, MODES, s)
    ref = _ref_cov(u, MODES, s)
    sd = np.sqrt(np.diag(ref))
    assert np.allclose(cov / np.outer(sd, sd), ref / np.outer(sd, sd), atol=1e-6)
    # s² scaling: doubling the noise quadruples every entry (F⁻¹ = s² (JᵀJ)⁻¹)
    assert np.allclose(C.covariance(u, MODES, 2 * s), 4 * cov, rtol=1e-12, atol=0)


def test_crb_is_the_diagonal_per_mode():
    u = np.arange(400) / FS
    s = 0.05
    got = C.crb(u, MODES, s)
    sd = np.sqrt(np.diag(_ref_cov(u, MODES, s)))
    assert len(got) == 2
    for k, b in enumerate(got):
        assert [b.amplitude, b.growth_rate_per_s, b.frequency_Hz, b.phase_rad] == pytest.approx(
            sd[4 * k:4 * k + 4], rel=1e-6)
    # without the offset: the offset's column is gone (a smaller bound for what it correlated with)
    nodc = np.sqrt(np.diag(_ref_cov(u, MODES, s, dc=False)))
    b0 = C.crb(u, MODES, s, dc=False)[0]
    assert [b0.amplitude, b0.growth_rate_per_s, b0.frequency_Hz, b0.phase_rad] == pytest.approx(nodc[:4], rel=1e-6)


def test_crb_reference_time_by_the_delta_method():
    """Samples t = 2 s + n/fs; the bound of the amplitude and phase at t_ref = 2.1 s, from the
    covariance at t_ref = 2 s (the default, the first sample) carried by ∇A(τ), ∇φ(τ), τ = 0.1 s."""
    t = 2.0 + np.arange(400) / FS
    s = 0.05
    m0 = MODES[:1]                                  # referred to t = 2 s
    tau = 0.1
    cov = _ref_cov(t - 2.0, m0, s)
    a, sig, f, _ = m0[0]
    ga = np.array([math.exp(sig * tau), a * tau * math.exp(sig * tau), 0, 0, 0])
    gp = np.array([0, 0, 2 * np.pi * tau, 1, 0])
    m1 = m0.copy()
    m1[0, 0] *= math.exp(sig * tau)
    m1[0, 3] += 2 * np.pi * f * tau
    b = C.crb(t, m1, s, t_ref_s=2.0 + tau)[0]
    assert b.amplitude == pytest.approx(math.sqrt(ga @ cov @ ga), rel=1e-6)
    assert b.phase_rad == pytest.approx(math.sqrt(gp @ cov @ gp), rel=1e-6)
    assert b.frequency_Hz == pytest.approx(math.sqrt(cov[2, 2]), rel=1e-6)
    # default reference: the first sample, not t = 0
    d = C.crb(t, m0, s)[0]
    assert d.amplitude == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-6)


def test_singular_information_is_refused():
    u = np.arange(200) / FS
    zero = r"^the Fisher information is singular \(a parameter does not affect the samples\)$"
    with pytest.raises(ValueError, match=zero):
        C.covariance(u, [(0.0, 0.0, 80.0, 0.0)], 1.0)         # A = 0: every other column is 0
    with pytest.raises(ValueError, match=zero), np.errstate(over="ignore"):
        C.covariance(u, [(1.0, 1e6, 80.0, 0.0)], 1.0)         # e^{σu} overflows: not finite
    with pytest.raises(ValueError, match=r"^the Fisher information is singular \(modes not separable on these samples\)$"):
        C.covariance(u, [(1.0, 0.0, 80.0, 0.0), (1.0, 0.0, 80.0, 0.0)], 1.0)   # the same mode twice
    # two modes 1/T apart are separable: a bound, finite and positive
    ok = C.covariance(u, [(1.0, 0.0, 80.0, 0.0), (1.0, 0.0, 85.0, 0.0)], 1.0)
    assert np.all(np.isfinite(ok)) and np.all(np.diag(ok) > 0)


def test_singular_means_condition_above_1e13():
    """Columns e1, e1 + 1e-6 e2, e1 + d e3 (unit norm to 1e-12): the equilibrated condition
    number (numpy's SVD here) is ~1e15 at d = 1e-15 (refused) and ~1e12 at d = 1e-12 (inverted:
    finite)."""
    for d, singular in ((1e-15, True), (1e-12, False)):
        j = np.zeros((5, 3))
        j[0] = 1.0
        j[1, 1], j[2, 2] = 1e-6, d
        sv = np.linalg.svd(j / np.linalg.norm(j, axis=0), compute_uv=False)
        assert (sv[-1] / sv[0] < 1e-13) == singular
        if singular:
            with pytest.raises(ValueError, match="modes not separable"):
                C._inverse_normal(j)
        else:
            assert np.all(np.isfinite(C._inverse_normal(j)))


def test_defaults_and_integer_input():
    """model's offset and synthetic_record's default to 0, jacobian's offset column is on by
    default; integer times and modes are taken as floats (the offset 0.5 is kept, the amplitude
    at a time is A e^{στ}, not truncated)."""
    u = np.arange(6) / FS
    assert C.model(u, MODES) == pytest.approx(_x(u, MODES.ravel(), 0.0), rel=1e-14)
    assert C.jacobian(u, MODES).shape == (6, 9)
    ints = C.model(np.arange(3), [(2, 0, 1, 0)], dc=0.5)
    assert ints.dtype == np.float64 and ints == pytest.approx([2.5, 2.5, 2.5], rel=1e-14)
    t, x, s = C.synthetic_record(FS, 0.05, MODES, 20.0, seed=3)
    assert x - _x(t, MODES.ravel(), 0.0) == pytest.approx(s * np.random.default_rng(3).standard_normal(50), abs=1e-12)
    got = C.rms_over_crb(lambda t, x: (math.exp(-0.2) * 2 + 0.01, -2.0, 70.0), FS, 0.2, [(2, -2, 70, 0)], 20.0,
                         seeds=range(1), amplitude_at_s=0.1)
    assert got["n"] == 1 and math.isfinite(got["amplitude"]) and got["amplitude"] > 0


def test_modes_array_shapes():
    one = C.model(np.arange(5) / FS, (1.0, 0.0, 80.0, 0.0), dc=0.5)
    assert one.shape == (5,) and one[0] == pytest.approx(1.5, rel=1e-15)
    with pytest.raises(ValueError, match=r"got shape \(2, 2, 4\)"):
        C.model(np.arange(5) / FS, np.zeros((2, 2, 4)))
    with pytest.raises(ValueError, match=r"rows \(amplitude, growth_rate_per_s, frequency_Hz, phase_rad\); got shape \(1, 3\)"):
        C.crb(np.arange(5) / FS, [(1.0, 0.0, 80.0)], 1.0)


def test_undamped_closed_form_by_hand():
    """Rife & Boorstyn (the docstring's formulas) at N = 1000, fs = 1 kHz, A = 2, s = 0.1."""
    n, fs, a, s = 1000, 1000.0, 2.0, 0.1
    eta = a * a / (2 * s * s)
    b = C.undamped_crb(n, fs, a, s)
    assert b.frequency_Hz == pytest.approx(math.sqrt(12 * fs**2 / ((2 * math.pi) ** 2 * eta * n * (n * n - 1))), rel=1e-14)
    assert b.amplitude == pytest.approx(math.sqrt(2 * s * s / n), rel=1e-14)
    assert b.phase_rad == pytest.approx(math.sqrt(2 * (2 * n - 1) / (eta * n * (n + 1))), rel=1e-14)
    assert math.isnan(b.growth_rate_per_s)


def test_synthetic_record_noise_and_grid():
    """s = A₀ / sqrt(2 · 10^(SNR/10)) (A₀ = 1.3); t = n / fs for round(duration fs) samples; x − model is the
    seed's standard normal draw times s (numpy's default_rng, drawn here again)."""
    t, x, s = C.synthetic_record(FS, 0.2505, MODES, 20.0, seed=5, dc=0.3)
    assert s == pytest.approx(MODES[0, 0] / math.sqrt(2 * 100.0), rel=1e-14)
    assert t.size == 250 and t[0] == 0.0 and t[-1] == pytest.approx(249 / FS, rel=1e-15)
    w = np.random.default_rng(5).standard_normal(250)
    assert np.allclose(x - _x(t, MODES.ravel(), 0.3), s * w, rtol=0, atol=1e-12)


def _truth_plus(offset, calls=None):
    """A fit that returns the first mode's (A at 0, σ, f) plus ``offset``; None on the calls listed."""
    count = [0]

    def fit(t, x):
        count[0] += 1
        if calls and count[0] in calls:
            return None
        return MODES[0, 0] + offset[0], MODES[0, 1] + offset[1], MODES[0, 2] + offset[2]
    return fit


def test_rms_over_crb_records_carry_the_offset():
    """The records rms_over_crb gives the fit are synthetic_record's (times and values) with its
    dc and seeds."""
    seen = []
    C.rms_over_crb(lambda t, x: seen.append((t, x)) or None, FS, 0.1, MODES, 20.0, seeds=[2, 5], dc=0.3)
    for seed, (t, x) in zip((2, 5), seen):
        ref = C.synthetic_record(FS, 0.1, MODES, 20.0, seed, dc=0.3)
        assert t == pytest.approx(ref[0], rel=1e-15) and x == pytest.approx(ref[1], rel=1e-15)
    assert abs(np.mean(seen[0][1]) - 0.3) < 0.05
    seen.clear()
    C.rms_over_crb(lambda t, x: seen.append(x) or None, FS, 0.1, MODES, 20.0, seeds=[2])
    assert seen[0] == pytest.approx(C.synthetic_record(FS, 0.1, MODES, 20.0, 2)[1], rel=1e-15)


def test_rms_over_crb_of_a_known_error():
    """A fit off by a fixed (dA, dσ, df) has RMS error |d|: the ratios are |d| / the bound
    (the reference covariance above, all modes and the offset estimated, the whole record);
    the calls that return None are counted as missed and left out."""
    dur, snr = 0.3, 20.0
    off = (2e-3, -0.05, 0.01)
    r = C.rms_over_crb(_truth_plus(off, calls={2}), FS, dur, MODES, snr, seeds=range(4))
    assert r["missed"] == 1 and r["n"] == 3
    t = np.arange(300) / FS
    s = MODES[0, 0] / math.sqrt(2 * 100.0)
    sd = np.sqrt(np.diag(_ref_cov(t, MODES, s)))
    assert r["amplitude"] == pytest.approx(abs(off[0]) / sd[0], rel=1e-6)
    assert r["growth_rate_per_s"] == pytest.approx(abs(off[1]) / sd[1], rel=1e-6)
    assert r["frequency_Hz"] == pytest.approx(abs(off[2]) / sd[2], rel=1e-6)
    assert not any(k.startswith("window_") for k in r)


def test_rms_over_crb_amplitude_now_and_a_window():
    """amplitude_at_s = the last sample: the truth is A e^{σT} and the bound the delta-method
    one of A(T); window_s = (0.1, 0.25) s: the bound of the samples inside it alone (amplitude at T, the
    window's own covariance)."""
    dur, snr = 0.3, 20.0
    T = 0.299
    off = (1e-3, 0.02, -0.003)
    a0, sig = MODES[0, 0], MODES[0, 1]
    fit = _truth_plus((a0 * math.exp(sig * T) - a0 + off[0], off[1], off[2]))
    r = C.rms_over_crb(fit, FS, dur, MODES, snr, seeds=range(2), amplitude_at_s=T, window_s=(0.1, 0.25))
    s = MODES[0, 0] / math.sqrt(2 * 100.0)
    ga = np.zeros(9)
    ga[0], ga[1] = math.exp(sig * T), a0 * T * math.exp(sig * T)
    t = np.arange(300) / FS
    cov = _ref_cov(t, MODES, s)
    assert r["amplitude"] == pytest.approx(abs(off[0]) / math.sqrt(ga @ cov @ ga), rel=1e-6)
    assert r["frequency_Hz"] == pytest.approx(abs(off[2]) / math.sqrt(cov[2, 2]), rel=1e-6)
    sel = t[(t >= 0.1 - 1e-9) & (t <= 0.25 + 1e-9)]
    assert sel.size == 151
    cw = _ref_cov(sel, MODES, s)                     # referred to t = 0, as MODES are
    assert r["window_amplitude"] == pytest.approx(abs(off[0]) / math.sqrt(ga @ cw @ ga), rel=1e-6)
    assert r["window_growth_rate_per_s"] == pytest.approx(abs(off[1]) / math.sqrt(cw[1, 1]), rel=1e-6)
    assert r["window_frequency_Hz"] == pytest.approx(abs(off[2]) / math.sqrt(cw[2, 2]), rel=1e-6)
