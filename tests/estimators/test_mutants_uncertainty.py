"""nip_twin/estimators/uncertainty.py against quadrature and its docstring's formulas written out
again: the tests behind its mutation score (docs/RELIABILITY.md "Mutation testing").

The integrals J_k = ∫₀ᵀ aᵏ e^{−ra} da and the slope's variance factor are checked against
scipy.integrate.quad of their definitions (quad's error ~1e-14 here; asserted at 1e-9, 1e-6
where the closed form loses digits to cancellation just above the series' range |rT| < 1e-3:
(2 − e^{−x}(2 + 2x + x²))/r³ keeps ~1e-16/x³ ~ 1e-7 of its value at x = 1.1e-3). The envelope's
noise bandwidth B_A = fs/2 Σ h_A² is summed over the impulse response of its two first-order
sections (scipy.signal.lfilter), and StandardErrors' four formulas are the module docstring's,
evaluated here on stand-in filters with chosen constants.

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import integrate, signal

from nip_twin.estimators import uncertainty as U


def _quad(f, T):
    return integrate.quad(f, 0.0, T, epsabs=0, epsrel=1e-13, limit=200)[0]


@pytest.mark.parametrize("r, T, rel", [(2.0, 3.0, 1e-9), (-1.5, 0.5, 1e-9), (0.0, 2.0, 1e-12),
                                       (1e-5, 0.5, 1e-12), (1.8e-3, 0.5, 1e-9), (-1.8e-3, 0.5, 1e-9),
                                       (2.2e-3, 0.5, 1e-6), (0.5, 1.0, 1e-9)])
def test_moments_are_the_integrals(r, T, rel):
    """Both branches: the series (|rT| < 1e-3: 5e-6, 9e-4, −9e-4, 0) and the closed form
    (1.1e-3, 0.5, 6, −0.75)."""
    got = U._moments(r, T)
    for k in range(3):
        ref = _quad(lambda a: a ** k * math.exp(-r * a), T)
        assert float(got[k]) == pytest.approx(ref, rel=rel), k


def test_moments_take_arrays():
    j0, j1, j2 = U._moments(np.array([1.0, 0.0]), np.array([2.0, 2.0]))
    assert j0.shape == (2,)
    assert j0[1] == pytest.approx(2.0, rel=1e-15) and j1[1] == pytest.approx(2.0, rel=1e-15)
    assert j2[1] == pytest.approx(8.0 / 3.0, rel=1e-15)


def _factor_by_quadrature(age, tau, sigma):
    w = lambda a: math.exp(-a / tau)                     # noqa: E731
    abar = _quad(lambda a: w(a) * a, age) / _quad(w, age)
    num = _quad(lambda a: w(a) ** 2 * math.exp(2 * sigma * a) * (a - abar) ** 2, age)
    den = _quad(lambda a: w(a) * (a - abar) ** 2, age)
    return num / den ** 2


@pytest.mark.parametrize("age, tau, sigma", [(0.5, 0.5, 0.0), (2.0, 0.5, -1.0), (1.0, 0.3, 2.0),
                                             (3.0, 1.0, 0.4)])
def test_slope_variance_factor_is_its_definition(age, tau, sigma):
    assert float(U.slope_variance_factor(age, tau, sigma)) == pytest.approx(
        _factor_by_quadrature(age, tau, sigma), rel=1e-8)


def test_slope_variance_factor_long_window():
    """1/(4 τ³) for T → ∞ at σ = 0 (the docstring)."""
    tau = 0.5
    assert float(U.slope_variance_factor(200.0, tau, 0.0)) == pytest.approx(1 / (4 * tau ** 3), rel=1e-9)


FS = 2500.0


def _stand_ins(tau_a=0.02, rv=lambda age: 0.01 + 0 * np.asarray(age, dtype=float)):
    """An envelope of two first-order sections (λ = e^{−h/τ_A}) and a noise stage of chosen
    bandwidths; ``rv`` the floor's relative variance at an age."""
    h = 1.0 / FS
    lam = math.exp(-h / tau_a)
    env = SimpleNamespace(lam=lam, b=1.0 - lam, h=h)
    noise = SimpleNamespace(bandwidth_bp_Hz=37.0, bp_fourth_ratio=0.61, relative_variance_at=rv)
    return env, noise


def test_envelope_bandwidth_is_half_fs_times_the_squared_impulse_response():
    env, noise = _stand_ins()
    se = U.StandardErrors(FS, env, noise, growth_tau_s=0.5)
    imp = np.zeros(40000)
    imp[0] = 1.0
    one = [env.b], [1.0, -env.lam]
    hA = signal.lfilter(*one, signal.lfilter(*one, imp))
    assert se.envelope_bandwidth_Hz == pytest.approx(0.5 * FS * np.sum(hA ** 2), rel=1e-10)
    # ~ 1/(8 τ_A) (the docstring's approximation; h/τ_A = 0.02 here)
    assert se.envelope_bandwidth_Hz == pytest.approx(1 / (8 * 0.02), rel=0.05)


