"""nip_twin/analysis/normal_form.py: the amplitude law of its docstring, the Hopf point's search
paths and refusals: the tests behind its mutation score beside the orbit tests
(docs/RELIABILITY.md "Mutation testing").

References: r² = −g1 (h − h_c)/g2 (docs/analysis.md's normal form, h = 1/s) on a HopfPoint
with chosen coefficients; the Hopf point itself by the rightmost characteristic root
(nip_twin.analysis.roots, checked against Lambert W in tests/analysis/test_roots.py) having
Re λ = 0 there.

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import dataclasses
import math

import numpy as np
import pytest

from nip_twin.analysis.normal_form import HopfPoint, HopfPointNotFound, hopf_point, normal_form
from nip_twin.analysis.roots import rightmost_roots
from nip_twin.model import first_order_system
from nip_twin.params import NipParameters

P480 = NipParameters.default().with_values(speed_mpm=480.0)


def _point(g1, g2, h_c=1000.0):
    return HopfPoint(speed_mps=8.0, hold="force", critical_inverse_thickness_per_m=h_c,
                     critical_thickness_m=1 / h_c, chatter_frequency_Hz=80.0, residual=0.0, g1=g1, g2=g2,
                     g4=0.0, kind="supercritical", unstable_side="thinner", ratio_y_to_x1=1.0,
                     ratio_x2_to_x1=0.5, force_per_x1_N_per_m=1.0)


def test_amplitude_law():
    hp = _point(g1=2.0, g2=-3e6)
    s = np.array([1 / 1010.0, 1 / 1000.0, 1 / 990.0])
    got = hp.amplitude_x1_m(s)
    assert got[0] == pytest.approx(math.sqrt(2.0 * 10.0 / 3e6), rel=1e-12)      # h − h_c = 10
    assert got[1] == 0.0
    assert math.isnan(got[2])                                                  # the stable side: none
    # the other signs: a subcritical point has its (unstable) cycle on the stable side
    sub = _point(g1=2.0, g2=3e6)
    assert math.isnan(float(sub.amplitude_x1_m(1 / 1010.0)))
    assert float(sub.amplitude_x1_m(1 / 990.0)) == pytest.approx(math.sqrt(2.0 * 10.0 / 3e6), rel=1e-12)


def test_as_dict_is_every_field():
    hp = _point(g1=2.0, g2=-3e6)
    d = hp.as_dict()
    assert d == {f.name: getattr(hp, f.name) for f in dataclasses.fields(HopfPoint)}


def _re_rightmost(h, params=P480):
    q = params.replace(thickness_m=1 / h)
    a0, a1 = first_order_system(q)
    return rightmost_roots(a0, a1, q.delay_s, count=2)[0].value


def test_hopf_point_from_a_frequency_guess():
    """Given ω (0.1 % off), the search starts at the guess's thickness itself: the same crossing,
    on the axis (rightmost root's Re λ < 1e-9 1/s, Im λ = ω)."""
    h, w, res = hopf_point(P480, 1.05e-3)
    h2, w2, res2 = hopf_point(P480, 1.05e-3, omega_guess=w * 1.001)
    assert res2 < 1e-12
    assert h2 == pytest.approx(h, rel=1e-10) and w2 == pytest.approx(w, rel=1e-10)
    lam = _re_rightmost(h2)
    assert abs(lam.real) < 1e-9 and lam.imag == pytest.approx(w2, rel=1e-10)


def test_hopf_point_default_guess_is_the_current_thickness():
    h, w, _ = hopf_point(P480.replace(thickness_m=1.05e-3))
    assert h == pytest.approx(hopf_point(P480, 1.05e-3)[0], rel=1e-12)


@pytest.mark.parametrize("mm, why", [(3.0, "the search left the allowed thickness range; search a range instead"),
                                     (10.0, "not making good progress")])
def test_no_crossing_near_the_guess(mm, why):
    """At 480 m/min no crossing lies near 3 mm (Newton leaves the allowed range) or 10 mm
    (hybr stalls): HopfPointNotFound naming the guess, and normal_form raises it too."""
    with pytest.raises(HopfPointNotFound, match=rf"^no crossing \(Hopf point\) found near s = {mm:g} mm: .*{why}"):
        hopf_point(P480, mm * 1e-3)
    with pytest.raises(HopfPointNotFound):
        normal_form(P480, mm * 1e-3)


@pytest.mark.parametrize("guess_m", [1.05e-3, 0.2e-3])
def test_normal_form_signs_name_the_kind_and_side(guess_m):
    """kind from g2 (> 0 subcritical), unstable side from g1 (> 0: thinner, h > h_c, unstable):
    checked by the rightmost root 1e-4 either side (its sign of Re λ); at 480 m/min the crossing
    near 1.05 mm is unstable on the thinner side, the one near 0.2 mm on the thicker."""
    hp = normal_form(P480, guess_m)
    h_c = hp.critical_inverse_thickness_per_m
    thinner = _re_rightmost(h_c * (1 + 1e-4)).real
    assert hp.unstable_side == ("thinner" if thinner > 0 else "thicker")
    assert (hp.g1 > 0) == (thinner > 0)
    assert hp.kind == ("subcritical" if hp.g2 > 0 else "supercritical")
    assert hp.critical_thickness_m == pytest.approx(1 / h_c, rel=1e-15)
    assert hp.chatter_frequency_Hz == pytest.approx(_re_rightmost(h_c).imag / (2 * math.pi), rel=1e-9)
    assert hp.speed_mps == pytest.approx(8.0, rel=1e-12) and hp.hold == P480.hold


def test_amplitude_with_rolls_that_differ():
    """Roll 2 half again as heavy (6000 kg: x2/x1 = 0.56 in the critical mode): the normal
    form's x1 amplitude at an orbit's thickness against the harmonic-balance orbit itself
    (nip_twin.analysis.orbits, an independent solve of the full equations), 0.02 δ0 from the
    Hopf point: they differ by O(a²), 5.1e-5 when written; asserted at 5e-4; the amplitude
    ratios (1e-3) and the force per x1 amplitude (1.5e-6 measured, 1e-5 asserted) against the
    orbit's. (With identical rolls, the default, |q_y| = |2 q_1| = 1 in the critical mode: a mode
    normalised by its x2 component, or a power of q_y, gives the same coefficients.)"""
    from nip_twin.analysis.orbits import orbit_at_amplitude

    p = NipParameters.default().with_values(speed_mpm=480.0, hold="penetration").replace(mass2_kg=6000.0)
    hp = normal_form(p, 1.05e-3)
    assert 0.5 < hp.ratio_x2_to_x1 < 0.6
    orb = orbit_at_amplitude(p, hp, 0.02, floquet=False)[0]
    assert float(hp.amplitude_x1_m(orb.thickness_m)) == pytest.approx(orb.amplitude_x1_m, rel=5e-4)
    assert hp.ratio_x2_to_x1 == pytest.approx(orb.amplitude_x2_m / orb.amplitude_x1_m, rel=1e-3)
    assert hp.ratio_y_to_x1 == pytest.approx(orb.amplitude_y_m / orb.amplitude_x1_m, rel=1e-3)
    assert hp.force_per_x1_N_per_m == pytest.approx(orb.amplitude_force_N / orb.amplitude_x1_m, rel=1e-5)
    # subcritical: the cycle coexists with a stable equilibrium (Re λ < 0 at its thickness)
    assert hp.kind == "subcritical" and _re_rightmost(1 / orb.thickness_m, p).real < 0


def test_force_per_x1_against_a_small_orbit():
    """The first-harmonic force per x1 amplitude |k_c (1 − c_e e^{−iωτ}) + iω c| |y/x1| against a
    0.01 δ0 orbit's half peak-to-peak force over its x1 amplitude (1.2e-6 apart when written:
    the harmonics; asserted at 1e-5)."""
    from nip_twin.analysis.orbits import orbit_at_amplitude

    p = P480.with_values(hold="penetration")
    hp = normal_form(p, 1.0338e-3)
    orb = orbit_at_amplitude(p, hp, 0.01, floquet=False)[0]
    assert hp.force_per_x1_N_per_m == pytest.approx(orb.amplitude_force_N / orb.amplitude_x1_m, rel=1e-5)
    assert hp.residual < 1e-12
