"""Tests of nip_twin.analysis.lobes_general (exact D-subdivision of two rolls coupled through
the linearised nip, any rolls), cross-checked against the model's characteristic matrix, the
spectral root finder (nip_twin.analysis.roots via stability.rightmost) and lobes.py."""
import time

import numpy as np
import pytest

from nip_twin.analysis import lobes as L
from nip_twin.analysis import lobes_general as G
from nip_twin.analysis.roots import characteristic_matrix
from nip_twin.analysis.stability import (rightmost, speed_crossings, stability_chart,
                                         thickness_crossings, two_roll_coefficients)
from nip_twin.model import first_order_system
from nip_twin.params import NipParameters

P0 = NipParameters.default()
SETS = {
    # one sublevel interval everywhere
    "mass2+10%": P0.with_values(mass2_kg=4400.0),
    # the interval narrows and vanishes near s = 1.05 mm: stripes thin out to nothing
    "vanishing": P0.with_values(mass2_kg=3000.0, stiffness2_N_per_m=4.0e8, damping2_Ns_per_m=2.0e4),
    # a second interval (roll 2's own mode) is born near s = 0.98 mm
    "two-intervals": P0.with_values(mass2_kg=1000.0, stiffness2_N_per_m=1.0e9,
                                    relaxation_fraction=0.05),
}
# unstable only in thin stripes (s < 0.73 mm, where the only interval vanishes)
THIN = P0.with_values(mass2_kg=1000.0, damping1_Ns_per_m=5000.0, damping2_Ns_per_m=15500.0,
                      relaxation_fraction=0.03)


def coeffs(q):
    return two_roll_coefficients(q)[:9]


def spectral_count(q):
    r = rightmost(q, 8)
    assert r[-1].real < 0          # enough roots asked for
    return sum(2 if abs(z.imag) > 0 else 1 for z in r if z.real > 0)


@pytest.mark.parametrize("name", sorted(SETS))
def test_boundary_points_are_roots_of_the_model(name):
    # At an endpoint omega_e and tau = (2 pi j - phi_e)/omega_e, i omega_e is a root of the
    # 4-dimensional linearisation of model.py: sigma_min/sigma_max of Delta(i omega) ~ rounding.
    q0 = SETS[name]
    checked = 0
    for s in np.linspace(0.7e-3, 1.4e-3, 8):
        q = q0.replace(thickness_m=float(s))
        e, phi = G.endpoint_levels(*coeffs(q))
        for w, ph in zip(e[np.isfinite(e)], phi[np.isfinite(e)]):
            j = np.ceil((w * 0.18 + ph) / (2 * np.pi))
            tau = (2 * np.pi * j - ph) / w
            qt = q.replace(speed_mps=q.cover_circumference_m / tau)
            a0, a1 = first_order_system(qt)
            sv = np.linalg.svd(characteristic_matrix(1j * w, a0, a1, qt.delay_s), compute_uv=False)
            assert sv[-1] / sv[0] < 1e-12
            checked += 1
    assert checked >= 4


def test_receptance_in_series_and_phase_branch():
    # R = 1/H + kc + i d w with H = 1/P1 + 1/P2; phi continuous from 0, exp(i phi) = R/|R|
    c = coeffs(SETS["two-intervals"])
    m1, c1, k1, m2, c2, k2, kc, d, kd = c
    w = np.linspace(0.0, 2 * np.pi * 300, 20001)
    h = 1 / (k1 - m1 * w**2 + 1j * c1 * w) + 1 / (k2 - m2 * w**2 + 1j * c2 * w)
    r = G.receptance_ratio(w, *c[:8])
    assert np.allclose(r, 1 / h + kc + 1j * d * w, rtol=1e-12, atol=0)
    phi = G.boundary_phase(w, *c[:8])
    assert abs(phi[0]) < 1e-15
    assert np.max(np.abs(np.diff(phi))) < 0.1
    assert np.allclose(np.exp(1j * phi), r / np.abs(r), rtol=0, atol=1e-13)
    # the sublevel set is exactly where |R| < kd
    e = G.sublevel_endpoints(*c)
    inside = np.zeros(w.shape, bool)
    for a, b in e[np.isfinite(e)].reshape(-1, 2):
        inside |= (w > a) & (w < b)
    assert np.array_equal(inside, np.abs(r) < kd)
    assert np.all(np.abs(np.abs(G.receptance_ratio(e[np.isfinite(e)], *c[:8])) / kd - 1) < 1e-14)


