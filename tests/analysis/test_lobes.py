"""Tests of nip_twin.analysis.lobes (D-subdivision of m y'' + c y' + k y - K y(t-tau) = 0),
cross-checked against the spectral root finder (nip_twin.analysis.roots) and the
closed-form turning-chatter lobes (m y'' + c y' + k y = -w (y - y(t - tau)))."""
import time

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from nip_twin.analysis import lobes as L
from nip_twin.analysis import roots as R

# application scale: omega_n = 2 pi 80 rad/s, tau ~ 0.2 s -> omega tau ~ 100
M_ = 1000.0
WN = 2 * np.pi * 80.0
K_ = M_ * WN**2
ZETA = 0.02
C_ = 2 * ZETA * np.sqrt(K_ * M_)


def first_order(m, c, k, K):
    return R.second_order_to_first_order(m, c, k, K)


def test_boundary_curves_are_roots():
    # On (tau_j(omega), K(omega)) the characteristic function vanishes at i omega:
    # |f| / (k + m omega^2 + K) at rounding level (1e-12 leaves margin for the
    # exp(-i omega tau) with omega tau ~ 100, whose argument has error ~ 100 eps).
    omega = np.linspace(0.2 * WN, 1.8 * WN, 101)
    K, tau = L.lobe_curves(M_, C_, K_, omega, range(1, 25))
    f = L.characteristic_function(1j * omega[None, :], M_, C_, K_, K[None, :], tau)
    scale = K_ + M_ * omega**2 + K
    ok = tau > 0
    assert np.all(np.abs(f[ok]) / np.broadcast_to(scale, f.shape)[ok] < 1e-12)


@pytest.mark.parametrize("zeta", [0.01, 0.2, 0.6, 0.75, 1.2])
def test_min_unstable_stiffness_closed_form(zeta):
    m, k = 2.0, 50.0
    c = 2 * zeta * np.sqrt(k * m)
    Kmin, wmin = L.min_unstable_stiffness(m, c, k)
    # independent: numerical minimum of K(omega) over omega >= 0, capped by k (divergence)
    wn = np.sqrt(k / m)
    res = minimize_scalar(lambda w: L.boundary_stiffness(w, m, c, k), bounds=(0, 3 * wn),
                          method="bounded", options=dict(xatol=1e-12))
    expected = min(res.fun, k)
    # a numerical minimum value is accurate to ~eps in K but only ~sqrt(eps) in omega
    # (K is flat there): 1e-9 in K, 1e-5 in omega
    assert abs(Kmin - expected) < 1e-9 * k
    if zeta < 1 / np.sqrt(2):
        assert abs(Kmin - 2 * zeta * k * np.sqrt(1 - zeta**2)) < 1e-12 * k
        assert abs(wmin - res.x) < 1e-5 * wn
    else:
        assert Kmin == k and wmin == 0.0


def test_critical_stiffness_vs_all_lobes():
    # brute force: min over lobes 1..60 of K_j(tau), and k
    tau = np.linspace(0.15, 0.25, 301)
    cs = L.critical_stiffness(M_, C_, K_, tau)
    Kj, wj = L.lobe_stiffness(tau[:, None], np.arange(1, 61), M_, C_, K_)
    brute = np.minimum(Kj.min(axis=1), K_)
    assert np.allclose(cs.K, brute, rtol=1e-12, atol=0)
    i = np.argmin(Kj, axis=1)
    assert np.array_equal(cs.lobe, i + 1)
    assert np.allclose(cs.omega, wj[np.arange(tau.size), i], rtol=1e-12)
    # lobe number ~ number of chatter periods per delay (omega* tau / 2 pi, 12..20 here;
    # phi adds less than half a period), and K_crit >= K_min everywhere
    Kmin, wstar = L.min_unstable_stiffness(M_, C_, K_)
    assert np.all(np.abs(cs.lobe - wstar * tau / (2 * np.pi)) <= 1.5)
    assert np.all(cs.K >= Kmin * (1 - 1e-12))


