"""Tests of nip_twin.analysis.roots against independent references.

References: Lambert W (scipy.special.lambertw) for scalar equations
x' = a x + b x(t - tau), whose roots are lambda_k = a + W_k(b tau e^{-a tau}) / tau;
for the complex-scalar equation z' = mu z + b z(t - tau) (mu = a + i w0), written as a
real 2x2 system, lambda_k = mu + W_k(b tau e^{-mu tau}) / tau and their conjugates.
"""
import time

import numpy as np
import pytest
from scipy.special import lambertw

from nip_twin.analysis import roots as R

# Polished roots are exact to rounding (Newton converges quadratically; the residual
# sigma_min(Delta)/scale is ~1e-16), lambertw to ~1e-15 relative: 1e-10 relative
# leaves a large margin and still catches a wrong branch or a missed root (root
# spacings here are >= 1e-1).
ROOT_RTOL = 1e-10


def lambert_reference(a, b, tau, branches=80):
    """Roots with Im >= 0 of x' = a x + b x(t - tau) (real a, b) by Lambert W, sorted by
    real part descending."""
    x = b * tau * np.exp(-a * tau)
    lam = np.array([a + lambertw(x, k) / tau for k in range(-branches, branches + 1)])
    lam = lam[lam.imag >= -1e-14]
    lam = np.where(np.abs(lam.imag) < 1e-14, lam.real + 0j, lam)
    out = []
    for v in lam[np.argsort(-lam.real)]:
        if not any(abs(v - o) < 1e-9 * (1 + abs(o)) for o in out):
            out.append(v)
    return np.array(out)


def rotated_system(a, w0, b):
    """Real 2x2 form of z' = (a + i w0) z + b z(t - tau), state (Re z, Im z)."""
    return np.array([[a, -w0], [w0, a]]), b * np.eye(2)


def rotated_reference(a, w0, b, tau, branches=80):
    mu = a + 1j * w0
    lam = np.array([mu + lambertw(b * tau * np.exp(-mu * tau), k) / tau
                    for k in range(-branches, branches + 1)])
    lam = np.concatenate([lam, lam.conj()])
    lam = lam[lam.imag >= 0]
    return lam[np.argsort(-lam.real)]


def assert_roots_match(found, ref, count):
    vals = np.array([r.value for r in found])
    assert len(vals) == count
    for v, e in zip(vals, ref[:count]):
        assert abs(v - e) <= ROOT_RTOL * max(1.0, abs(e)), (v, e)


@pytest.mark.parametrize("a,b,tau,count", [
    (0.0, -1.0, 1.0, 6),      # x' = -x(t-1): rightmost -0.3181 +- 1.3372i
    (-0.5, -2.0, 1.0, 6),     # unstable pair
    (0.2, 0.3, 2.0, 4),       # real rightmost roots (W_0 and W_-1 real)
    (-1.0, -60.0, 0.5, 8),    # strong delay feedback
])
def test_scalar_lambert(a, b, tau, count):
    found = R.rightmost_roots([[a]], [[b]], tau, count)
    ref = lambert_reference(a, b, tau)
    assert_roots_match(found, ref, count)
    for r in found:
        assert r.residual < 1e-13
        assert r.imag >= 0


def test_scalar_many_roots_large_omega_tau():
    # 20 rightmost (upper half-plane) roots of x' = -x(t-1): Im tau up to ~ 120.
    found = R.rightmost_roots([[0.0]], [[-1.0]], 1.0, 20)
    ref = lambert_reference(0.0, -1.0, 1.0, branches=60)
    assert_roots_match(found, ref, 20)
    assert found[-1].imag * 1.0 > 110


def test_rightmost_at_omega_tau_110():
    # The application's scale: rightmost roots with Im * tau ~ 110.
    a, w0, b, tau = -1.0, 550.0, -8.0, 0.2
    A0, A1 = rotated_system(a, w0, b)
    res = R.rightmost_roots_result(A0, A1, tau, 6)
    ref = rotated_reference(a, w0, b, tau)
    assert_roots_match(res.roots, ref, 6)
    assert 105 < res.roots[0].imag * tau < 115
    assert res.roots[0].real > 0          # unstable: the reference says Re = 3.209...
    # the verified count right of sigma_cut agrees with the independent reference
    assert res.winding == sum(1 if x.imag == 0 else 2 for x in ref if x.real > res.sigma_cut)


