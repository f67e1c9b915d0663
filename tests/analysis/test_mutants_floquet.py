"""nip_twin/analysis/floquet.py's helpers against their definitions: the tests behind its mutation
score beside the orbit tests (docs/RELIABILITY.md "Mutation testing").

Lagrange interpolation on q nodes is exact for polynomials of degree < q; the two-sided Fourier
coefficients of a trigonometric polynomial sampled on a grid are its coefficients; the
multipliers e^{λT} are listed once each with their conjugates, largest first.

The methods themselves against references that are not floquet.py's:

* the equilibrium as a constant "orbit" (zero coefficients, any period T < τ): the variational
  equation has constant coefficients, so its Floquet multipliers are e^{λT} of the
  characteristic roots λ (:func:`nip_twin.analysis.roots.rightmost_roots`, checked against
  Lambert W in tests/analysis/test_roots.py) and the Hill matrix's roots are those λ mod iω;
* a true periodic orbit has the trivial multiplier 1 (its time derivative solves the
  variational equation): in contact (0.8 δ0, K = 8) the monodromy's |μ_triv − 1| is 2.0e-6 at its
  96 RK4 steps (asserted 1e-5) and the Hill matrix's trivial exponent −5e-12 1/s; with 37 %
  contact loss (1.5 δ0, K = 32) the monodromy's is 7.8e-3 at 96 steps (the RK4 steps across the
  force's switch), 7.2e-4 at 384 (asserted 2e-3), and the Hill matrix's 7.3e-3 (its AFT grid:
  asserted 2e-2); there the two methods' multipliers agree (the real one to 0.9 %);
* the Hill matrix's derivative T′(λ) against a central difference of T(λ), and its blocks
  against the Fourier coefficients of the force's partials by central differences.

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import cmath
import math
import warnings

import numpy as np
import pytest

from nip_twin.analysis import floquet as FQ
from nip_twin.analysis.harmonic_balance import Orbit
from nip_twin.analysis.normal_form import normal_form
from nip_twin.analysis.orbits import orbit_at_amplitude
from nip_twin.analysis.roots import rightmost_roots
from nip_twin.model import first_order_system
from nip_twin.params import NipParameters

P = NipParameters.default().with_values(speed_mpm=480.0, hold="penetration").replace(thickness_m=1.0e-3)
#: the supercritical crossing near 1.0338 mm of P's family (tests/analysis/test_orbits.py EDGES)
EDGE_M = 1.0338e-3


@pytest.mark.parametrize("q", [2, 3, 4, 5, 6])
@pytest.mark.parametrize("frac", [0.0, 0.3, 0.99])
def test_lagrange_weights_interpolate_polynomials_exactly(q, frac):
    nodes, w = FQ._lagrange_weights(frac, q)
    assert nodes.dtype.kind == "i" and nodes.tolist() == list(range(-q // 2 + 1, q // 2 + 1))
    for deg in range(q):
        coef = np.random.default_rng(deg).standard_normal(deg + 1)
        assert np.dot(w, np.polyval(coef, nodes)) == pytest.approx(np.polyval(coef, frac), rel=1e-12, abs=1e-12)
    # degree q is not exact (unless at a node): the weights are the q-point ones
    if frac not in nodes:
        assert abs(np.dot(w, nodes.astype(float) ** q) - frac ** q) > 1e-6


def test_toeplitz_coefficients_of_a_trigonometric_polynomial():
    n_grid, n = 32, 4
    theta = 2 * np.pi * np.arange(n_grid) / n_grid
    g = {-3: 0.5 - 0.2j, -1: 1.5j, 0: 2.0, 2: -0.7 + 0.1j, 4: 0.25}
    values = sum(c * np.exp(1j * m * theta) for m, c in g.items())
    got = FQ._toeplitz_coeffs(values, n)
    assert got.shape == (2 * n + 1,)
    for m in range(-n, n + 1):
        assert got[m + n] == pytest.approx(g.get(m, 0.0), abs=1e-14)


def test_collect_lists_each_multiplier_once_largest_first():
    T = 0.01
    lams = [complex(-5.0, 300.0),            # a complex pair: μ and its conjugate
            complex(-20.0, 0.0),             # real
            complex(-5.0, 300.0) + 1e-9,     # the same as the first within 1e-7: dropped
            complex("nan"),                  # Newton did not converge: skipped
            complex(1.0, 0.0)]               # |μ| > 1
    out = FQ._collect(lams, T)
    mu = cmath.exp(complex(-5.0, 300.0) * T)
    expect = [cmath.exp(1.0 * T), mu, mu.conjugate(), math.exp(-20.0 * T)]
    assert len(out) == 4
    assert np.abs(out).tolist() == pytest.approx(sorted(np.abs(expect), reverse=True), rel=1e-12)
    for e in expect:
        assert np.min(np.abs(out - e)) < 1e-12
    # a root whose multiplier is real to 1e-9 is listed once
    out2 = FQ._collect([complex(-3.0, 1e-12)], T)
    assert len(out2) == 1
    # two multipliers 2e-7 apart are two
    out3 = FQ._collect([complex(-3.0, 0.0), complex(-3.0 + 2e-5, 0.0)], T)
    assert len(out3) == 2


def test_collect_real_test_and_distance_scale():
    T = 0.01
    # |μ| = 1e-3 with Im μ = 1e-7 (> 1e-9 |μ|): complex, listed with its conjugate 2e-7 away
    mu = 1e-3 * cmath.exp(1e-4j)
    out = FQ._collect([cmath.log(mu) / T], T)
    assert len(out) == 2 and np.min(np.abs(out - mu.conjugate())) < 1e-15
    # |μ| = 2: the distance below which two are one scales with |μ| (1.5e-7 < 1e-7 · 2)
    out = FQ._collect([math.log(2.0) / T, math.log(2.0 + 1.5e-7) / T], T)
    assert len(out) == 1 and out.dtype == complex
    assert FQ._collect([], T).shape == (0,)


# ---------------------------------------------------------------- the equilibrium as an orbit
def _roots(count=8):
    a0, a1 = first_order_system(P)
    return [r.value for r in rightmost_roots(a0, a1, P.delay_s, count=count)]


def _equilibrium(omega, k=4):
    """The equilibrium as an "orbit" of frequency ``omega`` [rad/s]: y ≡ 0."""
    return Orbit(params=P, parameter="thickness", coefficients=np.zeros(2 * k + 1), y_ref_m=P.penetration_m,
                 omega=omega, residual=0.0, harmonics=k)


def _exp_roots(roots, period):
    return np.array([cmath.exp(z * period) for r in roots for z in ((r, r.conjugate()) if r.imag else (r,))])


def _check_equilibrium_multipliers(orbit, roots, atol):
    mult, triv = FQ.monodromy_multipliers(orbit)
    ref = _exp_roots(roots, orbit.period_s)
    assert len(mult) == 12                                    # count = 12 nontrivial
    assert np.all(np.diff(np.abs(mult)) <= 0)                 # largest |μ| first
    both = np.r_[mult, triv]
    assert max(np.min(np.abs(ref - m)) for m in both) < atol
    # the 13 values are the 13 largest e^{λT}
    assert np.sort(np.abs(both))[::-1] == pytest.approx(np.sort(np.abs(ref))[::-1][:13], abs=atol)
    # the trivial one is the value nearest 1
    assert abs(triv - 1) == pytest.approx(np.min(np.abs(both - 1)), abs=0.0)
    return mult, triv


def test_monodromy_of_the_equilibrium_is_exp_of_the_roots():
    """e^{λT} of the 8 rightmost roots (and conjugates) at T = 2π/(1.1 Im λ_1), τ = 19.5 T:
    the 13 largest found to 3.6e-7 (the RK4 and interpolation error), asserted 1e-6."""
    roots = _roots()
    orb = _equilibrium(1.1 * roots[0].imag)
    mult, _ = _check_equilibrium_multipliers(orb, roots, 1e-6)
    # the steps are the ones asked for: RK4's error grows when they are halved
    ref = _exp_roots(roots, orb.period_s)
    half = FQ.monodromy_multipliers(orb, steps=48, count=6)[0]
    assert len(half) == 6
    err = [max(np.min(np.abs(ref - m)) for m in mm[:4]) for mm in (half, mult)]
    assert err[0] > 4 * err[1]


def test_monodromy_at_the_shortest_delay_it_accepts():
    """τ = (M + 2.5) steps: the stencil of the last stage reaches η(0) = ξ1(0) − ξ2(0) itself
    (the newest point, from the state rather than the history) and is accepted; τ = (M + 1.5)
    steps is refused. (At T ≈ τ, 96 steps are too coarse for multipliers to compare with e^{λT}:
    960 steps give 1.1e-4, 1920 steps 7e-6, seconds each; not asserted here.)"""
    m = 96
    mult, triv = FQ.monodromy_multipliers(_equilibrium(2 * math.pi * (m + 2.5) / (m * P.delay_s)))
    assert len(mult) == 12 and np.all(np.isfinite(mult)) and np.isfinite(triv)
    short = _equilibrium(2 * math.pi * (m + 1.5) / (m * P.delay_s))
    with pytest.raises(ValueError, match=r"delay τ = 0.216 s must exceed the period T = 0.21\d* s plus the stencil"):
        FQ.monodromy_multipliers(short)


def test_hill_newton_on_the_equilibrium():
    """Newton on det T(λ) of the constant orbit: the roots mod iω, Im folded into (−ω/2, ω/2];
    deflated by a root and its images j iω (|j| ≤ 3) it finds another root or NaN, never that
    root; an image 4 ω away is not deflated."""
    roots = _roots()
    omega = 1.1 * roots[0].imag
    hill = FQ.Hill(_equilibrium(omega))

    def fold(z):
        return z - 1j * omega * math.floor(z.imag / omega + 0.5)

    for r in roots[:4]:
        for n in (-1, 0, 2):
            lam = hill.newton(r + 1j * n * omega + 0.5)
            assert abs(lam - fold(r)) < 1e-9 * abs(r)
            assert -omega / 2 < lam.imag <= omega / 2
    r = roots[0]
    for n in (-3, -2, -1, 0, 1, 2, 3):
        lam = hill.newton(r + 1j * n * omega + 0.3, deflate=[r])
        assert not abs(lam - fold(r)) < 1e-6                  # NaN or another root
    assert abs(hill.newton(r + 4j * omega + 0.3, deflate=[r]) - fold(r)) < 1e-9 * abs(r)
    # started on a deflated root: no step to take, NaN (and no warning)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lam = hill.newton(r, deflate=[r])
    assert isinstance(lam, complex) and cmath.isnan(lam)


def test_floquet_exponents_one_each():
    """Three guesses: a root, one that its deflation sends to another root, and its image 4 ω
    away (not deflated: Newton lands on the root again, which is then dropped as known)."""
    roots = _roots()
    omega = 1.1 * roots[0].imag
    orb = _equilibrium(omega)
    r = roots[0]
    lams, _ = FQ.floquet_exponents(orb, [r, r - 1j * omega + 0.3, r + 4j * omega + 0.3])
    assert lams.dtype == complex and len(lams) == 2
    ref = [z - 1j * omega * math.floor(z.imag / omega + 0.5) for q in roots for z in (q, q.conjugate())]
    for lam in lams:
        assert min(abs(lam - z) for z in ref) < 1e-9 * abs(lam)
    assert abs(lams[0] - lams[1]) > 1.0


def test_hill_derivative_and_size():
    roots = _roots()
    hill = FQ.Hill(_equilibrium(1.1 * roots[0].imag))
    for lam in (roots[0], complex(-3.0, 40.0)):
        t, dt = hill.matrices(lam)
        h = 1e-4
        fd = (hill.matrices(lam + h)[0] - hill.matrices(lam - h)[0]) / (2 * h)
        assert np.max(np.abs(dt - fd)) < 1e-6 * np.max(np.abs(dt))
        fdi = (hill.matrices(lam + 1j * h)[0] - hill.matrices(lam - 1j * h)[0]) / (2j * h)
        assert np.max(np.abs(dt - fdi)) < 1e-6 * np.max(np.abs(dt))
    assert t.shape == (9, 9)                                  # K = 4 of the orbit
    assert FQ.Hill(_equilibrium(500.0), harmonics=2).matrices(0.0)[0].shape == (5, 5)


# ---------------------------------------------------------------- true orbits: the trivial multiplier
def _orbit(amplitude, k):
    hp = normal_form(P.replace(thickness_m=EDGE_M), EDGE_M)
    return orbit_at_amplitude(P, hp, amplitude, harmonics=k, floquet=False)[0], hp


def test_trivial_multiplier_in_contact():
    orb, _ = _orbit(0.8, 8)
    orb.measure()
    assert orb.contact_loss_fraction == 0.0
    _, triv = FQ.monodromy_multipliers(orb)
    assert abs(triv - 1) < 1e-5
    hill = FQ.Hill(orb)
    assert abs(hill.newton(0.0)) < 1e-8


def test_trivial_multiplier_with_contact_loss():
    """1.5 δ0, K = 32, 37 % of the period without contact. The monodromy at 384 steps: trivial
    multiplier 7.2e-4 from 1 (first-order convergence across the force's switch: 7.8e-3 at 96
    steps), asserted 2e-3; its real multiplier 1.0803 against the Hill matrix's 1.0708 (two
    methods, 0.9 % apart; 1.0932 at 96 steps), asserted 2 %; the complex pair agrees to 1e-7
    (asserted 1e-5). The Hill matrix's trivial multiplier is 7.3e-3 from 1 (its AFT grid of 512),
    asserted 2e-2."""
    orb, _ = _orbit(1.5, 32)
    orb.measure()
    assert orb.contact_loss_fraction > 0.3
    mono, triv = FQ.monodromy_multipliers(orb, steps=384)
    assert abs(triv - 1) < 2e-3
    hill = FQ.Hill(orb)
    lam0 = hill.newton(0.0)
    assert abs(cmath.exp(lam0 * orb.period_s) - 1) < 2e-2
    for m, tol in ((mono[0], 2e-2), (mono[1], 1e-5)):
        lam = hill.newton(cmath.log(m) / orb.period_s, deflate=[lam0])
        assert abs(cmath.exp(lam * orb.period_s) - m) < tol * abs(m)
    assert abs(mono[0].imag) < 1e-12 and abs(mono[0]) > 1.05          # real, unstable


def test_hill_blocks_are_the_partials_fourier_coefficients_on_the_orbits_grid():
    """Q's blocks â(k − j), b̂, ĉ are the Fourier coefficients of ∂N/∂δ, ∂N/∂δ_τ, ∂N/∂δ' on the
    orbit's AFT grid: here the partials by central differences of the contact force along
    Orbit.evaluate on 1024 points (3e-7 of the largest coefficient apart, asserted 1e-5; the
    same orbit on 512 points differs by 3e-4–1.6e-3: the grid is the orbit's)."""
    import dataclasses

    from nip_twin.model import contact_force, pack

    base, _ = _orbit(1.5, 32)
    orb = dataclasses.replace(base, grid=1024)
    hill = FQ.Hill(orb)
    k = (hill.qa.shape[0] - 1) // 2
    tn = np.arange(orb.grid) * orb.period_s / orb.grid
    p = orb.params
    d0, pv = p.penetration_m, pack(p)
    now, past = orb.evaluate(tn), orb.evaluate(tn - p.delay_s)
    args = [d0 + now["y"], d0 + past["y"], now["y_rate"]]
    active = contact_force(*args, pv) > 0
    for name, which, h in (("qa", 0, 1e-9 * d0), ("qb", 1, 1e-9 * d0), ("qc", 2, 1e-9)):
        up, down = list(args), list(args)
        up[which], down[which] = args[which] + h, args[which] - h
        g = np.where(active, (contact_force(*up, pv) - contact_force(*down, pv)) / (2 * h), 0.0)
        ref = np.fft.fft(g) / orb.grid
        want = np.array([ref[m % orb.grid] for m in range(-k, k + 1)])
        col = getattr(hill, name)[:, k]                          # Q[i, j] = ĝ(i − j)
        assert np.max(np.abs(col - want)) < 1e-5 * np.max(np.abs(want))


def test_hopf_guesses():
    """2 g2 r² (the normal form's nontrivial exponent), then the rightmost roots at the Hopf
    point without the critical one iω_c."""
    hp = normal_form(P.replace(thickness_m=EDGE_M), EDGE_M)
    pc = P.replace(thickness_m=hp.critical_thickness_m, speed_mps=hp.speed_mps)
    r = 3e-5
    g = FQ.hopf_guesses(pc, hp, r)
    assert len(g) == 6
    assert g[0] == 2 * hp.g2 * r * r
    a0, a1 = first_order_system(pc)
    roots = [q.value for q in rightmost_roots(a0, a1, pc.delay_s, count=6)]
    crit = 2j * math.pi * hp.chatter_frequency_Hz
    assert min(abs(q - crit) for q in roots) < 1e-6
    assert g[1:] == [q for q in roots if abs(q - crit) > 1e-3]
    assert len(FQ.hopf_guesses(pc, hp, r, count=3)) == 3


def test_floquet_multipliers_fall_back_to_the_monodromy():
    """With no exponent from the Hill matrix (no guess) the multipliers are the monodromy's, and
    the exponents their logarithms over T; one guess gives its multiplier pair only."""
    orb, _ = _orbit(0.8, 8)
    mult, triv, lams = FQ.floquet_multipliers(orb, guesses=[])
    mono, mtriv = FQ.monodromy_multipliers(orb)
    assert mult == pytest.approx(mono, abs=1e-12) and triv == pytest.approx(mtriv, abs=1e-12)
    assert np.exp(lams * orb.period_s) == pytest.approx(mono, rel=1e-12)
    # the default guesses: the 8 rightmost roots and 2 real ones, one exponent each but one (9;
    # count 6: 6, count 9: 10; regression values of this orbit, measured)
    assert len(FQ.floquet_multipliers(orb)[2]) == 9
    assert len(FQ.floquet_multipliers(orb, count=6)[2]) == 6
    one, triv1, lams1 = FQ.floquet_multipliers(orb, guesses=[mono_exponent(mono[0], orb.period_s)])
    assert len(lams1) == 1 and len(one) == 2
    assert np.min(np.abs(one - mono[0])) < 1e-4 and abs(triv1 - 1) < 1e-8


def mono_exponent(mu, period):
    return cmath.log(mu) / period