@pytest.mark.parametrize("hold", ["load", "penetration"])
def test_identical_rolls_reduce_to_lobes(hold):
    p = P0.with_values(hold=hold)
    v = np.linspace(450.0, 570.0, 200) / 60
    s = np.linspace(0.7e-3, 1.4e-3, 200)
    exact = stability_chart(p, v, s)              # lobes.py (identical rolls)
    general = stability_chart(p, v, s, method="general")
    assert np.count_nonzero(exact) > 5000
    assert np.array_equal(exact, general)
    for speed in (480.0, 510.0):
        q = p.with_values(speed_mpm=speed)
        a = thickness_crossings(q, 0.7e-3, 1.4e-3, method="lobes")
        b = thickness_crossings(q, 0.7e-3, 1.4e-3, method="general")
        assert len(a) == len(b) >= 4
        for x, y in zip(a, b):
            assert y.value == pytest.approx(x.value, rel=1e-11)
            assert y.frequency_Hz == pytest.approx(x.frequency_Hz, rel=1e-11)
            assert (y.direction, y.unstable_after) == (x.direction, x.unstable_after)


def test_identical_rolls_random_scalar_equations():
    # m y'' + c y' + k y - K y(t - tau): rolls m, c_r, k_r, nip kc, d, kd with
    # c = c_r + 2 d, k = k_r + 2 kc, K = 2 kd
    rng = np.random.default_rng(7)
    tau = np.linspace(0.05, 0.4, 300)
    for _ in range(20):
        m, kr = rng.uniform(100, 5000), rng.uniform(1e7, 1e9)
        kc, cr, d = rng.uniform(0.1, 3) * kr, rng.uniform(0.001, 0.05), rng.uniform(0, 0.05)
        wn = np.sqrt((kr + 2 * kc) / m)
        cr, d = 2 * cr * m * wn, 2 * d * m * wn
        kd = rng.uniform(0.0, 0.3) * (kr / 2 + kc)
        n_l = L.unstable_root_count(m, cr + 2 * d, kr + 2 * kc, 2 * kd, tau)
        n_g = G.unstable_root_count(m, cr, kr, m, cr, kr, kc, d, kd, tau)
        assert np.array_equal(n_l, n_g)


@pytest.mark.parametrize("name,n", [("vanishing", 16), ("mass2+10%", 12), ("two-intervals", 10)])
def test_chart_against_spectral(name, n):
    """The chart's counts on an n x n grid equal the spectral root finder's at every point (one
    spectral solve a point; 25 x 25 for every set in the slow tier)."""
    q = SETS[name]
    v = np.linspace(450.0, 570.0, n) / 60
    s = np.linspace(0.7e-3, 1.4e-3, n)
    counts = stability_chart(q, v, s)
    ref = np.array([[spectral_count(q.replace(thickness_m=float(x), speed_mps=float(y)))
                     for y in v] for x in s])
    assert 0 < np.count_nonzero(ref) < ref.size or ref.max() > 2
    assert np.array_equal(counts, ref)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SETS))
def test_chart_against_spectral_25(name):
    test_chart_against_spectral(name, 25)


@pytest.mark.parametrize("name,speeds", [("mass2+10%", (480.0, 520.0)),
                                         ("two-intervals", (490.0,)),
                                         ("vanishing", (500.0,))])
def test_every_spectral_crossing_is_found(name, speeds):
    for v in speeds:
        q = SETS[name].with_values(speed_mpm=v)
        ref = thickness_crossings(q, 0.8e-3, 1.1e-3, n_grid=150, method="spectral")
        got = thickness_crossings(q, 0.8e-3, 1.1e-3)          # auto: general for these rolls
        assert len(ref) >= 1
        assert len(got) == len(ref)
        for a, b in zip(ref, got):
            assert b.value == pytest.approx(a.value, rel=1e-9)
            assert b.frequency_Hz == pytest.approx(a.frequency_Hz, rel=1e-9)
            assert b.direction == a.direction
        for b in got:      # the count after each crossing is the spectral count there
            assert b.unstable_after == spectral_count(q.replace(thickness_m=b.value * (1 + 1e-6)))


def test_speed_crossings_against_spectral():
    q = SETS["two-intervals"].with_values(thickness_mm=1.0)
    ref = speed_crossings(q, 470 / 60, 530 / 60, n_grid=100, method="spectral")
    got = speed_crossings(q, 470 / 60, 530 / 60)
    assert len(got) == len(ref) >= 2
    for a, b in zip(ref, got):
        assert b.value == pytest.approx(a.value, rel=1e-9)
        assert b.direction == a.direction