def test_null_vectors_and_residual():
    a, w0, b, tau = -1.0, 550.0, -8.0, 0.2
    A0, A1 = rotated_system(a, w0, b)
    for r in R.rightmost_roots(A0, A1, tau, 4):
        D = R.characteristic_matrix(r.value, A0, A1, tau)
        scale = np.linalg.norm(D, 2) + abs(r.value)
        assert abs(np.linalg.norm(r.right) - 1) < 1e-14
        assert abs(np.linalg.norm(r.left) - 1) < 1e-14
        # a null vector of a matrix known to rounding: ||D v|| ~ eps ||D||
        assert np.linalg.norm(D @ r.right) < 1e-12 * scale
        assert np.linalg.norm(r.left.conj() @ D) < 1e-12 * scale
        assert r.residual < 1e-13


def test_too_few_nodes_raw_is_wrong_then_raise_or_converge():
    a, w0, b, tau = -1.0, 550.0, -8.0, 0.2
    A0, A1 = rotated_system(a, w0, b)
    ref = rotated_reference(a, w0, b, tau)
    # N = 20 resolves |lambda| tau / 2 <~ 20, far below 55: the raw rightmost eigenvalue
    # is wrong by O(1) -- it even has the wrong sign of the real part (the system is
    # unstable, Re = +3.21; the raw value says stable), with no warning.
    ev = R.collocation_eigenvalues(A0, A1, tau, 20)
    raw_rightmost = ev[np.argmax(ev.real)]
    assert raw_rightmost.real < 0 < ref[0].real
    assert abs(raw_rightmost - ref[0]) > 1.0
    # fixed N = 20: the verification fails -> raise, not warn
    with pytest.raises(R.NotConvergedError):
        R.rightmost_roots(A0, A1, tau, 6, n_nodes=20)
    # start at N = 20 but allow growth: converges by increasing N
    res = R.rightmost_roots_result(A0, A1, tau, 6, n_nodes=20, max_nodes=400)
    assert res.history[0][0] == 20 and res.n_nodes > 20
    assert res.history[0][1] != res.history[0][2]      # first attempt not verified
    assert_roots_match(res.roots, ref, 6)


def test_nodes_rule_covers_the_rightmost_imaginary_parts():
    # The automatic N resolves |lambda| tau / 2 of every reported root.
    a, w0, b, tau = -1.0, 550.0, -8.0, 0.2
    A0, A1 = rotated_system(a, w0, b)
    res = R.rightmost_roots_result(A0, A1, tau, 6)
    assert res.n_nodes >= max(abs(r.value) for r in res.roots) * tau / 2
    # and the spectral bound holds: every reported root is inside rho
    assert all(abs(r.value) <= res.rho for r in res.roots)


def test_newton_polish_from_perturbed_start():
    ref = lambert_reference(0.0, -1.0, 1.0)
    r = R.newton_polish(ref[1] + 0.05 - 0.03j, [[0.0]], [[-1.0]], 1.0)
    assert abs(r.value - ref[1]) <= ROOT_RTOL * abs(ref[1])


def test_root_derivative_against_lambert():
    # d lambda / d b for x' = a x + b x(t - tau): central difference of the Lambert W
    # root, step 1e-6 -> truncation error ~1e-12, rounding ~1e-10: compare at 1e-7.
    a, b, tau = -0.5, -2.0, 1.0
    r = R.rightmost_roots([[a]], [[b]], tau, 1)[0]
    h = 1e-6
    f = lambda bb: a + lambertw(bb * tau * np.exp(-a * tau), 0) / tau  # noqa: E731
    k = 0 if abs(f(b) - r.value) < 1e-9 else -1
    f = lambda bb: a + lambertw(bb * tau * np.exp(-a * tau), k) / tau  # noqa: E731
    fd = (f(b + h) - f(b - h)) / (2 * h)
    d = R.root_derivative(r, [[b]], tau, dA1=[[1.0]])
    assert abs(d - fd) < 1e-7 * abs(fd)
    # and w.r.t. tau
    g = lambda tt: a + lambertw(b * tt * np.exp(-a * tt), k) / tt  # noqa: E731
    fdt = (g(tau + h) - g(tau - h)) / (2 * h)
    dt = R.root_derivative(r, [[b]], tau, dtau=1.0)
    assert abs(dt - fdt) < 1e-7 * abs(fdt)


