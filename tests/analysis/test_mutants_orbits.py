"""nip_twin/analysis/orbits.py checked from outside the harmonic balance: the tests behind its
mutation score (docs/RELIABILITY.md "Mutation testing").

The independent reference is the project's delay integrator (nip_twin.integrator, itself
checked against jitcdde to 1e-15 in tests/test_integrator.py): started on a harmonic-balance
orbit (:func:`orbit_start`), it must come back to the same state after one period and swing
over the orbit's amplitude. Measured when written (480 m/min, hold penetration, 0.3 δ0 at
the supercritical edge 1.03377 mm of docs/analysis.md): the state after one period differs
by 5e-11 of the amplitude (dt = T/400), the swing by 5e-11; asserted at 1e-8. The other
checks are the docstrings' own conventions (phase condition b₁ = 0, a₁ the requested
amplitude, 2K + 1 coefficients, the trivial Floquet multiplier 1 of an autonomous orbit).

Function-scoped fixtures on purpose: mutmut maps each test to the functions called while it
runs (a module-scoped fixture's work would count for its first test only).
"""
import numpy as np
import pytest

from nip_twin.analysis.normal_form import normal_form
from nip_twin.analysis.orbits import DEFAULT_HARMONICS, orbit_at_amplitude, orbit_start, periodic_orbit
from nip_twin.integrator import NipIntegrator
from nip_twin.params import NipParameters

P = NipParameters.default().with_values(speed_mpm=480.0, hold="penetration")
EDGE_M = 1.0338e-3          # the supercritical edge at 480 m/min (docs/analysis.md)
A = 0.3                     # the orbit's fundamental of y, in δ0(h_c)
REL = 1e-8                  # periodicity under the integrator, of the amplitude (measured 5e-11)


@pytest.fixture
def hopf():
    return normal_form(P, EDGE_M)


@pytest.fixture
def orbit(hopf):
    return orbit_at_amplitude(P, hopf, A, floquet=False)[0]


def _one_period(orb, steps=400):
    """(initial state, the integrator's run over one period from orbit_start(orb))."""
    initial, past = orbit_start(orb, 1.0)
    run = NipIntegrator(orb.params, orb.period_s / steps, initial=initial, past=past).advance(orb.period_s)
    return initial, run


def _assert_periodic(orb):
    initial, run = _one_period(orb)
    assert run.t[-1] == pytest.approx(orb.period_s, rel=1e-12)
    end = (run.x1[-1], run.v1[-1], run.x2[-1], run.v2[-1])
    scale = (orb.amplitude_x1_m, orb.amplitude_x1_m * orb.omega, orb.amplitude_x2_m, orb.amplitude_x2_m * orb.omega)
    for e, s0, a in zip(end, initial, scale):
        assert abs(e - s0) < REL * a
    assert 0.5 * (run.x1.max() - run.x1.min()) == pytest.approx(orb.amplitude_x1_m, rel=REL)


def test_orbit_at_amplitude_is_a_periodic_orbit_of_the_integrator(orbit):
    """The integrator started on the orbit returns to it after one period (module docstring)."""
    _assert_periodic(orbit)
    # the phase condition and the requested fundamental (orbits.py: y's fundamental a cosine)
    assert orbit.coefficients[1] == A and orbit.coefficients[2] == 0.0
    assert orbit.amplitude_y_m == pytest.approx(A * P.replace(thickness_m=EDGE_M).penetration_m, rel=0.05)
    assert orbit.residual < 1e-10
    assert orbit.parameter == "thickness" and len(orbit.multipliers) == 0


def test_orbit_at_amplitude_near_the_normal_form(hopf):
    """A small orbit sits where the normal form puts it: thickness from r² = −g1 (h − h_c)/g2
    (the start of the Newton solve, exact to O(r⁴)): within 1 % of the distance to the edge at
    0.05 δ0. (Its frequency is held by the periodicity checks: the integrator's period.)"""
    a = 0.05
    orb = orbit_at_amplitude(P, hopf, a, floquet=False)[0]
    r = a * P.replace(thickness_m=EDGE_M).penetration_m / hopf.ratio_y_to_x1
    h = hopf.critical_inverse_thickness_per_m - hopf.g2 * r ** 2 / hopf.g1
    assert 1.0 / orb.thickness_m - hopf.critical_inverse_thickness_per_m == pytest.approx(
        h - hopf.critical_inverse_thickness_per_m, rel=0.01)
    assert orb.frequency_Hz == pytest.approx(hopf.chatter_frequency_Hz, rel=1e-3)