def test_critical_stiffness_overdamped_is_divergence():
    cs = L.critical_stiffness(1.0, 2.0, 1.0, np.array([0.5, 3.0, 30.0]))   # zeta = 1
    assert np.all(cs.K == 1.0) and np.all(cs.lobe == 0) and np.all(cs.omega == 0)


@pytest.mark.parametrize("tau", [0.1987, 0.2033, 0.2116, 0.2160])
def test_spectral_on_boundary_and_sign_flip(tau):
    # 2-dim first-order form against the D-subdivision boundary, omega tau ~ 100
    cs = L.critical_stiffness(M_, C_, K_, tau)
    Kc, wc = float(cs.K), float(cs.omega)
    A0, A1 = first_order(M_, C_, K_, Kc)
    lam = R.rightmost_roots(A0, A1, tau, 2)[0].value
    # K_crit comes from omega_j solved to xrtol 1e-13 and Re lambda is Lipschitz in K
    # (|d lambda/dK| |K| / |lambda| ~ 0.1 here), so |Re| <~ 1e-14 |lambda| is expected
    # (observed ~1e-17); 1e-10 leaves margin and is tighter than the 1e-8 asked for.
    assert abs(lam.real) < 1e-10 * abs(lam)
    assert abs(lam.imag - wc) < 1e-10 * wc
    assert 90 < wc * tau < 120
    for factor, sign in ((1 - 1e-3, -1), (1 + 1e-3, +1)):
        A0, A1 = first_order(M_, C_, K_, Kc * factor)
        rts = R.rightmost_roots(A0, A1, tau, 3)
        assert np.sign(rts[0].real) == sign
        # near a lobe intersection (0.2033 here) a 0.1 % step crosses two lobes: compare
        # the count with the spectral one instead of assuming 2
        n = L.unstable_root_count(M_, C_, K_, Kc * factor, tau)
        assert n == sum(r.multiplicity_with_conjugate for r in rts if r.real > 0)
        assert (n == 0) == (sign < 0)


def test_unstable_count_closed_form_vs_lobe_table():
    rng = np.random.default_rng(7)
    tau = rng.uniform(0.05, 0.4, 2000)
    K = rng.uniform(0, 1.3 * K_, 2000)
    n = L.unstable_root_count(M_, C_, K_, K, tau)
    Kj, _ = L.lobe_stiffness(tau[:, None], np.arange(1, 80), M_, C_, K_)
    assert L.max_lobe(tau, M_, C_, K_, K.max()) < 80
    brute = 2 * np.sum(Kj < K[:, None], axis=1) + (K > K_)
    assert np.array_equal(n, brute)