def test_second_order_conversion_determinant():
    # det(lambda I - A0 - A1 e) = det(lambda^2 M + lambda C + K - K_tau e) / det M
    rng = np.random.default_rng(1)
    M = np.diag([2.0, 3.0])
    C = np.array([[0.3, -0.1], [-0.1, 0.2]])
    K = np.array([[5.0, -1.0], [-1.0, 4.0]])
    Kt = np.array([[0.5, -0.5], [-0.5, 0.5]])
    tau = 0.7
    A0, A1 = R.second_order_to_first_order(M, C, K, Kt)
    for lam in rng.normal(size=5) + 1j * rng.normal(size=5) * 3:
        lhs = np.linalg.det(R.characteristic_matrix(lam, A0, A1, tau))
        rhs = np.linalg.det(lam**2 * M + lam * C + K - Kt * np.exp(-lam * tau)) / np.linalg.det(M)
        assert abs(lhs - rhs) < 1e-12 * abs(rhs)


def test_winding_count_lambert():
    # number of roots (with conjugates) right of sigma from the Lambert reference
    ref = lambert_reference(0.0, -1.0, 1.0, branches=60)
    for sigma in (-0.5, -1.7, -2.9):
        expected = sum(1 if v.imag == 0 else 2 for v in ref if v.real > sigma)
        rho = R.spectral_bound([[0.0]], [[-1.0]], 1.0, sigma)
        assert R.winding_count([[0.0]], [[-1.0]], 1.0, sigma, rho) == expected


def _four_dim_nip_like():
    """Two rolls coupled by a delayed contact: M x'' + C x' + K x = K_tau x(t - tau)."""
    m1, m2 = 1500.0, 1200.0
    k1, k2 = 2.0e8, 1.6e8
    c1, c2 = 2 * 0.02 * np.sqrt(k1 * m1), 2 * 0.02 * np.sqrt(k2 * m2)
    kc, ce = 1.0e8, 0.3
    S = np.array([[1.0, -1.0], [-1.0, 1.0]])
    return R.second_order_to_first_order(np.diag([m1, m2]), np.diag([c1, c2]),
                                         np.diag([k1, k2]) + kc * S, kc * ce * S), 0.2


def _mp_root(lam0, tau):
    """The root of the closed-form determinant of _four_dim_nip_like nearest lam0 (mpmath, 30 digits)."""
    import mpmath as mp

    mp.mp.dps = 30
    m1, m2 = mp.mpf(1500), mp.mpf(1200)
    k1, k2 = mp.mpf("2.0e8"), mp.mpf("1.6e8")
    c1, c2 = 2 * mp.mpf("0.02") * mp.sqrt(k1 * m1), 2 * mp.mpf("0.02") * mp.sqrt(k2 * m2)
    kc, ce = mp.mpf("1.0e8"), mp.mpf("0.3")

    def det(lam):
        g = kc * (1 - ce * mp.exp(-lam * tau))       # the delayed contact spring on y = x1 − x2
        return ((m1 * lam**2 + c1 * lam + k1 + g) * (m2 * lam**2 + c2 * lam + k2 + g) - g**2) / (m1 * m2 * lam**4)

    return mp.findroot(det, mp.mpc(lam0), tol=mp.mpf(10) ** -40)


def test_four_dim_consistency_and_timing():
    (A0, A1), tau = _four_dim_nip_like()
    t0 = time.perf_counter()
    res = R.rightmost_roots_result(A0, A1, tau, 4)
    elapsed = time.perf_counter() - t0
    lam = res.roots[0].value
    assert 100 < lam.imag * tau < 115                 # omega tau ~ 110 regime
    # independent check: each root is a zero of the second-order characteristic determinant
    # det(λ²M + λC + K − K_τ e^{−λτ}), written out for the 2x2 case and solved by mpmath's
    # secant at 30 digits from the reported root (not the code's residual)
    for r in res.roots:
        exact = _mp_root(r.value, tau)
        assert abs(complex(exact) - r.value) < 1e-12 * abs(r.value), (r.value, exact)
    # a larger fixed N gives the same roots
    res2 = R.rightmost_roots_result(A0, A1, tau, 4, n_nodes=2 * res.n_nodes)
    for x, y in zip(res.roots, res2.roots):
        assert abs(x.value - y.value) < ROOT_RTOL * abs(y.value)
    # generous bound: the shared CI machine is noisy (typically ~0.06 s single-threaded)
    assert elapsed < 2.0