def test_orbit_in_speed_holds_the_thickness(hopf):
    """The branch in speed: the thickness stays the Hopf point's, the speed moves; periodic."""
    orb = orbit_at_amplitude(P, hopf, A, parameter="speed", floquet=False)[0]
    assert orb.parameter == "speed"
    assert orb.thickness_m == hopf.critical_thickness_m
    assert orb.speed_mps != hopf.speed_mps
    _assert_periodic(orb)


def test_orbit_multipliers(hopf):
    """With floquet: the trivial multiplier is 1 (an autonomous orbit; 1e-10), the others inside
    the unit circle (the supercritical edge's cycle is stable)."""
    assert hopf.kind == "supercritical"
    orb = orbit_at_amplitude(P, hopf, A)[0]
    assert abs(orb.trivial_multiplier - 1) < 1e-10
    assert len(orb.multipliers) > 0 and orb.max_multiplier < 1 and orb.stable


def test_periodic_orbit_from_a_nearby_orbit(orbit):
    """Newton from the orbit at a thickness 0.1 % away: a periodic orbit there (the integrator
    again), of a different amplitude; with the guess's exponents its multipliers too."""
    h2 = orbit.thickness_m * 1.001
    o2 = periodic_orbit(orbit.params.replace(thickness_m=h2), orbit, floquet=False)
    assert o2.thickness_m == h2 and o2.coefficients[2] == 0.0
    assert abs(o2.amplitude_x1_m / orbit.amplitude_x1_m - 1) > 1e-3
    _assert_periodic(o2)
    assert len(o2.multipliers) == 0
    o3 = periodic_orbit(orbit.params, orbit)
    assert abs(o3.trivial_multiplier - 1) < 1e-10 and o3.max_multiplier < 1


@pytest.mark.parametrize("thickness_mm", [2.0, 0.6])
def test_periodic_orbit_onto_the_equilibrium_is_refused(orbit, thickness_mm):
    """Asked for a thickness far from the guess's, Newton lands on the equilibrium (c = 0
    solves the balance for any ω; it did, amplitude ~1e-20, with no error): refused, the
    thickness named."""
    with pytest.raises(RuntimeError, match=r"thickness_m = .*equilibrium"):
        periodic_orbit(orbit.params.replace(thickness_m=thickness_mm * 1e-3), orbit, floquet=False)


def test_periodic_orbit_changes_the_harmonics(orbit):
    """Resolved with more or fewer harmonics than the guess's K = DEFAULT_HARMONICS: 2K + 1
    coefficients, the same amplitude (geometric convergence in contact: 1e-7 at K = 8,
    tests/analysis/test_orbits.py::test_harmonic_convergence_in_contact)."""
    assert orbit.harmonics == DEFAULT_HARMONICS
    for k in (DEFAULT_HARMONICS + 4, 8):
        o = periodic_orbit(orbit.params, orbit, harmonics=k, floquet=False)
        assert o.harmonics == k and len(o.coefficients) == 2 * k + 1
        assert o.amplitude_x1_m == pytest.approx(orbit.amplitude_x1_m, rel=1e-6)
        assert o.coefficients[2] == 0.0


def test_orbit_start_scales_the_deviation(orbit):
    """scale × the orbit's state at θ = 0 and scale × its past (y, y')."""
    i1, p1 = orbit_start(orbit, 1.0)
    i9, p9 = orbit_start(orbit, 0.9)
    s0 = orbit.evaluate(np.array([0.0]))
    assert i1 == tuple(float(s0[k][0]) for k in ("x1", "v1", "x2", "v2"))
    assert np.allclose(i9, 0.9 * np.asarray(i1), rtol=1e-15, atol=0)
    th = np.linspace(-1.0, 0.0, 7)
    y1, r1 = p1(th)
    y9, r9 = p9(th)
    v = orbit.evaluate(th)
    assert np.array_equal(y1, v["y"]) and np.array_equal(r1, v["y_rate"])
    assert np.allclose(y9, 0.9 * y1, rtol=1e-15) and np.allclose(r9, 0.9 * r1, rtol=1e-15)


def test_orbit_at_amplitude_bad_parameter(hopf):
    with pytest.raises(ValueError, match=r"parameter = 'load' must be one of thickness, speed"):
        orbit_at_amplitude(P, hopf, A, parameter="load")