def test_amplitude_standard_error_formula():
    """se(A) = A sqrt(8 N0 (A_y² + N0 ∫|H|⁴) B_A + floor⁴ rv_n) / (2 A_y²), N0 = floor²/(2 B_bp);
    NaN where A_y² <= 0; the floor's relative variance read at the age given."""
    ages = []
    env, noise = _stand_ins(rv=lambda age: (ages.append(age), 0.04)[1])
    se = U.StandardErrors(FS, env, noise, growth_tau_s=0.5)
    a, floor2 = 2e-6, 1e-13
    ay2 = a * a - floor2
    n0 = floor2 / (2 * 37.0)
    ref = a * math.sqrt(8 * n0 * (ay2 + n0 * 0.61) * se.envelope_bandwidth_Hz + floor2 ** 2 * 0.04) / (2 * ay2)
    assert float(se.amplitude(a, ay2, floor2, 0.7)) == pytest.approx(ref, rel=1e-12)
    assert ages == [0.7]
    out = se.amplitude(np.array([a, a]), np.array([ay2, 0.0]), floor2, 0.7)
    assert out[0] == pytest.approx(ref, rel=1e-12) and math.isnan(out[1])
    assert math.isnan(float(se.amplitude(a, -1e-14, floor2, 0.7)))


def test_amplitude_with_growth_adds_the_correction():
    """se + |A k se(σ)|, k = 2h e/(1 − e), e = λ e^{−2σh}: added, not in quadrature."""
    env, noise = _stand_ins()
    se = U.StandardErrors(FS, env, noise, growth_tau_s=0.5)
    for sig, sg in ((3.0, 0.2), (-2.0, 0.5)):
        e = env.lam * math.exp(-2 * sig * env.h)
        k = 2 * env.h * e / (1 - e)
        assert float(se.amplitude_with_growth(1e-8, -2e-6, sig, sg)) == pytest.approx(
            1e-8 + 2e-6 * k * sg, rel=1e-12)


def test_frequency_standard_error_formula():
    """se_t² = max(floor²/2 / (A_y² (2πf)²), period variance / 2); se(f) = f² se_t sqrt(Q)/den."""
    env, noise = _stand_ins()
    se = U.StandardErrors(FS, env, noise, growth_tau_s=0.5)
    f, ay2, floor2, q = 83.0, 4e-12, 1e-13, 0.02
    st2 = 0.5 * floor2 / (ay2 * (2 * math.pi * f) ** 2)
    assert float(se.frequency(f, ay2, floor2, 0.0, q)) == pytest.approx(f * f * math.sqrt(st2 * q), rel=1e-12)
    # a wandering frequency: its period variance, halved, where larger
    pv = 4 * st2
    assert float(se.frequency(f, ay2, floor2, pv, q)) == pytest.approx(f * f * math.sqrt(0.5 * pv * q), rel=1e-12)
    assert math.isnan(float(se.frequency(f, 0.0, floor2, 0.0, q)))


def test_growth_standard_error_formula():
    """se(σ)² = S_L × the variance factor, S_L = N0 (A_y² + N0 ∫|H|⁴) / A_y⁴; σ NaN counts as 0;
    NaN for A_y² <= 0 or age <= 0."""
    env, noise = _stand_ins()
    tau_s = 0.5
    se = U.StandardErrors(FS, env, noise, growth_tau_s=tau_s)
    ay2, floor2 = 4e-12, 1e-13
    n0 = floor2 / (2 * 37.0)
    s_l = n0 * (ay2 + n0 * 0.61) / ay2 ** 2
    for age, sig in ((1.0, 0.0), (2.0, -1.0), (0.5, 1.5)):
        ref = math.sqrt(s_l * _factor_by_quadrature(age, tau_s, sig))
        assert float(se.growth(ay2, floor2, sig, age)) == pytest.approx(ref, rel=1e-8)
    assert float(se.growth(ay2, floor2, math.nan, 1.0)) == pytest.approx(
        math.sqrt(s_l * _factor_by_quadrature(1.0, tau_s, 0.0)), rel=1e-8)
    out = se.growth(np.array([ay2, 0.0, ay2]), floor2, 0.0, np.array([1.0, 1.0, 0.0]))
    assert math.isfinite(out[0]) and math.isnan(out[1]) and math.isnan(out[2])