@pytest.mark.parametrize("verify", ["refine", "both"])
def test_refine_verification(verify):
    a, w0, b, tau = -1.0, 550.0, -8.0, 0.2
    A0, A1 = rotated_system(a, w0, b)
    ref = rotated_reference(a, w0, b, tau)
    res = R.rightmost_roots_result(A0, A1, tau, 6, verify=verify)
    assert_roots_match(res.roots, ref, 6)
    assert any(h[1] == "agree" for h in res.history)
    # too few nodes, fixed: the refined discretisation disagrees -> raise
    with pytest.raises(R.NotConvergedError):
        R.rightmost_roots(A0, A1, tau, 6, n_nodes=20, verify="refine")
    res = R.rightmost_roots_result(A0, A1, tau, 6, n_nodes=20, max_nodes=400, verify=verify)
    assert res.n_nodes > 20
    assert_roots_match(res.roots, ref, 6)


def test_no_delay_coupling_finite_spectrum():
    # A1 = 0: the roots are the n eigenvalues of A0 only; asking for more returns those,
    # verified by the winding count (no other roots right of the cut).
    A0 = np.array([[-1.0, 5.0], [-5.0, -1.0]])
    rts = R.rightmost_roots(A0, np.zeros((2, 2)), 0.3, 4)
    assert len(rts) == 1
    assert abs(rts[0].value - (-1 + 5j)) < 1e-12 * 5


def test_reduced_collocation_same_spectrum():
    # reduced (n + r N, rank A1 = 1 here) vs standard n (N+1) discretisation: every
    # reduced eigenvalue is an eigenvalue of the standard one (dense eig of a
    # non-normal matrix: agreement to ~1e-9 relative is what rounding allows here).
    (A0, A1), tau = _four_dim_nip_like()
    full = R.collocation_eigenvalues(A0, A1, tau, 60, reduced=False)
    red = R.collocation_eigenvalues(A0, A1, tau, 60, reduced=True)
    assert red.size == 4 + 60 and full.size == 4 * 61
    top = red[np.argsort(-red.real)][:20]
    for x in top:
        assert np.min(np.abs(full - x)) < 1e-9 * abs(x)


def test_four_dim_dense_against_lambert():
    # two rotated blocks (omega0 tau = 110 and 90) mixed by a dense similarity T, so A0 and
    # A1 are full, non-normal 4x4 matrices with Lambert-W roots.
    tau = 0.2
    blocks = [(-1.0, 550.0, -8.0), (-0.5, 450.0, -3.0)]
    T = np.array([[1.0, 0.3, -0.2, 0.5], [0.1, 1.0, 0.4, -0.3],
                  [0.2, -0.6, 1.0, 0.1], [-0.4, 0.2, 0.3, 1.0]])
    Ti = np.linalg.inv(T)
    B0 = np.zeros((4, 4)); B1 = np.zeros((4, 4))
    ref = []
    for i, (a, w0, b) in enumerate(blocks):
        X0, X1 = rotated_system(a, w0, b)
        B0[2 * i:2 * i + 2, 2 * i:2 * i + 2] = X0
        B1[2 * i:2 * i + 2, 2 * i:2 * i + 2] = X1
        ref.append(rotated_reference(a, w0, b, tau))
    ref = np.concatenate(ref)
    ref = ref[np.argsort(-ref.real)]
    A0, A1 = T @ B0 @ Ti, T @ B1 @ Ti
    res = R.rightmost_roots_result(A0, A1, tau, 8, verify="both")
    assert_roots_match(res.roots, ref, 8)


def test_multiple_roots_raise_quickly():
    # two identical decoupled scalar equations: every root is double. The winding number
    # counts 2, Newton on det converges only linearly to ~sqrt(eps): not supported, and
    # the function must say so (raise) instead of refining to max_nodes.
    t0 = time.perf_counter()
    with pytest.raises(R.NotConvergedError, match="multiple root"):
        R.rightmost_roots(np.diag([-0.5, -0.5]), np.diag([-2.0, -2.0]), 1.0, 3)
    assert time.perf_counter() - t0 < 5.0
