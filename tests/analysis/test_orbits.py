"""Periodic orbits by harmonic balance, their Floquet multipliers and branches (issue 17, item 6).

Checked against the project's own simulator (nip_twin.integrator) and against the Hopf normal
form near the crossing. Edges at 480 m/min (docs/analysis.md "Results at the paper's speeds"):
hold penetration: supercritical 1.03377 mm, subcritical 0.96625 mm; hold load: 1.05134 mm,
0.95005 mm. Distances μ = (h − h_c)/h_c on the side where the cycle lives.
"""

import math

import numpy as np
import pytest

from nip_twin.analysis.bifurcation import settled_amplitude
from nip_twin.analysis.continuation import continue_branch
from nip_twin.analysis.normal_form import normal_form
from nip_twin.analysis.floquet import floquet_multipliers, monodromy_multipliers
from nip_twin.analysis.orbits import orbit_at_amplitude, orbit_start, periodic_orbit
from nip_twin.analysis.stability import speed_crossings
from nip_twin.integrator import NipIntegrator
from nip_twin.params import NipParameters

EDGES = {"penetration": (1.0338e-3, 0.9662e-3), "load": (1.0513e-3, 0.9501e-3)}
DISTANCES = (0.01, 0.02, 0.05, 0.10)
RANGE = (0.75e-3, 1.2e-3)


def _p(hold):
    return NipParameters.default().with_values(speed_mpm=480.0, hold=hold)


@pytest.fixture(scope="module", params=sorted(EDGES))
def edges(request):
    hold = request.param
    p = _p(hold)
    sup, sub = (normal_form(p, s) for s in EDGES[hold])
    assert (sup.kind, sub.kind) == ("supercritical", "subcritical")
    return (hold, p, sup, continue_branch(p, sup, max_points=50, range_=RANGE),
            sub, continue_branch(p, sub, max_points=50, range_=RANGE))


def _orbit_at(branch, thickness_m):
    """The exact orbit at a thickness, from the branch's nearest point (Newton, fixed s)."""
    i = int(np.argmin(np.abs(branch.thickness_m - thickness_m)))
    o = branch.orbits[i]
    return periodic_orbit(o.params.replace(thickness_m=thickness_m), o)


def _thickness(hp, mu):
    return 1.0 / (hp.critical_inverse_thickness_per_m * (1 + mu))


def _end_ratio(orbit, scale, duration_s=30.0):
    """Half peak-to-peak of x1 over the last second of a run started on scale × orbit, / orbit's."""
    initial, past = orbit_start(orbit, scale)
    s = NipIntegrator(orbit.params, 1e-4, initial=initial, past=past).advance(duration_s)
    tail = s.t > duration_s - 1.0
    return 0.5 * (s.x1[tail].max() - s.x1[tail].min()) / orbit.amplitude_x1_m


def test_stable_orbits_match_simulation(edges):
    # supercritical edge: the orbit is the settled simulation (started at the normal form's
    # amplitude, which is 2-27 % off) to 0.2 %, is stable, and the normal form is not
    hold, p, sup, branch, _, _ = edges
    assert branch.stable.all() and len(branch.orbits) >= 15
    omega = 2 * math.pi * sup.chatter_frequency_Hz
    for mu in DISTANCES:
        s = _thickness(sup, mu)
        orb = _orbit_at(branch, s)
        pred = float(sup.amplitude_x1_m(s))
        sim, _ = settled_amplitude(p.replace(thickness_m=s), pred, 60.0, tail_s=2.0, dt_s=1e-4, omega=omega)
        assert orb.amplitude_x1_m == pytest.approx(sim, rel=2e-3), (hold, mu)
        assert orb.stable and orb.max_multiplier < 1.0
        assert abs(pred / sim - 1) > 0.01          # the normal form misses by more than 1 %


def test_unstable_orbits_bracketed_by_simulation(edges):
    # subcritical edge: started 10 % inside the orbit the nip decays, 10 % outside it grows
    hold, p, _, _, sub, branch = edges
    assert not branch.stable.any()
    for mu in DISTANCES:
        orb = _orbit_at(branch, _thickness(sub, mu))
        assert orb.stable is False and orb.max_multiplier > 1.0
        assert _end_ratio(orb, 0.9) < 0.9, (hold, mu)
        assert _end_ratio(orb, 1.1) > 1.1, (hold, mu)


def test_large_stable_cycle_beside_the_subcritical_edge(edges):
    # on the stable side of the subcritical edge the supercritical branch (continued through
    # the stripe into contact loss) is the coexisting large cycle: simulation settles on it
    hold, p, _, sup_branch, sub, _ = edges
    for mu in (0.02, 0.10):
        orb = _orbit_at(sup_branch, _thickness(sub, mu))
        sim, _ = settled_amplitude(orb.params, 1.05 * orb.amplitude_x1_m, 40.0, tail_s=2.0, dt_s=1e-4,
                                   omega=orb.omega)
        assert orb.amplitude_x1_m == pytest.approx(sim, rel=2e-3), (hold, mu)
        assert orb.stable and orb.contact_loss_fraction > 0.1


