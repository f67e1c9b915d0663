"""The identical-rolls hypothesis (issue 21 item 2): fitted with the roll pairs tied and
compared by the likelihood ratio (χ² on 3 degrees of freedom); proposed where it holds.

1.5 s records of x1, x2 and the force at 490 and 480 m/min; free: the six roll parameters,
started 5 % off. The far rig (rolls differ by a factor 2 in mass) is rejected by far; the
same rig with roll 2 made equal to roll 1 is not (its p-value is a draw of U(0, 1) under
the hypothesis: the seed's is asserted above 0.05, as the docs state)."""

import pytest

from nip_twin.fit import compare_identical_rolls, fit

from fit_records import TRUTH, pair

ROLLS = ["mass1_kg", "mass2_kg", "stiffness1_N_per_m", "stiffness2_N_per_m", "damping1_Ns_per_m",
         "damping2_Ns_per_m"]
IDENTICAL = TRUTH.replace(mass2_kg=TRUTH.mass1_kg, stiffness2_N_per_m=TRUTH.stiffness1_N_per_m,
                          damping2_Ns_per_m=TRUTH.damping1_Ns_per_m)


def _test(truth):
    ds = pair(1.5, ("x1", "x2", "force"), seed=3, truth=truth)
    start = truth.replace(**{n: 1.05 * getattr(truth, n) for n in ROLLS})
    r = fit(ds, start, ROLLS)
    return compare_identical_rolls(r, ds)


def test_different_rolls_are_told_apart():
    h = _test(TRUTH)
    assert h.dof == 3 and h.statistic > 1e3 and h.p_value < 1e-6 and not h.holds
    assert "the rolls differ" in h.text()


def test_identical_rolls_are_proposed():
    h = _test(IDENTICAL)
    assert h.holds and h.p_value > 0.05, h.text()
    assert "proposed" in h.text()
    tied = h.tied
    assert set(tied.free) == {"mass1_kg=mass2_kg", "stiffness1_N_per_m=stiffness2_N_per_m",
                              "damping1_Ns_per_m=damping2_Ns_per_m"}
    assert tied.params.mass1_kg == tied.params.mass2_kg
    iv = tied.intervals()
    assert iv["mass1_kg=mass2_kg"][0] <= IDENTICAL.mass1_kg <= iv["mass1_kg=mass2_kg"][1]
    assert tied.values["stiffness1_N_per_m=stiffness2_N_per_m"] == pytest.approx(IDENTICAL.stiffness1_N_per_m,
                                                                                  rel=0.01)