def test_thin_stripe_is_found_on_a_coarse_grid():
    # A stripe in thickness about 0.011 mm wide, found by the spectral scan on a fine grid;
    # the exact crossing search finds both edges with an 8-point grid (spacing 0.1 mm) and
    # the chart counts a grid point inside it.
    q = THIN.with_values(speed_mpm=485.0)
    ref = thickness_crossings(q, 0.70e-3, 0.73e-3, n_grid=60, method="spectral")
    assert [c.direction for c in ref] == [1, -1]
    lo, hi = ref[0].value, ref[1].value
    assert hi - lo < 0.015e-3
    got = thickness_crossings(q, 0.7e-3, 1.4e-3, n_grid=8)
    assert (1.4e-3 - 0.7e-3) / 7 > 5 * (hi - lo)
    assert len(got) == 2
    assert got[0].value == pytest.approx(lo, rel=1e-9) and got[1].value == pytest.approx(hi, rel=1e-9)
    mid = 0.5 * (lo + hi)
    assert spectral_count(q.replace(thickness_m=mid)) == 2
    s = np.array([0.7e-3, mid, mid + 0.1e-3, mid + 0.2e-3])
    v = np.array([470.0, 485.0, 500.0]) / 60
    counts = stability_chart(q, v, s)
    ref_counts = np.array([[spectral_count(q.replace(thickness_m=float(x), speed_mps=float(y)))
                            for y in v] for x in s])
    assert counts[1, 1] == 2
    assert np.array_equal(counts, ref_counts)


def test_thin_stripe_in_speed():
    # near where the interval vanishes the speed stripes are thin too
    q = THIN.with_values(thickness_mm=0.72)
    got = speed_crossings(q, 450 / 60, 570 / 60, n_grid=10)
    assert len(got) >= 4 and [c.direction for c in got[:2]] == [1, -1]
    width = got[1].value - got[0].value
    assert width < 0.1 * (120 / 60) / 9
    for c in got[:2]:
        assert abs(rightmost(q.replace(speed_mps=c.value), 1)[0].real) < 1e-8
    mid = 0.5 * (got[0].value + got[1].value)
    assert spectral_count(q.replace(speed_mps=mid)) == 2
    assert stability_chart(q, [450 / 60, mid, 570 / 60], [0.72e-3])[0, 1] == 2


def test_crossing_counts_match_the_closed_form_count():
    q = SETS["two-intervals"].with_values(speed_mpm=500.0)

    def cf(p):
        rows = np.array([two_roll_coefficients(q.replace(thickness_m=float(x))) for x in p])
        return tuple(rows[:, i] for i in range(10))

    found, count0 = G.crossings(cf, 0.7e-3, 1.4e-3, n_grid=50)
    assert len(found) >= 4
    assert count0 == G.unstable_root_count(*cf(np.array([0.7e-3])))[0]
    for c in found:
        before = G.unstable_root_count(*cf(np.array([c.p * (1 - 1e-9)])))[0]
        after = G.unstable_root_count(*cf(np.array([c.p * (1 + 1e-9)])))[0]
        assert (before, after) == (c.count_before, c.count_after)
        assert c.count_after - c.count_before == 2 * c.direction
    finer, _ = G.crossings(cf, 0.7e-3, 1.4e-3, n_grid=400)
    assert np.allclose([c.p for c in finer], [c.p for c in found], rtol=1e-12, atol=0)


def test_chart_speed_non_identical():
    # generous wall-clock bound: the machine is shared (typically ~0.05 s)
    q = SETS["mass2+10%"]
    v = np.linspace(480.0, 540.0, 200) / 60
    s = np.linspace(0.7e-3, 1.4e-3, 200)
    t0 = time.perf_counter()
    counts = stability_chart(q, v, s)
    elapsed = time.perf_counter() - t0
    assert counts.shape == (200, 200) and np.count_nonzero(counts) > 5000
    assert elapsed < 2.0


def test_bad_input():
    c = list(coeffs(SETS["mass2+10%"]))
    with pytest.raises(ValueError, match="m2 must be > 0"):
        G.sublevel_endpoints(*c[:3], -1.0, *c[4:])
    with pytest.raises(ValueError, match="kd = .* must be < R"):
        G.sublevel_endpoints(*c[:8], c[6] + c[2])
    with pytest.raises(ValueError, match="tau must be > 0"):
        G.unstable_root_count(*c, 0.0)
    with pytest.raises(ValueError, match="need p_hi > p_lo"):
        G.crossings(lambda p: None, 1.0, 1.0)
    with pytest.raises(ValueError, match="method"):
        stability_chart(SETS["mass2+10%"], [8.0], [1e-3], method="lobes")
