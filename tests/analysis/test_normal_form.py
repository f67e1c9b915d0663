"""Hopf normal form of the nip against direct simulation with the core integrator."""

import numpy as np
import pytest

from nip_twin.analysis.bifurcation import check_normal_form
from nip_twin.analysis.normal_form import hopf_point, normal_form
from nip_twin.analysis.roots import rightmost_roots
from nip_twin.integrator import simulate
from nip_twin.model import first_order_system
from nip_twin.params import NipParameters

P480 = NipParameters.default().with_values(speed_mpm=480.0)


def test_hopf_point_is_on_the_imaginary_axis():
    h_c, omega, res = hopf_point(P480, 1.05e-3)
    assert res < 1e-12
    q = P480.replace(thickness_m=1 / h_c)
    a0, a1 = first_order_system(q)
    lam = rightmost_roots(a0, a1, q.delay_s, count=2)[0].value
    assert abs(lam.real) < 1e-9 and lam.imag == pytest.approx(omega, rel=1e-10)


def test_g1_matches_finite_difference_of_rightmost_root():
    hp = normal_form(P480, 1.05e-3)
    h_c = hp.critical_inverse_thickness_per_m
    re = []
    for h in (h_c * (1 - 1e-4), h_c * (1 + 1e-4)):
        q = P480.replace(thickness_m=1 / h)
        a0, a1 = first_order_system(q)
        re.append(rightmost_roots(a0, a1, q.delay_s, count=2)[0].value.real)
    assert hp.g1 == pytest.approx((re[1] - re[0]) / (2e-4 * h_c), rel=1e-5)


@pytest.mark.parametrize("near_m,kind,unstable_side", [(1.05e-3, "supercritical", "thinner"),
                                                       (0.95e-3, "subcritical", "thicker")])
def test_cycle_amplitude_matches_simulation(near_m, kind, unstable_side):
    # The two edges of the 480 m/min stripe. Supercritical (thick edge, s_c ≈ 1.05 mm): the
    # stable cycle on the thinner side, simulated for 80 s from the predicted amplitude (it
    # attracts at ≈ 2 g1 (h − h_c) ≥ 0.4 1/s). Subcritical (thin edge, s_c ≈ 0.95 mm): the
    # unstable cycle on the stable (thinner) side, by bisection on the initial amplitude of
    # the critical mode. The normal form is the leading term of an expansion in
    # μ = (h − h_c)/h_c, so its relative error is O(μ). Measured (`nip-twin check-normal-form
    # --speed-mpm 480 --near-mm 1.05` / `0.95`): −2.0/−3.9/−9.5 % (super) and
    # −3.0/−5.4/−12.1 % (sub) at μ = 1/2/5 %. Asserted: |error| < 3 μ and growing with μ.
    out = check_normal_form(P480, near_m, (0.01, 0.02, 0.05))
    assert out["hopf_point"]["kind"] == kind
    assert out["hopf_point"]["unstable_side"] == unstable_side
    errors = [r["relative_error"] for r in out["rows"]]
    for mu, err in zip((0.01, 0.02, 0.05), errors):
        assert abs(err) < 3 * mu, (mu, errors)
    assert abs(errors[0]) < abs(errors[1]) < abs(errors[2])
    # x2 moves in antiphase with x1 (paper): |x1 − x2| = 2 |x1|
    assert out["hopf_point"]["ratio_y_to_x1"] == pytest.approx(2.0, rel=1e-9)


def test_no_cycle_on_the_wrong_side():
    hp = normal_form(P480, 1.05e-3)
    s_stable = 1 / (hp.critical_inverse_thickness_per_m * 0.99)
    assert np.isnan(hp.amplitude_x1_m(s_stable))


def test_growth_rate_near_hopf_point_matches_root_and_g1():
    # Just inside the stripe (h 2 % above the thick-edge h_c): a tiny perturbation grows at
    # Re λ of the rightmost root. g1 (h − h_c) is its tangent: the stripe is only ≈ 10 % wide
    # in h, so Re λ(h) bends quickly: measured Re λ / (g1 Δh) = 0.79 at 2 %; at 0.2 % the
    # tangent holds to 3 %.
    hp = normal_form(P480, 1.05e-3)
    h_c = hp.critical_inverse_thickness_per_m

    def re_lam(h):
        q = P480.replace(thickness_m=1 / h)
        a0, a1 = first_order_system(q)
        return rightmost_roots(a0, a1, q.delay_s, count=2)[0].value.real, q

    small, _ = re_lam(h_c * 1.002)
    assert small == pytest.approx(hp.g1 * 0.002 * h_c, rel=0.03)
    h = h_c * 1.02
    lam_re, q = re_lam(h)
    sim = simulate(q, 14.0, kick_m=1e-10, include_initial=False)
    y = (sim.x1 - sim.x2)[sim.t > 6.0]
    t = sim.t[sim.t > 6.0]
    peaks = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    slope = np.polyfit(t[peaks], np.log(y[peaks]), 1)[0]
    assert slope == pytest.approx(lam_re, abs=0.02)


def test_a_guess_at_the_thinnest_cover_allowed_is_searched_not_refused():
    """A guess of 0.05 mm (the range's lower end): the derivative step goes the other way
    and the search says it found no crossing there (it was a ParameterError for 0.04999995 mm,
    a thickness the caller never gave); a guess outside the range is refused with it."""
    from nip_twin.analysis.normal_form import HopfPointNotFound, hopf_point
    from nip_twin.params import NipParameters, ParameterError

    p = NipParameters.default()
    with pytest.raises(HopfPointNotFound, match="near s = 0.05 mm"):
        hopf_point(p, thickness_guess_m=0.05e-3)
    with pytest.raises(ParameterError, match=r"thickness_mm.*allowed \[0.05, 50\]"):
        hopf_point(p, thickness_guess_m=0.04e-3)