def test_random_cross_check_spectral_vs_dsubdivision():
    # seeded random chatter sets; classification and number of unstable roots agree.
    rng = np.random.default_rng(20261212)
    checked = 0
    for _ in range(40):
        m = 10 ** rng.uniform(-1, 3)
        wn = 10 ** rng.uniform(0, 3)
        k = m * wn**2
        zeta = 10 ** rng.uniform(-2.5, -0.5)
        c = 2 * zeta * np.sqrt(k * m)
        tau = rng.uniform(2, 110) / wn          # omega_n tau in [2, 110]
        K = rng.uniform(0.0, 0.4) * k
        Kc = float(L.critical_stiffness(m, c, k, tau).K)
        if abs(K / Kc - 1) < 1e-3:
            continue                             # too close to the boundary to classify
        n = int(L.unstable_root_count(m, c, k, K, tau))
        A0, A1 = first_order(m, c, k, K)
        rts = R.rightmost_roots(A0, A1, tau, n // 2 + 2)
        n_spec = sum(r.multiplicity_with_conjugate for r in rts if r.real > 0)
        assert n_spec == n, (m, c, k, K, tau)
        assert (rts[0].real < 0) == (K < Kc)
        checked += 1
    assert checked >= 35


# ----------------------------------------------------------------------------
# turning chatter: m y'' + c y' + k y = -w (y - y(t - tau)), i.e. k_eff = k + w, K = w
# closed forms (derived independently of lobes.py):
#   G(i w) = 1 / (k - m w^2 + i c w);  w_lim(omega) = -1 / (2 Re G),  omega > omega_n;
#   omega tau = 2 pi n + pi + 2 arg G   (arg G in (-pi, -pi/2));
#   w_min = 2 zeta k (1 + zeta) at omega = omega_n sqrt(1 + 2 zeta).
# ----------------------------------------------------------------------------
def turning_closed_form(omega, m, c, k, n):
    G = 1.0 / (k - m * omega**2 + 1j * c * omega)
    w = -1.0 / (2.0 * G.real)
    tau = (2 * np.pi * n + np.pi + 2 * np.angle(G)) / omega
    return w, tau


def test_turning_lobes_closed_form_minimum():
    m, k, zeta = 1.0, 1.0e4, 0.03
    c = 2 * zeta * np.sqrt(k * m)
    wn = np.sqrt(k / m)
    w_min = 2 * zeta * k * (1 + zeta)
    w_star = wn * np.sqrt(1 + 2 * zeta)
    wl, tl = turning_closed_form(w_star, m, c, k, 17)
    assert abs(wl - w_min) < 1e-12 * w_min
    # crossings in the width p = w at this tau: the first one is w_min at omega*
    cr, n0 = L.crossings(lambda p: (m, c, k + p, p, tl), 1e-3 * w_min, 2 * w_min, n_grid=200)
    assert n0 == 0
    # the crossing p solves e(p) = 0 with a transversal sign change (bracketing, xrtol
    # 1e-14), and omega follows from the phase equation: both to ~1e-15 (observed 1e-15)
    assert abs(cr[0].p - w_min) < 1e-11 * w_min
    assert abs(cr[0].omega - w_star) < 1e-11 * w_star
    assert cr[0].direction == 1
    # spectral: on the boundary and stable just below for many delays
    A0, A1 = first_order(m, c, k + w_min, w_min)
    lam = R.rightmost_roots(A0, A1, tl, 1)[0].value
    assert abs(lam.real) < 1e-10 * abs(lam) and abs(lam.imag - w_star) < 1e-10 * w_star
    for tau in np.linspace(0.5, 12.0, 9) / wn * 10:
        A0, A1 = first_order(m, c, k + 0.99 * w_min, 0.99 * w_min)
        assert R.rightmost_roots(A0, A1, tau, 1)[0].real < 0


def test_turning_lobes_frequency_tau_relation():
    # points of the closed-form lobes are on the D-subdivision boundary of k_eff = k + w
    m, k, zeta = 1.0, 1.0e4, 0.03
    c = 2 * zeta * np.sqrt(k * m)
    wn = np.sqrt(k / m)
    for omega in wn * np.array([1.01, 1.05, 1.1, 1.3]):
        for n in (1, 5, 17):
            w, tau = turning_closed_form(omega, m, c, k, n)
            f = L.characteristic_function(1j * omega, m, c, k + w, w, tau)
            # rounding of exp(-i omega tau) (omega tau up to ~110) ~ 1e-14 relative
            assert abs(f) < 1e-11 * (k + w)
            # the lobes module gives the same crossing, as the width varies
            cr, _ = L.crossings(lambda p: (m, c, k + p, p, tau), 0.5 * w, 1.5 * w, n_grid=300)
            hit = [x for x in cr if abs(x.p - w) < 1e-8 * w]
            assert len(hit) == 1 and abs(hit[0].omega - omega) < 1e-8 * omega


def test_crossings_several_with_directions():
    # delay as the parameter at fixed K (speed sweep): the line tau enters and leaves
    # lobes, so crossings of both directions, counted and checked at every crossing.
    K = 0.06 * K_
    cr, n0 = L.crossings(lambda p: (M_, C_, K_, K, p), 0.18, 0.23, n_grid=2000)
    assert len(cr) >= 6
    dirs = {x.direction for x in cr}
    assert dirs == {1, -1}
    for x in cr:
        # on the boundary (rounding of exp(-i omega tau), omega tau ~ 110: ~1e-14 K)
        f = L.characteristic_function(1j * x.omega, M_, C_, K_, K, x.p)
        assert abs(f) < 1e-11 * K_
        # implicit-differentiation direction agrees with the change of the root count
        assert np.sign(x.dre_dp) == x.direction
        assert x.count_after - x.count_before == 2 * x.direction
        below = L.unstable_root_count(M_, C_, K_, K, x.p - 1e-7)
        above = L.unstable_root_count(M_, C_, K_, K, x.p + 1e-7)
        assert (below, above) == (x.count_before, x.count_after)
        # and the spectral root at the crossing moves with d Re lambda / d tau = dre_dp
        # (it need not be the rightmost one when other roots are already unstable)
        A0, A1 = first_order(M_, C_, K_, K)
        rts = R.rightmost_roots(A0, A1, x.p, max(x.count_before, x.count_after) // 2 + 1)
        r = min(rts, key=lambda q: abs(q.value - 1j * x.omega))
        assert abs(r.real) < 1e-10 * x.omega
        assert abs(r.imag - x.omega) < 1e-10 * x.omega
        # two analytic formulas (scalar f vs null vectors of the 2x2 Delta); rounding of
        # exp(-i omega tau) at omega tau ~ 100 gives ~1e-13 (observed 3e-11 from the
        # root's position error); 1e-9
        d = R.root_derivative(r, A1, x.p, dtau=1.0)
        assert abs(d.real - x.dre_dp) < 1e-9 * abs(x.dre_dp)


def test_crossings_all_coefficients_vary():
    # like the nip's thickness parameter h: c, k and K all depend on p; derivatives
    # given analytically vs finite differences; count at p_lo from the closed form.
    c_nip, kc0, ce, tau = 0.02 * C_, 0.5 * K_, 0.15, 0.2033

    def coeffs(h):
        return (M_, C_ + 2 * h * c_nip, K_ + 2 * kc0 * h, 2 * kc0 * h * ce, tau)

    def dcoeffs(h):
        z = np.zeros_like(np.asarray(h, float))
        return (z, 2 * c_nip + z, 2 * kc0 + z, 2 * kc0 * ce + z, z)

    cr_a, n0 = L.crossings(coeffs, 0.05, 3.0, n_grid=600, dcoeffs=dcoeffs)
    cr_n, _ = L.crossings(coeffs, 0.05, 3.0, n_grid=600)
    assert len(cr_a) >= 1 and len(cr_a) == len(cr_n)
    assert n0 == L.unstable_root_count(*coeffs(0.05))
    for a, b in zip(cr_a, cr_n):
        assert abs(a.p - b.p) < 1e-12 * 3.0
        assert abs(a.dre_dp - b.dre_dp) < 1e-5 * abs(a.dre_dp)   # central difference O(h^2)
        assert np.sign(a.dre_dp) == a.direction
        assert a.count_after - a.count_before == 2 * a.direction
    # stripes: stabilising and destabilising crossings alternate in this range
    assert {a.direction for a in cr_a} == {1, -1}
    for a in cr_a:
        if a.p > 1.0:        # spectral check of the first ones only (runtime)
            break
        m, c, k, K, t = coeffs(a.p)
        A0, A1 = first_order(m, c, k, K)
        rts = R.rightmost_roots(A0, A1, t, max(a.count_before, a.count_after) // 2 + 1)
        r = min(rts, key=lambda q: abs(q.value - 1j * a.omega))
        assert abs(r.real) < 1e-10 * a.omega and abs(r.imag - a.omega) < 1e-10 * a.omega


def test_chart_speed():
    # 200 x 200 (delay x delayed stiffness) classification; generous wall-clock bound
    # because the test machine is shared (typically ~10 ms).
    tau = np.linspace(0.19, 0.22, 200)
    K = np.linspace(0.0, 0.2 * K_, 200)
    t0 = time.perf_counter()
    n = L.unstable_root_count(M_, C_, K_, K[:, None], tau[None, :])
    cs = L.critical_stiffness(M_, C_, K_, tau)
    elapsed = time.perf_counter() - t0
    assert n.shape == (200, 200)
    assert np.array_equal(n == 0, K[:, None] < cs.K[None, :])
    assert elapsed < 2.0