def test_tends_to_normal_form_at_the_crossing():
    # amplitude → normal form's, nontrivial multiplier → 1 as 1 + 2 g2 r² T (sign = the kind)
    for near in EDGES["penetration"]:
        p = _p("penetration")
        hp = normal_form(p, near)
        errs = []
        for a in (0.01, 0.04):
            orb, _ = orbit_at_amplitude(p, hp, a)
            nf = float(hp.amplitude_x1_m(orb.thickness_m))
            errs.append(abs(orb.amplitude_x1_m / nf - 1))
            mu1 = orb.multipliers[np.argmin(np.abs(orb.multipliers - 1))]
            pred = 2 * hp.g2 * nf**2 * orb.period_s
            assert (mu1.real - 1) == pytest.approx(pred, rel=0.02)
            assert abs(orb.trivial_multiplier - 1) < 1e-10
        assert errs[0] < 5e-5 and errs[0] < errs[1] / 10      # O(distance) = O(a²)


def test_hill_multipliers_agree_with_monodromy():
    p = _p("penetration")
    hp = normal_form(p, EDGES["penetration"][0])
    for a in (0.2, 0.8):
        orb, _ = orbit_at_amplitude(p, hp, a)
        mono, triv = monodromy_multipliers(orb)
        assert abs(triv - 1) < 1e-4
        top = orb.multipliers[:5]
        for m in top:
            assert np.min(np.abs(mono - m)) < 1e-4
    # a standalone orbit (no branch): default guesses give the same leading multiplier
    m, _, _ = floquet_multipliers(orb)
    assert np.abs(m[0]) == pytest.approx(np.abs(orb.multipliers[0]), abs=1e-8)


def test_harmonic_convergence_in_contact():
    # no contact loss: geometric convergence in K
    p = _p("penetration")
    hp = normal_form(p, EDGES["penetration"][0])
    amps = [orbit_at_amplitude(p, hp, 0.6, harmonics=k, floquet=False)[0] for k in (4, 8, 32)]
    assert amps[2].contact_loss_fraction == 0.0
    e4 = abs(amps[0].amplitude_x1_m - amps[2].amplitude_x1_m) / amps[2].amplitude_x1_m
    e8 = abs(amps[1].amplitude_x1_m - amps[2].amplitude_x1_m) / amps[2].amplitude_x1_m
    assert e8 < 1e-7 and e8 < e4 / 100


def test_speed_fold_located():
    # default parameters (hold load, 1 mm): the subcritical branch born at 502.46 m/min turns
    # back at a fold near 462.30 m/min (in contact loss, 38 % of the period) and returns
    # stable; the fold's speed agrees to 1e-6 between AFT grids 2048 and 4096
    p = NipParameters.default()
    cr = [c for c in speed_crossings(p, 8.0, 9.0)]
    hp = normal_form(p.replace(speed_mps=cr[1].value), 1e-3)
    assert hp.kind == "subcritical"
    folds = []
    for grid in (2048, 4096):
        # 40 points: the branch goes ~0.7 m/min past the fold. With 30 it stopped 0.2 m/min past
        # it, where the fold's own multiplier is still ≈ 0.982 (Hill; the 96-step monodromy
        # cannot resolve it from the trivial one there, and which point the branch's steps
        # land on differs between machines' floating point): the stable side's checks below
        # need the orbit clear of the fold (all its multipliers ≈ 0.9745).
        br = continue_branch(p, hp, parameter="speed", max_points=40, range_=(7.3, 9.3), grid=grid)
        assert len(br.folds) == 1
        folds.append(br.folds[0])
    v1, v2 = folds[0].value, folds[1].value
    assert abs(v1 / v2 - 1) < 1e-6
    assert 462.0 < v2 * 60 < 462.6 and abs(folds[1].tangent_component) < 1e-9
    # stability changes at the fold: unstable before, stable after; simulation agrees
    st = br.stable
    k = next(i for i in range(1, len(br.orbits)) if br.speed_mps[i] > br.speed_mps[i - 1])
    assert not st[:k - 1].any() and st[k + 1:].all()
    before = min(br.orbits[:k], key=lambda o: abs(o.speed_mps * 60 - 470.0))
    assert _end_ratio(before, 0.9) < 0.9 and _end_ratio(before, 1.1) > 1.0
    # the stable side: started 0.2 % inside or 2 % outside the orbit's shape, the nip returns
    # to it (2 % inside decays: the unstable orbit is only 0.4 % below, so near the fold; a
    # cosine start of the same amplitude decays too: the shape, 38 % contact loss, matters)
    after = br.orbits[-1]
    assert after.stable and after.max_multiplier < 0.98
    mono, _ = monodromy_multipliers(after)
    assert np.abs(mono[0]) == pytest.approx(after.max_multiplier, abs=1e-3)
    assert _end_ratio(after, 0.998) == pytest.approx(1.0, abs=1e-3)
    assert _end_ratio(after, 1.02) == pytest.approx(1.0, abs=1e-3)


def test_bad_input():
    p = _p("load")
    hp = normal_form(p, EDGES["load"][0])
    with pytest.raises(ValueError, match="parameter"):
        continue_branch(p, hp, parameter="load")
    with pytest.raises(ValueError, match="harmonics"):
        orbit_at_amplitude(p, hp, 0.1, harmonics=1)
    with pytest.raises(ValueError, match="range_"):
        continue_branch(p, hp, range_=(1.1e-3, 0.9e-3))