def test_orbit_grid_is_kept_or_chosen(hopf):
    """A given AFT grid is the orbit's and stays with it through periodic_orbit; with new
    harmonics the grid is chosen again (a power of two ≥ 16 K, at least 512: 1024 for K = 40)."""
    orb, bal = orbit_at_amplitude(P, hopf, A, floquet=False, grid=2048)
    assert orb.grid == 2048 and bal.nt == 2048
    assert periodic_orbit(orb.params, orb, floquet=False).grid == 2048
    assert periodic_orbit(orb.params, orb, harmonics=40, floquet=False).grid == 1024


def test_orbit_residual_is_the_solved_balance(hopf):
    """The orbit's residual is max |R| of its own coefficients (the Balance returned with it),
    and the solve reaches the default tol = 1e-12: measured max |R| 5.9e-16 here and 2.4e-14
    for periodic_orbit 0.1 % away (with scipy's own default xtol 1.5e-8 instead: 2e-12 and
    1.4e-11); asserted below 1e-13."""
    orb, bal = orbit_at_amplitude(P, hopf, A, floquet=False)
    r = bal.residual(orb.coefficients, orb.omega, orb.thickness_m)
    assert orb.residual == pytest.approx(float(np.max(np.abs(r))), rel=1e-6)
    assert 0 < orb.residual < 1e-13
    o2 = periodic_orbit(orb.params.replace(thickness_m=orb.thickness_m * 1.001), orb, floquet=False)
    assert 0 < o2.residual < 1e-13


def test_orbit_at_amplitude_takes_the_hopf_points_speed(hopf):
    """Parameters at another speed: the orbit is computed at the Hopf point's speed."""
    orb = orbit_at_amplitude(P.with_values(speed_mpm=500.0), hopf, A, floquet=False)[0]
    assert orb.speed_mps == hopf.speed_mps
    _assert_periodic(orb)


def test_orbit_start_default_starts_on_the_orbit(orbit):
    assert orbit_start(orbit)[0] == orbit_start(orbit, 1.0)[0]


def test_orbit_at_amplitude_refuses_what_newton_cannot_reach(hopf):
    """5 δ0 (far outside the normal form's reach, in contact loss): Newton from the normal
    form's start does not converge (max |R| 2.6 when written; from some other starts it does)
    and the error names the amplitude."""
    with pytest.raises(RuntimeError, match=r"no orbit of amplitude 5 δ0 near the Hopf point: "):
        orbit_at_amplitude(P, hopf, 5.0, floquet=False)


def test_a_tolerance_hybr_cannot_meet_is_not_a_failure(orbit, hopf):
    """tol = 0: scipy's hybr stops with success False ("xtol=0.000000 is too small, no
    further improvement ... is possible") although the balance holds to rounding (max |R|
    2e-16 when written). Converged is success *or* a residual under 1e-10 (orbits.py): both
    functions return the orbit, the same as at the default tolerance."""
    o = periodic_orbit(orbit.params, orbit, floquet=False, tol=0.0)
    assert o.residual < 1e-13
    assert o.amplitude_x1_m == pytest.approx(orbit.amplitude_x1_m, rel=1e-10)
    o2 = orbit_at_amplitude(P, hopf, A, floquet=False, tol=0.0)[0]
    assert o2.residual < 1e-13
    assert o2.thickness_m == pytest.approx(orbit.thickness_m, rel=1e-10)


def test_orbit_at_amplitude_a_near_miss_is_a_failure(hopf):
    """2 δ0: Newton from the normal form stalls ("not making good progress") with max |R| ~1e-3
    (1.1e-3 when written): under 1, far above 1e-10, refused."""
    with pytest.raises(RuntimeError, match=r"no orbit of amplitude 2 δ0 near the Hopf point: .*progress"):
        orbit_at_amplitude(P, hopf, 2.0, floquet=False)


def test_periodic_orbit_that_does_not_converge_is_refused(hopf):
    """From the 1.5 δ0 orbit (0.888 mm) to a thickness 10 % thinner, Newton stalls ("not making
    good progress", max |R| 4e-4 when written): a RuntimeError naming the parameter and its
    value, with scipy's message."""
    big = orbit_at_amplitude(P, hopf, 1.5, floquet=False)[0]
    h = 0.9 * big.thickness_m
    with pytest.raises(RuntimeError, match=rf"^periodic orbit did not converge at thickness_m = {h:g}: .*progress"):
        periodic_orbit(P.replace(thickness_m=h), big, floquet=False)
