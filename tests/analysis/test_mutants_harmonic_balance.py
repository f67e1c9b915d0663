"""nip_twin/analysis/harmonic_balance.py against its definitions, on small problems: the tests
behind its mutation score beside the orbit tests (docs/RELIABILITY.md "Mutation testing").

References: the Fourier series u(θ) = c₀ + Σ a_k cos kθ + b_k sin kθ evaluated term by term;
the rolls' dynamic stiffness P_i(s) = m_i s² + c_i s + k_i and D = P1 P2 / (P1 + P2);
central differences of the residual for its Jacobian (step 1e-6 of each unknown's scale:
~1e-9 relative error measured, asserted at 1e-6); the roll equations P1 X1 = −P2 X2 = P1 P2 Y /
(P1 + P2) harmonic by harmonic; the orbit's direct time evaluation against its FFT sampling.
The coefficients here are chosen, not solved: every function below holds for any c.

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import math

import numpy as np
import pytest

from nip_twin.analysis import harmonic_balance as HB
from nip_twin.model import contact_force, pack
from nip_twin.params import NipParameters

P = NipParameters.default().with_values(speed_mpm=480.0, hold="penetration").replace(thickness_m=1.0e-3)
K = 4


def _bal(k=K, grid=None):
    return HB.Balance(P, "thickness", k, P.penetration_m, P.static_force_N, 0.1 * P.thickness_m, grid)


def _c(k=K, seed=0, size=0.3):
    c = size * np.random.default_rng(seed).standard_normal(2 * k + 1) / np.r_[1.0, np.repeat(np.arange(1, k + 1), 2)]
    c[0] = 0.05
    return c


def _u(c, theta):
    """c₀ + Σ a_k cos kθ + b_k sin kθ, term by term."""
    out = np.full_like(theta, c[0])
    for k in range(1, (len(c) - 1) // 2 + 1):
        out += c[2 * k - 1] * np.cos(k * theta) + c[2 * k] * np.sin(k * theta)
    return out


def test_grid_size_rule():
    """A power of two >= 16 K, at least 512."""
    assert [HB._grid_size(k) for k in (2, 32, 33, 64, 65)] == [512, 512, 1024, 1024, 2048]


def test_balance_refuses_bad_input():
    with pytest.raises(ValueError, match=r"parameter = 'tension' must be one of thickness, speed"):
        HB.Balance(P, "tension", K, 1.0, 1.0, 1.0)
    for bad in (1, 2001, 4.0):
        with pytest.raises(ValueError, match=rf"harmonics = {bad!r} must be an integer in \[2, 2000\]"):
            HB.Balance(P, "thickness", bad, 1.0, 1.0, 1.0)
    HB.Balance(P, "thickness", 2, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"grid = 17 must be at least 4 K \+ 2 = 18 points"):
        HB.Balance(P, "thickness", K, 1.0, 1.0, 1.0, grid=17)
    assert HB.Balance(P, "thickness", K, 1.0, 1.0, 1.0, grid=18).nt == 18
    assert HB.Balance(P, "speed", K, 1.0, 1.0, 1.0).attr == "speed_mps"


def test_basis_and_projection():
    bal = _bal()
    c = _c()
    theta = 2 * np.pi * np.arange(bal.nt) / bal.nt
    assert bal.nt == 512 and bal.E.shape == (512, 2 * K + 1)
    assert bal.E @ c == pytest.approx(_u(c, theta), rel=1e-12, abs=1e-14)
    assert bal.proj @ _u(c, theta) == pytest.approx(c, abs=1e-14)             # the inverse on the grid
    assert bal.kk.tolist() == [1, 1, 2, 2, 3, 3, 4, 4]


def test_rotate_and_derivative():
    bal = _bal()
    c = _c(seed=1)
    theta = np.linspace(0, 2 * np.pi, 97)
    for phi in (0.0, 0.4, -2.9):
        assert _u(bal.rotate(c, phi), theta) == pytest.approx(_u(c, theta - phi), rel=1e-12, abs=1e-14)
    h = 1e-6
    du = (_u(c, theta + h) - _u(c, theta - h)) / (2 * h)
    assert _u(bal.dtheta(c), theta) - bal.dtheta(c)[0] == pytest.approx(du, rel=1e-7, abs=1e-8)
    assert bal.dtheta(c)[0] == 0.0


def test_dynamic_stiffness_of_the_two_rolls():
    bal = _bal()
    polys = HB._roll_polys(P)
    assert polys == ((P.mass1_kg, P.damping1_Ns_per_m, P.stiffness1_N_per_m),
                     (P.mass2_kg, P.damping2_Ns_per_m, P.stiffness2_N_per_m))
    omega = 2 * np.pi * 80.0
    d, dd = bal.dynamic_stiffness(omega, polys)
    s = 1j * omega * np.arange(K + 1)
    p1 = P.mass1_kg * s**2 + P.damping1_Ns_per_m * s + P.stiffness1_N_per_m
    p2 = P.mass2_kg * s**2 + P.damping2_Ns_per_m * s + P.stiffness2_N_per_m
    assert d == pytest.approx(p1 * p2 / (p1 + p2), rel=1e-12)
    h = 1e-4 * omega
    num = (bal.dynamic_stiffness(omega + h, polys)[0] - bal.dynamic_stiffness(omega - h, polys)[0]) / (2 * h)
    assert dd == pytest.approx(num, rel=1e-6, abs=1e-9 * np.abs(d).max())


def test_linear_form_is_d_times_the_complex_harmonic():
    """out_a − i out_b = D_k (a_k − i b_k) for k ≥ 1, D_0 c_0 for the mean; the matrix is the same map."""
    bal = _bal()
    c = _c(seed=2)
    dk = np.array([3.0 + 0j, 1.0 + 2.0j, -0.5 + 0.25j, 4.0 - 1.0j, 0.1 + 0.7j])
    out = bal._linear(dk, c)
    assert out[0] == pytest.approx(3.0 * c[0], rel=1e-15)
    z = dk[1:] * (c[1::2] - 1j * c[2::2])
    assert out[1::2] == pytest.approx(z.real, rel=1e-14) and out[2::2] == pytest.approx(-z.imag, rel=1e-14)
    assert bal._linear_matrix(dk) @ c == pytest.approx(out, rel=1e-14, abs=1e-16)


def test_samples_are_the_series_on_the_grid():
    bal = _bal()
    c = _c(seed=3)
    value = P.thickness_m
    omega = 2 * np.pi * 80.0
    delta, delta_tau, rate, force = bal.samples(c, omega, value)
    theta = 2 * np.pi * np.arange(bal.nt) / bal.nt
    ys, d0, tau = P.penetration_m, P.penetration_m, P.delay_s
    assert delta == pytest.approx(d0 + ys * _u(c, theta), rel=1e-12)
    assert delta_tau == pytest.approx(d0 + ys * _u(c, theta - omega * tau), rel=1e-10)
    assert rate == pytest.approx(ys * omega * (_u(bal.dtheta(c), theta) - 0.0), rel=1e-10, abs=1e-12)
    assert force == pytest.approx(contact_force(delta, delta_tau, rate, pack(P)), rel=1e-15)
    p, pv, dd0, n0, tt, polys = bal.constants(value)
    assert p.thickness_m == value and dd0 == P.penetration_m and n0 == P.static_force_N and tt == P.delay_s
    assert bal.constants(value) is bal.constants(value)                        # cached


def _fd_columns(fun, x, scale):
    cols = []
    for i in range(len(x)):
        h = 1e-6 * scale[i]
        e = np.zeros_like(x)
        e[i] = h
        cols.append((fun(x + e) - fun(x - e)) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("size", [0.3, 1.5])      # in contact; with contact loss (|u| > 1 in places)
def test_residual_jacobian_by_central_differences(size):
    bal = _bal()
    c = _c(seed=4, size=size)
    omega, value = 2 * np.pi * 80.0, P.thickness_m
    r, jc, jw = bal.residual(c, omega, value, jacobian=True)
    assert r == pytest.approx(bal.residual(c, omega, value), rel=1e-15)
    num_c = _fd_columns(lambda cc: bal.residual(cc, omega, value), c, np.full(c.size, 1e-3))
    tol = 1e-6 * np.abs(jc).max()
    assert np.abs(jc - num_c).max() < tol
    num_w = (bal.residual(c, omega * (1 + 1e-7), value) - bal.residual(c, omega * (1 - 1e-7), value)) / (2e-7 * omega)
    assert np.abs(jw - num_w).max() < 1e-6 * np.abs(jw).max()


def test_residual_is_the_harmonics_of_the_balance():
    """R N_ref = y_ref D_k Y_k + the force's harmonics − N0 on the mean (the rolls' equations)."""
    bal = _bal()
    c = _c(seed=5)
    omega, value = 2 * np.pi * 80.0, P.thickness_m
    _, _, _, force = bal.samples(c, omega, value)
    d, _ = bal.dynamic_stiffness(omega, HB._roll_polys(P))
    fk = bal.proj @ force
    fk[0] -= P.static_force_N
    ref = (P.penetration_m * bal._linear(d, c) + fk) / P.static_force_N
    assert bal.residual(c, omega, value) == pytest.approx(ref, rel=1e-12, abs=1e-15)


def test_parameter_derivative_and_packing():
    bal = _bal()
    c = _c(seed=6)
    omega, value = 2 * np.pi * 80.0, P.thickness_m
    h = 1e-5 * bal.p_ref
    num = (bal.residual(c, omega, value + h) - bal.residual(c, omega, value - h)) * bal.p_ref / (2 * h)
    assert bal.residual_dp(c, omega, value) == pytest.approx(num, rel=1e-4, abs=1e-8 * np.abs(num).max())
    c0 = c.copy()
    c0[2] = 0.0
    omega_ref = 500.0
    x = bal.pack_x(c0, omega, value, omega_ref)
    assert x.size == 2 * K + 2 and x[-2] == omega / omega_ref and x[-1] == value / bal.p_ref
    cc, w, v = bal.unpack(x, omega_ref)
    assert cc == pytest.approx(c0, rel=1e-15) and w == pytest.approx(omega, rel=1e-15)
    assert v == pytest.approx(value, rel=1e-15)
    r, jac = bal.full(x, omega_ref)
    assert jac.shape == (2 * K + 1, 2 * K + 2)
    assert r == pytest.approx(bal.residual(c0, omega, value), rel=1e-15)
    num = _fd_columns(lambda xx: bal.full(xx, omega_ref)[0], x, np.r_[np.full(2 * K, 1e-3), 1e-3, 1e-2])
    assert np.abs(jac - num).max() < 1e-5 * np.abs(jac).max()


def _orbit(size=0.3, multipliers=()):
    c = _c(seed=7, size=size)
    c[2] = 0.0
    return HB.Orbit(P, "thickness", c, P.penetration_m, 2 * np.pi * 80.0, 1e-14, K,
                    multipliers=np.array(multipliers, dtype=complex))


def test_orbit_harmonics_satisfy_the_roll_equations():
    orb = _orbit()
    z1, z2, zy = orb._harmonics_xy()
    s = 1j * orb.omega * np.arange(K + 1)
    p1 = P.mass1_kg * s**2 + P.damping1_Ns_per_m * s + P.stiffness1_N_per_m
    p2 = P.mass2_kg * s**2 + P.damping2_Ns_per_m * s + P.stiffness2_N_per_m
    assert z1 - z2 == pytest.approx(zy, rel=1e-12, abs=1e-20)
    assert p1 * z1 == pytest.approx(-p2 * z2, rel=1e-12, abs=1e-12)
    c = orb.coefficients
    assert zy == pytest.approx(np.r_[c[0], c[1::2] - 1j * c[2::2]] * P.penetration_m, rel=1e-15)


def test_orbit_evaluate_sampled_force_and_measure():
    orb = _orbit(size=1.5)                         # with contact loss
    n = 256
    v = orb.sampled(n)
    t = np.arange(n) * orb.period_s / n
    e = orb.evaluate(t)
    for key in ("x1", "v1", "x2", "v2", "y"):
        assert v[key] == pytest.approx(e[key], rel=1e-9, abs=1e-12 * np.abs(e[key]).max()), key
    assert v["y_rate"] == pytest.approx(e["y_rate"], rel=1e-9, abs=1e-12 * np.abs(e["y_rate"]).max())
    assert e["y"] == pytest.approx(e["x1"] - e["x2"], abs=1e-15)
    theta = orb.omega * t
    assert e["y"] == pytest.approx(P.penetration_m * _u(orb.coefficients, theta), rel=1e-9, abs=1e-15)
    f = orb.force(t)
    assert v["force"] == pytest.approx(f, rel=1e-8, abs=1e-9 * np.abs(f).max())
    assert np.any(f == 0.0) and np.any(f > 0.0)
    orb.measure(n)
    assert orb.amplitude_x1_m == pytest.approx(0.5 * (v["x1"].max() - v["x1"].min()), rel=1e-15)
    assert orb.amplitude_x2_m == pytest.approx(0.5 * (v["x2"].max() - v["x2"].min()), rel=1e-15)
    assert orb.amplitude_y_m == pytest.approx(0.5 * (v["y"].max() - v["y"].min()), rel=1e-15)
    assert orb.amplitude_force_N == pytest.approx(0.5 * (v["force"].max() - v["force"].min()), rel=1e-15)
    assert orb.mean_y_m == pytest.approx(np.mean(v["y"]), rel=1e-12)
    assert orb.contact_loss_fraction == pytest.approx(np.mean(v["force"] <= 0.0), rel=1e-15)
    assert 0.0 < orb.contact_loss_fraction < 1.0


def test_orbit_sampled_on_an_odd_grid_and_by_default():
    """t_n = n T / samples for an odd count too (the inverse FFT's length is the count asked
    for, not 2 (len − 1)); 2048 points by default."""
    orb = _orbit(size=1.5)
    n = 255
    v = orb.sampled(n)
    e = orb.evaluate(np.arange(n) * orb.period_s / n)
    for key in ("x1", "v1", "x2", "v2", "y", "y_rate"):
        assert len(v[key]) == n
        assert v[key] == pytest.approx(e[key], rel=1e-9, abs=1e-12 * np.abs(e[key]).max()), key
    f = orb.force(np.arange(n) * orb.period_s / n)
    assert v["force"] == pytest.approx(f, rel=1e-8, abs=1e-9 * np.abs(f).max())
    assert {len(a) for a in orb.sampled().values()} == {2048}


def test_orbit_properties_and_dict():
    orb = _orbit()
    assert orb.period_s == pytest.approx(1 / 80.0, rel=1e-15) and orb.frequency_Hz == pytest.approx(80.0, rel=1e-15)
    assert orb.thickness_m == P.thickness_m and orb.speed_mps == P.speed_mps
    assert math.isnan(orb.max_multiplier) and orb.stable is None
    st = _orbit(multipliers=[0.5 + 0.5j, -0.9])
    assert st.max_multiplier == pytest.approx(0.9, rel=1e-15) and st.stable is True
    un = _orbit(multipliers=[0.2, 1.0 + 1e-9j])
    assert un.stable is False
    d = st.as_dict()
    assert d["multipliers"] == [[0.5, 0.5], [-0.9, 0.0]] and d["stable"] is True
    assert d["thickness_m"] == P.thickness_m and d["speed_mps"] == P.speed_mps and d["hold"] == P.hold
    assert d["frequency_Hz"] == st.frequency_Hz and d["period_s"] == st.period_s
    assert d["harmonics"] == K and d["residual"] == 1e-14 and d["max_multiplier"] == st.max_multiplier
    for key in ("amplitude_x1_m", "amplitude_x2_m", "amplitude_y_m", "amplitude_force_N", "mean_y_m",
                "contact_loss_fraction"):
        assert key in d and math.isnan(d[key])
